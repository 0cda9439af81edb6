//! The `classical` routing baseline: shorter routes than `greedy`, and just as safe.
//!
//! Episodes come from the scenario files; `greedy` runs on the same scenario and seed as the
//! yardstick (customers never depend on the policy, so both serve the same orders).

use crate::common;

use common::check_invariants;
use safegpt_engine::demand;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::geometry::{Point, distance};
use safegpt_engine::ids::CustomerId;
use safegpt_engine::policy::Policy;
use safegpt_engine::report::EpisodeReport;
use safegpt_engine::scenario::{ExplicitCustomer, Scenario};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_engine::trace::{TraceKind, trace_hash};
use safegpt_policies::{Classical, ClassicalParams, Greedy, PolicyContext};
use std::collections::BTreeMap;

fn scenario(file: &str, seed: u64) -> Scenario {
    common::shipped_scenario(file, seed)
}

fn run(s: &Scenario, policy: &mut dyn Policy) -> EpisodeOutcome {
    common::run_traced(s, policy)
}

fn metres_per_delivery(r: &EpisodeReport) -> f64 {
    r.total_distance_m / f64::from(r.delivered.max(1))
}

fn stat(r: &EpisodeReport, name: &str) -> u64 {
    r.policy_stats[name]
        .as_u64()
        .unwrap_or_else(|| panic!("no `{name}` in {}", r.policy_stats))
}

/// What every classical episode must show beyond the engine's invariants: no drone lost or
/// grounded, no wasted or invalid action, no customer flown to twice, every drone above its
/// reserve.
fn check_safe(s: &Scenario, out: &EpisodeOutcome) {
    let r = &out.report;
    check_invariants(r, &out.trace);
    let i = &r.incidents;
    assert_eq!(i.lost_drones, 0, "{}: {i:?}", s.name);
    assert_eq!(i.inactive_drones, 0, "{}: {i:?}", s.name);
    assert_eq!(i.duplicate_visits, 0, "{}: {i:?}", s.name);
    assert_eq!(i.no_package_visits, 0, "{}: {i:?}", s.name);
    assert_eq!(i.invalid_actions, 0, "{}: {i:?}", s.name);
    assert_eq!(i.hover_idles, 0, "{}: {i:?}", s.name);
    let mut departures: BTreeMap<CustomerId, u32> = BTreeMap::new();
    for rec in &out.trace {
        if let TraceKind::Depart { customer, .. } = rec.kind {
            *departures.entry(customer).or_default() += 1;
        }
    }
    let twice: Vec<_> = departures.iter().filter(|&(_, &n)| n > 1).collect();
    assert!(twice.is_empty(), "{}: flown to twice: {twice:?}", s.name);
    let reserves: Vec<f64> = s
        .fleet
        .iter()
        .flat_map(|g| {
            let reserve = s.aircraft[g.aircraft].battery.reserve_fraction;
            std::iter::repeat_n(reserve, g.count as usize)
        })
        .collect();
    for (d, reserve) in r.drones.iter().zip(&reserves) {
        assert!(
            d.min_soc_pct >= 100.0 * reserve - 1e-6,
            "{}: drone {} fell to {} % (reserve {} %)",
            s.name,
            d.drone,
            d.min_soc_pct,
            100.0 * reserve
        );
    }
}

/// `s` with one order that never arrives (due at the horizon): the episode runs to the horizon
/// instead of stopping at the last delivery, so every sortie is flown home, landed and counted.
fn with_sorties_finished(mut s: Scenario) -> Scenario {
    s.customers.explicit.push(ExplicitCustomer {
        label: None,
        position: s.world.warehouse,
        arrival_s: s.horizon.duration_s,
    });
    s
}

fn kwh_per_delivery(r: &EpisodeReport) -> f64 {
    r.total_energy_kwh / f64::from(r.delivered.max(1))
}

#[test]
fn classical_flies_much_shorter_routes_than_greedy_on_the_paper_scenario() {
    let (mut greedy_m, mut classical_m) = (0.0, 0.0);
    let (mut greedy_n, mut classical_n) = (0, 0);
    for seed in 1..=5 {
        let s = scenario("paper.scn", seed);
        let g = run(&s, &mut Greedy).report;
        let out = run(&s, &mut Classical::new());
        check_safe(&s, &out);
        let c = &out.report;
        assert!(c.delivered >= g.delivered, "seed {seed}: {c:?} vs {g:?}");
        assert_eq!(c.end_reason, "all_served", "seed {seed}");
        // Measured: 14-19 % shorter per delivery on every seed (checked at 5 %).
        assert!(
            metres_per_delivery(c) <= 0.95 * metres_per_delivery(&g),
            "seed {seed}: classical {:.1} m vs greedy {:.1} m per delivery",
            metres_per_delivery(c),
            metres_per_delivery(&g)
        );
        greedy_m += g.total_distance_m;
        classical_m += c.total_distance_m;
        greedy_n += g.delivered;
        classical_n += c.delivered;
        // Energy per package is mostly hover (take-off, drops, landing), the same for both,
        // and the reported figure stops at the last delivery, whoever is still in the air, so
        // it moves with the makespan (seed 2: greedy 6.856, classical 6.897 kWh). With every
        // sortie flown home classical uses less on every seed (measured -0.5 to -0.7 %).
        let s = with_sorties_finished(s);
        let g = run(&s, &mut Greedy).report;
        let out = run(&s, &mut Classical::new());
        check_safe(&s, &out);
        let c = &out.report;
        assert_eq!((c.delivered, g.delivered), (100, 100), "seed {seed}");
        assert!(
            kwh_per_delivery(c) < kwh_per_delivery(&g),
            "seed {seed}: classical {:.4} kWh vs greedy {:.4} kWh per delivery",
            kwh_per_delivery(c),
            kwh_per_delivery(&g)
        );
    }
    let (g_per, c_per) = (
        greedy_m / f64::from(greedy_n),
        classical_m / f64::from(classical_n),
    );
    // Measured: 242.7 vs 290.3 m per delivery over the five seeds (-16 %).
    assert!(c_per <= 0.9 * g_per, "{c_per:.1} m vs {g_per:.1} m");
}

#[test]
fn classical_is_safe_and_no_worse_than_greedy_around_no_fly_zones_and_on_a_tight_battery() {
    for file in ["downtown_nofly.scn", "tight_battery.scn"] {
        for seed in 1..=3 {
            let s = scenario(file, seed);
            let g = run(&s, &mut Greedy).report;
            let out = run(&s, &mut Classical::new());
            check_safe(&s, &out);
            let c = &out.report;
            assert!(c.delivered >= g.delivered, "{file} seed {seed}");
            // downtown_nofly: 6-7 % shorter; tight_battery carries one package per trip, so
            // there is nothing to route and both fly the same trips.
            assert!(
                metres_per_delivery(c) <= metres_per_delivery(&g) * (1.0 + 1e-9),
                "{file} seed {seed}: classical {:.1} m vs greedy {:.1} m per delivery",
                metres_per_delivery(c),
                metres_per_delivery(&g)
            );
        }
    }
}

#[test]
fn every_completed_sortie_on_the_paper_scenario_is_an_optimal_tour() {
    for seed in 1..=3 {
        let s = scenario("paper.scn", seed);
        let out = run(&s, &mut Classical::new());
        // Without late orders or conflicts nobody replans: each sortie flies its first plan.
        assert_eq!(stat(&out.report, "replans"), 0, "seed {seed}");
        let positions: Vec<Point> = demand::generate(&s).iter().map(|c| c.position).collect();
        let home = s.world.warehouse;
        let mut sorties: BTreeMap<u32, Vec<CustomerId>> = BTreeMap::new();
        let mut checked = 0;
        for rec in &out.trace {
            let Some(d) = rec.drone else { continue };
            match rec.kind {
                TraceKind::TakeOff { .. } => {
                    sorties.insert(d.0, Vec::new());
                }
                TraceKind::Depart { customer, .. } => {
                    sorties.entry(d.0).or_default().push(customer);
                }
                TraceKind::ReturnHome { .. } => {
                    let stops: Vec<Point> = sorties
                        .remove(&d.0)
                        .unwrap_or_default()
                        .iter()
                        .map(|c| positions[c.index()])
                        .collect();
                    assert!(stops.len() <= 4, "more stops than packages");
                    let flown = tour_m(home, &stops);
                    let best = best_tour_m(home, &stops);
                    assert!(
                        flown <= best + 1e-6,
                        "seed {seed}: drone {d} flew {flown} m, best order {best} m"
                    );
                    checked += 1;
                }
                _ => {}
            }
        }
        assert!(checked >= 20, "seed {seed}: only {checked} sorties");
    }
}

fn tour_m(home: Point, stops: &[Point]) -> f64 {
    let mut at = home;
    let mut total = 0.0;
    for p in stops.iter().chain(std::iter::once(&home)) {
        total += distance(&at, p);
        at = *p;
    }
    total
}

/// The shortest closed tour through `stops` from `home`, by enumerating every order.
fn best_tour_m(home: Point, stops: &[Point]) -> f64 {
    fn permute(items: &mut Vec<Point>, k: usize, home: Point, best: &mut f64) {
        if k == items.len() {
            *best = best.min(tour_m(home, items));
            return;
        }
        for i in k..items.len() {
            items.swap(k, i);
            permute(items, k + 1, home, best);
            items.swap(k, i);
        }
    }
    let mut best = f64::INFINITY;
    permute(&mut stops.to_vec(), 0, home, &mut best);
    best
}

/// `file` with the paper aircraft's battery (and charge per visit) cut to `kwh`.
fn small_battery(file: &str, seed: u64, kwh: f64) -> Scenario {
    let mut s = scenario(file, seed);
    let battery = &mut s.aircraft[0].battery;
    battery.capacity_j = kwh * JOULES_PER_KWH;
    battery.charge_cap_per_visit_j = kwh * JOULES_PER_KWH;
    s
}

#[test]
fn a_small_battery_limits_every_plan_and_nobody_drops_below_the_reserve() {
    // 25 kWh with a 20 % reserve holds about two drops per sortie, never four: the split must
    // respect the battery, not only the packages.
    let s = small_battery("paper.scn", 1, 25.0);
    let g = run(&s, &mut Greedy).report;
    let out = run(&s, &mut Classical::new());
    check_safe(&s, &out);
    let c = &out.report;
    assert!(
        c.delivered >= g.delivered,
        "{} vs {}",
        c.delivered,
        g.delivered
    );
    // Measured: 426.0 vs 460.5 m per delivery.
    assert!(metres_per_delivery(c) < metres_per_delivery(&g));
    let sorties: u32 = c.drones.iter().map(|d| d.trips).sum();
    let per_sortie = f64::from(c.delivered) / f64::from(sorties);
    assert!(per_sortie < 3.0, "{per_sortie} deliveries per sortie");
}

#[test]
fn replans_in_the_air_are_shortened_to_fit_the_battery() {
    // Late orders make drones replan mid-sortie, where the selection fills every package
    // first and the feasibility step must then drop customers (measured: 30 dropped).
    let s = small_battery("rush_hour.scn", 1, 25.0);
    let g = run(&s, &mut Greedy).report;
    let out = run(&s, &mut Classical::new());
    check_safe(&s, &out);
    let c = &out.report;
    assert!(stat(c, "shortened") > 0, "{}", c.policy_stats);
    assert!(
        c.delivered >= g.delivered,
        "{} vs {}",
        c.delivered,
        g.delivered
    );
}

#[test]
fn late_orders_are_taken_up_by_replanning_in_the_air() {
    for seed in 1..=2 {
        let s = scenario("rush_hour.scn", seed);
        let g = run(&s, &mut Greedy).report;
        let out = run(&s, &mut Classical::new());
        check_safe(&s, &out);
        let c = &out.report;
        assert!(stat(c, "replans") > 0, "seed {seed}: {}", c.policy_stats);
        assert!(c.delivered >= g.delivered, "seed {seed}");
    }
}

#[test]
fn local_search_ordering_matches_the_exact_one_on_four_package_trips() {
    // exact_stops = 0 sends every plan of five or more nodes through greedy edge, 2-opt, 3-opt,
    // Or-opt and the kick-bounded iterated search instead of the exact solver.
    let s = scenario("paper.scn", 4);
    let exact = run(&s, &mut Classical::new());
    let params = ClassicalParams {
        exact_stops: 0,
        ..ClassicalParams::default()
    };
    let heuristic = run(&s, &mut Classical::with_params(params));
    check_safe(&s, &heuristic);
    let (e, h) = (&exact.report, &heuristic.report);
    assert_eq!(e.delivered, h.delivered);
    assert!(
        metres_per_delivery(h) <= metres_per_delivery(e) * 1.01,
        "{} vs {}",
        metres_per_delivery(h),
        metres_per_delivery(e)
    );
}

#[test]
fn same_seed_gives_an_identical_episode_and_a_reused_policy_forgets_the_last_one() {
    for file in ["paper.scn", "downtown_nofly.scn"] {
        let s = scenario(file, 3);
        let a = run(&s, &mut Classical::new());
        let mut reused = Classical::new();
        let _ = run(&scenario(file, 4), &mut reused);
        let b = run(&s, &mut reused);
        assert_eq!(a.report, b.report, "{file}");
        assert_eq!(trace_hash(&a.trace), trace_hash(&b.trace), "{file}");
        let other = run(&scenario(file, 5), &mut Classical::new());
        assert_ne!(trace_hash(&a.trace), trace_hash(&other.trace), "{file}");
    }
}

#[test]
fn the_registry_builds_classical_by_name() {
    let mut s = scenario("paper.scn", 1);
    s.policy.name = "classical".into();
    assert!(safegpt_policies::descriptor("classical").is_some());
    let via_registry =
        safegpt_lab::run::run_episode(&s, SimOptions::default(), &PolicyContext::default())
            .expect("classical runs")
            .report;
    let direct = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut Classical::new())
        .report;
    assert_eq!(via_registry.policy, "classical");
    assert_eq!(via_registry, direct);
}
