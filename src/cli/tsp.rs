//! `safegpt tsp FILE.tsp [--time-limit MS]`.
//!
//! Reads a TSPLIB `EUC_2D` instance, solves it with the engine's routing module (local search,
//! then an iterated local search for `--time-limit` milliseconds) and prints the tour as
//! whitespace-separated 0-based node indices on stdout. The tour length (TSPLIB nint metric) and
//! the solve time go to stderr as `length=... time_s=...`, so other tools can read them.

use miette::{LabeledSpan, NamedSource, miette};
use safegpt_engine::routing::{SolverOptions, solve_closed, tsplib};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Arguments of `safegpt tsp`.
#[derive(Debug, clap::Args)]
pub(super) struct TspArgs {
    /// A TSPLIB file with EUC_2D coordinates.
    pub file: PathBuf,
    /// Time budget for the iterated local search, milliseconds (0: local search only).
    #[arg(long, default_value_t = 0)]
    pub time_limit: u64,
}

/// Runs the command.
pub(super) fn run(args: &TspArgs) -> miette::Result<ExitCode> {
    let shown = args.file.display().to_string();
    let text =
        std::fs::read_to_string(&args.file).map_err(|e| miette!("cannot read `{shown}`: {e}"))?;
    let instance = tsplib::parse(&text).map_err(|e| report(&shown, &text, &e))?;
    let started = Instant::now();
    let options = if args.time_limit > 0 {
        SolverOptions::with_time_limit(Duration::from_millis(args.time_limit))
    } else {
        SolverOptions::default()
    };
    let tour = solve_closed(&instance.costs(), &options);
    let elapsed = started.elapsed();
    let line = tour
        .order()
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(" ");
    let mut out = std::io::stdout().lock();
    writeln!(out, "{line}").map_err(|e| miette!("cannot write the tour: {e}"))?;
    eprintln!(
        "length={} time_s={:.6}",
        tour.length(),
        elapsed.as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// A report for a parse error, pointing at the offending line when there is one.
fn report(shown: &str, text: &str, err: &tsplib::TsplibError) -> miette::Report {
    let message = format!("`{shown}` is not a TSPLIB EUC_2D instance: {err}");
    report_parse_error(shown, text, &message, err.line())
}

/// A report of `message` about file `shown`, pointing at 1-based `line` of `text` if given.
pub(super) fn report_parse_error(
    shown: &str,
    text: &str,
    message: &str,
    line: Option<usize>,
) -> miette::Report {
    match line.and_then(|l| line_span(text, l)) {
        Some((start, len)) => miette!(
            labels = vec![LabeledSpan::at(start..start + len, "here")],
            "{message}"
        )
        .with_source_code(NamedSource::new(shown, text.to_string())),
        None => miette!("{message}"),
    }
}

/// Byte offset and length of the 1-based line `line` of `text` (without its line break).
fn line_span(text: &str, line: usize) -> Option<(usize, usize)> {
    let mut start = 0;
    for (i, l) in text.split_inclusive('\n').enumerate() {
        if i + 1 == line {
            let body = l.trim_end_matches(['\n', '\r']);
            return Some((start, body.len()));
        }
        start += l.len();
    }
    None
}
