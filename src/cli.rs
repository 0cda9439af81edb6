//! Command-line front end: parses arguments and dispatches to one module per subcommand.
//!
//! Only this layer touches files, the terminal and the network.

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
    /// Solve a TSPLIB EUC_2D instance and print the tour as 0-based node indices.
    Tsp(tsp::TspArgs),
}

/// Parses the command line and runs the chosen subcommand.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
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
