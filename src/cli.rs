//! Command-line front end: parses arguments and dispatches to one module per subcommand.
//!
//! Only this layer touches files, the terminal and the network.

mod check;
mod fmt;
mod tsp;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// SafeGPT: a deterministic UAV delivery simulator with a two-tier LLM planner and a shield.
#[derive(Debug, Parser)]
#[command(name = "safegpt", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Parse, resolve and validate scenario files; exit 1 if any has an error.
    Check(check::CheckArgs),
    /// Rewrite scenario files in the canonical layout (or `--check` that they are).
    Fmt(fmt::FmtArgs),
    /// Solve a TSPLIB EUC_2D instance and print the tour as 0-based node indices.
    Tsp(tsp::TspArgs),
}

/// Parses the command line and runs the chosen subcommand.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Check(args) => check::run(args),
        Command::Fmt(args) => fmt::run(args),
        Command::Tsp(args) => tsp::run(args),
    };
    match result {
        Ok(code) => code,
        Err(report) => {
            eprintln!("{report:?}");
            ExitCode::FAILURE
        }
    }
}
