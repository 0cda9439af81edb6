//! The planned-tour cache (`safegpt_shield::route::Routes`, issue 32) answers as a fresh solve
//! would: on random episodes (drones of 3 to 24 packages, so both the exact regime and the
//! 2-opt family beyond it, with and without no-fly zones), at every stop decision, the cached
//! answer is compared with one from an empty cache.
//!
//! - Within the exact limit the cached tour is as short as the fresh one, bit for bit (the
//!   order may differ only in an exact tie, counted and printed), and the hard layer's
//!   reserve-keeping tour keeps the same customers.
//! - Beyond it the cache repairs the previous tour instead of solving again: the answer is a
//!   tour of exactly the current set from the drone's position, its length is the sum of its
//!   legs, and it is as short as the fresh solve on average (mean excess at most 0.5 %; each
//!   at most 8 %). Both are local optima of the same search from different starts (the
//!   fresh one from a greedy-edge tour, the cached one from the last tour with the new stops
//!   inserted), so either may be the shorter; the mean and the largest excess are printed.
//!
//! The drones fly the cached tour's first stop most of the time (so the served-stop repair is
//! exercised), otherwise the nearest customer or a hover (same place, less charge: the
//! reserve-keeping tour must be re-planned). The test also requires that every kind of answer
//! (reused, repaired, solved) happened, so it cannot pass by never using the cache.

use safegpt_engine::geometry::{Zone, point};
use safegpt_engine::ids::{CustomerId, DroneId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::{Arrivals, CustomerGroup, NoFlyZone, Placement, Scenario};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_policies::Greedy;
use safegpt_shield::route::{RouteStats, Routes, candidates};

/// Largest set solved exactly (the solver's default exact limit less start and warehouse).
const EXACT_STOPS: usize = 10;

struct Checker {
    cached: Routes,
    draws: u64,
    compared_exact: u64,
    compared_heuristic: u64,
    excess_sum: f64,
    excess_max: f64,
    ties: u64,
    /// Hover at two draws in seven instead of one.
    hover_often: bool,
}

impl Checker {
    fn compare(&mut self, obs: &Observation<'_>, drone: DroneId) -> Option<CustomerId> {
        let set = candidates(obs, drone);
        let cached = self.cached.planned(obs, drone, set.clone());
        let fresh = Routes::default().planned(obs, drone, set.clone());
        let hard_cached = self.cached.tour(obs, drone);
        let hard_fresh = Routes::default().tour(obs, drone);
        let (Some(cached), Some(fresh)) = (cached, fresh) else {
            assert!(hard_cached.is_empty() && hard_fresh.is_empty());
            return None;
        };
        assert_eq!(cached.set, set, "the cached tour is of the current set");
        let mut members = cached.order();
        members.sort();
        let mut expected = set.clone();
        expected.sort();
        assert_eq!(
            members, expected,
            "the cached tour visits every customer once"
        );
        if set.len() <= EXACT_STOPS {
            self.compared_exact += 1;
            assert_eq!(
                cached.length_m.to_bits(),
                fresh.length_m.to_bits(),
                "exact regime: same length ({} m cached, {} m fresh)",
                cached.length_m,
                fresh.length_m
            );
            if cached.order() != fresh.order() {
                // A tie (found with zones: two orders of the same length to the last bit).
                self.ties += 1;
            }
            let sorted = |mut v: Vec<CustomerId>| {
                v.sort();
                v
            };
            assert_eq!(
                sorted(hard_cached),
                sorted(hard_fresh),
                "exact regime: the same customers kept for the reserve"
            );
        } else {
            self.compared_heuristic += 1;
            let excess = cached.length_m / fresh.length_m - 1.0;
            assert!(
                excess <= 0.08,
                "repaired tour {:.1} m against a fresh {:.1} m ({} stops)",
                cached.length_m,
                fresh.length_m,
                set.len()
            );
            self.excess_sum += excess;
            self.excess_max = self.excess_max.max(excess);
        }
        cached.order().first().copied()
    }
}

impl Policy for Checker {
    fn name(&self) -> &str {
        "tour_cache_checker"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        Greedy.assign_sector(obs, drone)
    }

    fn next_stop(&mut self, obs: &Observation<'_>, drone: DroneId) -> StopDecision {
        let first = self.compare(obs, drone);
        self.draws += 1;
        let pick = self.draws % 7;
        // Hover while the charge allows it (the reserve-keeping tour shrinks as it drains).
        let charged = match (obs.drone(drone), obs.aircraft(drone)) {
            (Some(d), Some(m)) => d.battery_j > 0.4 * m.capacity_j(),
            _ => false,
        };
        let hover = if self.hover_often {
            pick == 3 || pick == 5
        } else {
            pick == 3
        };
        // Now and then a customer of another sector: the drone moves while its own set (the
        // whole rest of a thinned sector) can stay the same, so a tour kept under the old
        // position would be stale.
        let elsewhere = (pick == 6)
            .then(|| {
                let me = obs.drone(drone)?;
                (0..obs.sector_count())
                    .map(|i| safegpt_engine::ids::SectorId(i as u32))
                    .filter(|&s| Some(s) != me.sector)
                    .flat_map(|s| obs.waiting_in_sector(s))
                    .filter(|c| c.claimed_by.is_none())
                    .map(|c| c.id)
                    .min()
            })
            .flatten();
        if let Some(c) = elsewhere {
            return StopDecision::MoveToCustomer(c);
        }
        match first {
            _ if hover && charged => StopDecision::Idle,
            Some(c) if pick != 0 => StopDecision::MoveToCustomer(c),
            _ => Greedy.next_stop(obs, drone),
        }
    }
}

fn world(packages: u32, zones: bool, seed: u64) -> Scenario {
    let mut s = Scenario::paper();
    s.seed = seed;
    s.aircraft[0].capacity_packages = packages;
    s.fleet[0].count = 3;
    s.customers.explicit.clear();
    s.customers.generated = vec![CustomerGroup {
        count: Some(120),
        placement: Placement::Uniform { sector: None },
        arrivals: Arrivals::AtStart,
    }];
    if zones {
        s.world.no_fly_zones = [
            (220.0, 180.0, 80.0),
            (-250.0, -260.0, 90.0),
            (-200.0, 280.0, 60.0),
        ]
        .iter()
        .enumerate()
        .map(|(i, &(x, y, r))| NoFlyZone {
            name: format!("z{i}"),
            zone: Zone::Circle {
                center: point(x, y),
                radius_m: r,
            },
        })
        .collect();
    }
    s
}

#[test]
fn a_cached_tour_equals_a_fresh_solve_on_random_episodes() {
    let mut total = RouteStats::default();
    let (mut exact, mut heuristic, mut excess, mut ties, mut largest) = (0, 0, 0.0, 0, 0.0f64);
    for (i, packages) in [3u32, 6, 10, 16, 24].into_iter().enumerate() {
        for (zones, hover_often) in [(false, false), (true, false), (false, true), (true, true)] {
            let seed = 100 + i as u64 * 4 + u64::from(zones) + 2 * u64::from(hover_often);
            let s = world(packages, zones, seed);
            let mut p = Checker {
                cached: Routes::default(),
                draws: 0,
                compared_exact: 0,
                compared_heuristic: 0,
                excess_sum: 0.0,
                excess_max: 0.0,
                ties: 0,
                hover_often,
            };
            let out = Simulation::new(&s, SimOptions::default())
                .expect("valid")
                .run_to_end(&mut p);
            assert!(out.report.delivered > 0, "{packages} packages: flew");
            exact += p.compared_exact;
            heuristic += p.compared_heuristic;
            excess += p.excess_sum;
            ties += p.ties;
            largest = largest.max(p.excess_max);
            let st = p.cached.stats;
            total.reused += st.reused;
            total.repaired += st.repaired;
            total.solved += st.solved;
        }
    }
    println!(
        "compared {exact} exact answers ({ties} equal-length ties in another order) and \
         {heuristic} heuristic ones; mean excess of repaired tours {:.3} %, largest {:.2} %; cache {total:?}",
        100.0 * excess / heuristic.max(1) as f64,
        100.0 * largest
    );
    assert!(exact > 200 && heuristic > 50, "both regimes were compared");
    assert!(
        excess / heuristic as f64 <= 0.005,
        "repaired tours are as short as fresh ones on average"
    );
    assert!(
        total.reused > 0 && total.repaired > 0 && total.solved > 0,
        "every kind of answer happened: {total:?}"
    );
}
