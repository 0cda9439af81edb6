//! The `planner` baseline: the fleet flies a plan from the routing module's fleet planner
//! (`safegpt_engine::routing::vrp`), no LLM, no learning. It sits beside `classical`, which
//! keeps planning tours one sector and one drone at a time.
//!
//! The plan and its upkeep (trips across sectors, repair when orders arrive, new orders
//! joining trips in the air, trips in the air never re-planned) are the shield's
//! [`FleetPlan`], which `follow_route` under the GPT policies shares. At the warehouse the
//! drone boards the first queued trip its charge can fly with the reserve kept and takes off
//! for the sector of the trip's first customer; with none that fits it waits. In the air it
//! flies its trip's next stop while the leg, the drop and the way home keep the reserve, and
//! returns when the trip is done.

use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_shield::fleet_plan::FleetPlan;

/// The fleet-plan policy.
#[derive(Clone, Debug, Default)]
pub struct Planner {
    plan: FleetPlan,
}

impl Planner {
    /// A planner with nothing planned yet.
    pub fn new() -> Planner {
        Planner::default()
    }
}

impl Policy for Planner {
    fn name(&self) -> &str {
        "planner"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        self.plan.landed(drone);
        self.plan.refresh(obs);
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

    fn episode_stats(&self) -> serde_json::Value {
        let stats = &self.plan.stats;
        crate::PolicyStats {
            replans: Some(stats.replans),
            sortie_plans: Some(stats.plans),
            absorbed: Some(stats.absorbed),
            split: Some(stats.split),
            ..Default::default()
        }
        .to_value()
    }
}
