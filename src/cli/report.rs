//! `safegpt report DIR`: the folder's tables as Markdown on standard output.

use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt report`.
#[derive(Debug, clap::Args)]
pub(super) struct ReportArgs {
    /// A results folder: of `compare --out`, `sweep --out`, or holding `train --log` files
    /// (a training log file itself also works).
    pub dir: PathBuf,
}

/// Runs the command.
pub(super) fn run(args: &ReportArgs) -> miette::Result<ExitCode> {
    let results = super::plot::load(&args.dir)?;
    let text = safegpt_lab::tables::markdown(&results);
    let mut stdout = std::io::stdout().lock();
    // A closed pipe (`| head`) is not an error worth a report.
    let _ = stdout.write_all(text.as_bytes());
    Ok(ExitCode::SUCCESS)
}
