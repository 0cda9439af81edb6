//! `safegpt lsp`: the language server of `.scn` files on standard input and output, for
//! editors (`docs/editors.md`). It reports what `safegpt check` reports, as the user types.

use miette::IntoDiagnostic;
use std::process::ExitCode;

/// Arguments of `safegpt lsp` (none: editors start it and talk on stdio).
#[derive(Debug, clap::Args)]
pub(super) struct LspArgs {
    /// Accepted and ignored: the transport is always standard input and output (some
    /// clients pass it).
    #[arg(long)]
    pub stdio: bool,
}

/// Runs the server until the client sends `exit`.
pub(super) fn run(_args: &LspArgs) -> miette::Result<ExitCode> {
    safegpt_lsp::run_stdio().into_diagnostic()?;
    Ok(ExitCode::SUCCESS)
}
