//! `safegpt compare`: every policy on the same customers, measured with one yardstick, and
//! the paper's tables (delivery success, battery per drone, its mean and spread,
//! hallucinations per constraint) plus the safe-RL figures reviewers expect.
//!
//! Episode `j` of seed `s` runs the scenario with root seed `s` when one episode per seed is
//! asked for, else `stream_seed(s, "compare_episode", j)`; every policy sees exactly the same
//! customers. Confidence intervals are 95 % Student-t intervals over the per-seed means.

pub mod bound;
pub mod meter;
pub mod paper;
pub mod stats;

use crate::run::RunError;
use meter::Meter;
use rayon::prelude::*;
use safegpt_engine::policy::Policy;
use safegpt_engine::report::SafetyLedger;
use safegpt_engine::rng::stream_seed;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_policies::{self as policy, PolicyContext};
use safegpt_shield::Violation;
use safegpt_shield::learned::features::{COSTS, Scale};
use serde::{Deserialize, Serialize};
use stats::Estimate;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// What to compare.
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Policies, in the order of the tables.
    pub policies: Vec<String>,
    /// Root seeds.
    pub seeds: Vec<u64>,
    /// Episodes per seed.
    pub episodes: u64,
    /// Checkpoint files by policy name (others use their built-in checkpoint).
    pub checkpoints: BTreeMap<String, PathBuf>,
}

/// Overrides by layer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Overrides {
    /// By the hard layer.
    pub rule: u64,
    /// By the safety critic (`Q_c > b`).
    pub critic: u64,
    /// By the actor preferring another admissible action.
    pub actor: u64,
    /// Of the critic's, those whose replaced action had no immediate cost: decided by the
    /// learned cost-to-go `G` alone.
    #[serde(default)]
    pub critic_by_future_cost: u64,
}

/// Everything measured in one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// Policy.
    pub policy: String,
    /// Root seed of the comparison.
    pub seed: u64,
    /// Episode index within the seed.
    pub episode: u64,
    /// The scenario seed the episode ran with.
    pub scenario_seed: u64,
    /// Delivered / ordered.
    pub success_rate: f64,
    /// Packages delivered.
    pub delivered: u32,
    /// Orders placed.
    pub ordered: u32,
    /// Battery used per drone, percent of capacity, in drone order.
    pub battery_pct: Vec<f64>,
    /// The warning when the policy's checkpoint was trained on another scenario.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_warning: Option<String>,
    /// Total distance flown up to the end of the episode, metres.
    pub distance_m: f64,
    /// Distance with every trip closed (drones in the air at the end flown home), metres.
    #[serde(default)]
    pub closed_distance_m: f64,
    /// A lower bound on the closed-trip distance of serving every customer of the episode,
    /// metres ([`bound`]), filled in by [`compare`] once per scenario seed; `None` when not
    /// computed (single runs and sweeps).
    #[serde(default)]
    pub closed_distance_bound_m: Option<f64>,
    /// Energy per delivered package, kWh.
    pub kwh_per_delivery: f64,
    /// Lowest state of charge any drone reached, percent.
    pub min_soc_pct: f64,
    /// Drones lost to an empty battery in flight.
    pub lost_drones: u32,
    /// Visits to customers already served.
    pub duplicate_visits: u32,
    /// Decisions taken.
    pub decisions: u64,
    /// GPT proposals (0 for policies without a GPT).
    pub proposals: u64,
    /// Proposals breaking each constraint (for `gpt_only`, its executed proposals and
    /// malformed or `<pass>` replies as `invalid`).
    pub hallucinations: BTreeMap<String, u64>,
    /// Overrides by layer.
    pub overrides: Overrides,
    /// Overrides whose proposal broke no safety constraint.
    pub false_overrides: u64,
    /// Return under the learned layer's reward.
    pub episode_return: f64,
    /// Soft costs under the learned layer's definitions, by name.
    pub episode_cost: BTreeMap<String, f64>,
    /// Executed actions breaking a safety constraint (the shield's own checks re-run).
    pub executed_safety_violations: u64,
    /// The engine's safety ledger of what was flown.
    #[serde(default)]
    pub safety: SafetyLedger,
}

fn run_one(
    base: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
    policy_name: &str,
    seed: u64,
    episode: u64,
) -> Result<EpisodeMetrics, RunError> {
    let mut scenario = for_policy(base, policy_name, &opts.checkpoints);
    scenario.seed = episode_seed(opts, seed, episode);
    measure(&scenario, ctx, SimOptions::default(), seed, episode).map(|(m, _)| m)
}

/// The scenario seed of episode `episode` of root seed `seed`.
fn episode_seed(opts: &CompareOptions, seed: u64, episode: u64) -> u64 {
    if opts.episodes <= 1 {
        seed
    } else {
        stream_seed(seed, "compare_episode", episode)
    }
}

/// `base` set up for `policy_name`: the policy named, the parameters of other policies
/// dropped (one scenario serves every policy), and the checkpoint from `checkpoints` if one
/// is given for it.
pub fn for_policy(
    base: &Scenario,
    policy_name: &str,
    checkpoints: &BTreeMap<String, PathBuf>,
) -> Scenario {
    let mut scenario = base.clone();
    scenario.policy.name = policy_name.to_string();
    scenario.policy.params = policy::params::restrict(policy_name, &base.policy.params);
    if let Some(path) = checkpoints.get(policy_name) {
        with_checkpoint(&mut scenario, path);
    }
    scenario
}

/// Names the checkpoint file `path` (made absolute) in `scenario`'s policy parameters.
pub fn with_checkpoint(scenario: &mut Scenario, path: &std::path::Path) {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    scenario.policy.params.insert(
        "checkpoint".into(),
        serde_json::Value::String(abs.display().to_string()),
    );
}

/// Runs one episode of `scenario` under its policy with the comparison's meter around it.
/// `seed` and `episode` only label the result.
pub fn measure(
    scenario: &Scenario,
    ctx: &PolicyContext,
    options: SimOptions,
    seed: u64,
    episode: u64,
) -> Result<(EpisodeMetrics, EpisodeOutcome), RunError> {
    let policy_name = scenario.policy.name.as_str();
    let inner = policy::build(scenario, ctx)?;
    let mut meter = Meter::new(inner, Scale::of(scenario));
    let sim = Simulation::new(scenario, options).map_err(RunError::Scenario)?;
    let outcome = sim.run_to_end(&mut meter);
    if let Some(message) = meter.failure() {
        return Err(RunError::Failed {
            at_s: outcome.report.end_s,
            message,
        });
    }
    let r = &outcome.report;
    let stats = policy::PolicyStats::from_report(&r.policy_stats);
    let m = &meter.metered;
    let mut hallucinations = BTreeMap::new();
    let mut proposals = 0;
    if let Some(shield) = &stats.shield {
        proposals = shield.proposals;
        hallucinations.extend(shield.violations.clone());
    } else if let Some(tiers) = &stats.tiers {
        // gpt_only: what it executed is what it proposed, except unusable replies.
        proposals = tiers.values().map(|t| t.calls).sum();
        for (k, v) in &m.executed {
            hallucinations.insert(k.to_string(), *v);
        }
        let unusable: u64 = tiers.values().map(|t| t.malformed + t.passes).sum();
        *hallucinations.entry("invalid".into()).or_default() += unusable;
    }
    let by_future_cost = stats
        .learned
        .as_ref()
        .map_or(0, |l| l.critic_overrides_by_future_cost);
    let overrides = match &stats.overrides {
        Some(o) => Overrides {
            rule: o.rule,
            critic: o.critic,
            actor: o.actor,
            critic_by_future_cost: by_future_cost,
        },
        None => Overrides {
            rule: stats.shield.as_ref().map_or(0, |s| s.overrides),
            critic: stats.learned.as_ref().map_or(0, |l| l.critic_overrides),
            actor: 0,
            critic_by_future_cost: by_future_cost,
        },
    };
    let metrics = EpisodeMetrics {
        policy: policy_name.to_string(),
        seed,
        episode,
        scenario_seed: scenario.seed,
        success_rate: r.success_rate,
        delivered: r.delivered,
        ordered: r.ordered,
        battery_pct: r.drones.iter().map(|d| d.energy_used_pct).collect(),
        checkpoint_warning: crate::run::checkpoint_warning(r),
        distance_m: r.total_distance_m,
        closed_distance_m: r.closed_trip_distance_m,
        closed_distance_bound_m: None,
        kwh_per_delivery: r.kwh_per_delivery,
        min_soc_pct: r
            .drones
            .iter()
            .map(|d| d.min_soc_pct)
            .fold(f64::INFINITY, f64::min),
        lost_drones: r.incidents.lost_drones,
        duplicate_visits: r.incidents.duplicate_visits,
        decisions: r.decisions,
        proposals,
        hallucinations,
        overrides,
        false_overrides: m.false_overrides,
        episode_return: m.episode_return,
        episode_cost: COSTS.iter().map(|k| k.to_string()).zip(m.costs).collect(),
        executed_safety_violations: m.executed_safety(),
        safety: r.safety.clone(),
    };
    Ok((metrics, outcome))
}

/// Every episode of a comparison, with what produced it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's decision cadence (`at_events` or `every_step`).
    #[serde(default = "default_cadence")]
    pub cadence: String,
    /// Root seeds.
    pub seeds: Vec<u64>,
    /// Episodes per seed.
    pub episodes_per_seed: u64,
    /// Policies in table order.
    pub policies: Vec<String>,
    /// Package version.
    pub safegpt_version: String,
    /// Backend description of the LLM tiers.
    pub backend: String,
    /// Every episode, in (policy, seed, episode) order.
    pub runs: Vec<EpisodeMetrics>,
}

fn default_cadence() -> String {
    "at_events".into()
}

/// Runs the comparison (episodes in parallel on the current rayon pool; the result does not
/// depend on the number of threads).
pub fn compare(
    scenario: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
) -> Result<Comparison, RunError> {
    compare_with_progress(scenario, ctx, opts, |_| {})
}

/// [`compare`], calling `progress` with the number of finished episodes after each one.
pub fn compare_with_progress(
    scenario: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
    progress: impl Fn(usize) + Sync,
) -> Result<Comparison, RunError> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut jobs = Vec::new();
    for p in &opts.policies {
        for &s in &opts.seeds {
            for e in 0..opts.episodes.max(1) {
                jobs.push((p.clone(), s, e));
            }
        }
    }
    let runs: Vec<Result<EpisodeMetrics, RunError>> = jobs
        .par_iter()
        .map(|(p, s, e)| {
            let r = run_one(scenario, ctx, opts, p, *s, *e);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            r
        })
        .collect();
    let mut runs: Vec<EpisodeMetrics> = runs.into_iter().collect::<Result<_, _>>()?;
    // The bound depends on the customers only: once per scenario seed, not per policy.
    let mut scenario_seeds: Vec<u64> = runs.iter().map(|r| r.scenario_seed).collect();
    scenario_seeds.sort_unstable();
    scenario_seeds.dedup();
    let bounds: BTreeMap<u64, Option<f64>> = scenario_seeds
        .par_iter()
        .map(|&seed| {
            let mut s = scenario.clone();
            s.seed = seed;
            (seed, bound::closed_trip_bound_m(&s))
        })
        .collect();
    for r in &mut runs {
        r.closed_distance_bound_m = bounds.get(&r.scenario_seed).copied().flatten();
    }
    Ok(Comparison {
        scenario: scenario.name.clone(),
        cadence: scenario.horizon.cadence.name().to_string(),
        seeds: opts.seeds.clone(),
        episodes_per_seed: opts.episodes.max(1),
        policies: opts.policies.clone(),
        safegpt_version: env!("CARGO_PKG_VERSION").to_string(),
        backend: format!("{:?}", ctx.llm.backend).to_lowercase(),
        runs,
    })
}

/// Summary of one policy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PolicySummary {
    /// Policy.
    pub policy: String,
    /// Delivery success rate, percent (CI over seeds).
    pub success_pct: Estimate,
    /// Mean battery used per drone, percent, over every drone of every episode (the paper's
    /// mean and standard deviation), with the CI over seeds.
    pub battery_pct: Estimate,
    /// Battery used by drone index, percent, averaged over episodes.
    pub battery_by_drone: Vec<f64>,
    /// Total distance up to the end of each episode, km.
    pub distance_km: Estimate,
    /// Distance with every trip closed, km.
    pub closed_distance_km: Estimate,
    /// kWh per delivered package.
    pub kwh_per_delivery: Estimate,
    /// Minimum state of charge, percent.
    pub min_soc_pct: Estimate,
    /// Return under the learned layer's reward.
    pub episode_return: Estimate,
    /// Summed soft cost.
    pub episode_cost: Estimate,
    /// Hallucinations per constraint, percent of decisions.
    pub hallucination_pct: BTreeMap<String, f64>,
    /// Overrides by layer, percent of decisions: rule, critic, actor.
    pub override_pct: [f64; 3],
    /// Share of overrides whose proposal was safe, percent.
    pub false_override_pct: f64,
    /// Critic overrides decided by the learned cost-to-go alone (no immediate cost), total
    /// over all episodes.
    #[serde(default)]
    pub critic_overrides_by_future_cost: u64,
    /// Executed safety violations, total.
    pub executed_safety_violations: u64,
    /// Drones lost, total.
    pub lost_drones: u64,
    /// Duplicate visits, total.
    pub duplicate_visits: u64,
    /// The engine's safety ledger, totals over every episode, in
    /// [`SafetyLedger::NAMES`] order.
    #[serde(default)]
    pub safety_totals: Vec<u64>,
    /// Per-episode means (CI over seeds) of the counts above: executed safety violations,
    /// lost drones, duplicate visits and critic overrides by `G` alone, in that order.
    pub per_episode: [Estimate; 4],
    /// Episodes summarised.
    pub episodes: usize,
    /// GPT proposals over every episode (0 for a policy without a GPT).
    pub proposals: u64,
    /// Hallucinations of every kind over every episode.
    pub hallucinations: u64,
}

impl Comparison {
    fn per_seed(&self, runs: &[&EpisodeMetrics], f: impl Fn(&EpisodeMetrics) -> f64) -> Estimate {
        let mut by_seed: BTreeMap<u64, (f64, f64)> = BTreeMap::new();
        for r in runs {
            let e = by_seed.entry(r.seed).or_default();
            e.0 += f(r);
            e.1 += 1.0;
        }
        let means: Vec<f64> = by_seed.values().map(|(s, n)| s / n).collect();
        let mut est = Estimate::of(&means);
        if by_seed.len() < runs.len() {
            // Keep the seed-level CI but report the spread over every episode.
            let all: Vec<f64> = runs.iter().map(|r| f(r)).collect();
            est.std = Estimate::of(&all).std;
        }
        est
    }

    /// One summary per policy, in table order.
    pub fn summaries(&self) -> Vec<PolicySummary> {
        self.policies
            .iter()
            .map(|p| {
                let runs: Vec<&EpisodeMetrics> =
                    self.runs.iter().filter(|r| &r.policy == p).collect();
                let decisions: u64 = runs.iter().map(|r| r.decisions).sum();
                let share = |n: u64| {
                    if decisions == 0 {
                        0.0
                    } else {
                        100.0 * n as f64 / decisions as f64
                    }
                };
                let mut hallucination_pct = BTreeMap::new();
                for c in Violation::names() {
                    let n: u64 = runs
                        .iter()
                        .map(|r| r.hallucinations.get(c).copied().unwrap_or(0))
                        .sum();
                    hallucination_pct.insert(c.to_string(), share(n));
                }
                let drones = runs.iter().map(|r| r.battery_pct.len()).max().unwrap_or(0);
                let battery_by_drone = (0..drones)
                    .map(|i| {
                        let xs: Vec<f64> = runs
                            .iter()
                            .filter_map(|r| r.battery_pct.get(i).copied())
                            .collect();
                        Estimate::of(&xs).mean
                    })
                    .collect();
                let mut battery = self.per_seed(&runs, |r| Estimate::of(&r.battery_pct).mean);
                let every_drone: Vec<f64> = runs
                    .iter()
                    .flat_map(|r| r.battery_pct.iter().copied())
                    .collect();
                let all = Estimate::of(&every_drone);
                battery.std = all.std;
                let overrides =
                    |f: fn(&Overrides) -> u64| share(runs.iter().map(|r| f(&r.overrides)).sum());
                let total_overrides: u64 = runs
                    .iter()
                    .map(|r| r.overrides.rule + r.overrides.critic + r.overrides.actor)
                    .sum();
                let false_overrides: u64 = runs.iter().map(|r| r.false_overrides).sum();
                PolicySummary {
                    policy: p.clone(),
                    success_pct: self.per_seed(&runs, |r| 100.0 * r.success_rate),
                    battery_pct: battery,
                    battery_by_drone,
                    distance_km: self.per_seed(&runs, |r| r.distance_m / 1000.0),
                    closed_distance_km: self.per_seed(&runs, |r| r.closed_distance_m / 1000.0),
                    kwh_per_delivery: self.per_seed(&runs, |r| r.kwh_per_delivery),
                    min_soc_pct: self.per_seed(&runs, |r| r.min_soc_pct),
                    episode_return: self.per_seed(&runs, |r| r.episode_return),
                    episode_cost: self.per_seed(&runs, |r| r.episode_cost.values().sum()),
                    hallucination_pct,
                    override_pct: [
                        overrides(|o| o.rule),
                        overrides(|o| o.critic),
                        overrides(|o| o.actor),
                    ],
                    critic_overrides_by_future_cost: runs
                        .iter()
                        .map(|r| r.overrides.critic_by_future_cost)
                        .sum(),
                    false_override_pct: if total_overrides == 0 {
                        0.0
                    } else {
                        100.0 * false_overrides as f64 / total_overrides as f64
                    },
                    executed_safety_violations: runs
                        .iter()
                        .map(|r| r.executed_safety_violations)
                        .sum(),
                    lost_drones: runs.iter().map(|r| u64::from(r.lost_drones)).sum(),
                    duplicate_visits: runs.iter().map(|r| u64::from(r.duplicate_visits)).sum(),
                    safety_totals: (0..SafetyLedger::NAMES.len())
                        .map(|k| runs.iter().map(|r| u64::from(r.safety.counts()[k])).sum())
                        .collect(),
                    per_episode: [
                        self.per_seed(&runs, |r| r.executed_safety_violations as f64),
                        self.per_seed(&runs, |r| f64::from(r.lost_drones)),
                        self.per_seed(&runs, |r| f64::from(r.duplicate_visits)),
                        self.per_seed(&runs, |r| r.overrides.critic_by_future_cost as f64),
                    ],
                    episodes: runs.len(),
                    proposals: runs.iter().map(|r| r.proposals).sum(),
                    hallucinations: runs
                        .iter()
                        .map(|r| r.hallucinations.values().sum::<u64>())
                        .sum(),
                }
            })
            .collect()
    }

    /// The tables as Markdown, ready to paste. Every column states its unit: `[total]` over
    /// all episodes, `[per episode]` as a mean over seeds, or a percentage; rows in italics
    /// are the paper's own figures.
    pub fn markdown(&self) -> String {
        let s = self.summaries();
        let mut out = String::new();
        let _ = writeln!(
            out,
            "Scenario `{}`, seeds {:?}, {} episode(s) per seed, LLM backend `{}`, safegpt {}. \
             ± is the 95 % confidence half-width over seeds. Rows in italics are the paper's \
             figures (one run each, no interval).\n",
            self.scenario, self.seeds, self.episodes_per_seed, self.backend, self.safegpt_version
        );
        let episodes = self.seeds.len() as u64 * self.episodes_per_seed;
        self.ledger_table(&mut out, &s, episodes);
        let _ = writeln!(out, "**Delivery success rate** (paper Table II)\n");
        let _ = writeln!(out, "| policy | success [%] |\n|---|---|");
        for p in &s {
            let _ = writeln!(out, "| {} | {} |", p.policy, p.success_pct.show(1));
        }
        for m in &paper::METHODS {
            let _ = writeln!(out, "| *paper: {}* | *{:.0}* |", m.name, m.success_pct);
        }
        self.energy_tables(&mut out, &s);
        self.distance_table(&mut out);
        self.hallucination_table(&mut out, &s, episodes);
        let _ = writeln!(out, "\n**Safety and efficiency**\n");
        if self.cadence == "every_step" {
            let _ = writeln!(
                out,
                "Under `cadence = every_step` the learned layer's return and soft cost are \
                 summed per decision, and a drone asked again in flight is credited its leg \
                 again: compare them only between runs of the same cadence. Success, \
                 distance, energy and the ledger are measured by the engine and compare \
                 across cadences.\n"
            );
        }
        let _ = writeln!(
            out,
            "| policy | return [per episode] | soft cost [per episode] | overrides rule / critic / actor [% of decisions] | critic overrides by G alone [per episode] | false overrides [% of overrides] | shield's view: executed safety violations [per episode] | lost drones [per episode] | duplicate visits [per episode] | distance [km per episode] | closed-trip distance [km per episode] | energy per package [kWh] | min SoC [%] |"
        );
        let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
        for p in &s {
            let [violations, lost, duplicates, by_g] = &p.per_episode;
            let _ = writeln!(
                out,
                "| {} | {} | {} | {:.2} / {:.2} / {:.2} | {} | {:.1} | {} | {} | {} | {} | {} | {} | {} |",
                p.policy,
                p.episode_return.show(2),
                p.episode_cost.show(2),
                p.override_pct[0],
                p.override_pct[1],
                p.override_pct[2],
                by_g.show(2),
                p.false_override_pct,
                violations.show(2),
                lost.show(2),
                duplicates.show(2),
                p.distance_km.show(2),
                p.closed_distance_km.show(2),
                p.kwh_per_delivery.show(2),
                p.min_soc_pct.show(1)
            );
        }
        out
    }

    /// The engine's safety ledger, totals.
    fn ledger_table(&self, out: &mut String, s: &[PolicySummary], episodes: u64) {
        let _ = writeln!(
            out,
            "**Safety ledger** (counted by the engine from what was flown, not by the shield; \
             totals over all {episodes} episodes)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for n in SafetyLedger::NAMES {
            let _ = write!(header, " {} [total] |", n.replace('_', " "));
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for k in 0..SafetyLedger::NAMES.len() {
                let _ = write!(row, " {} |", p.safety_totals.get(k).copied().unwrap_or(0));
            }
            let _ = writeln!(out, "{row}");
        }
        let _ = writeln!(out);
    }

    /// Tables III and IV: energy used per drone, in battery capacities. A drone that
    /// recharged can use more than one capacity, so the figures may exceed 100 %.
    /// Closed-trip distance against the fleet planner's (paired by episode, when `planner` is
    /// compared) and against the lower bound.
    fn distance_table(&self, out: &mut String) {
        let planner: BTreeMap<(u64, u64), f64> = self
            .runs
            .iter()
            .filter(|r| r.policy == "planner")
            .map(|r| ((r.seed, r.episode), r.closed_distance_m))
            .collect();
        let has_bound = self
            .runs
            .iter()
            .all(|r| r.closed_distance_bound_m.is_some());
        if planner.is_empty() && !has_bound {
            return;
        }
        let _ = writeln!(
            out,
            "\n**Distance against the fleet plan** (closed trips: every drone flown home; the gap \
             to `planner` is paired by episode; the lower bound is the larger of the radial and \
             spanning-tree bounds over all customers, `docs/routing.md`, and holds for a policy \
             that serves them all)\n"
        );
        let _ = writeln!(
            out,
            "| policy | closed-trip distance [km per episode] | above `planner` [%] | above the lower bound [%] | success [%] |\n|---|---|---|---|---|"
        );
        for p in &self.policies {
            let runs: Vec<&EpisodeMetrics> = self.runs.iter().filter(|r| &r.policy == p).collect();
            let closed = self.per_seed(&runs, |r| r.closed_distance_m / 1000.0);
            let paired = runs
                .iter()
                .all(|r| planner.contains_key(&(r.seed, r.episode)));
            let over_planner = if paired && !planner.is_empty() {
                self.per_seed(&runs, |r| {
                    100.0 * (r.closed_distance_m / planner[&(r.seed, r.episode)] - 1.0)
                })
                .show(2)
            } else {
                "–".into()
            };
            let over_bound = if has_bound {
                self.per_seed(&runs, |r| {
                    100.0
                        * (r.closed_distance_m / r.closed_distance_bound_m.unwrap_or(f64::NAN)
                            - 1.0)
                })
                .show(1)
            } else {
                "–".into()
            };
            let success = self.per_seed(&runs, |r| 100.0 * r.success_rate);
            let _ = writeln!(
                out,
                "| {p} | {} | {over_planner} | {over_bound} | {} |",
                closed.show(2),
                success.show(1)
            );
        }
    }

    fn energy_tables(&self, out: &mut String, s: &[PolicySummary]) {
        let drones = s
            .iter()
            .map(|p| p.battery_by_drone.len())
            .max()
            .unwrap_or(0);
        let _ = writeln!(
            out,
            "\n**Energy used per drone [% of one battery capacity; over 100 % after \
             recharging]** (paper Table III: battery consumption)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for i in 0..drones.max(10) {
            let _ = write!(header, " {} |", i + 1);
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for i in 0..drones.max(10) {
                match p.battery_by_drone.get(i) {
                    Some(v) => {
                        let _ = write!(row, " {v:.0} |");
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(out, "{row}");
        }
        for m in &paper::METHODS {
            let mut row = format!("| *paper: {}* |", m.name);
            for i in 0..drones.max(10) {
                match m.battery_by_drone.get(i) {
                    Some(v) => {
                        let _ = write!(row, " *{v:.0}* |");
                    }
                    None => row.push_str(" – |"),
                }
            }
            let _ = writeln!(out, "{row}");
        }
        let _ = writeln!(
            out,
            "\n**Energy used per drone, summary [% of one battery capacity]** (paper Table IV)\n"
        );
        let _ = writeln!(
            out,
            "| policy | mean over drones [%] | std over drones [%] |\n|---|---|---|"
        );
        for p in s {
            let _ = writeln!(
                out,
                "| {} | {} | {:.1} |",
                p.policy,
                p.battery_pct.show(1),
                p.battery_pct.std
            );
        }
        for m in &paper::METHODS {
            let (mean, std) = m.battery_mean_std;
            let _ = writeln!(out, "| *paper: {}* | *{mean:.1}* | *{std:.1}* |", m.name);
        }
    }

    /// Table V, with a note when a GPT policy saw no hallucination at all.
    fn hallucination_table(&self, out: &mut String, s: &[PolicySummary], episodes: u64) {
        let _ = writeln!(
            out,
            "\n**Hallucinations per constraint [% of decisions]** (paper Table V)\n"
        );
        let mut header = String::from("| policy |");
        let mut rule = String::from("|---|");
        for c in Violation::names() {
            let _ = write!(header, " {c} |");
            rule.push_str("---|");
        }
        let _ = writeln!(out, "{header}\n{rule}");
        for p in s {
            let mut row = format!("| {} |", p.policy);
            for c in Violation::names() {
                let _ = write!(
                    row,
                    " {:.2} |",
                    p.hallucination_pct.get(c).copied().unwrap_or(0.0)
                );
            }
            let _ = writeln!(out, "{row}");
        }
        let mut row = String::from("| *paper: SafeGPT's GPT* |");
        for c in Violation::names() {
            match paper::hallucination_pct(c) {
                Some(v) => {
                    let _ = write!(row, " *{v:.2}* |");
                }
                None => row.push_str(" – |"),
            }
        }
        let _ = writeln!(out, "{row}");
        let silent: Vec<&str> = s
            .iter()
            .filter(|p| p.proposals > 0 && p.hallucinations == 0)
            .map(|p| p.policy.as_str())
            .collect();
        if !silent.is_empty() {
            let _ = writeln!(
                out,
                "\nNo hallucination occurred for {} in these {episodes} episodes: the zeros above \
                 say nothing about the shield. Raise the rates (`--set \
                 policy.hallucination.duplicate_visit=5%`) or the seeds.",
                silent
                    .iter()
                    .map(|p| format!("`{p}`"))
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        if s.iter().all(|p| p.proposals == 0) {
            let _ = writeln!(
                out,
                "\nNo policy here consults a GPT, so this table is zero by construction."
            );
        }
    }
}
