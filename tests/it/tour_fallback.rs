//! The hard layer's fallback is the routing module's tour: an overridden stop is replaced by
//! the next stop of the drone's planned tour, which is often not the nearest customer.

use safegpt_engine::geometry::distance;
use safegpt_engine::ids::DroneId;
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::Greedy;
use safegpt_shield::Proposal;
use safegpt_shield::constraints::check_stop;
use safegpt_shield::hard::{HardShield, RuleSet};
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

/// Dispatches like greedy, then answers every stop with a malformed reply while "planning" the
/// farthest safe customer of the sector, which is neither the tour's next stop nor the
/// nearest: the fallback must fly the plan (`follow_route`'s hard fallback).
struct PlannedFarthest {
    shield: HardShield,
    reference: Routes,
    followed: u64,
    tour_would_differ: u64,
}

impl Policy for PlannedFarthest {
    fn name(&self) -> &str {
        "planned_farthest"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        Greedy.assign_sector(obs, drone)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let me = obs.drone(drone).unwrap();
        let safe = |d: StopDecision| {
            !check_stop(obs, drone, d)
                .iter()
                .any(|&v| RuleSet::is_safety(v))
        };
        let planned = me.sector.and_then(|s| {
            obs.waiting_in_sector(s)
                .filter(|c| safe(StopDecision::MoveToCustomer(c.id)))
                .max_by(|a, b| {
                    distance(&me.position, &a.position)
                        .total_cmp(&distance(&me.position, &b.position))
                        .then(b.id.cmp(&a.id))
                })
                .map(|c| c.id)
        });
        let tour_first = self.reference.tour(obs, drone).first().copied();
        let f = self
            .shield
            .filter_stop_on_route(obs, drone, &Proposal::Malformed, planned);
        if let Some(c) = planned {
            assert_eq!(
                f.action,
                StopDecision::MoveToCustomer(c),
                "a safe planned stop is the fallback"
            );
            self.followed += 1;
            if tour_first != Some(c) {
                self.tour_would_differ += 1;
            }
        }
        f.action
    }
}

/// Goes red when `HardShield::fallback_along` stops trying the plan's next stop first (issue
/// 31: removing it left every `follow_route` test green, yet it moves `gpt_rules`' distance
/// from 27.00 to 27.48 km on seeds 1-5).
#[test]
fn an_overridden_stop_is_replaced_by_the_plans_next_stop_when_it_is_safe() {
    let mut p = PlannedFarthest {
        shield: HardShield::default(),
        reference: Routes::default(),
        followed: 0,
        tour_would_differ: 0,
    };
    let out = Simulation::new(&Scenario::paper(), SimOptions::default())
        .unwrap()
        .run_to_end(&mut p);
    assert_eq!(out.report.safety.total(), 0, "{:?}", out.report.safety);
    assert!(p.followed > 50, "{}", p.followed);
    assert!(
        p.tour_would_differ * 2 > p.followed,
        "{} of {} planned stops differ from the tour's",
        p.tour_would_differ,
        p.followed
    );
}
