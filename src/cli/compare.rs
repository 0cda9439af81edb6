//! `safegpt compare SCENARIO --episodes N --seeds 1,2,3 --policies a,b,...`.

use miette::IntoDiagnostic;
use safegpt_lab::compare::{CompareOptions, compare_with_progress};
use std::path::PathBuf;
use std::process::ExitCode;

/// How the comparison is printed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub(super) enum CompareFormat {
    /// Markdown tables.
    Markdown,
    /// Every episode and the summaries as JSON.
    Json,
}

/// Arguments of `safegpt compare`.
#[derive(Debug, clap::Args)]
pub(super) struct CompareArgs {
    /// A `.scn` scenario file.
    pub scenario: PathBuf,
    /// Episodes per seed (new customers each).
    #[arg(long, default_value_t = 1, value_parser = super::parse_episodes)]
    pub episodes: u64,
    /// Root seeds: `1..10`, `1,2,3` or both (`1..3,7`), as for `sweep --seeds`.
    #[arg(long, default_value = "1..5")]
    pub seeds: super::SeedList,
    /// Policies, in table order.
    #[arg(long, value_delimiter = ',', default_values_t = safegpt_policies::registry::names().into_iter().map(String::from).collect::<Vec<_>>())]
    pub policies: Vec<String>,
    /// A policy with some parameters changed, compared on the same seeds under its own label
    /// (repeatable): `LABEL=POLICY,KEY=VALUE,...`, e.g. `safegpt_g_off=safegpt,future_cost=false`.
    /// It is added after `--policies`; `--baseline POLICY` then gives the ablation's paired
    /// difference.
    #[arg(long = "variant", value_name = "LABEL=POLICY,KEY=VALUE")]
    pub variants: Vec<String>,
    /// Also report every other policy's paired difference against this one (policy minus
    /// baseline per seed, with its 95 % t interval); it must be one of `--policies`.
    #[arg(long, value_name = "POLICY")]
    pub baseline: Option<String>,
    /// Checkpoints of learned policies.
    #[command(flatten)]
    pub checkpoints: super::CheckpointArgs,
    /// Also write `comparison.json` and `comparison.md` into this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Terminal output.
    #[arg(long, value_enum, default_value_t = CompareFormat::Markdown)]
    pub format: CompareFormat,
    /// Worker threads (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = super::parse_jobs)]
    pub jobs: Option<usize>,
    /// Override a scenario value (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// LLM options (backend, cassette, models).
    #[command(flatten)]
    pub llm: super::LlmArgs,
    /// No progress on stderr.
    #[arg(long)]
    pub quiet: bool,
}

/// Runs the command.
pub(super) fn run(args: &CompareArgs) -> miette::Result<ExitCode> {
    let loaded = super::load_scenario(&args.scenario, &args.sets, true)?;
    let ctx = args.llm.context(Some(&args.scenario))?;
    let checkpoints = args.checkpoints.by_policy();
    for p in &args.policies {
        if safegpt_policies::descriptor(p).is_none() {
            miette::bail!(
                "unknown policy `{p}`; available: {}",
                safegpt_policies::registry::names().join(", ")
            );
        }
    }
    let mut policies = args.policies.clone();
    let mut variants = std::collections::BTreeMap::new();
    for spec in &args.variants {
        let (label, variant) = safegpt_lab::compare::Variant::parse(spec)
            .map_err(|e| miette::miette!("--variant: {e}"))?;
        let mut probe = loaded.scenario.clone();
        probe.policy.name = variant.policy.clone();
        probe.policy.params.extend(variant.params.clone());
        let problems = safegpt_policies::params::check(&probe.policy, true);
        if let Some(p) = problems.first() {
            miette::bail!("--variant `{label}`: {p}");
        }
        if !policies.contains(&label) {
            policies.push(label.clone());
        }
        variants.insert(label, variant);
    }
    if let Some(b) = &args.baseline {
        safegpt_lab::compare::paired::check_baseline(&policies, b).into_diagnostic()?;
    }
    let opts = CompareOptions {
        policies,
        variants,
        seeds: args.seeds.0.clone(),
        episodes: args.episodes,
        checkpoints,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .into_diagnostic()?;
    let total = (opts.policies.len() * opts.seeds.len()) as u64 * opts.episodes.max(1);
    let bar = std::sync::Mutex::new(super::progress::Progress::new(
        total, "episodes", args.quiet,
    ));
    let comparison = pool
        .install(|| {
            compare_with_progress(&loaded.scenario, &ctx, &opts, |n| {
                if let Ok(mut b) = bar.lock() {
                    b.set_position(n as u64);
                }
            })
        })
        .into_diagnostic()?;
    if let Ok(b) = bar.lock() {
        b.finish();
    }
    let warnings: std::collections::BTreeSet<&str> = comparison
        .runs
        .iter()
        .filter_map(|r| r.checkpoint_warning.as_deref())
        .collect();
    for w in warnings {
        eprintln!("{w}");
    }
    let paired = args
        .baseline
        .as_deref()
        .map(|b| comparison.paired(b))
        .transpose()
        .into_diagnostic()?;
    let mut markdown = comparison.markdown();
    let mut json = serde_json::json!({
        "comparison": comparison,
        "summaries": comparison.summaries(),
        "scenario_hash": loaded.source_hash,
    });
    if let Some(p) = &paired {
        markdown.push_str(&p.markdown());
        json["paired"] = serde_json::to_value(p).into_diagnostic()?;
    }
    let json = serde_json::to_string_pretty(&json).into_diagnostic()? + "\n";
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).into_diagnostic()?;
        super::write_atomic(&dir.join("comparison.json"), json.as_bytes())?;
        super::write_atomic(&dir.join("comparison.md"), markdown.as_bytes())?;
    }
    match args.format {
        CompareFormat::Markdown => print!("{markdown}"),
        CompareFormat::Json => print!("{json}"),
    }
    Ok(ExitCode::SUCCESS)
}
