//! The `greedy` baseline: no LLM, no learning.
//!
//! - At the warehouse: the sector with the most waiting orders that are neither claimed nor
//!   about to be claimed by drones already sent there (each assigned drone is expected to claim
//!   as many orders as it has unclaimed packages); `idle` when no sector has any left.
//! - At a stop: the nearest unclaimed waiting order of the drone's sector, as long as flying
//!   there, dropping, and flying home and landing keeps the battery reserve; otherwise (or with
//!   no package left, or none to serve) return to base.

use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};

/// The greedy baseline policy.
#[derive(Clone, Debug, Default)]
pub struct Greedy;

impl Policy for Greedy {
    fn name(&self) -> &str {
        "greedy"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, _drone: DroneId) -> SectorDecision {
        let mut expected_claims = vec![0i64; obs.sector_count()];
        for d in obs.drones() {
            if let (Some(s), false) = (d.sector, d.activity.out_of_service()) {
                expected_claims[s.index()] += d.packages as i64 - d.target.is_some() as i64;
            }
        }
        let best = (0..obs.sector_count())
            .map(|i| {
                let s = SectorId(i as u32);
                (obs.unclaimed_count(s) as i64 - expected_claims[i], s)
            })
            .filter(|&(score, _)| score > 0)
            // Highest score; ties go to the lowest sector index.
            .min_by_key(|&(score, s)| (-score, s));
        match best {
            Some((_, s)) => SectorDecision::Sector(s),
            None => SectorDecision::Idle,
        }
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
        let nearest = obs
            .waiting_in_sector(sector)
            .filter(|c| c.claimed_by.is_none())
            .map(|c| (distance(&me.position, &c.position), c))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.id.cmp(&b.1.id)));
        let Some((leg_m, customer)) = nearest else {
            return StopDecision::ReturnToBase;
        };
        let needed_j = model.leg_energy_j(leg_m)
            + model.drop_energy_j()
            + model.leg_energy_j(distance(&customer.position, &home))
            + model.landing_energy_j();
        if me.battery_j - needed_j >= model.reserve_j() {
            StopDecision::MoveToCustomer(customer.id)
        } else {
            StopDecision::ReturnToBase
        }
    }
}
