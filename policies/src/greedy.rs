//! The `greedy` baseline: no LLM, no learning.
//!
//! - At the warehouse: the sector with the most waiting orders that are neither claimed nor
//!   about to be claimed by drones already sent there (each assigned drone is expected to claim
//!   as many orders as it has unclaimed packages), among those where the drone can serve at
//!   least its nearest order and come back with the reserve kept; `idle` when there is none.
//! - At a stop: the nearest unclaimed waiting order of the drone's sector, as long as flying
//!   there, dropping, and flying home and landing keeps the battery reserve; otherwise (or with
//!   no package left, or none to serve) return to base.

use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};

/// The greedy baseline policy.
#[derive(Clone, Debug, Default)]
pub struct Greedy;

impl Greedy {
    /// Whether `drone`, from where it is, can take off, serve the nearest unclaimed order of
    /// `sector`, fly home and land while keeping its reserve.
    fn can_serve_one(&self, obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return false;
        };
        let home = obs.world().warehouse();
        let nearest_m = obs
            .nearest_unclaimed_by_leg(sector, &home)
            .map(|(leg_m, _)| leg_m);
        nearest_m.is_some_and(|leg_m| {
            let needed_j = model.takeoff_energy_j()
                + 2.0 * model.leg_energy_j(leg_m)
                + model.drop_energy_j()
                + model.landing_energy_j();
            me.battery_j - needed_j >= model.reserve_j()
        })
    }
}

impl Policy for Greedy {
    fn name(&self) -> &str {
        "greedy"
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
            .find(|&(_, s)| self.can_serve_one(obs, drone, s))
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
        let home = obs.world().warehouse();
        let Some((_, customer)) = obs.nearest_unclaimed(sector, &me.position) else {
            return StopDecision::ReturnToBase;
        };
        let world = obs.world();
        let needed_j = model.leg_energy_j(world.leg_length_m(&me.position, &customer.position))
            + model.drop_energy_j()
            + model.leg_energy_j(world.leg_length_m(&customer.position, &home))
            + model.landing_energy_j();
        if me.battery_j - needed_j >= model.reserve_j() {
            StopDecision::MoveToCustomer(customer.id)
        } else {
            StopDecision::ReturnToBase
        }
    }
}
