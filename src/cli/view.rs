//! `safegpt view TRACE [TRACE2] --scenario SCN --out FILE`: an HTML page that animates one
//! episode, or two side by side on a shared clock.

use miette::{IntoDiagnostic, WrapErr, miette};
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::trace::TraceRecord;
use safegpt_lab::view::{self, EpisodeView};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `safegpt view`.
#[derive(Debug, clap::Args)]
pub(super) struct ViewArgs {
    /// One or two traces: a `trace.jsonl`, or a `run --out` folder holding one. A
    /// `report.json` beside it supplies the policy name and the seed.
    #[arg(required = true, num_args = 1..=2)]
    pub traces: Vec<PathBuf>,
    /// The scenario the episodes ran (default: the built-in paper scenario).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The `--set` overrides the episodes ran with (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// The seed the episodes ran with (default: from `report.json`, else the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where to write the page (default: `view.html` beside the first trace).
    #[arg(long, short)]
    pub out: Option<PathBuf>,
}

/// Runs the command.
pub(super) fn run(args: &ViewArgs) -> miette::Result<ExitCode> {
    for path in &args.traces {
        refuse_scenario_as_trace(path)?;
    }
    let scenario = match (&args.scenario, recorded_scenario(&args.traces[0])) {
        (Some(path), _) => super::load_scenario(path, &args.sets, true)?.scenario,
        (None, Some((path, sets))) if args.sets.is_empty() => {
            super::load_scenario(&path, &sets, true)?.scenario
        }
        (None, _) if args.sets.is_empty() => Scenario::paper(),
        (None, _) => return Err(miette!("--set needs --scenario")),
    };
    let mut episodes = Vec::new();
    for path in &args.traces {
        episodes.push(load_episode(
            path,
            &scenario,
            args.scenario.as_deref(),
            args.seed,
        )?);
    }
    let html = view::render_html(&episodes).into_diagnostic()?;
    let out = match &args.out {
        Some(p) => p.clone(),
        None => trace_file(&args.traces[0])
            .parent()
            .unwrap_or(Path::new("."))
            .join("view.html"),
    };
    super::write_atomic(&out, html.as_bytes())?;
    println!("wrote {} ({} kB)", out.display(), html.len().div_ceil(1024));
    Ok(ExitCode::SUCCESS)
}

/// Writes `view.html` for a finished run into `dir` (used by `safegpt run --view`).
pub(crate) fn write_for_run(
    dir: &Path,
    scenario: &Scenario,
    trace: &[TraceRecord],
    report: &EpisodeReport,
) -> miette::Result<()> {
    let episode = view::episode_view(scenario, trace, &report.policy)
        .into_diagnostic()?
        .with_ledger(&report.safety);
    let html = view::render_html(&[episode]).into_diagnostic()?;
    super::write_atomic(&dir.join("view.html"), html.as_bytes())
}

/// The scenario file and `--set` values a `run --out` folder was made with, from its
/// `manifest.json` (`scenario_path` as typed then, resolved against the current folder);
/// `None` for a bare trace, an older manifest, or a file that is not there.
fn recorded_scenario(trace: &Path) -> Option<(PathBuf, Vec<String>)> {
    let dir = trace_file(trace).parent()?.to_path_buf();
    let text = std::fs::read_to_string(dir.join("manifest.json")).ok()?;
    let m: serde_json::Value = serde_json::from_str(&text).ok()?;
    let path = PathBuf::from(m.get("scenario_path")?.as_str()?);
    let sets = m
        .get("sets")
        .and_then(|s| s.as_array())
        .map(|a| {
            a.iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect()
        })
        .unwrap_or_default();
    path.is_file().then_some((path, sets))
}

fn trace_file(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("trace.jsonl")
    } else {
        path.to_path_buf()
    }
}

/// A scenario file where a trace belongs is a mistake with a known fix: run it first.
fn refuse_scenario_as_trace(path: &Path) -> miette::Result<()> {
    if path.is_file() && path.extension().is_some_and(|e| e == "scn") {
        let p = path.display();
        return Err(miette!(
            help = format!(
                "run it with a trace first, then view the folder:\n  safegpt run {p} --out \
                 out/run1 --view    (writes out/run1/view.html)\n  safegpt view out/run1 \
                 --scenario {p}"
            ),
            "{p} is a scenario, not a trace: `view` shows an episode that `run` recorded"
        ));
    }
    Ok(())
}

fn load_episode(
    path: &Path,
    scenario: &Scenario,
    given: Option<&Path>,
    seed: Option<u64>,
) -> miette::Result<EpisodeView> {
    let file = trace_file(path);
    let text = std::fs::read_to_string(&file)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot read {}", file.display()))?;
    let trace = view::parse_trace(&text)
        .into_diagnostic()
        .wrap_err_with(|| format!("in {}", file.display()))?;
    let report_path = file.with_file_name("report.json");
    let report: Option<EpisodeReport> = match std::fs::read_to_string(&report_path) {
        Ok(text) => Some(
            serde_json::from_str(&text)
                .into_diagnostic()
                .wrap_err_with(|| format!("cannot read {}", report_path.display()))?,
        ),
        Err(_) => None,
    };
    let mut scenario = scenario.clone();
    if let Some(r) = &report {
        if r.scenario != scenario.name {
            let fix = match given {
                Some(g) => format!(
                    "--scenario {} is `{}`: pass the file of scenario `{}` instead",
                    g.display(),
                    scenario.name,
                    r.scenario
                ),
                None => format!("pass the file of scenario `{}` with --scenario", r.scenario),
            };
            return Err(miette!(
                "{} was recorded with scenario `{}`, not `{}`; {fix}",
                file.display(),
                r.scenario,
                scenario.name
            ));
        }
        scenario.seed = r.seed;
    }
    if let Some(s) = seed {
        scenario.seed = s;
    }
    let policy = report
        .as_ref()
        .map_or(scenario.policy.name.clone(), |r| r.policy.clone());
    let shown = view::episode_view(&scenario, &trace, &policy)
        .into_diagnostic()
        .wrap_err_with(|| format!("cannot show {}", file.display()))?;
    Ok(match &report {
        Some(r) => shown.with_ledger(&r.safety),
        None => shown,
    })
}
