//! The training loop: collect episodes with a frozen agent in parallel, store their
//! transitions in the RL replay buffer, take minibatch gradient steps, update the multipliers.
//!
//! Iteration `k` runs episodes `k·E .. (k+1)·E` (E = `episodes_per_iteration`), each on the
//! scenario with its seed replaced by `stream_seed(root, "train_episode", i)` (new customers
//! every episode, as in the paper) and exploring with the `("rl_explore", i)` stream. Results
//! are merged in episode order and minibatches come from the `("rl_minibatch", k)` stream, so
//! a training run is the same at any thread count.

use rayon::prelude::*;
use safegpt_engine::policy::Policy;
use safegpt_engine::rng::{self, stream_seed};
use safegpt_engine::scenario::{Scenario, ScenarioError};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::{PolicyContext, PolicyError, RlOnly, SafeGpt, build_planner};
use safegpt_shield::learned::LearnedLayer;
use safegpt_shield::learned::agent::{Agent, AgentConfig};
use safegpt_shield::learned::buffer::{ReplayBuffer, Transition};
use safegpt_shield::learned::checkpoint::{Checkpoint, FORMAT};
use safegpt_shield::learned::features::{COST_CHANNELS, RewardSpec, Scale};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::Arc;
use thiserror::Error;

/// What to train.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Episodes to run.
    pub episodes: u64,
    /// Root seed (the scenario's when `None`).
    pub seed: Option<u64>,
    /// `safegpt` or `rl_only`.
    pub policy: String,
    /// Hyper-parameters (ignored when continuing from `init`).
    pub config: AgentConfig,
    /// Reward definition (ignored when continuing from `init`).
    pub reward: RewardSpec,
    /// Continue from this checkpoint.
    pub init: Option<Checkpoint>,
}

/// Why training failed.
#[derive(Debug, Error)]
pub enum TrainError {
    /// The policy cannot be trained.
    #[error("cannot train `{0}`; trainable policies: {names}", names = safegpt_policies::registry::trainable_names().join(", "))]
    NotTrainable(String),
    /// The scenario is invalid (each problem keeps its kind and where it is).
    #[error("invalid scenario: {}", .0.iter().map(|e| e.to_string()).collect::<Vec<_>>().join("; "))]
    Scenario(Vec<ScenarioError>),
    /// The GPT tiers could not be built.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// An episode failed (for example an LLM backend error).
    #[error("episode {episode} failed: {failure}")]
    Episode {
        /// Episode index.
        episode: u64,
        /// What went wrong: the policy's error, typed.
        failure: safegpt_engine::policy::PolicyFailure,
    },
    /// The networks diverged.
    #[error(
        "training diverged at iteration {0} (a weight is not finite); lower the learning rates"
    )]
    Diverged(u64),
}

/// One line of the training log (`*.log.jsonl`): the one definition of the format, which
/// `train` writes and `plot` and `report` read. Absent fields read as zero or empty, so older
/// logs still plot.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct IterationLog {
    /// Iteration number, from 0.
    pub iteration: u64,
    /// Episodes finished so far.
    pub episodes: u64,
    /// Mean undiscounted episode return in this iteration.
    pub mean_return: f64,
    /// Mean episode cost per soft channel in this iteration (`features::COSTS` order).
    pub mean_cost: Vec<f64>,
    /// Multipliers after this iteration's dual update.
    pub lambda: Vec<f64>,
    /// Share of decisions where the learned layer executed something other than an admissible
    /// GPT proposal (for `rl_only`: the critic's overrides).
    pub learned_override_rate: f64,
    /// Share of decisions where the critic's `Q_c > b` override fired.
    pub critic_override_rate: f64,
    /// Share of GPT proposals rejected by the hard layer (0 for `rl_only`).
    pub rule_override_rate: f64,
    /// Mean delivery success rate.
    pub success_rate: f64,
    /// Mean total distance flown per episode, metres.
    pub distance_m: f64,
    /// Mean battery used per drone, percent of capacity.
    pub battery_pct: f64,
    /// Reward critic, cost critic and actor loss of the last gradient step.
    pub losses: Vec<f64>,
}

struct EpisodeResult {
    transitions: Vec<Transition>,
    ret: f64,
    costs: [f64; COST_CHANNELS],
    decisions: u64,
    deviations: u64,
    critic: u64,
    rule: u64,
    proposals: u64,
    success: f64,
    distance_m: f64,
    battery_pct: f64,
}

/// Whether the learned layer of `policy` overrides the GPT tiers (`safegpt`) rather than
/// deciding alone (`rl_only`).
fn over_llm(policy: &str) -> bool {
    safegpt_policies::descriptor(policy).is_some_and(|d| {
        matches!(
            d.family,
            safegpt_policies::registry::Family::Learned { over_llm: true, .. }
        )
    })
}

fn run_one(
    base: &Scenario,
    ctx: &PolicyContext,
    policy: &str,
    agent: &Arc<Agent>,
    reward: &RewardSpec,
    root: u64,
    episode: u64,
) -> Result<EpisodeResult, TrainError> {
    let mut scenario = base.clone();
    scenario.seed = stream_seed(root, "train_episode", episode);
    scenario.policy.name = policy.to_string();
    let layer = LearnedLayer::new(agent.clone(), reward.clone(), Scale::of(&scenario))
        .training(rng::stream(root, "rl_explore", episode));
    let sim = Simulation::new(&scenario, SimOptions::default()).map_err(TrainError::Scenario)?;
    let (outcome, layer_stats, transitions, extra) = if over_llm(policy) {
        let planner = build_planner(&scenario, ctx)?;
        let mut p = SafeGpt::new(planner, layer);
        let outcome = sim.run_to_end(&mut p);
        if let Some(failure) = p.failure() {
            return Err(TrainError::Episode { episode, failure });
        }
        let data = p.episode_stats();
        let stats = safegpt_policies::PolicyStats::of(data.as_ref())
            .cloned()
            .unwrap_or_default();
        let rule = stats.overrides.map_or(0, |o| o.rule);
        let proposals = stats.shield.map_or(0, |s| s.proposals);
        let l = p.layer_mut();
        (
            outcome,
            l.stats.clone(),
            l.take_transitions(),
            (rule, proposals),
        )
    } else {
        let mut p = RlOnly::new(layer);
        let outcome = sim.run_to_end(&mut p);
        let l = p.layer_mut();
        (outcome, l.stats.clone(), l.take_transitions(), (0, 0))
    };
    let mut costs = [0.0; COST_CHANNELS];
    for (c, name) in costs
        .iter_mut()
        .zip(safegpt_shield::learned::features::COSTS)
    {
        *c = layer_stats.episode_cost.get(name).copied().unwrap_or(0.0);
    }
    Ok(EpisodeResult {
        transitions,
        ret: layer_stats.episode_return,
        costs,
        decisions: layer_stats.decisions,
        deviations: layer_stats.deviations,
        critic: layer_stats.critic_overrides,
        rule: extra.0,
        proposals: extra.1,
        success: outcome.report.success_rate,
        distance_m: outcome.report.total_distance_m,
        battery_pct: outcome.report.mean_energy_used_pct,
    })
}

/// The gradient steps of `log`'s iteration over `buffer` (the minibatch streams of iteration
/// `resumed + log.iteration`, `resumed` counting a resumed checkpoint's iterations), then the
/// multipliers' step towards the budgets from `mean` (the cost window's mean as of that
/// iteration's rollouts); fills in `log`'s losses and multipliers.
fn gradient_steps(
    agent: &mut Agent,
    buffer: &ReplayBuffer,
    root: u64,
    resumed: u64,
    mut log: IterationLog,
    mean: [f64; COST_CHANNELS],
) -> Result<IterationLog, TrainError> {
    let index = resumed + log.iteration;
    for u in 0..agent.config.updates_per_iteration {
        let mut rng = rng::stream(root, "rl_minibatch", index * 1_000 + u as u64);
        let batch = buffer.sample(agent.config.batch, &mut rng);
        log.losses = agent.update(&batch).to_vec();
    }
    if !agent.is_finite() {
        return Err(TrainError::Diverged(log.iteration));
    }
    agent.lagrange.update(&mean);
    log.lambda = agent.lagrange.values();
    Ok(log)
}

/// Trains the learned layer of `opts.policy` on `scenario`. `progress` is called after every
/// iteration with its log line.
pub fn train(
    scenario: &Scenario,
    ctx: &PolicyContext,
    opts: &TrainOptions,
    mut progress: impl FnMut(&IterationLog),
) -> Result<(Checkpoint, Vec<IterationLog>), TrainError> {
    if !safegpt_policies::descriptor(&opts.policy).is_some_and(|d| d.trainable()) {
        return Err(TrainError::NotTrainable(opts.policy.clone()));
    }
    let root = opts.seed.unwrap_or(scenario.seed);
    let (mut agent, reward, done_before) = match &opts.init {
        Some(c) => (c.agent.clone(), c.reward.clone(), c.episodes),
        None => {
            let mut init = rng::stream(root, "rl_init", 0);
            (
                Agent::new(opts.config.clone(), &mut init),
                opts.reward.clone(),
                0,
            )
        }
    };
    let per_iteration = agent.config.episodes_per_iteration.max(1) as u64;
    let mut buffer = ReplayBuffer::new(agent.config.buffer_capacity);
    let mut window: VecDeque<[f64; COST_CHANNELS]> = VecDeque::new();
    let mut logs = Vec::new();
    let mut next = 0u64;
    let mut iteration = 0u64;
    // Iterations run before this call (a resumed checkpoint's), for the minibatch streams.
    let resumed = done_before / per_iteration;
    // The iteration whose gradient steps are still to run: its log and its window's mean cost.
    let mut pending: Option<(IterationLog, [f64; COST_CHANNELS])> = None;
    while next < opts.episodes {
        let end = (next + per_iteration).min(opts.episodes);
        let frozen = Arc::new(agent.clone());
        // The last iteration's gradient steps run beside this iteration's rollouts, which fly
        // the agent as it was before those steps (one iteration behind, a fixed schedule, so
        // the result does not depend on the number of threads).
        let steps = pending.take();
        let (stepped, results) = rayon::join(
            || {
                steps.map(|(log, mean)| {
                    gradient_steps(&mut agent, &buffer, root, resumed, log, mean)
                })
            },
            || {
                (next..end)
                    .into_par_iter()
                    .map(|i| {
                        run_one(
                            scenario,
                            ctx,
                            &opts.policy,
                            &frozen,
                            &reward,
                            root,
                            done_before + i,
                        )
                    })
                    .collect::<Vec<Result<EpisodeResult, TrainError>>>()
            },
        );
        if let Some(log) = stepped {
            let log = log?;
            progress(&log);
            logs.push(log);
        }
        let mut results = results.into_iter().collect::<Result<Vec<_>, _>>()?;
        let n = results.len().max(1) as f64;
        let mut log = IterationLog {
            iteration,
            episodes: end,
            mean_return: 0.0,
            mean_cost: vec![0.0; COST_CHANNELS],
            lambda: Vec::new(),
            learned_override_rate: 0.0,
            critic_override_rate: 0.0,
            rule_override_rate: 0.0,
            success_rate: 0.0,
            distance_m: 0.0,
            battery_pct: 0.0,
            losses: vec![0.0; 3],
        };
        let (mut decisions, mut deviations, mut critic, mut rule, mut proposals) = (0, 0, 0, 0, 0);
        for r in &mut results {
            log.mean_return += r.ret / n;
            for k in 0..COST_CHANNELS {
                log.mean_cost[k] += r.costs[k] / n;
            }
            log.success_rate += r.success / n;
            log.distance_m += r.distance_m / n;
            log.battery_pct += r.battery_pct / n;
            decisions += r.decisions;
            deviations += r.deviations;
            critic += r.critic;
            rule += r.rule;
            proposals += r.proposals;
            window.push_back(r.costs);
            while window.len() > agent.config.cost_window.max(1) {
                window.pop_front();
            }
            for t in r.transitions.drain(..) {
                buffer.push(t);
            }
        }
        let share = |a: u64, b: u64| if b == 0 { 0.0 } else { a as f64 / b as f64 };
        log.learned_override_rate = share(
            if over_llm(&opts.policy) {
                deviations
            } else {
                critic
            },
            decisions,
        );
        log.critic_override_rate = share(critic, decisions);
        log.rule_override_rate = share(rule, proposals);
        let mut mean = [0.0; COST_CHANNELS];
        for w in &window {
            for k in 0..COST_CHANNELS {
                mean[k] += w[k] / window.len() as f64;
            }
        }
        pending = Some((log, mean));
        next = end;
        iteration += 1;
    }
    if let Some((log, mean)) = pending.take() {
        let log = gradient_steps(&mut agent, &buffer, root, resumed, log, mean)?;
        progress(&log);
        logs.push(log);
    }
    agent.clear_training_state();
    let checkpoint = Checkpoint {
        format: FORMAT.to_string(),
        safegpt_version: env!("CARGO_PKG_VERSION").to_string(),
        policy: opts.policy.clone(),
        scenario: scenario.name.clone(),
        trained_on: safegpt_engine::scenario::Fingerprint::of(scenario),
        seed: root,
        episodes: done_before + opts.episodes,
        reward,
        agent,
        upgraded_from: None,
    };
    Ok((checkpoint, logs))
}
