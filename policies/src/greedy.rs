//! The `greedy` baseline: no LLM, no learning.
//!
//! - At the warehouse: the sector with the most waiting orders that are neither claimed nor
//!   about to be claimed by drones already sent there (each assigned drone is expected to claim
//!   as many orders as it has unclaimed packages), among those where the drone can serve at
//!   least its nearest order and come back with the reserve kept; `idle` when there is none.
//! - At a stop: the nearest unclaimed waiting order of the drone's sector, as long as flying
//!   there, dropping, and flying home and landing keeps the battery reserve; otherwise (or with
//!   no package left, or none to serve) return to base.

use crate::registry::{Family, PolicyDescriptor};
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_shield::constraints::{can_serve_one, path_keeps_reserve};

/// `greedy`'s registry entry.
pub(crate) const DESCRIPTOR: PolicyDescriptor = PolicyDescriptor {
    name: "greedy",
    summary: "nearest waiting customer of the drone's sector; no LLM",
    family: Family::Baseline { dispatch: false },
    colour: (230, 159, 0),
    build: |_| Ok(Box::new(Greedy)),
};

/// The greedy baseline policy.
#[derive(Clone, Debug, Default)]
pub struct Greedy;

impl Policy for Greedy {
    fn name(&self) -> &str {
        DESCRIPTOR.name
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let mut ranked: Vec<(i64, SectorId)> = (0..obs.sector_count())
            .map(|i| {
                let s = SectorId(i as u32);
                // Each drone out there still claims one order per package beyond its target.
                let expected_claims =
                    i64::from(obs.packages_assigned(s)) - i64::from(obs.targets_assigned(s));
                (i64::from(obs.unclaimed_count(s)) - expected_claims, s)
            })
            .filter(|&(score, _)| score > 0)
            .collect();
        // Highest score first; ties go to the lowest sector index.
        ranked.sort_by_key(|&(score, s)| (-score, s));
        ranked
            .into_iter()
            .find(|&(_, s)| can_serve_one(obs, drone, s))
            .map_or(SectorDecision::Idle, |(_, s)| SectorDecision::Sector(s))
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return StopDecision::ReturnToBase;
        };
        let Some(sector) = me.sector else {
            return StopDecision::ReturnToBase;
        };
        if me.packages == 0 {
            return StopDecision::ReturnToBase;
        }
        let Some((_, customer)) = obs.nearest_unclaimed(sector, &me.position) else {
            return StopDecision::ReturnToBase;
        };
        if path_keeps_reserve(
            obs.world(),
            model,
            me.battery_j,
            me.position,
            &[customer.position],
        ) {
            StopDecision::MoveToCustomer(customer.id)
        } else {
            StopDecision::ReturnToBase
        }
    }
}
