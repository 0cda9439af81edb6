//! A policy's episodes reduced to its figures: means with confidence intervals over seeds,
//! totals, and shares of decisions.

use super::stats::Estimate;
use super::{Comparison, EpisodeMetrics, Overrides};
use safegpt_engine::report::SafetyLedger;
use safegpt_shield::Violation;
use serde::Serialize;
use std::collections::BTreeMap;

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

/// Each root seed's mean of `f` over its episodes among `runs`.
pub(super) fn seed_means<'a>(
    runs: impl IntoIterator<Item = &'a EpisodeMetrics>,
    f: impl Fn(&EpisodeMetrics) -> f64,
) -> BTreeMap<u64, f64> {
    let mut by_seed: BTreeMap<u64, (f64, f64)> = BTreeMap::new();
    for r in runs {
        let e = by_seed.entry(r.seed).or_default();
        e.0 += f(r);
        e.1 += 1.0;
    }
    by_seed
        .into_iter()
        .map(|(seed, (s, n))| (seed, s / n))
        .collect()
}

impl Comparison {
    /// The episodes of `policy`, in run order.
    pub(super) fn runs_of<'a>(
        &'a self,
        policy: &'a str,
    ) -> impl Iterator<Item = &'a EpisodeMetrics> {
        self.runs.iter().filter(move |r| r.policy == policy)
    }

    /// The estimate over seeds of `f`, averaged first within each seed.
    pub(super) fn per_seed(
        &self,
        runs: &[&EpisodeMetrics],
        f: impl Fn(&EpisodeMetrics) -> f64,
    ) -> Estimate {
        let by_seed = seed_means(runs.iter().copied(), &f);
        let means: Vec<f64> = by_seed.values().copied().collect();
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
                let runs: Vec<&EpisodeMetrics> = self.runs_of(p).collect();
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
}
