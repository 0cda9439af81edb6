//! Command-line front end: parses arguments and dispatches to one module per subcommand.
//!
//! Only this layer touches files, the terminal and the network.

mod calibrate;
mod check;
mod compare;
mod fmt;
mod lsp;
mod merge;
mod plot;
mod progress;
mod report;
mod run;
mod sweep;
mod train;
mod tsp;
mod view;
mod vrp;

use clap::{Parser, Subcommand};
use miette::IntoDiagnostic;
use std::path::Path;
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
    /// Run one episode and print its report.
    Run(run::RunArgs),
    /// Estimate a recorded model's hallucination rates (per kind, and by state with linfa).
    Calibrate(calibrate::CalibrateArgs),
    /// Run every policy on the same customers and print the paper's tables.
    Compare(compare::CompareArgs),
    /// Parse, resolve and validate scenario files; exit 1 if any has an error.
    Check(check::CheckArgs),
    /// Rewrite scenario files in the canonical layout (or `--check` that they are).
    Fmt(fmt::FmtArgs),
    /// Serve the `.scn` language to an editor over stdio (diagnostics, hover, completion,
    /// definitions, formatting).
    Lsp(lsp::LspArgs),
    /// Run every point of a sweep x seeds x policies in parallel into a results folder.
    Sweep(sweep::SweepArgs),
    /// Join the folders of `sweep --shard K/N` slices into one sweep folder.
    Merge(merge::MergeArgs),
    /// Draw the figures of a comparison, training run or sweep folder as SVG and PNG.
    Plot(plot::PlotArgs),
    /// Print the tables of a comparison, training run or sweep folder as Markdown.
    Report(report::ReportArgs),
    /// Train the learned layer of `safegpt` or `rl_only` and write a checkpoint.
    Train(train::TrainArgs),
    /// Solve a TSPLIB EUC_2D instance and print the tour as 0-based node indices.
    Tsp(tsp::TspArgs),
    /// Plan a CVRPLIB instance or a scenario's customers with the fleet planner and print the
    /// routes.
    Vrp(vrp::VrpArgs),
    /// Write an HTML page that animates one episode's trace, or two side by side.
    View(view::ViewArgs),
}

/// Parses the command line and runs the chosen subcommand.
pub(crate) fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Run(args) => run::run(args),
        Command::Calibrate(args) => calibrate::run(args),
        Command::Check(args) => check::run(args),
        Command::Compare(args) => compare::run(args),
        Command::Fmt(args) => fmt::run(args),
        Command::Lsp(args) => lsp::run(args),
        Command::Tsp(args) => tsp::run(args),
        Command::Vrp(args) => vrp::run(args),
        Command::Train(args) => train::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Merge(args) => merge::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Report(args) => report::run(args),
        Command::View(args) => view::run(args),
    };
    match result {
        Ok(code) => code,
        Err(report) => {
            eprintln!("{report:?}");
            ExitCode::FAILURE
        }
    }
}

/// Loads a `.scn` file (with `--set` overrides) into an engine scenario; on failure prints
/// every diagnostic and returns an error.
/// `shared`: the policy parameters serve several policies (see
/// [`safegpt_lab::load::load_scenario`]).
pub(crate) fn load_scenario(
    path: &Path,
    sets: &[String],
    shared: bool,
) -> miette::Result<safegpt_dsl::Loaded> {
    safegpt_lab::load::load_scenario(path, sets, &[], shared)
        .map(warn)
        .map_err(|d| load_failure(path, &d))
}

/// Prints a loaded scenario's warnings (policy parameters a `--set policy=...` left out) to
/// stderr, and passes it on.
fn warn(loaded: safegpt_dsl::Loaded) -> safegpt_dsl::Loaded {
    if !loaded.warnings.problems().is_empty() {
        eprint!("{}", loaded.warnings.render_human());
    }
    loaded
}

/// Prints the diagnostics of a scenario that did not load, and the closing line: where the
/// problems are, and what to run next. A file that cannot be read, or a bad `--set`, is not
/// something `safegpt check` on the file would show.
fn load_failure(path: &Path, d: &safegpt_dsl::Diagnostics) -> miette::Report {
    eprint!("{}", d.render_human());
    let problems = d.problems();
    let all = |prefix: &str| problems.iter().all(|p| p.code.starts_with(prefix));
    if all("scn::io") {
        miette::miette!("nothing was run")
    } else if all("scn::set") {
        miette::miette!(
            "{} `--set` problem(s) above; nothing was run",
            problems.len()
        )
    } else {
        miette::miette!(
            "{} has {} problem(s); fix them and run `safegpt check {}`",
            path.display(),
            problems.len(),
            path.display()
        )
    }
}

/// [`load_scenario`] with sweep axes from the command line.
pub(crate) fn load_scenario_sweeping(
    path: &Path,
    sets: &[String],
    axes: &[String],
    shared: bool,
) -> miette::Result<safegpt_dsl::Loaded> {
    safegpt_lab::load::load_scenario(path, sets, axes, shared)
        .map(warn)
        .map_err(|d| load_failure(path, &d))
}

/// The scenario's `outputs.dir`, resolved against the folder of the scenario file (as its
/// imports are); `None` when the file names none.
pub(crate) fn outputs_dir(
    scenario: &Path,
    outputs: &safegpt_dsl::OutputSpec,
) -> Option<std::path::PathBuf> {
    let dir = outputs.dir.as_ref()?;
    Some(
        scenario
            .parent()
            .map_or_else(|| std::path::PathBuf::from(dir), |p| p.join(dir)),
    )
}

/// Writes `bytes` to `path` atomically (see [`safegpt_lab::io::write_atomic`]).
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> miette::Result<()> {
    safegpt_lab::io::write_atomic(path, bytes).map_err(|e| miette::miette!("{e}"))
}

/// LLM options shared by every command that runs episodes.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct LlmArgs {
    /// Run configuration file (default: `safegpt.toml` in the current folder, if present).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Which model answers the LLM tiers.
    #[arg(long, value_parser = named(&safegpt_llm::BackendKind::ALL, safegpt_llm::BackendKind::name))]
    pub backend: Option<safegpt_llm::BackendKind>,
    /// A cassette to replay from or record into. `{seed}` and `{policy}` in the path are
    /// replaced per episode, so `compare` can replay one cassette per seed and policy.
    #[arg(long)]
    pub cassette: Option<std::path::PathBuf>,
    /// How the cassette is used.
    #[arg(long, value_parser = named(&safegpt_llm::RecordMode::ALL, safegpt_llm::RecordMode::name))]
    pub record_mode: Option<safegpt_llm::RecordMode>,
    /// What replay does with a request the cassette holds no reply for: stop (`strict`) or
    /// let the synthetic stand-in answer it, counted in the report (`stand_in`).
    #[arg(long, value_parser = named(&safegpt_llm::OnCassetteMiss::ALL, safegpt_llm::OnCassetteMiss::name))]
    pub on_cassette_miss: Option<safegpt_llm::OnCassetteMiss>,
    /// The stand-in's profile for `--on-cassette-miss stand_in`: a run configuration whose
    /// `[llm.synthetic]` and `[llm.style]` it uses (e.g. `configs/smollm2_profile.toml`).
    #[arg(long, value_name = "PROFILE.toml")]
    pub stand_in: Option<std::path::PathBuf>,
}

/// A command-line value parser for a library's enum given its variants and their names (the
/// libraries below the CLI know no clap).
fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
) -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(all.iter().map(|&v| name(v))).map(move |s| {
        *all.iter()
            .find(|&&v| name(v) == s)
            .expect("clap accepted one of the listed names")
    })
}

impl LlmArgs {
    /// The policy context: the configuration file, then the command line on top.
    pub(crate) fn context(
        &self,
        scenario: Option<&Path>,
    ) -> miette::Result<safegpt_policies::PolicyContext> {
        let default = Path::new("safegpt.toml");
        let mut config = match (&self.config, default.exists()) {
            (Some(p), _) => safegpt_llm::RunConfig::load(p).into_diagnostic()?,
            (None, true) => safegpt_llm::RunConfig::load(default).into_diagnostic()?,
            (None, false) => safegpt_llm::RunConfig::default(),
        };
        if let Some(b) = self.backend {
            config.llm.backend = b;
        }
        if let Some(c) = &self.cassette {
            config.llm.cassette = Some(c.clone());
        }
        if let Some(m) = self.record_mode {
            config.llm.mode = m;
        }
        if let Some(m) = self.on_cassette_miss {
            config.llm.on_cassette_miss = m;
        }
        if let Some(p) = &self.stand_in {
            config.llm.stand_in_profile = Some(p.clone());
        }
        Ok(safegpt_policies::PolicyContext {
            llm: config.llm,
            scenario_dir: scenario
                .and_then(Path::parent)
                .map(Path::to_path_buf)
                .unwrap_or_default(),
        })
    }
}

/// `--checkpoint POLICY=FILE` options of the commands that run learned policies.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct CheckpointArgs {
    /// A checkpoint for a learned policy, as `POLICY=FILE` (repeatable; default: built-in).
    #[arg(long = "checkpoint", value_name = "POLICY=FILE", value_parser = parse_checkpoint)]
    pub checkpoints: Vec<(String, std::path::PathBuf)>,
}

impl CheckpointArgs {
    /// The checkpoint file of each policy named; a later option for a policy wins.
    pub(crate) fn by_policy(&self) -> std::collections::BTreeMap<String, std::path::PathBuf> {
        self.checkpoints.iter().cloned().collect()
    }
}

/// Parses a list of root seeds: single seeds and inclusive ranges, separated by commas or
/// spaces, optionally in brackets (`1..10`, `1,2,3`, `1..3,7`, `"1 2 3"`, `[1, 2, 3]`). Every
/// command that takes `--seeds` uses it.
/// `--jobs N`: a number of worker threads, at least 1 (leave the flag out for all cores).
pub(crate) fn parse_jobs(text: &str) -> Result<usize, String> {
    match text.trim().parse::<usize>() {
        Ok(0) => Err(
            "0 threads would run nothing: give at least 1, or leave out --jobs to \
                      use every core"
                .into(),
        ),
        Ok(n) => Ok(n),
        Err(_) => Err(format!(
            "`{text}` is not a whole number of threads, e.g. `--jobs 2`"
        )),
    }
}

/// `--episodes N`: at least 1 (no episode would train or measure nothing, yet write a file).
pub(crate) fn parse_episodes(text: &str) -> Result<u64, String> {
    match text.trim().parse::<u64>() {
        Ok(0) => Err(
            "0 episodes would run nothing (and `train` would write an untrained \
                      checkpoint): give at least 1, or pass `train --untrained` for an \
                      untrained checkpoint on purpose"
                .into(),
        ),
        Ok(n) => Ok(n),
        Err(_) => Err(format!(
            "`{text}` is not a whole number of episodes, e.g. `--episodes 100`"
        )),
    }
}

pub(crate) fn parse_seed_list(text: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    let inner = text.trim();
    let inner = inner
        .strip_prefix('[')
        .and_then(|t| t.strip_suffix(']'))
        .unwrap_or(inner);
    for part in inner
        .split([',', ' '])
        .map(str::trim)
        .filter(|p| !p.is_empty())
    {
        let number = |t: &str| {
            t.trim()
                .parse::<u64>()
                .map_err(|_| format!("`{t}` is not a seed (a whole number >= 0) in `{text}`"))
        };
        match part.split_once("..") {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b.trim_start_matches('='))?);
                if b < a {
                    return Err(format!(
                        "the range `{part}` runs backwards; write `{b}..{a}`"
                    ));
                }
                if b - a >= 1_000_000 {
                    return Err(format!(
                        "the range `{part}` holds more than a million seeds"
                    ));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(number(part)?),
        }
    }
    if seeds.is_empty() {
        return Err("no seed given; write e.g. `1..10` or `1,2,3`".into());
    }
    Ok(seeds)
}

/// A list of seeds as one clap value (see [`parse_seed_list`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub(crate) struct SeedList(pub Vec<u64>);

impl std::str::FromStr for SeedList {
    type Err = String;
    fn from_str(s: &str) -> Result<SeedList, String> {
        parse_seed_list(s).map(SeedList)
    }
}

impl std::fmt::Display for SeedList {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let text: Vec<String> = self.0.iter().map(u64::to_string).collect();
        write!(f, "{}", text.join(","))
    }
}

/// Parses one `POLICY=FILE`.
fn parse_checkpoint(text: &str) -> Result<(String, std::path::PathBuf), String> {
    match text.split_once('=') {
        Some((policy, file)) if !policy.is_empty() && !file.is_empty() => {
            Ok((policy.to_string(), file.into()))
        }
        _ => Err(format!(
            "expected POLICY=FILE (for example safegpt=checkpoints/mine.json), found `{text}`"
        )),
    }
}
