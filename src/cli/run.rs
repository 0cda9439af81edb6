//! `safegpt run [SCENARIO] --seed N --policy NAME --out DIR --trace --format table|json`.

use miette::{IntoDiagnostic, WrapErr};
use safegpt::run::{render_table, run_episode};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_engine::trace;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// How results are printed on the terminal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// A human table.
    Table,
    /// The report as JSON.
    Json,
}

/// Arguments of `safegpt run`.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// A `.scn` scenario file (default: the built-in paper scenario).
    pub scenario: Option<PathBuf>,
    /// Override a scenario value, e.g. `--set fleet.size=20` (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// Override the scenario's root seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the scenario's policy.
    #[arg(long)]
    pub policy: Option<String>,
    /// Write `report.json` (and `trace.jsonl` with `--trace`) into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Record the full event trace (written to `--out`, or to stdout as JSON lines without it).
    #[arg(long)]
    pub trace: bool,
    /// Terminal output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// LLM options (backend, cassette, models).
    #[command(flatten)]
    pub llm: super::LlmArgs,
}

/// Runs the command.
pub fn run(args: &RunArgs) -> miette::Result<ExitCode> {
    let (mut scenario, wants_trace) = match &args.scenario {
        Some(path) => {
            let loaded = super::load_scenario(path, &args.sets)?;
            (loaded.scenario, loaded.outputs.trace)
        }
        None => (Scenario::paper(), false),
    };
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(policy) = &args.policy {
        scenario.policy.name = policy.clone();
    }
    let started = Instant::now();
    let ctx = args.llm.context(args.scenario.as_deref())?;
    let trace = args.trace || wants_trace;
    let outcome = run_episode(&scenario, SimOptions { trace }, &ctx).into_diagnostic()?;
    let wall = started.elapsed().as_secs_f64();
    let report_json = serde_json::to_string_pretty(&outcome.report).into_diagnostic()? + "\n";
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot create {}", dir.display()))?;
        super::write_atomic(&dir.join("report.json"), report_json.as_bytes())?;
        if trace {
            let lines = trace::to_json_lines(&outcome.trace);
            super::write_atomic(&dir.join("trace.jsonl"), lines.as_bytes())?;
        }
    }
    match args.format {
        Format::Table => print!("{}", render_table(&outcome.report, Some(wall))),
        Format::Json => print!("{report_json}"),
    }
    if args.trace && args.out.is_none() {
        print!("{}", trace::to_json_lines(&outcome.trace));
    }
    Ok(ExitCode::SUCCESS)
}
