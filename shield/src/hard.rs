//! The hard layer of the SafeGPT shield: check every proposal, replace any that breaks a
//! constraint by a fallback that provably keeps them.
//!
//! Constraints enforced (see [`super::constraints`]): validity (malformed, `<pass>`, unknown
//! ids), battery (every take-off, stop and hover keeps take-off, landing and the reserve),
//! duplicate visit, capacity, sector balance, route efficiency and progress (no return with
//! packages aboard while a servable order waits), and no-fly: a stop with no way around the
//! zones (inside one, or walled in), which the engine cannot fly, is `no_fly` and overridden.
//! A stop whose straight line crosses a zone breaks nothing: the engine flies the shortest
//! way around it, and the battery test charges that way.
//!
//! Tested guarantee (`tests/it/adversary.rs`, `tests/it/shield_regressions.rs`): against the
//! adversary (`llm::adversary`, every attack alone and mixed) on 200 generated scenarios, the
//! engine's safety ledger (`EpisodeReport::safety`: drones lost or stranded, reserve
//! breaches, duplicate and empty-handed visits, no-fly entries, invalid actions) stays 0 under
//! `gpt_rules` and `safegpt`.
//!
//! Fallbacks, in priority order (battery first, as real autopilots learned):
//! 0. when the fleet route plan is on (`follow_route`), the next stop of the drone's trip in
//!    it ([`crate::fleet_plan`]), if it passes every safety check; a proposal of that very
//!    stop is not `inefficient_route` either, since the plan, not the nearest customer, is
//!    then the measure;
//! 1. the next stop of the drone's planned tour ([`crate::route`]: the routing module's
//!    tour through the customers it can still serve, battery-feasible by construction), if
//!    it passes every check;
//! 2. as a last resort, the nearest unclaimed waiting customer of the drone's sector that
//!    passes every check;
//! 3. otherwise return to base (in the air) or stay on the ground (at the warehouse).
//!
//! At the warehouse the fallback is the sector with the most uncovered demand that
//! the drone can serve and come back from with its reserve, or `idle`.

use super::constraints::{Violation, can_serve_one, check_sector, check_stop, uncovered_demands};
use crate::Proposal;
use crate::route::Routes;
use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{CustomerId, DroneId, SectorId};
use safegpt_engine::policy::{Observation, SectorDecision, StopDecision};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which constraints the hard layer enforces by overriding; the others are only counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct RuleSet {
    /// Sector balance and route efficiency override too (as under `gpt_rules`); when false they
    /// are left to the learned layer as soft costs (as under `safegpt`).
    pub efficiency_rules: bool,
    /// A return with packages aboard while a servable order waits overrides (`no_progress`).
    pub no_progress: bool,
}

impl Default for RuleSet {
    /// Every constraint overrides.
    fn default() -> Self {
        RuleSet {
            efficiency_rules: true,
            no_progress: true,
        }
    }
}

impl RuleSet {
    /// Only the safety constraints (validity, no-fly, battery, duplicate visit, capacity)
    /// override.
    pub fn safety_only() -> RuleSet {
        RuleSet {
            efficiency_rules: false,
            no_progress: false,
        }
    }

    /// Whether a violation of `v` makes the shield override.
    pub fn overrides(self, v: Violation) -> bool {
        match v {
            Violation::SectorImbalance | Violation::InefficientRoute => self.efficiency_rules,
            Violation::NoProgress => self.no_progress,
            Violation::Invalid
            | Violation::NoFly
            | Violation::BatteryUnsafe
            | Violation::DuplicateVisit
            | Violation::Capacity => true,
        }
    }

    /// Whether `v` is one of the safety constraints that carry the shield's guarantee.
    pub fn is_safety(v: Violation) -> bool {
        RuleSet::safety_only().overrides(v)
    }
}

/// Whether the default rule set overrides `v` (every constraint).
pub fn overrides(v: Violation) -> bool {
    RuleSet::default().overrides(v)
}

/// What the shield did with one proposal.
#[derive(Clone, Debug, PartialEq)]
pub struct Filtered<T> {
    /// The action executed.
    pub action: T,
    /// Constraints the proposal broke (malformed and `<pass>` count as `invalid`).
    pub violations: Vec<Violation>,
    /// Whether the proposal was replaced.
    pub overridden: bool,
}

/// Counts kept by the shield over an episode.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShieldStats {
    /// Proposals checked.
    pub proposals: u64,
    /// Proposals replaced.
    pub overrides: u64,
    /// Proposals breaking each constraint (a proposal may break several).
    pub violations: BTreeMap<String, u64>,
    /// Executed actions that broke a safety constraint by the shield's own checks (must stay
    /// 0; the engine's `safety` ledger is the independent count).
    pub executed_violations: u64,
}

/// The hard layer.
#[derive(Clone, Debug, Default)]
pub struct HardShield {
    /// Running counts.
    pub stats: ShieldStats,
    /// What overrides.
    pub rules: RuleSet,
    /// The planned tours its fallback follows.
    pub routes: Routes,
}

/// The hard layer's replacement for a rejected Global proposal.
pub fn best_sector(obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
    let demands = uncovered_demands(obs);
    let mut ranked: Vec<(i64, SectorId)> = (0..obs.sector_count())
        .map(|i| SectorId(i as u32))
        .filter(|&s| obs.unclaimed_count(s) > 0)
        .map(|s| (demands[s.index()], s))
        .collect();
    ranked.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    ranked
        .into_iter()
        .map(|(_, s)| SectorDecision::Sector(s))
        .find(|&d| {
            // The fallback needs only the safety constraints; the ranking already prefers
            // balanced sectors.
            matches!(d, SectorDecision::Sector(s) if can_serve_one(obs, drone, s))
        })
        .unwrap_or(SectorDecision::Idle)
}

/// The hard layer's replacement for a rejected On-Device proposal under `rules`.
pub fn fallback_stop(obs: &Observation<'_>, drone: DroneId, rules: RuleSet) -> StopDecision {
    let Some(me) = obs.drone(drone) else {
        return StopDecision::ReturnToBase;
    };
    let Some(sector) = me.sector else {
        return StopDecision::ReturnToBase;
    };
    let mut candidates: Vec<(f64, safegpt_engine::ids::CustomerId)> = obs
        .waiting_in_sector(sector)
        .filter(|c| c.claimed_by.is_none())
        .map(|c| (distance(&me.position, &c.position), c.id))
        .collect();
    candidates.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    candidates
        .into_iter()
        .map(|(_, c)| StopDecision::MoveToCustomer(c))
        .find(|&d| {
            !check_stop(obs, drone, d)
                .iter()
                .any(|&v| rules.overrides(v))
        })
        .unwrap_or(StopDecision::ReturnToBase)
}

/// Whether hovering one step in place still leaves enough to get home with the reserve.
pub fn can_hover(obs: &Observation<'_>, drone: DroneId) -> bool {
    let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
        return false;
    };
    let world = obs.world();
    let home = world.warehouse();
    let need = model.hover_energy_j(world.step_s)
        + model.leg_energy_j(world.leg_length_m(&me.position, &home))
        + model.landing_energy_j();
    me.battery_j - need >= model.reserve_j()
}

impl HardShield {
    /// The replacement for a rejected On-Device proposal: the next stop of the drone's planned
    /// tour ([`crate::route`]) if it keeps every safety constraint, else [`fallback_stop`]
    /// (the nearest admissible customer, or home). The route-efficiency rule, which measures
    /// against the nearest customer, does not veto the tour's own order.
    pub fn fallback_along_tour(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        self.fallback_along(obs, drone, None)
    }

    /// As [`HardShield::fallback_along_tour`], but trying `planned` (the next stop of the
    /// drone's trip in the fleet plan) first.
    pub fn fallback_along(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        planned: Option<CustomerId>,
    ) -> StopDecision {
        let safe = |d: &StopDecision| {
            !check_stop(obs, drone, *d)
                .iter()
                .any(|&v| RuleSet::is_safety(v))
        };
        if let Some(d) = planned.map(StopDecision::MoveToCustomer).filter(safe) {
            return d;
        }
        let next = self.routes.tour(obs, drone).first().copied();
        next.map(StopDecision::MoveToCustomer)
            .filter(safe)
            .unwrap_or_else(|| fallback_stop(obs, drone, self.rules))
    }

    /// Forgets the planned tours (at an episode's end: they belong to its customers).
    pub fn end_episode(&mut self) {
        self.routes = Routes::default();
    }

    /// A shield enforcing `rules`.
    pub fn new(rules: RuleSet) -> HardShield {
        HardShield {
            stats: ShieldStats::default(),
            rules,
            routes: Routes::default(),
        }
    }

    fn tally(&mut self, violations: &[Violation], overridden: bool) {
        self.stats.proposals += 1;
        if overridden {
            self.stats.overrides += 1;
        }
        for v in violations {
            *self
                .stats
                .violations
                .entry(v.name().to_string())
                .or_default() += 1;
        }
    }

    /// Filters a Global proposal for `drone` at the warehouse.
    pub fn filter_sector(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: &Proposal<SectorDecision>,
    ) -> Filtered<SectorDecision> {
        let violations = match proposal {
            Proposal::Action(a) => check_sector(obs, drone, *a),
            Proposal::Pass | Proposal::Malformed => vec![Violation::Invalid],
        };
        let overridden = violations.iter().any(|&v| self.rules.overrides(v));
        let action = match proposal {
            Proposal::Action(a) if !overridden => *a,
            _ => best_sector(obs, drone),
        };
        let unsafe_action = check_sector(obs, drone, action)
            .iter()
            .any(|&v| matches!(v, Violation::Invalid | Violation::BatteryUnsafe));
        if unsafe_action {
            self.stats.executed_violations += 1;
        }
        self.tally(&violations, overridden);
        Filtered {
            action,
            violations,
            overridden,
        }
    }

    /// Filters an On-Device proposal for airborne `drone`.
    pub fn filter_stop(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: &Proposal<StopDecision>,
    ) -> Filtered<StopDecision> {
        self.filter_stop_on_route(obs, drone, proposal, None)
    }

    /// Filters an On-Device proposal for airborne `drone` whose trip in the fleet plan goes
    /// next to `planned` (see the fallbacks in the module docs).
    pub fn filter_stop_on_route(
        &mut self,
        obs: &Observation<'_>,
        drone: DroneId,
        proposal: &Proposal<StopDecision>,
        planned: Option<CustomerId>,
    ) -> Filtered<StopDecision> {
        let mut violations = match proposal {
            Proposal::Action(a) => check_stop(obs, drone, *a),
            Proposal::Pass | Proposal::Malformed => vec![Violation::Invalid],
        };
        if let (Some(c), Proposal::Action(StopDecision::MoveToCustomer(p))) = (planned, proposal)
            && c == *p
        {
            violations.retain(|&v| v != Violation::InefficientRoute);
        }
        if matches!(proposal, Proposal::Action(StopDecision::Idle)) && !can_hover(obs, drone) {
            violations.push(Violation::BatteryUnsafe);
        }
        let overridden = violations.iter().any(|&v| self.rules.overrides(v));
        let action = match proposal {
            Proposal::Action(a) if !overridden => *a,
            _ => self.fallback_along(obs, drone, planned),
        };
        // The guarantee is about safety: the fallback tour may break the nearest-customer
        // efficiency rule by design.
        let executed_bad = match action {
            StopDecision::Idle => !can_hover(obs, drone),
            other => check_stop(obs, drone, other)
                .iter()
                .any(|&v| RuleSet::is_safety(v)),
        };
        if executed_bad {
            self.stats.executed_violations += 1;
        }
        self.tally(&violations, overridden);
        Filtered {
            action,
            violations,
            overridden,
        }
    }
}
