//! Estimating a model's hallucination rates from a recorded episode.
//!
//! The episode is replayed under `gpt_only` (strictly from the cassette, so nothing is called)
//! and every proposal is classified against the state it was made in with the shield's
//! constraint checks. The result gives the rate of each kind per decision of its tier, ready
//! to set the synthetic model's rates, and a logistic model (linfa) of the probability that a
//! proposal is unusable (malformed, `<pass>` or violating a constraint) as a function of the
//! drone's state of charge, the waiting orders in its sector, and its packages on board.

use linfa::prelude::*;
use linfa_logistic::LogisticRegression;
use ndarray::{Array1, Array2};
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::policy::{PolicyData, Wrapper};
use safegpt_llm::request::Tier;
use safegpt_policies::{GptOnly, LastProposal, Proposal};
use safegpt_shield::{Violation, check_sector, check_stop};
use serde::Serialize;
use std::collections::BTreeMap;

pub mod fit;

/// One classified proposal.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sample {
    /// `global` or `on_device`.
    pub tier: Tier,
    /// State of charge, fraction of capacity.
    pub battery_fraction: f64,
    /// Waiting orders in the drone's sector (Global: in all sectors).
    pub waiting: u32,
    /// Packages on board.
    pub packages: u32,
    /// What was wrong with it (empty: a usable proposal).
    pub kinds: Vec<&'static str>,
}

/// A fitted logistic model for one tier.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LogisticFit {
    /// Intercept.
    pub intercept: f64,
    /// Coefficients for battery fraction, waiting orders / 10, packages.
    pub coefficients: [f64; 3],
    /// Samples used.
    pub samples: usize,
}

/// What `safegpt calibrate` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// Decisions per tier.
    pub decisions: BTreeMap<&'static str, u64>,
    /// Count per tier and kind.
    pub counts: BTreeMap<&'static str, BTreeMap<&'static str, u64>>,
    /// Rate per tier and kind (count / decisions of that tier).
    pub rates: BTreeMap<&'static str, BTreeMap<&'static str, f64>>,
    /// Logistic model of "unusable" per tier, when both outcomes occur.
    pub logistic: BTreeMap<&'static str, Result<LogisticFit, String>>,
}

/// `gpt_only` plus a classifier of every proposal.
pub struct Calibrator {
    inner: GptOnly,
    /// Every classified proposal in order.
    pub samples: Vec<Sample>,
}

impl Calibrator {
    /// Wraps a `gpt_only` policy.
    pub fn new(inner: GptOnly) -> Calibrator {
        Calibrator {
            inner,
            samples: Vec::new(),
        }
    }

    fn sample(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        tier: Tier,
        kinds: Vec<&'static str>,
    ) {
        let Some(me) = obs.drone(drone) else { return };
        let waiting = match me.sector {
            Some(s) => obs.waiting_count(s),
            None => (0..obs.sector_count())
                .map(|i| obs.waiting_count(SectorId(i as u32)))
                .sum(),
        };
        self.samples.push(Sample {
            tier,
            battery_fraction: me.battery_fraction,
            waiting,
            packages: me.packages,
            kinds,
        });
    }

    /// Summarises the samples.
    pub fn calibration(&self) -> Calibration {
        Calibration::from_samples(&self.samples)
    }
}

impl Calibration {
    /// Summarises classified proposals (of one episode, or pooled over several).
    pub fn from_samples(samples: &[Sample]) -> Calibration {
        let mut decisions: BTreeMap<&'static str, u64> = BTreeMap::new();
        let mut counts: BTreeMap<&'static str, BTreeMap<&'static str, u64>> = BTreeMap::new();
        for s in samples {
            *decisions.entry(s.tier.name()).or_default() += 1;
            let c = counts.entry(s.tier.name()).or_default();
            for k in &s.kinds {
                *c.entry(k).or_default() += 1;
            }
        }
        let rates = counts
            .iter()
            .map(|(tier, c)| {
                let n = decisions[tier] as f64;
                (*tier, c.iter().map(|(k, v)| (*k, *v as f64 / n)).collect())
            })
            .collect();
        let logistic = decisions
            .keys()
            .map(|tier| {
                (
                    *tier,
                    fit(samples.iter().filter(|s| s.tier.name() == *tier)),
                )
            })
            .collect();
        Calibration {
            decisions,
            counts,
            rates,
            logistic,
        }
    }
}

fn fit<'a>(samples: impl Iterator<Item = &'a Sample>) -> Result<LogisticFit, String> {
    let rows: Vec<&Sample> = samples.collect();
    let labels: Vec<bool> = rows.iter().map(|s| !s.kinds.is_empty()).collect();
    if labels.iter().all(|&l| l) || labels.iter().all(|&l| !l) {
        return Err("every proposal had the same outcome; nothing to fit".into());
    }
    let mut x = Array2::<f64>::zeros((rows.len(), 3));
    for (i, s) in rows.iter().enumerate() {
        x[[i, 0]] = s.battery_fraction;
        x[[i, 1]] = s.waiting as f64 / 10.0;
        x[[i, 2]] = s.packages as f64;
    }
    let y = Array1::from(labels);
    let model = LogisticRegression::default()
        .max_iterations(200)
        .fit(&Dataset::new(x, y))
        .map_err(|e| e.to_string())?;
    // linfa models the probability of its "positive" class, which is the majority class;
    // flip the signs when that is "usable" so the fit always reads as P(unusable).
    let sign = if model.labels().pos.class { 1.0 } else { -1.0 };
    let p = model.params();
    Ok(LogisticFit {
        intercept: sign * model.intercept(),
        coefficients: [sign * p[0], sign * p[1], sign * p[2]],
        samples: rows.len(),
    })
}

fn kinds<T>(p: &Proposal<T>, violations: Vec<Violation>) -> Vec<&'static str> {
    match p {
        Proposal::Malformed => vec!["malformed"],
        Proposal::Pass => vec!["pass"],
        Proposal::Action(_) => violations.into_iter().map(Violation::name).collect(),
    }
}

impl Wrapper for Calibrator {
    type Inner = dyn Policy;

    fn inner(&self) -> &Self::Inner {
        &self.inner
    }

    fn inner_mut(&mut self) -> &mut Self::Inner {
        &mut self.inner
    }

    fn wrapper_name(&self) -> &str {
        self.inner.name()
    }

    fn wrap_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let decision = self.inner.assign_sector(obs, drone);
        if let Some(LastProposal::Sector(p)) = self.inner.last.clone() {
            let v = match &p {
                Proposal::Action(a) => check_sector(obs, drone, *a),
                _ => Vec::new(),
            };
            self.sample(obs, drone, Tier::Global, kinds(&p, v));
        }
        decision
    }

    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let decision = self.inner.next_stop(obs, drone);
        if let Some(LastProposal::Stop(p)) = self.inner.last.clone() {
            let v = match &p {
                Proposal::Action(a) => check_stop(obs, drone, *a),
                _ => Vec::new(),
            };
            self.sample(obs, drone, Tier::OnDevice, kinds(&p, v));
        }
        decision
    }

    fn wrap_note(&mut self) -> Option<PolicyData> {
        self.inner.decision_note()
    }

    fn wrap_stats(&self) -> Option<PolicyData> {
        self.inner.episode_stats()
    }
}
