//! The `planner` baseline: the fleet flies a plan from the routing module's fleet planner
//! (`safegpt_engine::routing::vrp`), no LLM, no learning. It sits beside `classical`, which
//! keeps planning tours one sector and one drone at a time.
//!
//! The plan and its upkeep (trips across sectors, repair when orders arrive, new orders
//! joining trips in the air, trips in the air never re-planned) are the shield's
//! [`FleetPlan`], which `follow_route` under the GPT policies shares. At the warehouse the
//! drone boards the first queued trip its charge can fly with the reserve kept and takes off
//! for the sector of the trip's first customer; with none that fits it waits. When orders
//! arrive over time and that trip carries fewer orders than the drone's packages, it waits
//! for more, up to `dispatch { hold }` after the oldest of them was seen. In the air it
//! flies its trip's next stop while the leg, the drop and the way home keep the reserve, and
//! returns when the trip is done.

use crate::params::DispatchParams;
use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, PolicyData, SectorDecision, StopDecision};
use safegpt_shield::fleet_plan::FleetPlan;

/// `planner`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "planner",
    summary: "the fleet planner's multi-trip plan across sectors; no LLM",
    family: Family::Baseline { dispatch: true },
    colour: (0, 0, 0),
    build: |b| {
        let hold_s = b
            .params
            .dispatch
            .hold
            .unwrap_or(DispatchParams::DEFAULT_HOLD_S);
        Ok(Box::new(Planner::with_hold(hold_s)))
    },
};

/// The fleet-plan policy.
#[derive(Clone, Debug, Default)]
pub struct Planner {
    plan: FleetPlan,
    /// How long a drone waits at the warehouse for an underfull trip to fill, seconds.
    hold_s: f64,
}

impl Planner {
    /// A planner with nothing planned yet that sends a drone off at once, however few
    /// orders its trip holds (no hold).
    pub fn new() -> Planner {
        Planner::default()
    }

    /// A planner whose drones wait up to `hold_s` seconds at the warehouse for an underfull
    /// trip to fill ([`FleetPlan::worth_waiting`]); the registry's `planner` uses
    /// `dispatch { hold }`, default 2 min.
    pub fn with_hold(hold_s: f64) -> Planner {
        Planner {
            plan: FleetPlan::new(),
            hold_s,
        }
    }
}

impl Policy for Planner {
    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.plan.landed(drone);
        self.plan.refresh(obs);
        if self.hold_s > 0.0 && self.plan.worth_waiting(obs, drone, self.hold_s) {
            return SectorDecision::Idle;
        }
        match self.plan.board(obs, drone, None) {
            Some(sector) => SectorDecision::Sector(sector),
            None => SectorDecision::Idle,
        }
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        self.plan.refresh(obs);
        match self.plan.next_stop(obs, drone) {
            Some(c) => StopDecision::MoveToCustomer(c),
            None => StopDecision::ReturnToBase,
        }
    }

    fn episode_stats(&self) -> Option<PolicyData> {
        let stats = &self.plan.stats;
        Some(PolicyData::new(crate::PolicyStats {
            replans: Some(stats.replans),
            sortie_plans: Some(stats.plans),
            absorbed: Some(stats.absorbed),
            split: Some(stats.split),
            ..Default::default()
        }))
    }
}
