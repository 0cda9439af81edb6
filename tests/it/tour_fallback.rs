//! The hard layer's fallback is the routing module's tour: an overridden stop is replaced by
//! the next stop of the drone's planned tour, which is often not the nearest customer.

use safegpt_engine::geometry::distance;
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::Greedy;
use safegpt_shield::Proposal;
use safegpt_shield::hard::HardShield;
use safegpt_shield::route::Routes;

/// Dispatches like greedy, then answers every stop with a malformed reply, so the hard layer
/// always falls back; checks each fallback against an independently planned tour.
struct AlwaysOverridden {
    shield: HardShield,
    reference: Routes,
    tour_first: u64,
    differs_from_nearest: u64,
}

impl Policy for AlwaysOverridden {
    fn name(&self) -> &str {
        "always_overridden"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        Greedy.assign_sector(obs, drone)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let tour = self.reference.tour(obs, drone);
        let f = self.shield.filter_stop(obs, drone, &Proposal::Malformed);
        assert!(f.overridden);
        if let Some(&first) = tour.first() {
            assert_eq!(
                f.action,
                StopDecision::MoveToCustomer(first),
                "the fallback is the tour's next stop"
            );
            self.tour_first += 1;
            let me = obs.drone(drone).unwrap();
            let nearest = obs
                .waiting_in_sector(me.sector.unwrap())
                .filter(|c| c.claimed_by.is_none_or(|d| d == drone))
                .min_by(|a, b| {
                    distance(&me.position, &a.position)
                        .total_cmp(&distance(&me.position, &b.position))
                        .then(a.id.cmp(&b.id))
                })
                .map(|c| c.id);
            if nearest != Some(first) {
                self.differs_from_nearest += 1;
            }
        }
        f.action
    }
}

#[test]
fn an_overridden_stop_is_replaced_by_the_tours_next_stop_not_the_nearest_customer() {
    let s = Scenario::paper();
    let mut p = AlwaysOverridden {
        shield: HardShield::default(),
        reference: Routes::default(),
        tour_first: 0,
        differs_from_nearest: 0,
    };
    let out = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut p);
    assert_eq!(out.report.safety.total(), 0, "{:?}", out.report.safety);
    assert!(p.tour_first > 50, "{}", p.tour_first);
    assert!(
        p.differs_from_nearest > 0,
        "the tour never left the nearest-first order in {} fallbacks",
        p.tour_first
    );
    eprintln!(
        "{} fallbacks along the tour, {} of them not to the nearest customer; delivered {}",
        p.tour_first, p.differs_from_nearest, out.report.delivered
    );
}
