//! The `planner` policy: the fleet flies the fleet planner's plan. Shorter closed trips than
//! `classical` on the paper's set-up, with the engine's safety ledger clean on every shipped
//! scenario it can fly, re-planning when orders arrive, and the same episode on every run.

use crate::common;

use common::check_invariants;
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::EpisodeOutcome;
use safegpt_engine::trace::{TraceKind, trace_hash};
use safegpt_policies::{Classical, Planner};
use std::collections::{BTreeMap, BTreeSet};

fn scenario(file: &str, seed: u64) -> Scenario {
    common::shipped_scenario(file, seed)
}

fn run(s: &Scenario, policy: &mut dyn Policy) -> EpisodeOutcome {
    common::run_traced(s, policy)
}

fn stat(out: &EpisodeOutcome, name: &str) -> u64 {
    out.report.policy_stats[name].as_u64().unwrap_or(0)
}

#[test]
fn the_planner_flies_shorter_closed_trips_than_classical_on_the_paper_scenario() {
    let (mut planner_m, mut classical_m) = (0.0, 0.0);
    for seed in 1..=5 {
        let s = scenario("paper.scn", seed);
        let c = run(&s, &mut Classical::new()).report;
        let out = run(&s, &mut Planner::new());
        check_invariants(&out.report, &out.trace);
        let p = &out.report;
        assert_eq!(p.delivered, 100, "seed {seed}");
        assert_eq!(p.safety.total(), 0, "seed {seed}: {:?}", p.safety);
        // 100 customers, 4 packages: the plan needs exactly 25 trips (classical flies more).
        let takeoffs = out
            .trace
            .iter()
            .filter(|r| matches!(r.kind, TraceKind::TakeOff { .. }))
            .count();
        assert_eq!(takeoffs, 25, "seed {seed}");
        // Measured: 3-6 % shorter on seeds 1-5 (checked at 2 %).
        assert!(
            p.closed_trip_distance_m <= 0.98 * c.closed_trip_distance_m,
            "seed {seed}: planner {:.0} m vs classical {:.0} m",
            p.closed_trip_distance_m,
            c.closed_trip_distance_m
        );
        planner_m += p.closed_trip_distance_m;
        classical_m += c.closed_trip_distance_m;
    }
    assert!(planner_m < classical_m);
}

#[test]
fn trips_cross_sector_boundaries_when_that_is_shorter() {
    let s = scenario("paper.scn", 1);
    let out = run(&s, &mut Planner::new());
    // Each drone's trip: the sectors of the customers it departs for between take-offs.
    let seeds = safegpt_engine::demand::generate(&s);
    let sector_of = |c: usize| s.world.sector_of(&seeds[c].position);
    let mut trips: BTreeMap<u32, BTreeSet<usize>> = BTreeMap::new();
    let mut crossing = 0;
    for r in &out.trace {
        let Some(d) = r.drone else { continue };
        match r.kind {
            TraceKind::TakeOff { .. } => {
                let done = trips.insert(d.0, BTreeSet::new()).unwrap_or_default();
                crossing += usize::from(done.len() > 1);
            }
            TraceKind::Depart { customer, .. } => {
                if let Some(sec) = sector_of(customer.index()) {
                    trips.entry(d.0).or_default().insert(sec);
                }
            }
            _ => {}
        }
    }
    crossing += trips.values().filter(|t| t.len() > 1).count();
    assert!(crossing > 0, "no trip crossed a sector boundary");
}

#[test]
fn the_planner_is_safe_on_zones_arrivals_and_mixed_fleets() {
    for file in [
        "downtown_nofly.scn",
        "rush_hour.scn",
        "mixed_fleet.scn",
        "tight_battery.scn",
    ] {
        for seed in 1..=2 {
            let s = scenario(file, seed);
            let out = run(&s, &mut Planner::new());
            check_invariants(&out.report, &out.trace);
            let r = &out.report;
            assert_eq!(r.safety.total(), 0, "{file} seed {seed}: {:?}", r.safety);
            assert_eq!(r.incidents.invalid_actions, 0, "{file} seed {seed}");
            let c = run(&s, &mut Classical::new()).report;
            assert!(
                r.delivered + 2 >= c.delivered,
                "{file} seed {seed}: planner {} vs classical {}",
                r.delivered,
                c.delivered
            );
        }
    }
}

#[test]
fn orders_that_arrive_later_are_inserted_by_repair() {
    let s = scenario("rush_hour.scn", 1);
    let out = run(&s, &mut Planner::new());
    assert!(stat(&out, "replans") > 0, "{}", out.report.policy_stats);
    // Some join a trip already in the air instead of waiting for a take-off.
    assert!(stat(&out, "absorbed") > 0, "{}", out.report.policy_stats);
    assert!(out.report.delivered > 0);
}

#[test]
fn the_same_episode_gives_the_same_trace() {
    let s = scenario("paper.scn", 3);
    let a = run(&s, &mut Planner::new());
    let b = run(&s, &mut Planner::new());
    assert_eq!(trace_hash(&a.trace), trace_hash(&b.trace));
}

#[test]
fn in_a_mixed_fleet_the_plan_is_made_for_the_largest_aircraft_and_smaller_ones_fly_part_of_a_trip()
{
    // Measured on seeds 1-3: -4.3 %, +2.0 % and +1.3 % against classical (checked at 3 %).
    for seed in 1..=3 {
        let s = scenario("mixed_fleet.scn", seed);
        let c = run(&s, &mut Classical::new()).report;
        let out = run(&s, &mut Planner::new());
        check_invariants(&out.report, &out.trace);
        let p = &out.report;
        assert_eq!(p.delivered, c.delivered, "seed {seed}");
        assert_eq!(p.safety.total(), 0, "seed {seed}: {:?}", p.safety);
        assert!(stat(&out, "split") > 0, "{}", p.policy_stats);
        // The lower bound `compare` reports holds for both (it once used the smallest
        // capacity, which put it above every policy here).
        let bound = safegpt_lab::compare::bound::closed_trip_bound_m(&s).expect("a bound");
        for (name, r) in [("planner", p), ("classical", &c)] {
            assert!(
                r.closed_trip_distance_m >= bound,
                "seed {seed}: {name} {:.0} m under the bound {bound:.0} m",
                r.closed_trip_distance_m
            );
        }
        println!(
            "seed {seed}: planner {:.0} m, classical {:.0} m",
            p.closed_trip_distance_m, c.closed_trip_distance_m
        );
        assert!(
            p.closed_trip_distance_m <= 1.03 * c.closed_trip_distance_m,
            "seed {seed}: planner {:.0} m vs classical {:.0} m",
            p.closed_trip_distance_m,
            c.closed_trip_distance_m
        );
    }
}

#[test]
fn holding_an_underfull_trip_for_more_orders_shortens_the_trips_when_orders_arrive_over_time() {
    // Measured (closed trips, hold 2 min against none): rush_hour seeds 1-3 and paper_regime
    // seeds 1-2 are 6-13 % shorter; checked at 2 %, with the success rate at most 1 % lower.
    for (file, seeds) in [("rush_hour.scn", 1..=3), ("paper_regime.scn", 1..=2)] {
        for seed in seeds {
            let s = scenario(file, seed);
            let eager = run(&s, &mut Planner::new()).report;
            let out = run(&s, &mut Planner::with_hold(120.0));
            check_invariants(&out.report, &out.trace);
            let held = &out.report;
            assert_eq!(
                held.safety.total(),
                0,
                "{file} seed {seed}: {:?}",
                held.safety
            );
            println!(
                "{file} seed {seed}: held {:.0} m, eager {:.0} m; on time {:?} / {:?}, delivered {} / {}",
                held.closed_trip_distance_m,
                eager.closed_trip_distance_m,
                held.on_time,
                eager.on_time,
                held.delivered,
                eager.delivered
            );
            assert!(
                held.closed_trip_distance_m <= 0.98 * eager.closed_trip_distance_m,
                "{file} seed {seed}: held {:.0} m vs eager {:.0} m",
                held.closed_trip_distance_m,
                eager.closed_trip_distance_m
            );
            assert!(
                held.success_rate >= eager.success_rate - 0.01,
                "{file} seed {seed}"
            );
        }
    }
}

#[test]
fn with_every_order_known_from_the_start_no_drone_waits() {
    // At 3 packages, paper.scn's 100 customers leave one trip underfull.
    for (file, packages) in [
        ("paper.scn", 3),
        ("downtown_nofly.scn", 3),
        ("mixed_fleet.scn", 4),
    ] {
        let mut s = scenario(file, 2);
        s.aircraft[0].capacity_packages = packages;
        let eager = run(&s, &mut Planner::new());
        let held = run(&s, &mut Planner::with_hold(120.0));
        assert_eq!(
            trace_hash(&eager.trace),
            trace_hash(&held.trace),
            "{file}: the hold changed an episode without arrivals"
        );
    }
}
