//! Scale: correctness of large episodes and of the indexes that make them fast. Speed itself
//! is measured by `cargo bench --bench scale` (`docs/scale.md`), not here.
//!
//! - A 1,000-drone, 10,000-customer `greedy` episode runs to the end, loses no drone, visits
//!   no customer twice, delivers every package and keeps the engine's incremental indexes
//!   equal to a recount all the way.
//! - `greedy`, which now asks the engine's 2-d trees and counters, decides exactly as the
//!   linear scans it replaced (kept below as `ScanGreedy`): identical traces and reports on
//!   every shipped scenario, enlarged.
//! - The indexes also stay exact under a policy that takes every failure path (`Chaos`).

use crate::common;

use crate::scale_world::scale_scenario;
use common::{Chaos, check_invariants};
use safegpt_engine::geometry::distance;
use safegpt_engine::ids::{DroneId, SectorId};
use safegpt_engine::policy::{Observation, Policy, SectorDecision, StopDecision};
use safegpt_engine::scenario::{Horizon, Scenario};
use safegpt_engine::sim::{EpisodeOutcome, SimOptions, Simulation};
use safegpt_engine::trace::trace_hash;
use safegpt_policies::Greedy;
use std::path::PathBuf;

/// Runs `s` under `policy` step by step, checking the engine's indexes every `every` events
/// and at the end.
fn run_checked(s: &Scenario, policy: &mut dyn Policy, trace: bool, every: u64) -> EpisodeOutcome {
    let mut sim = Simulation::new(s, SimOptions { trace }).expect("valid scenario");
    sim.verify_indexes().expect("indexes at the start");
    let mut events = 0u64;
    while sim.step(policy) {
        events += 1;
        if events % every == 0 {
            sim.verify_indexes()
                .unwrap_or_else(|e| panic!("{} after {events} events: {e}", s.name));
        }
    }
    sim.verify_indexes().expect("indexes at the end");
    sim.run_to_end(policy)
}

fn run(s: &Scenario, policy: &mut dyn Policy) -> EpisodeOutcome {
    Simulation::new(s, SimOptions { trace: true })
        .expect("valid scenario")
        .run_to_end(policy)
}

#[test]
fn a_thousand_drones_serve_ten_thousand_customers() {
    let s = scale_scenario(10_000, 1000);
    let out = run_checked(&s, &mut Greedy, true, 997);
    let r = &out.report;
    check_invariants(r, &out.trace);
    assert_eq!(r.drones.len(), 1000);
    assert_eq!(r.total_customers, 10_000);
    assert_eq!(r.delivered, 10_000, "{r:?}");
    assert_eq!(r.end_reason, "all_served");
    assert_eq!(r.incidents.lost_drones, 0);
    assert_eq!(r.incidents.inactive_drones, 0);
    assert_eq!(r.incidents.duplicate_visits, 0);
    assert_eq!(r.incidents.no_package_visits, 0);
    assert_eq!(r.incidents.invalid_actions, 0);
    assert!(
        r.drones.iter().all(|d| d.min_soc_pct >= 20.0),
        "reserve kept"
    );
    // Work spreads over the fleet: every drone flies and delivers.
    assert!(r.drones.iter().all(|d| d.deliveries > 0));
}

/// `greedy` as it was before the engine had indexes: linear scans over the drones and the
/// waiting orders at every decision. The reference for `greedy_decides_as_the_linear_scans`.
struct ScanGreedy;

impl ScanGreedy {
    fn can_serve_one(obs: &Observation<'_>, drone: DroneId, sector: SectorId) -> bool {
        let (Some(me), Some(model)) = (obs.drone(drone), obs.aircraft(drone)) else {
            return false;
        };
        let home = obs.world().warehouse();
        let nearest_m = obs
            .waiting_in_sector(sector)
            .filter(|c| c.claimed_by.is_none())
            .map(|c| obs.world().leg_length_m(&home, &c.position))
            .min_by(f64::total_cmp);
        nearest_m.is_some_and(|leg_m| {
            let needed_j = model.takeoff_energy_j()
                + 2.0 * model.leg_energy_j(leg_m)
                + model.drop_energy_j()
                + model.landing_energy_j();
            me.battery_j - needed_j >= model.reserve_j()
        })
    }
}

impl Policy for ScanGreedy {
    fn name(&self) -> &str {
        "greedy"
    }

    fn assign_sector(&mut self, obs: &Observation<'_>, drone: DroneId) -> SectorDecision {
        let mut expected_claims = vec![0i64; obs.sector_count()];
        for d in obs.drones() {
            if let (Some(s), false) = (d.sector, d.activity.out_of_service()) {
                expected_claims[s.index()] += d.packages as i64 - d.target.is_some() as i64;
            }
        }
        let mut ranked: Vec<(i64, SectorId)> = (0..obs.sector_count())
            .map(|i| {
                let s = SectorId(i as u32);
                (obs.unclaimed_count(s) as i64 - expected_claims[i], s)
            })
            .filter(|&(score, _)| score > 0)
            .collect();
        ranked.sort_by_key(|&(score, s)| (-score, s));
        ranked
            .into_iter()
            .find(|&(_, s)| Self::can_serve_one(obs, drone, s))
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
        let nearest = obs
            .waiting_in_sector(sector)
            .filter(|c| c.claimed_by.is_none())
            .map(|c| (distance(&me.position, &c.position), c))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.id.cmp(&b.1.id)));
        let Some((_, customer)) = nearest else {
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

fn shipped(file: &str, sets: &[&str]) -> Scenario {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    safegpt_dsl::load_file(&root.join("scenarios").join(file), &sets)
        .unwrap_or_else(|d| panic!("{}", d.render_human()))
        .scenario
}

#[test]
fn greedy_decides_as_the_linear_scans() {
    let mut cases = vec![scale_scenario(3000, 150), scale_scenario(2000, 10)];
    for file in [
        "paper.scn",
        "downtown_nofly.scn",
        "mixed_fleet.scn",
        "rush_hour.scn",
        "tight_battery.scn",
        "unbalanced_sectors.scn",
    ] {
        let s = shipped(file, &[]);
        // The same scenario, enlarged: ten times the customers of every fixed-size group and
        // five times the drones and chargers.
        let mut big = s.clone();
        big.name = format!("{}_x10", s.name);
        for g in &mut big.customers.generated {
            g.count = g.count.map(|n| n * 10);
        }
        for f in &mut big.fleet {
            f.count *= 5;
        }
        big.chargers.count *= 5;
        cases.push(s);
        cases.push(big);
    }
    for s in &cases {
        let fast = run_checked(s, &mut Greedy, true, 101);
        let scan = run(s, &mut ScanGreedy);
        assert_eq!(fast.report, scan.report, "{}: reports differ", s.name);
        assert_eq!(
            trace_hash(&fast.trace),
            trace_hash(&scan.trace),
            "{}: traces differ",
            s.name
        );
        assert!(fast.report.delivered > 0, "{}", s.name);
    }
}

#[test]
fn indexes_stay_exact_under_chaos() {
    for seed in 0..4 {
        let mut s = scale_scenario(400, 40);
        s.seed = seed;
        s.horizon = Horizon::steps(200, 10.0);
        let out = run_checked(&s, &mut Chaos::new(seed), true, 1);
        check_invariants(&out.report, &out.trace);
        let i = &out.report.incidents;
        assert!(i.duplicate_visits + i.invalid_actions > 0, "{i:?}");
    }
}
