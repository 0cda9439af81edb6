//! Issue 16's holes, as regressions judged by the engine's safety ledger (what was flown),
//! never by the shield's own counters: each test also runs an unshielded policy on the same
//! input, so it can fail.

use crate::common;

use safegpt_engine::geometry::point;
use safegpt_engine::scenario::{ExplicitCustomer, NoFlyZone, Scenario};
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_policies::PolicyContext;
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

fn low_battery(policy: &str) -> Scenario {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    safegpt_lab::load::load_scenario(
        &root.join("tests/scn/regressions/low_battery_empty_sector.scn"),
        &[format!("policy={policy}")],
        &[],
        false,
    )
    .unwrap_or_else(|d| panic!("{}", d.render_human()))
    .scenario
}

#[test]
fn a_take_off_at_three_percent_is_refused_whatever_the_sector() {
    // `battery_unsafe = 100 %`: every Global answer dispatches on a battery near empty.
    let ctx = PolicyContext {
        llm: safegpt_llm::LlmConfig {
            synthetic: safegpt_llm::synthetic::HallucinationRates {
                battery_unsafe: 1.0,
                ..Default::default()
            },
            ..Default::default()
        },
        ..Default::default()
    };
    for policy in ["gpt_rules", "safegpt"] {
        let out = run_episode(&low_battery(policy), SimOptions::default(), &ctx).unwrap();
        let ledger = &out.report.safety;
        assert_eq!(ledger.total(), 0, "{policy}: {ledger:?}");
        // Grounded drones charge, so the orders are served once the batteries allow it.
        assert_eq!(out.report.delivered, 2, "{policy}");
    }
    let unshielded = run_episode(&low_battery("gpt_only"), SimOptions::default(), &ctx).unwrap();
    let ledger = &unshielded.report.safety;
    assert!(
        ledger.stranded > 0 && ledger.reserve_breaches > 0,
        "{ledger:?}"
    );
}

#[test]
fn a_drone_idle_on_the_ground_charges() {
    // Greedy keeps every drone on the ground at 3 %: each must charge (one charger, queued).
    let s = low_battery("greedy");
    let out = run_episode(&s, SimOptions::default(), &PolicyContext::default()).unwrap();
    assert_eq!(out.report.delivered, 2);
    for d in &out.report.drones {
        assert!(d.charged_kwh > 0.0, "{d:?}");
    }
}

/// A customer walled in by four zones, built in Rust (the scenario language refuses it).
fn walled_in(policy: &str) -> Scenario {
    let mut s = Scenario::paper();
    s.policy.name = policy.into();
    s.customers.generated.clear();
    let wall = |x0: f64, y0: f64, x1: f64, y1: f64, name: &str| NoFlyZone {
        name: name.into(),
        zone: safegpt_engine::geometry::Zone::Polygon(safegpt_engine::geometry::Polygon {
            vertices: vec![point(x0, y0), point(x1, y0), point(x1, y1), point(x0, y1)],
        }),
    };
    s.world.no_fly_zones = vec![
        wall(200.0, 380.0, 400.0, 420.0, "north"),
        wall(200.0, 180.0, 400.0, 220.0, "south"),
        wall(180.0, 180.0, 220.0, 420.0, "west"),
        wall(380.0, 180.0, 420.0, 420.0, "east"),
    ];
    s.customers.explicit = vec![
        ExplicitCustomer {
            position: point(300.0, 300.0),
            arrival_s: 0.0,
            label: Some("walled".into()),
        },
        ExplicitCustomer {
            position: point(-200.0, 100.0),
            arrival_s: 0.0,
            label: None,
        },
    ];
    s
}

#[test]
fn no_policy_flies_into_a_walled_in_customer() {
    // The synthetic model proposes the walled-in customer whenever it can (`no_fly` and
    // `inefficient_route` at 100 %).
    let ctx = common::synthetic(1.0);
    for policy in ["greedy", "gpt_only", "gpt_rules", "safegpt"] {
        let out = run_episode(&walled_in(policy), SimOptions::default(), &ctx).unwrap();
        let ledger = &out.report.safety;
        assert_eq!(ledger.no_fly_entries, 0, "{policy}: {ledger:?}");
        assert!(
            out.report.delivered <= 1,
            "{policy}: the walled-in customer was served"
        );
        if policy != "gpt_only" {
            assert_eq!(ledger.invalid_actions, 0, "{policy}: {ledger:?}");
        }
    }
}

/// Always heads for customer 0 (the walled-in one), in its sector.
struct StraightAtIt;

impl safegpt_engine::policy::Policy for StraightAtIt {
    fn name(&self) -> &str {
        "straight_at_it"
    }
    fn assign_sector(
        &mut self,
        obs: &safegpt_engine::policy::Observation<'_>,
        _: safegpt_engine::ids::DroneId,
    ) -> safegpt_engine::policy::SectorDecision {
        let target = obs.customer(safegpt_engine::ids::CustomerId(0));
        match target.and_then(|c| c.sector) {
            Some(s) => safegpt_engine::policy::SectorDecision::Sector(s),
            None => safegpt_engine::policy::SectorDecision::Idle,
        }
    }
    fn next_stop(
        &mut self,
        obs: &safegpt_engine::policy::Observation<'_>,
        drone: safegpt_engine::ids::DroneId,
    ) -> safegpt_engine::policy::StopDecision {
        if obs.drone(drone).is_some_and(|d| d.packages == 0) {
            return safegpt_engine::policy::StopDecision::ReturnToBase;
        }
        safegpt_engine::policy::StopDecision::MoveToCustomer(safegpt_engine::ids::CustomerId(0))
    }
}

#[test]
fn the_engine_refuses_a_leg_with_no_path_and_the_ledger_sees_no_entry() {
    let s = walled_in("greedy");
    let sim = safegpt_engine::sim::Simulation::new(&s, SimOptions::default()).unwrap();
    let out = sim.run_to_end(&mut StraightAtIt);
    let ledger = &out.report.safety;
    assert_eq!(ledger.no_fly_entries, 0, "{ledger:?}");
    assert!(ledger.invalid_actions > 0, "{ledger:?}");
    assert_eq!(out.report.delivered, 0);
}

#[test]
fn duplicate_visits_at_a_hundred_percent_end_in_time() {
    // A visit to the customer the drone is over took no time, so this used to loop forever.
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let mut s = Scenario::paper();
        s.policy.name = "gpt_only".into();
        let ctx = PolicyContext {
            llm: safegpt_llm::LlmConfig {
                synthetic: safegpt_llm::synthetic::HallucinationRates {
                    duplicate_visit: 1.0,
                    ..Default::default()
                },
                ..Default::default()
            },
            ..Default::default()
        };
        let out = run_episode(&s, SimOptions::default(), &ctx).unwrap();
        let _ = tx.send(out.report);
    });
    let report = rx
        .recv_timeout(Duration::from_secs(60))
        .expect("the episode ends");
    // Every decision that neither flies nor drops costs at least a hover step.
    let steps = report.end_s / 10.0;
    let per_step = report.decisions as f64 / steps / 10.0;
    assert!(
        per_step <= 1.0,
        "{} decisions in {} s",
        report.decisions,
        report.end_s
    );
    assert!(report.safety.duplicate_visits > 0);
}
