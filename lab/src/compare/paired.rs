//! Paired differences against a baseline policy: every policy of a comparison sees the same
//! customers and model draws per seed, so the question "is policy A better than B" is
//! answered by the per-seed difference A − B and its 95 % t interval, not by whether two
//! unpaired intervals overlap.

use super::stats::Estimate;
use super::summary::seed_means;
use super::{Comparison, EpisodeMetrics};
use serde::Serialize;
use thiserror::Error;

/// One compared figure: its name, its unit and how to read it off an episode.
struct Metric {
    name: &'static str,
    unit: &'static str,
    of: fn(&EpisodeMetrics) -> f64,
}

/// The figures compared, in table order. Success is on-time success where the scenario has
/// deadlines (the engine's `success_rate`).
const METRICS: [Metric; 13] = [
    Metric {
        name: "success",
        unit: "%",
        of: |r| 100.0 * r.success_rate,
    },
    Metric {
        name: "lateness",
        unit: "min",
        of: |r| r.lateness_min.unwrap_or(0.0),
    },
    Metric {
        name: "delivered",
        unit: "packages",
        of: |r| f64::from(r.delivered),
    },
    Metric {
        name: "distance",
        unit: "km",
        of: |r| r.distance_m / 1000.0,
    },
    Metric {
        name: "closed-trip distance",
        unit: "km",
        of: |r| r.closed_distance_m / 1000.0,
    },
    Metric {
        name: "energy per package",
        unit: "kWh",
        of: |r| r.kwh_per_delivery,
    },
    Metric {
        name: "battery used per drone",
        unit: "%",
        of: |r| Estimate::of(&r.battery_pct).mean,
    },
    Metric {
        name: "min SoC",
        unit: "%",
        of: |r| r.min_soc_pct,
    },
    Metric {
        name: "return",
        unit: "",
        of: |r| r.episode_return,
    },
    Metric {
        name: "battery margin cost",
        unit: "",
        of: |r| r.episode_cost.get("battery_margin").copied().unwrap_or(0.0),
    },
    Metric {
        name: "soft cost",
        unit: "",
        of: |r| r.episode_cost.values().sum(),
    },
    Metric {
        name: "engine safety ledger",
        unit: "events",
        of: |r| f64::from(r.safety.total()),
    },
    Metric {
        name: "lost drones",
        unit: "drones",
        of: |r| f64::from(r.lost_drones),
    },
];

/// A comparison cannot be paired against the baseline asked for.
#[derive(Debug, Error, PartialEq)]
pub enum PairError {
    /// The baseline is not one of the compared policies.
    #[error(
        "the baseline `{baseline}` is not among the compared policies ({policies}); add it to --policies"
    )]
    UnknownBaseline {
        /// The baseline asked for.
        baseline: String,
        /// The policies compared, comma-separated.
        policies: String,
    },
}

/// One figure's paired difference, policy minus baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairedDifference {
    /// The figure (`success`, `distance`, ...).
    pub metric: &'static str,
    /// Its unit (empty for the learned layer's return and cost).
    pub unit: &'static str,
    /// Mean over seeds of (policy − baseline), each side averaged over the seed's episodes,
    /// with the 95 % t half-width over seeds.
    pub difference: Estimate,
    /// Whether the 95 % interval excludes 0 (a difference beyond the seed-to-seed noise).
    pub beyond_interval: bool,
}

/// One policy against the baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairedPolicy {
    /// The policy.
    pub policy: String,
    /// Seeds both the policy and the baseline ran.
    pub seeds: usize,
    /// Every figure, in table order.
    pub differences: Vec<PairedDifference>,
}

/// Every other policy of a comparison against one baseline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Paired {
    /// The baseline policy.
    pub baseline: String,
    /// The other policies, in table order.
    pub policies: Vec<PairedPolicy>,
}

/// Whether `baseline` can be paired against: it must be one of the compared `policies`
/// (checked before a comparison runs, and again when it is paired).
pub fn check_baseline(policies: &[String], baseline: &str) -> Result<(), PairError> {
    if policies.iter().any(|p| p == baseline) {
        Ok(())
    } else {
        Err(PairError::UnknownBaseline {
            baseline: baseline.to_string(),
            policies: policies.join(", "),
        })
    }
}

impl Comparison {
    /// The paired differences of every other policy against `baseline`.
    pub fn paired(&self, baseline: &str) -> Result<Paired, PairError> {
        check_baseline(&self.policies, baseline)?;
        let policies = self
            .policies
            .iter()
            .filter(|p| p.as_str() != baseline)
            .map(|p| {
                let mut seeds = 0;
                let differences = METRICS
                    .iter()
                    .map(|m| {
                        let base = seed_means(self.runs_of(baseline), m.of);
                        let d: Vec<f64> = seed_means(self.runs_of(p), m.of)
                            .into_iter()
                            .filter_map(|(seed, mine)| Some(mine - base.get(&seed)?))
                            .collect();
                        seeds = d.len();
                        let difference = Estimate::of(&d);
                        PairedDifference {
                            metric: m.name,
                            unit: m.unit,
                            beyond_interval: difference
                                .ci95
                                .is_some_and(|ci| difference.mean.abs() > ci),
                            difference,
                        }
                    })
                    .collect();
                PairedPolicy {
                    policy: p.clone(),
                    seeds,
                    differences,
                }
            })
            .collect();
        Ok(Paired {
            baseline: baseline.to_string(),
            policies,
        })
    }
}

impl Paired {
    /// The differences as a Markdown table: one row per figure, one column per policy.
    pub fn markdown(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "\n**Paired differences against `{}`** (policy − {} per seed, mean ± 95 % t \
             half-width over seeds; **bold** where the interval excludes 0)\n",
            self.baseline, self.baseline
        );
        let _ = write!(out, "| figure |");
        for p in &self.policies {
            let _ = write!(
                out,
                " {} − {} ({} seeds) |",
                p.policy, self.baseline, p.seeds
            );
        }
        let _ = write!(out, "\n|---|");
        for _ in &self.policies {
            let _ = write!(out, "---|");
        }
        out.push('\n');
        for (i, m) in METRICS.iter().enumerate() {
            let label = if m.unit.is_empty() {
                m.name.to_string()
            } else {
                format!("{} [{}]", m.name, m.unit)
            };
            let _ = write!(out, "| {label} |");
            for p in &self.policies {
                let d = &p.differences[i];
                let shown = signed(&d.difference);
                if d.beyond_interval {
                    let _ = write!(out, " **{shown}** |");
                } else {
                    let _ = write!(out, " {shown} |");
                }
            }
            out.push('\n');
        }
        out
    }
}

/// `+1.23 ± 0.45`: a difference with its sign.
fn signed(e: &Estimate) -> String {
    let mean = if e.mean.abs() < 0.005 { 0.0 } else { e.mean };
    match e.ci95 {
        Some(ci) => format!("{mean:+.2} ± {ci:.2}"),
        None => format!("{mean:+.2}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn run(policy: &str, seed: u64, success: f64, distance_m: f64) -> EpisodeMetrics {
        EpisodeMetrics {
            policy: policy.into(),
            seed,
            episode: 0,
            scenario_seed: seed,
            success_rate: success,
            delivered: 0,
            ordered: 0,
            battery_pct: vec![50.0],
            checkpoint_warning: None,
            distance_m,
            closed_distance_m: distance_m,
            closed_distance_bound_m: None,
            kwh_per_delivery: 0.0,
            min_soc_pct: 50.0,
            lateness_min: None,
            lost_drones: 0,
            duplicate_visits: 0,
            decisions: 0,
            proposals: 0,
            hallucinations: BTreeMap::new(),
            overrides: Default::default(),
            false_overrides: 0,
            episode_return: 0.0,
            episode_cost: BTreeMap::new(),
            executed_safety_violations: 0,
            safety: Default::default(),
        }
    }

    fn comparison(runs: Vec<EpisodeMetrics>) -> Comparison {
        Comparison {
            scenario: "t".into(),
            cadence: "at_events".into(),
            seeds: vec![1, 2, 3, 4],
            episodes_per_seed: 1,
            policies: vec!["base".into(), "new".into()],
            safegpt_version: "0".into(),
            backend: "synthetic".into(),
            cassette_mode: None,
            paper_setup: false,
            runs,
        }
    }

    /// The seeds vary a lot (0.5 to 0.9) but `new` is always 0.02 above: unpaired intervals
    /// overlap, the paired one is tight and excludes 0.
    #[test]
    fn a_small_steady_gain_is_found_through_large_seed_noise() {
        let mut runs = Vec::new();
        for (seed, level) in [(1, 0.5), (2, 0.9), (3, 0.6), (4, 0.8)] {
            runs.push(run("base", seed, level, 1000.0));
            runs.push(run("new", seed, level + 0.02 + 0.001 * seed as f64, 1000.0));
        }
        let c = comparison(runs);
        let unpaired = c.summaries();
        let (b, n) = (&unpaired[0].success_pct, &unpaired[1].success_pct);
        assert!(
            n.mean - n.ci95.unwrap() < b.mean + b.ci95.unwrap(),
            "unpaired overlap"
        );
        let p = c.paired("base").unwrap();
        let success = &p.policies[0].differences[0];
        assert_eq!(success.metric, "success");
        assert!((success.difference.mean - 2.25).abs() < 1e-9, "{success:?}");
        assert!(success.beyond_interval, "{success:?}");
        let distance = &p.policies[0].differences[2];
        assert_eq!(distance.difference.mean, 0.0);
        assert!(!distance.beyond_interval);
        let md = p.markdown();
        assert!(md.contains("| success [%] | **+2.25 ±"), "{md}");
    }

    #[test]
    fn a_baseline_that_was_not_compared_is_an_error() {
        let c = comparison(vec![run("base", 1, 0.5, 1.0), run("new", 1, 0.6, 1.0)]);
        let e = c.paired("gpt_rules").unwrap_err();
        assert!(e.to_string().contains("add it to --policies"), "{e}");
    }

    #[test]
    fn only_seeds_both_ran_are_paired() {
        let c = comparison(vec![
            run("base", 1, 0.5, 1.0),
            run("new", 1, 0.7, 1.0),
            run("new", 2, 0.1, 1.0),
        ]);
        let p = c.paired("base").unwrap();
        assert_eq!(p.policies[0].seeds, 1);
        assert!((p.policies[0].differences[0].difference.mean - 20.0).abs() < 1e-9);
    }
}
