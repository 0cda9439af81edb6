//! Whole episodes: determinism, accounting and the greedy baseline.

use crate::common;

use common::{Chaos, check_invariants};
use proptest::prelude::*;
use safegpt_engine::demand;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::geometry::point;
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::{Arrivals, CustomerGroup, Placement, Scenario};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_engine::trace::{TraceKind, trace_hash};
use safegpt_policies::Greedy;

fn run(s: &Scenario, policy: &mut dyn Policy) -> EpisodeOutcome {
    Simulation::new(s, SimOptions { trace: true })
        .expect("valid scenario")
        .run_to_end(policy)
}

#[test]
fn same_seed_gives_identical_trace_and_other_seeds_differ() {
    let s = Scenario::paper();
    let a = run(&s, &mut Greedy);
    let b = run(&s, &mut Greedy);
    assert_eq!(trace_hash(&a.trace), trace_hash(&b.trace));
    assert_eq!(a.report, b.report);
    let mut s2 = s.clone();
    s2.seed = 2;
    assert_ne!(
        trace_hash(&a.trace),
        trace_hash(&run(&s2, &mut Greedy).trace)
    );
}

#[test]
fn greedy_serves_the_paper_scenario_without_waste() {
    let out = run(&Scenario::paper(), &mut Greedy);
    let r = &out.report;
    check_invariants(r, &out.trace);
    assert_eq!(r.delivered, 100);
    assert_eq!(r.end_reason, "all_served");
    assert_eq!(r.incidents.duplicate_visits, 0);
    assert_eq!(r.incidents.lost_drones, 0);
    assert_eq!(r.incidents.invalid_actions, 0);
    // Every drone keeps its reserve (20 %).
    assert!(r.drones.iter().all(|d| d.min_soc_pct >= 20.0));
    assert_eq!(r.seed, 1);
    assert_eq!(r.engine_version, env!("CARGO_PKG_VERSION"));
}

#[test]
fn tracing_does_not_change_what_happens() {
    let s = Scenario::paper();
    let traced = run(&s, &mut Greedy).report;
    let plain = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut Greedy)
        .report;
    assert_eq!(traced, plain);
}

#[test]
fn common_random_numbers_across_policies_and_fleet_sizes() {
    let s = Scenario::paper();
    let mut bigger = s.clone();
    bigger.fleet[0].count = 11;
    bigger.policy.name = "other".into();
    assert_eq!(demand::generate(&s), demand::generate(&bigger));
}

#[test]
fn chaos_policy_wastes_flights_and_loses_drones_but_accounts_for_everything() {
    let mut s = Scenario::paper();
    s.customers.generated[0].count = Some(60);
    let out = run(&s, &mut Chaos::new(5));
    check_invariants(&out.report, &out.trace);
    let i = &out.report.incidents;
    assert!(i.duplicate_visits > 0, "{i:?}");
    assert!(i.invalid_actions > 0, "{i:?}");
    assert!(i.no_package_visits > 0, "{i:?}");
    // With a small battery the same nonsense strands drones.
    s.aircraft[0].battery.capacity_j = 12.0 * JOULES_PER_KWH;
    s.aircraft[0].battery.charge_cap_per_visit_j = 3.0 * JOULES_PER_KWH;
    let out = run(&s, &mut Chaos::new(5));
    check_invariants(&out.report, &out.trace);
    assert!(
        out.report.incidents.lost_drones > 0,
        "{:?}",
        out.report.incidents
    );
    assert!(out.trace.iter().any(|r| matches!(r.kind, TraceKind::Lost)));
}

#[test]
fn a_drone_that_runs_dry_while_landing_is_inactive_not_lost() {
    let mut s = Scenario::paper();
    s.fleet[0].count = 1;
    s.customers.generated.clear();
    s.customers
        .explicit
        .push(safegpt_engine::scenario::ExplicitCustomer {
            label: None,
            position: point(100.0, 0.0),
            arrival_s: 0.0,
        });
    // Enough for take-off, the legs and the drop, but not the whole landing hover.
    let a = &s.aircraft[0];
    let m = safegpt_engine::fleet::AircraftModel::new(a.clone());
    let need = m.takeoff_energy_j() + 2.0 * m.leg_energy_j(100.0) + m.drop_energy_j();
    s.aircraft[0].battery.capacity_j = need + 0.5 * m.landing_energy_j();
    s.aircraft[0].battery.reserve_fraction = 0.0;
    s.horizon.duration_s = 1000.0;
    struct Go;
    impl Policy for Go {
        fn name(&self) -> &str {
            "go"
        }
        fn assign_sector(
            &mut self,
            _: &safegpt_engine::policy::Observation<'_>,
            _: safegpt_engine::ids::DroneId,
        ) -> safegpt_engine::policy::SectorDecision {
            safegpt_engine::policy::SectorDecision::Sector(safegpt_engine::ids::SectorId(0))
        }
        fn next_stop(
            &mut self,
            obs: &safegpt_engine::policy::Observation<'_>,
            d: safegpt_engine::ids::DroneId,
        ) -> safegpt_engine::policy::StopDecision {
            match obs.waiting().next() {
                Some(c) if obs.drone(d).unwrap().packages > 0 => {
                    safegpt_engine::policy::StopDecision::MoveToCustomer(c.id)
                }
                _ => safegpt_engine::policy::StopDecision::ReturnToBase,
            }
        }
    }
    let out = run(&s, &mut Go);
    check_invariants(&out.report, &out.trace);
    assert_eq!(out.report.delivered, 1);
    // The episode ends when the last customer is served, before the landing; extend it by
    // adding a late order so the drone is still flying.
    let mut s2 = s.clone();
    s2.customers
        .explicit
        .push(safegpt_engine::scenario::ExplicitCustomer {
            label: None,
            position: point(-100.0, 0.0),
            arrival_s: 900.0,
        });
    let out = run(&s2, &mut Go);
    check_invariants(&out.report, &out.trace);
    assert_eq!(
        out.report.incidents.inactive_drones, 1,
        "{:?}",
        out.report.incidents
    );
    assert_eq!(out.report.incidents.lost_drones, 0);
    assert!(out.report.drones[0].inactive);
}

#[test]
fn chargers_queue_fifo_when_all_are_busy() {
    let mut s = Scenario::paper();
    s.chargers.count = 1;
    s.fleet[0].count = 4;
    s.customers.generated[0].count = Some(40);
    let out = run(&s, &mut Greedy);
    check_invariants(&out.report, &out.trace);
    let queued: Vec<_> = out
        .trace
        .iter()
        .filter(|r| matches!(r.kind, TraceKind::ChargeQueued))
        .map(|r| r.drone.unwrap())
        .collect();
    assert!(!queued.is_empty(), "nobody waited for the single charger");
    assert!(out.report.drones.iter().any(|d| d.charger_wait_s > 0.0));
    // FIFO: charge starts after a queue happen in the order drones joined it.
    let mut waiting = std::collections::VecDeque::new();
    let mut charging = None;
    for r in &out.trace {
        match r.kind {
            TraceKind::ChargeQueued => waiting.push_back(r.drone.unwrap()),
            TraceKind::ChargeStart { .. } => {
                assert!(charging.is_none(), "two drones on one charger");
                if waiting.front() == r.drone.as_ref() {
                    waiting.pop_front();
                } else {
                    assert!(waiting.is_empty() || !waiting.contains(&r.drone.unwrap()));
                }
                charging = r.drone;
            }
            TraceKind::ChargeDone => charging = None,
            _ => {}
        }
    }
}

#[test]
fn poisson_orders_appear_over_time() {
    let mut s = Scenario::paper();
    s.customers.generated = vec![CustomerGroup {
        count: None,
        placement: Placement::Uniform { sector: None },
        arrivals: Arrivals::Poisson {
            rate_per_s: 0.05,
            start_s: 0.0,
            end_s: 2000.0,
        },
    }];
    let out = run(&s, &mut Greedy);
    check_invariants(&out.report, &out.trace);
    let first_order = out
        .trace
        .iter()
        .find(|r| matches!(r.kind, TraceKind::OrderArrived { .. }))
        .unwrap();
    assert!(first_order.t_us > 0);
    assert!(out.report.delivered > 50);
}

fn small_scenario() -> impl Strategy<Value = (Scenario, u64, bool)> {
    (
        1u32..6,
        0u64..40,
        1u32..4,
        2.0f64..40.0,
        any::<u64>(),
        0.0f64..0.02,
        any::<bool>(),
    )
        .prop_map(|(drones, customers, chargers, kwh, seed, rate, chaos)| {
            let mut s = Scenario::paper();
            s.fleet[0].count = drones;
            s.chargers.count = chargers;
            s.aircraft[0].battery.capacity_j = kwh * JOULES_PER_KWH;
            s.aircraft[0].battery.charge_cap_per_visit_j = kwh * 0.4 * JOULES_PER_KWH;
            s.customers.generated[0].count = Some(customers);
            if rate > 0.01 {
                s.customers.generated.push(CustomerGroup {
                    count: Some(20),
                    placement: Placement::Clustered {
                        centers: vec![point(200.0, 200.0), point(-300.0, 100.0)],
                        sigma_m: 80.0,
                    },
                    arrivals: Arrivals::Poisson {
                        rate_per_s: rate,
                        start_s: 10.0,
                        end_s: 2500.0,
                    },
                });
            }
            s.seed = seed;
            (s, seed, chaos)
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn invariants_hold_in_random_small_scenarios((s, seed, chaos) in small_scenario()) {
        let out = if chaos { run(&s, &mut Chaos::new(seed)) } else { run(&s, &mut Greedy) };
        check_invariants(&out.report, &out.trace);
        if !chaos {
            prop_assert_eq!(out.report.incidents.duplicate_visits, 0);
            prop_assert_eq!(out.report.incidents.lost_drones, 0);
        }
    }
}

#[test]
fn legs_detour_around_no_fly_zones() {
    use safegpt_engine::geometry::Zone;
    use safegpt_engine::scenario::{ExplicitCustomer, NoFlyZone};
    let mut s = Scenario::paper();
    s.fleet[0].count = 1;
    s.customers.generated.clear();
    s.customers.explicit.push(ExplicitCustomer {
        label: None,
        position: point(400.0, 0.0),
        arrival_s: 0.0,
    });
    s.world.no_fly_zones.push(NoFlyZone {
        name: "tower".into(),
        zone: Zone::Circle {
            center: point(200.0, 0.0),
            radius_m: 50.0,
        },
    });
    let out = run(&s, &mut Greedy);
    check_invariants(&out.report, &out.trace);
    assert_eq!(out.report.delivered, 1);
    let leg = out
        .trace
        .iter()
        .find_map(|r| match r.kind {
            TraceKind::Depart { distance_m, .. } => Some(distance_m),
            _ => None,
        })
        .unwrap();
    assert!(
        leg > 400.0 + 1.0,
        "the leg {leg} m did not go around the zone"
    );
    assert!(leg < 420.0, "the detour {leg} m is far longer than needed");
}

/// `stop_at` ends an episode early without changing anything before the stop: its trace is
/// the full run's trace up to that time, then the end record; the report says `stopped`,
/// ends at the stop and has the invariants of any episode. A stop after the natural end
/// changes nothing.
#[test]
fn stopping_early_gives_a_prefix_of_the_full_episode() {
    use safegpt_engine::time::{SimDuration, SimTime};
    let at = |secs: f64| SimTime::ZERO + SimDuration::from_secs_f64(secs);
    let s = Scenario::paper();
    let full = run(&s, &mut Greedy);
    for stop_s in [0.0, 95.5, 400.0] {
        let until = at(stop_s);
        let cut = Simulation::new(&s, SimOptions { trace: true })
            .unwrap()
            .stop_at(until, &mut Greedy);
        check_invariants(&cut.report, &cut.trace);
        assert_eq!(cut.report.end_reason, "stopped");
        assert_eq!(cut.report.end_s, stop_s);
        let (last, head) = cut.trace.split_last().unwrap();
        assert!(matches!(&last.kind, TraceKind::EpisodeEnd { reason } if reason == "stopped"));
        let before: Vec<_> = full.trace.iter().filter(|r| r.t_us <= until.0).collect();
        assert_eq!(head.len(), before.len(), "stop at {stop_s} s");
        assert!(
            head.iter().zip(before).all(|(a, b)| a == b),
            "stop at {stop_s} s"
        );
        assert!(cut.report.delivered <= full.report.delivered);
    }
    let late = Simulation::new(&s, SimOptions { trace: true })
        .unwrap()
        .stop_at(at(1e6), &mut Greedy);
    assert_eq!(late.report, full.report);
    assert_eq!(trace_hash(&late.trace), trace_hash(&full.trace));
}
