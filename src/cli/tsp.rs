//! `safegpt tsp FILE.tsp [--time-limit MS]`.

use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt tsp`.
#[derive(Debug, clap::Args)]
pub struct TspArgs {
    /// A TSPLIB file with EUC_2D coordinates.
    pub file: PathBuf,
    /// Time budget for the iterated local search, milliseconds (0: local search only).
    #[arg(long, default_value_t = 0)]
    pub time_limit: u64,
}

/// Runs the command.
pub fn run(_args: &TspArgs) -> miette::Result<ExitCode> {
    Err(miette::miette!("the TSP solver is not built yet"))
}
