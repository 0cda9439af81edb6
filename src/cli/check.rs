//! `safegpt check`.

use std::process::ExitCode;

/// Arguments of `safegpt check`.
#[derive(Debug, clap::Args)]
pub struct CheckArgs {
    /// Scenario files.
    pub files: Vec<std::path::PathBuf>,
}

/// Runs the command.
pub fn run(_args: &CheckArgs) -> miette::Result<ExitCode> {
    Err(miette::miette!("`safegpt check` is not built yet"))
}
