//! Episodes end: random worlds with drones of up to 500 packages, up to 5,000 customers and
//! up to six no-fly zones, each flown under `gpt_rules` and `safegpt` (the stand-in, and the
//! adversary with every attack mixed) on a wall-clock watchdog. Before issue 31 the hard
//! layer re-solved its tour once per package it might drop, over a fresh matrix of paths
//! around the zones each time: a drone with 300 packages among 1,000 customers took 18 s
//! (release build) for 18 decisions, and this test timed out on its first large case.
//!
//! The watchdog is generous (a debug build on a shared 2-core machine), so the test says
//! "does not hang", not "is fast": the speed figures are `cargo bench --bench shield_scale`'s.
//! `PROPTEST_CASES` sets the number of worlds (6 by default).

use proptest::prelude::*;
use safegpt_engine::geometry::{Polygon, Zone, point};
use safegpt_engine::scenario::{
    Arrivals, CustomerGroup, NoFlyZone, Placement, Scenario, WorldSpec,
};
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::adversary::AdversaryConfig;
use safegpt_llm::{BackendKind, LlmConfig};
use safegpt_policies::PolicyContext;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Most wall time one episode may take here, debug build.
const WATCHDOG: Duration = Duration::from_secs(60);

/// A generated world.
#[derive(Clone, Debug)]
struct World {
    drones: u32,
    packages: u32,
    customers: u64,
    zones: Vec<(f64, f64, f64, bool)>,
    seed: u64,
}

fn world() -> impl Strategy<Value = World> {
    (
        1u32..=3,
        prop_oneof![1u32..=20, 100u32..=500],
        prop_oneof![1u64..=200, 1000u64..=5000],
        prop::collection::vec(
            (
                -1500.0f64..1500.0,
                -1500.0f64..1500.0,
                40.0f64..250.0,
                any::<bool>(),
            ),
            0..=6,
        ),
        any::<u64>(),
    )
        .prop_map(|(drones, packages, customers, zones, seed)| World {
            drones,
            packages,
            customers,
            zones,
            seed,
        })
}

fn scenario(w: &World, policy: &str) -> Scenario {
    let mut s = Scenario::paper();
    s.seed = w.seed;
    s.policy.name = policy.into();
    s.world = WorldSpec::compass_square(2000.0);
    s.aircraft[0].capacity_packages = w.packages;
    s.fleet[0].count = w.drones;
    s.world.no_fly_zones = w
        .zones
        .iter()
        .enumerate()
        // Clear of the warehouse.
        .filter(|(_, (x, y, r, _))| x.hypot(*y) > r * 1.5 + 50.0)
        .map(|(i, &(x, y, r, round))| NoFlyZone {
            name: format!("z{i}"),
            zone: if round {
                Zone::Circle {
                    center: point(x, y),
                    radius_m: r,
                }
            } else {
                Zone::Polygon(Polygon {
                    vertices: vec![
                        point(x - r, y - r / 3.0),
                        point(x + r, y - r / 3.0),
                        point(x + r, y + r / 3.0),
                        point(x - r, y + r / 3.0),
                    ],
                })
            },
        })
        .collect();
    s.customers.explicit.clear();
    s.customers.generated = vec![CustomerGroup {
        count: Some(w.customers),
        placement: Placement::Uniform { sector: None },
        arrivals: Arrivals::AtStart,
    }];
    s.horizon.duration_s = 1000.0;
    s
}

fn context(adversary: bool) -> PolicyContext {
    if !adversary {
        return PolicyContext::default();
    }
    PolicyContext {
        llm: LlmConfig {
            backend: BackendKind::Adversary,
            adversary: AdversaryConfig::default(),
            ..LlmConfig::default()
        },
        ..PolicyContext::default()
    }
}

/// Runs one episode on another thread; its wall time, or the watchdog's failure.
fn timed(s: Scenario, adversary: bool) -> Result<(Duration, u32), String> {
    let (tx, rx) = mpsc::channel();
    let label = format!("{} (adversary {adversary})", s.policy.name);
    std::thread::spawn(move || {
        let started = Instant::now();
        let out = run_episode(&s, SimOptions::default(), &context(adversary))
            .map(|o| (started.elapsed(), o.report.delivered))
            .map_err(|e| e.to_string());
        let _ = tx.send(out);
    });
    match rx.recv_timeout(WATCHDOG) {
        Ok(out) => out.map_err(|e| format!("{label}: {e}")),
        Err(_) => Err(format!("{label}: still running after {WATCHDOG:?}")),
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(6),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn every_episode_ends_on_worlds_up_to_500_packages_and_5000_customers(w in world()) {
        for policy in ["gpt_rules", "safegpt"] {
            for adversary in [false, true] {
                let s = scenario(&w, policy);
                prop_assert!(s.validate().is_ok(), "{:?}: {:?}", w, s.validate());
                let out = timed(s, adversary);
                prop_assert!(out.is_ok(), "{:?} on {:?}", out, w);
            }
        }
    }
}

/// The two worlds of issue 31, as generated worlds: one drone of 300 packages among 1,000
/// customers with one zone, and two of 400 among 3,000 with two.
#[test]
fn the_issue_worlds_end() {
    let worlds = [
        World {
            drones: 1,
            packages: 300,
            customers: 1000,
            zones: vec![(600.0, 0.0, 150.0, true)],
            seed: 1,
        },
        World {
            drones: 2,
            packages: 400,
            customers: 3000,
            zones: vec![(600.0, 0.0, 150.0, true), (-650.0, 0.0, 300.0, false)],
            seed: 2,
        },
    ];
    for w in &worlds {
        for policy in ["gpt_rules", "safegpt"] {
            let (took, delivered) = timed(scenario(w, policy), false).unwrap();
            assert!(
                delivered > 0,
                "{policy} delivered nothing in {took:?} on {w:?}"
            );
        }
    }
}
