//! One episode under the comparison's meter, and everything measured in it.

use super::meter::Meter;
use crate::run::RunError;
use safegpt_engine::policy::Policy;
use safegpt_engine::report::SafetyLedger;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_policies::{self as policy, PolicyContext};
use safegpt_shield::learned::features::{COSTS, LATENESS, Scale};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    /// Minutes past their deadlines, the engine's count (`EpisodeReport::lateness_min`);
    /// absent without a deadline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lateness_min: Option<f64>,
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
    if let Some(failure) = meter.failure() {
        return Err(RunError::Failed {
            at_s: outcome.report.end_s,
            failure,
        });
    }
    let r = &outcome.report;
    let stats = policy::PolicyStats::of(outcome.policy_stats.as_ref())
        .cloned()
        .unwrap_or_default();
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
        episode_cost: metered_costs(&m.costs, r.lateness_min),
        lateness_min: r.lateness_min,
        executed_safety_violations: m.executed_safety(),
        safety: r.safety.clone(),
    };
    Ok((metrics, outcome))
}

/// The soft costs of an episode under every policy alike: the first four channels metered
/// per decision with the learned layer's own scoring, `lateness` from the engine's count
/// (absent without a deadline), so no policy's cost is computed by the policy itself.
fn metered_costs(metered: &[f64; COSTS.len()], lateness_min: Option<f64>) -> BTreeMap<String, f64> {
    COSTS
        .iter()
        .zip(metered)
        .enumerate()
        .filter_map(|(k, (name, cost))| {
            let value = if k == LATENESS { lateness_min? } else { *cost };
            Some((name.to_string(), value))
        })
        .collect()
}
