//! `safegpt train SCENARIO --episodes N --policy safegpt|rl_only --out CHECKPOINT`.

use miette::IntoDiagnostic;
use safegpt_lab::train::{TrainOptions, train};
use safegpt_shield::learned::agent::AgentConfig;
use safegpt_shield::learned::features::{COST_CHANNELS, COSTS, RewardSpec};
use safegpt_shield::learned::lagrange::DualUpdate;
use std::io::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `safegpt train`.
#[derive(Debug, clap::Args)]
pub(super) struct TrainArgs {
    /// A `.scn` scenario file.
    pub scenario: PathBuf,
    /// Episodes to train (each with new customers), at least 1.
    #[arg(long, default_value_t = 10_000, value_parser = super::parse_episodes)]
    pub episodes: u64,
    /// Write the freshly initialised checkpoint without training it (the untrained-layer
    /// ablation); `--episodes` is then ignored.
    #[arg(long, conflicts_with = "episodes")]
    pub untrained: bool,
    /// Which learned policy: `safegpt` (GPT + shield) or `rl_only`.
    #[arg(long, default_value = safegpt_policies::registry::DEFAULT_TRAINED.name)]
    pub policy: String,
    /// Root seed of the run (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Where to write the checkpoint (default: `<scenario>_<policy>.checkpoint.json`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where to write the per-iteration log as JSON lines (default: next to the checkpoint).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Continue from this checkpoint.
    #[arg(long)]
    pub from: Option<PathBuf>,
    /// Worker threads for the episodes (default: all cores). Results do not depend on it.
    #[arg(long, value_parser = super::parse_jobs)]
    pub jobs: Option<usize>,
    /// Deviation penalty η.
    #[arg(long)]
    pub eta: Option<f64>,
    /// Override threshold b on the safety critic.
    #[arg(long)]
    pub override_threshold: Option<f64>,
    /// Discount per decision of the costs, γ_c in [0, 1] (default 0.95); 0 trains the safety
    /// critic's cost-to-go G to zero, the G-off ablation of training.
    #[arg(long)]
    pub cost_gamma: Option<f64>,
    /// Episode cost budget d, one value for every soft constraint or one per constraint
    /// (battery_margin,sector_imbalance,inefficient_route,no_progress,lateness; lateness in
    /// minutes past the deadlines per episode).
    #[arg(long, value_delimiter = ',')]
    pub budget: Vec<f64>,
    /// When the critic overrides the actor: `excess` (default), `absolute`, `per_channel`
    /// (with `--channel-thresholds`) or `lambda_weighted` (see docs/rl.md).
    #[arg(long)]
    pub override_rule: Option<String>,
    /// Per-channel override thresholds b_k of `per_channel`, one per soft constraint, each in
    /// its channel's unit.
    #[arg(long, value_delimiter = ',')]
    pub channel_thresholds: Vec<f64>,
    /// The share of the delivery reward a late delivery earns, in [0, 1] (only with a
    /// deadline; default: the scenario's `policy { late_reward }`, else 0). Stored in the
    /// checkpoint.
    #[arg(long)]
    pub late_reward: Option<f64>,
    /// Let the learned layer hover a drone while a customer is admissible (the ablation of
    /// `work_conserving`, docs/rl.md).
    #[arg(long)]
    pub allow_hover: bool,
    /// Hide the deadline features from the networks (they read 0): the ablation of a layer
    /// blind to due times.
    #[arg(long)]
    pub blind_to_deadlines: bool,
    /// Use the PID Lagrangian instead of plain dual ascent.
    #[arg(long)]
    pub pid: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Override a scenario value (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub sets: Vec<String>,
    /// LLM options (backend, cassette, models).
    #[command(flatten)]
    pub llm: super::LlmArgs,
}

/// Runs the command.
pub(super) fn run(args: &TrainArgs) -> miette::Result<ExitCode> {
    let loaded = super::load_scenario(&args.scenario, &args.sets, true)?;
    let scenario = loaded.scenario;
    let ctx = args.llm.context(Some(&args.scenario))?;
    let mut config = AgentConfig::default();
    if let Some(eta) = args.eta {
        config.eta = eta;
    }
    if let Some(b) = args.override_threshold {
        config.override_threshold = b;
    }
    if let Some(g) = args.cost_gamma {
        if !(0.0..=1.0).contains(&g) {
            miette::bail!("--cost-gamma must be in [0, 1], got {g}");
        }
        config.cost_gamma = g;
    }
    match args.budget.as_slice() {
        [] => {}
        [d] => config.budgets = [*d; COST_CHANNELS],
        many if many.len() == COST_CHANNELS => config.budgets.copy_from_slice(many),
        other => miette::bail!(
            "--budget takes 1 value or {COST_CHANNELS} (one per channel: {}), found {}",
            COSTS.join(", "),
            other.len()
        ),
    }
    if let Some(f) = args.late_reward.filter(|f| !(0.0..=1.0).contains(f)) {
        miette::bail!("--late-reward must be in [0, 1], got {f}");
    }
    let mut trained = scenario.clone();
    trained.policy.name = args.policy.clone();
    let scenario_share = safegpt_policies::learned_params(&trained)
        .map(|p| p.late_reward)
        .unwrap_or_default();
    let late_reward = args
        .late_reward
        .or(scenario_share)
        .unwrap_or(RewardSpec::default().late_delivery);
    if let Some(rule) = &args.override_rule {
        config.override_rule = safegpt_shield::learned::agent::OverrideRule::parse(rule)
            .map_err(|e| miette::miette!("--override-rule: {e}"))?;
    }
    match args.channel_thresholds.as_slice() {
        [] => {}
        many if many.len() == COST_CHANNELS => config.channel_thresholds.copy_from_slice(many),
        other => miette::bail!(
            "--channel-thresholds takes {COST_CHANNELS} values (one per channel: {}), found {}",
            COSTS.join(", "),
            other.len()
        ),
    }
    if args.pid {
        config.dual = DualUpdate::pid_default();
    }
    config.observe_deadlines = !args.blind_to_deadlines;
    config.work_conserving = !args.allow_hover;
    let init = match &args.from {
        Some(p) => Some(safegpt_policies::checkpoint_file::load(p).into_diagnostic()?),
        None => None,
    };
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "{}_{}.checkpoint.json",
            scenario.name.replace(['/', ' '], "_"),
            args.policy
        ))
    });
    let log_path = args
        .log
        .clone()
        .unwrap_or_else(|| out.with_extension("log.jsonl"));
    let opts = TrainOptions {
        episodes: episodes(args),
        seed: args.seed,
        policy: args.policy.clone(),
        config,
        reward: RewardSpec {
            late_delivery: late_reward,
            ..RewardSpec::default()
        },
        init,
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .into_diagnostic()
            .map_err(|e| e.context(format!("cannot create {}", dir.display())))?;
    }
    let mut bar = super::progress::Progress::new(episodes(args), "episodes", args.quiet);
    let mut log_text = String::new();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0))
        .build()
        .into_diagnostic()?;
    let result = pool.install(|| {
        train(&scenario, &ctx, &opts, |line| {
            bar.set_message(format!(
                "return {:.2}  cost {:.2}  λ {:.3}  override {:.1} %",
                line.mean_return,
                line.mean_cost.iter().sum::<f64>(),
                line.lambda.iter().sum::<f64>(),
                100.0 * line.learned_override_rate
            ));
            bar.set_position(line.episodes);
            log_text.push_str(&serde_json::to_string(line).unwrap_or_default());
            log_text.push('\n');
        })
    });
    bar.finish();
    let (checkpoint, logs) = result.into_diagnostic()?;
    safegpt_policies::checkpoint_file::save(&checkpoint, &out).into_diagnostic()?;
    super::write_atomic(&log_path, log_text.as_bytes())?;
    let wall = bar.elapsed();
    let last = logs.last();
    let mut stdout = std::io::stdout().lock();
    writeln!(
        stdout,
        "trained {} on {} for {} episodes in {:.1} s ({} episodes/s); seed {}, safegpt {}",
        args.policy,
        scenario.name,
        episodes(args),
        wall,
        super::progress::rate(episodes(args) as f64 / wall.max(1e-9)),
        checkpoint.seed,
        checkpoint.safegpt_version
    )
    .into_diagnostic()?;
    if let Some(l) = last {
        writeln!(
            stdout,
            "last iteration: return {:.3}, cost [{}], lambda [{}], learned overrides {:.2} %, success {:.1} %",
            l.mean_return,
            rounded(&l.mean_cost),
            rounded(&l.lambda),
            100.0 * l.learned_override_rate,
            100.0 * l.success_rate
        )
        .into_diagnostic()?;
    }
    writeln!(
        stdout,
        "checkpoint {}  log {}",
        out.display(),
        log_path.display()
    )
    .into_diagnostic()?;
    Ok(ExitCode::SUCCESS)
}

/// Values to three decimals, comma-separated.
fn rounded(xs: &[f64]) -> String {
    xs.iter()
        .map(|x| format!("{x:.3}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The episodes to run: none under `--untrained`.
fn episodes(args: &TrainArgs) -> u64 {
    if args.untrained { 0 } else { args.episodes }
}
