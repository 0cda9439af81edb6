//! `safegpt run [SCENARIO] --seed N --policy NAME --out DIR --trace --format table|json`.

use miette::{IntoDiagnostic, WrapErr};
use safegpt_dsl::OutputFormat;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_engine::time::{SimDuration, SimTime};
use safegpt_engine::trace;
use safegpt_lab::run::{render_table, run_episode_until};
use safegpt_llm::request::sha256_hex;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

/// How results are printed on the terminal.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum Format {
    /// A human table.
    Table,
    /// The report as JSON.
    Json,
}

/// Arguments of `safegpt run`.
#[derive(Debug, clap::Args)]
pub(super) struct RunArgs {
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
    /// Write `report.json` (and `trace.jsonl` with `--trace`) into this folder, with a
    /// `manifest.json` that says what produced them (version, scenario hashes, seed, policy,
    /// cassette) and their SHA-256.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Record the full event trace (written to `--out`, or to stdout as JSON lines without it).
    #[arg(long)]
    pub trace: bool,
    /// Also write `view.html`, an animated page of the episode, into `--out` (implies
    /// `--trace`).
    #[arg(long, requires = "out")]
    pub view: bool,
    /// End the episode at this simulated time, seconds, as if interrupted. Everything up to
    /// then is as in the full episode (the horizon still counts for every decision), so a
    /// cassette that covers only the start of an episode replays with it.
    #[arg(long, value_name = "SECONDS", value_parser = parse_stop_at)]
    pub stop_at: Option<f64>,
    /// Terminal output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// LLM options (backend, cassette, models).
    #[command(flatten)]
    pub llm: super::LlmArgs,
    /// Checkpoints of the learned policies.
    #[command(flatten)]
    pub checkpoints: super::CheckpointArgs,
}

/// Runs the command.
pub(super) fn run(args: &RunArgs) -> miette::Result<ExitCode> {
    let (mut scenario, outputs, source_hash) = match &args.scenario {
        Some(path) => {
            // `--policy NAME` is `--set policy=NAME`: parameters of the file's own policy that
            // NAME does not take are left out with a warning.
            let mut sets = args.sets.clone();
            sets.extend(args.policy.iter().map(|p| format!("policy={p}")));
            let loaded = super::load_scenario(path, &sets, false)?;
            (loaded.scenario, loaded.outputs, Some(loaded.source_hash))
        }
        None => (Scenario::paper(), safegpt_dsl::OutputSpec::default(), None),
    };
    let out_dir = args.out.clone().or_else(|| {
        args.scenario
            .as_deref()
            .and_then(|p| super::outputs_dir(p, &outputs))
    });
    let formats = &outputs.formats;
    let wants_trace = outputs.trace || formats.contains(&OutputFormat::Jsonl);
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    if let Some(policy) = &args.policy {
        scenario.policy.name = policy.clone();
    }
    let checkpoints = args.checkpoints.by_policy();
    if let Some(other) = checkpoints.keys().find(|p| **p != scenario.policy.name) {
        return Err(miette::miette!(
            "--checkpoint {other}=... names `{other}`, but this run flies `{}`",
            scenario.policy.name
        ));
    }
    if let Some(path) = checkpoints.get(&scenario.policy.name) {
        safegpt_lab::compare::with_checkpoint(&mut scenario, path);
    }
    let started = Instant::now();
    let ctx = args.llm.context(args.scenario.as_deref())?;
    let trace = args.trace || wants_trace || args.view;
    let stop_at = args
        .stop_at
        .map(|secs| SimTime::ZERO + SimDuration::from_secs_f64(secs));
    let outcome =
        run_episode_until(&scenario, SimOptions { trace }, &ctx, stop_at).into_diagnostic()?;
    let wall = started.elapsed().as_secs_f64();
    if let Some(w) = safegpt_lab::run::checkpoint_warning(&outcome.report) {
        eprintln!("{w}");
    }
    let report_json = serde_json::to_string_pretty(&outcome.report).into_diagnostic()? + "\n";
    if let Some(dir) = &out_dir {
        std::fs::create_dir_all(dir)
            .into_diagnostic()
            .wrap_err_with(|| format!("cannot create {}", dir.display()))?;
        let mut files = serde_json::Map::new();
        // The report is the run's record: written unless `formats` leaves `json` out.
        if formats.is_empty() || formats.contains(&OutputFormat::Json) {
            super::write_atomic(&dir.join("report.json"), report_json.as_bytes())?;
            files.insert(
                "report.json".into(),
                sha256_hex(report_json.as_bytes()).into(),
            );
        }
        if formats.contains(&OutputFormat::Csv) {
            let csv = drones_csv(&outcome.report);
            super::write_atomic(&dir.join("drones.csv"), csv.as_bytes())?;
            files.insert("drones.csv".into(), sha256_hex(csv.as_bytes()).into());
        }
        if trace {
            let lines = trace::to_json_lines(&outcome.trace);
            super::write_atomic(&dir.join("trace.jsonl"), lines.as_bytes())?;
            files.insert("trace.jsonl".into(), sha256_hex(lines.as_bytes()).into());
        }
        let manifest = manifest(
            args,
            &scenario,
            source_hash.as_deref(),
            &ctx,
            &outcome.report.engine_version,
            files,
        );
        let text = serde_json::to_string_pretty(&manifest).into_diagnostic()? + "\n";
        super::write_atomic(&dir.join("manifest.json"), text.as_bytes())?;
        if args.view {
            super::view::write_for_run(dir, &scenario, &outcome.trace, &outcome.report)?;
            eprintln!("viewer: {}", dir.join("view.html").display());
        }
    }
    match args.format {
        Format::Table => print!("{}", render_table(&outcome.report, Some(wall))),
        Format::Json => print!("{report_json}"),
    }
    if args.trace && out_dir.is_none() {
        print!("{}", trace::to_json_lines(&outcome.trace));
    }
    Ok(ExitCode::SUCCESS)
}

/// One row per drone: the run table's columns, machine-readable.
fn drones_csv(r: &safegpt_engine::report::EpisodeReport) -> String {
    let mut s = String::from(
        "drone,energy_used_kwh,energy_used_pct_of_capacity,charged_kwh,distance_m,deliveries,trips,charging_s,min_soc_pct,lost,inactive\n",
    );
    for d in &r.drones {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            d.drone,
            d.energy_used_kwh,
            d.energy_used_pct,
            d.charged_kwh,
            d.distance_m,
            d.deliveries,
            d.trips,
            d.charging_s,
            d.min_soc_pct,
            d.lost,
            d.inactive
        ));
    }
    s
}

/// What produced a run's files, so a published result can be traced back and re-run: the
/// versions, the hash of the scenario files read (`source_hash`, as `safegpt check` prints)
/// and of the scenario actually run after `--set`, `--seed` and `--policy`
/// (`scenario_sha256`, over its JSON), the seed, the policy, the LLM backend and cassette
/// (file name, mode and SHA-256), and the SHA-256 of every file written. Nothing here
/// depends on the wall clock or on where the checkout is.
fn manifest(
    args: &RunArgs,
    scenario: &Scenario,
    source_hash: Option<&str>,
    ctx: &safegpt_policies::PolicyContext,
    engine_version: &str,
    files: serde_json::Map<String, serde_json::Value>,
) -> serde_json::Value {
    let scenario_json = serde_json::to_string(scenario).unwrap_or_default();
    let llm = &ctx.llm;
    let cassette_path = llm.cassette_for(scenario.seed, &scenario.policy.name);
    let cassette = cassette_path.as_ref().map(|path| {
        serde_json::json!({
            "file": path.file_name().map(|n| n.to_string_lossy().into_owned()),
            "mode": llm.mode,
            "sha256": std::fs::read(path).ok().map(|b| sha256_hex(&b)),
        })
    });
    let mut manifest = serde_json::json!({
        "safegpt_version": env!("CARGO_PKG_VERSION"),
        "engine_version": engine_version,
        "scenario": scenario.name,
        "scenario_file": args
            .scenario
            .as_ref()
            .and_then(|p| p.file_name())
            .map(|n| n.to_string_lossy().into_owned()),
        // As typed, when relative (an absolute path would name this machine's folders):
        // `safegpt view` resolves it against the folder it runs in.
        "scenario_path": args
            .scenario
            .as_ref()
            .filter(|p| p.is_relative())
            .map(|p| p.to_string_lossy().replace('\\', "/")),
        "source_hash": source_hash,
        "sets": args.sets,
        "scenario_sha256": sha256_hex(scenario_json.as_bytes()),
        "seed": scenario.seed,
        "policy": scenario.policy.name,
        "llm_backend": llm.backend,
        "llm_on_error": llm.on_error,
        "cassette": cassette,
        "files": files,
    });
    if let Some(secs) = args.stop_at {
        manifest["stop_at_s"] = secs.into();
    }
    manifest
}

/// A `--stop-at` time: finite, not negative.
fn parse_stop_at(text: &str) -> Result<f64, String> {
    match text.trim_end_matches('s').trim().parse::<f64>() {
        Ok(secs) if secs.is_finite() && secs >= 0.0 => Ok(secs),
        _ => Err(format!(
            "expected a simulated time in seconds, such as 450 or 450s; found `{text}`"
        )),
    }
}
