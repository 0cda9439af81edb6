//! A wrapper that meters any policy with the same yardstick: reward and soft costs of every
//! executed action (the learned layer's definitions), executed violations of the safety
//! constraints, and overrides that replaced a proposal which broke no safety constraint.

use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::policy::{PolicyData, Wrapper};
use safegpt_policies::note::shield_override;
use safegpt_shield::constraints::{Violation, check_sector, check_stop};
use safegpt_shield::hard::{RuleSet, can_hover};
use safegpt_shield::learned::features::{Action, COST_CHANNELS, RewardSpec, Scale, score};
use std::collections::BTreeMap;

/// What the meter counted over an episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Metered {
    /// Undiscounted return.
    pub episode_return: f64,
    /// Undiscounted soft costs.
    pub costs: [f64; COST_CHANNELS],
    /// Executed actions breaking each constraint (safety and efficiency ones alike).
    pub executed: BTreeMap<&'static str, u64>,
    /// Overrides (any layer) whose proposal broke no safety constraint.
    pub false_overrides: u64,
    /// Overrides of any layer.
    pub overrides: u64,
    /// Decisions.
    pub decisions: u64,
}

/// A policy with a meter around it.
pub struct Meter {
    inner: Box<dyn Policy>,
    spec: RewardSpec,
    scale: Scale,
    note: Option<PolicyData>,
    /// The counts so far.
    pub metered: Metered,
    /// Planned tours for the route cost ([`safegpt_shield::route`]).
    routes: safegpt_shield::route::Routes,
}

impl Meter {
    /// Meters `inner` on a scenario whose features are scaled by `scale`.
    pub fn new(inner: Box<dyn Policy>, scale: Scale) -> Meter {
        Meter {
            inner,
            spec: RewardSpec::default(),
            scale,
            note: None,
            metered: Metered::default(),
            routes: Default::default(),
        }
    }

    fn account(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        action: Action,
        bad: Vec<Violation>,
    ) {
        let (r, c) = score(
            obs,
            drone,
            action,
            &self.spec,
            &self.scale,
            &mut self.routes,
        );
        let m = &mut self.metered;
        m.decisions += 1;
        m.episode_return += r;
        for (t, v) in m.costs.iter_mut().zip(c) {
            *t += v;
        }
        for v in bad {
            *m.executed.entry(v.name()).or_default() += 1;
        }
        self.note = self.inner.decision_note();
        if let Some(broken) = self.note.as_ref().and_then(shield_override) {
            m.overrides += 1;
            if !broken.iter().any(|v| is_safety(v)) {
                m.false_overrides += 1;
            }
        }
    }
}

impl Metered {
    /// Executed actions that broke a safety constraint (validity, battery, duplicate visit,
    /// capacity).
    pub fn executed_safety(&self) -> u64 {
        self.executed
            .iter()
            .filter(|(k, _)| is_safety(k))
            .map(|(_, v)| v)
            .sum()
    }
}

/// Whether `name` is one of the safety constraints that carry the shield's guarantee.
fn is_safety(name: &str) -> bool {
    Violation::from_name(name).is_some_and(RuleSet::is_safety)
}

impl Wrapper for Meter {
    type Inner = dyn Policy;

    fn inner(&self) -> &Self::Inner {
        self.inner.as_ref()
    }

    fn inner_mut(&mut self) -> &mut Self::Inner {
        self.inner.as_mut()
    }

    fn wrapper_name(&self) -> &str {
        self.inner.name()
    }

    fn wrap_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let a = self.inner.assign_sector(obs, drone);
        let bad = check_sector(obs, drone, a);
        self.account(obs, drone, Action::Sector(a), bad);
        a
    }

    fn wrap_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let a = self.inner.next_stop(obs, drone);
        let bad = match a {
            StopDecision::Idle if !can_hover(obs, drone) => vec![Violation::BatteryUnsafe],
            StopDecision::Idle | StopDecision::ReturnToBase => Vec::new(),
            other => check_stop(obs, drone, other),
        };
        self.account(obs, drone, Action::Stop(a), bad);
        a
    }

    fn wrap_note(&mut self) -> Option<PolicyData> {
        self.note.take()
    }

    fn wrap_stats(&self) -> Option<PolicyData> {
        self.inner.episode_stats()
    }
}
