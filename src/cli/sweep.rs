//! `safegpt sweep SCENARIO`: every run of the sweep, in parallel, into a results folder.

use miette::IntoDiagnostic;
use safegpt_lab::sweep::{RecordFormat, Shard, SweepOptions, SweepPlan, run_sweep, write_outputs};
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt sweep`.
#[derive(Debug, clap::Args)]
pub(super) struct SweepArgs {
    /// A `.scn` scenario file with a `sweep` block (or axes given with `--sweep`).
    pub scenario: PathBuf,
    /// An axis, replacing the file's axis of the same path: `fleet.size=5,10,20`,
    /// `seed=1..10`, `battery.capacity=[100 kWh, 150 kWh]` (repeatable).
    #[arg(long = "sweep", value_name = "PATH=VALUES")]
    pub axes: Vec<String>,
    /// Root seeds: `1..10`, `1,2,3`, `"1 2 3"` or both (`1..3,7`), as for `compare --seeds`.
    #[arg(long)]
    pub seeds: Option<super::SeedList>,
    /// Policies (`greedy,safegpt`): the same as `--sweep policy=...`.
    #[arg(long)]
    pub policies: Option<String>,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = super::parse_jobs)]
    pub jobs: Option<usize>,
    /// Results folder (default: the scenario's `outputs.dir`, else `runs/<scenario name>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Run only the K-th of N deterministic slices (`--shard 2/8`); join them with `safegpt merge`.
    #[arg(long, value_name = "K/N")]
    pub shard: Option<Shard>,
    /// Continue an interrupted sweep in `--out`, running only the runs it has no record of.
    #[arg(long)]
    pub resume: bool,
    /// Also write every run's trace as JSON lines.
    #[arg(long)]
    pub traces: bool,
    /// How run records are stored: `files` (`runs/run-00012.json`, one per run) or `chunks`
    /// (`runs/chunk-00000.jsonl`, 1,000 runs per file; for sweeps of many thousand runs).
    #[arg(long, value_name = "FORMAT", default_value = "files")]
    pub records: RecordFormat,
    /// Folder of per-run cassettes (`run-00012.jsonl`) to replay from or record into.
    #[arg(long)]
    pub cassettes: Option<PathBuf>,
    /// Checkpoints of learned policies.
    #[command(flatten)]
    pub checkpoints: super::CheckpointArgs,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Override a scenario value (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// LLM options (backend, models; cassettes are per run, see `--cassettes`).
    #[command(flatten)]
    pub llm: super::LlmArgs,
}

/// Runs the command.
pub(super) fn run(args: &SweepArgs) -> miette::Result<ExitCode> {
    let mut axes = args.axes.clone();
    if let Some(s) = &args.seeds {
        let list: Vec<String> = s.0.iter().map(u64::to_string).collect();
        axes.push(format!("seed=[{}]", list.join(", ")));
    }
    if let Some(p) = &args.policies {
        axes.push(format!("policy={p}"));
    }
    let loaded =
        super::load_scenario_sweeping(&args.scenario, &args.sets, &axes, args.policies.is_some())?;
    if args.llm.cassette.is_some()
        && args.cassettes.is_none()
        && !matches!(
            args.llm.record_mode,
            None | Some(safegpt_llm::RecordMode::Replay)
        )
    {
        miette::bail!(
            "a sweep records one cassette per run: give a folder with --cassettes DIR \
             (it also writes them merged as DIR/sweep.jsonl)"
        );
    }
    let ctx = args.llm.context(Some(&args.scenario))?;
    let plan = SweepPlan::new(&loaded, &args.scenario).map_err(|d| {
        eprint!("{}", d.render_human());
        miette::miette!("the sweep of {} has problems", args.scenario.display())
    })?;
    let checkpoints = args.checkpoints.by_policy();
    let out = args.out.clone().unwrap_or_else(|| {
        super::outputs_dir(&args.scenario, &loaded.outputs)
            .unwrap_or_else(|| PathBuf::from("runs").join(&plan.scenario))
    });
    let opts = SweepOptions {
        shard: args.shard,
        traces: args.traces,
        resume: args.resume,
        checkpoints,
        cassettes: args.cassettes.clone(),
        records: args.records,
    };
    let todo = plan.slice(args.shard).count() as u64;
    let bar = std::sync::Mutex::new(super::progress::Progress::new(todo, "runs", args.quiet));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .into_diagnostic()?;
    let outcome = pool
        .install(|| {
            run_sweep(&plan, &ctx, &opts, &out, |n| {
                if let Ok(mut b) = bar.lock() {
                    b.set_position(n as u64);
                }
            })
        })
        .into_diagnostic()?;
    if let Ok(b) = bar.lock() {
        b.finish();
    }
    let records = outcome.records;
    let manifest = plan.manifest(args.shard, &ctx, args.cassettes.as_deref(), args.records);
    let times = write_outputs(&out, &manifest, &records).into_diagnostic()?;
    if let Some(dir) = &args.cassettes {
        if ctx.llm.mode != safegpt_llm::RecordMode::Replay {
            let n = safegpt_llm::cassette::merge_files(dir, &dir.join("sweep.jsonl"))
                .into_diagnostic()?;
            eprintln!(
                "cassettes: {n} interactions merged into {}",
                dir.join("sweep.jsonl").display()
            );
        }
    }
    let kept = if outcome.kept > 0 {
        format!(
            "; {} kept from an earlier attempt, {} run now",
            outcome.kept,
            records.len() - outcome.kept
        )
    } else {
        String::new()
    };
    eprintln!(
        "{} run(s) of {} ({}{}) in {}: runs.csv, summary.csv, manifest.json; safegpt {}{kept}\n\
         tables: {times}",
        records.len(),
        plan.runs.len(),
        plan.scenario,
        args.shard
            .map(|s| format!(", shard {s}"))
            .unwrap_or_default(),
        out.display(),
        env!("CARGO_PKG_VERSION")
    );
    Ok(ExitCode::SUCCESS)
}
