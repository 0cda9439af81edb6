//! `safegpt fmt`.

use std::process::ExitCode;

/// Arguments of `safegpt fmt`.
#[derive(Debug, clap::Args)]
pub struct FmtArgs {
    /// Scenario files.
    pub files: Vec<std::path::PathBuf>,
}

/// Runs the command.
pub fn run(_args: &FmtArgs) -> miette::Result<ExitCode> {
    Err(miette::miette!("`safegpt fmt` is not built yet"))
}
