//! Every position the engine reports lies on the way actually flown. Drones that detour
//! around no-fly zones are observed at every event instant of random episodes (other drones'
//! decisions interrupt them mid-detour) and never appear inside a zone; a drone whose leg is
//! cut by the horizon ends on its detour, not on the straight line through the zone.
//!
//! Broken on purpose (positions interpolated on the straight line, as before issue 16), both
//! tests fail.

use proptest::prelude::*;
use safegpt_engine::geometry::{Zone, point};
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::{ExplicitCustomer, NoFlyZone, Scenario};
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_engine::time::SimTime;
use safegpt_policies::Greedy;

/// Cases per property unless `PROPTEST_CASES` says otherwise.
fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// The paper world with `zones`, `drones` drones and customers at `spots` (those inside a
/// zone dropped), ending at the last delivery or after `horizon_steps` steps.
fn world(zones: Vec<Zone>, drones: u32, spots: &[(f64, f64)], horizon_steps: u32) -> Scenario {
    let mut s = Scenario::paper();
    s.world.no_fly_zones = zones
        .into_iter()
        .enumerate()
        .map(|(i, zone)| NoFlyZone {
            name: format!("z{i}"),
            zone,
        })
        .collect();
    s.fleet[0].count = drones;
    s.customers.generated.clear();
    s.customers.explicit = spots
        .iter()
        .filter(|(x, y)| {
            let p = point(*x, *y);
            !s.world.no_fly_zones.iter().any(|z| z.zone.contains(&p))
        })
        .map(|&(x, y)| ExplicitCustomer {
            position: point(x, y),
            arrival_s: 0.0,
            label: None,
        })
        .collect();
    s.horizon = safegpt_engine::scenario::Horizon::steps(u64::from(horizon_steps), 10.0);
    s
}

/// A zone that `p` is strictly inside, by name.
fn inside(s: &Scenario, p: &safegpt_engine::geometry::Point) -> Option<String> {
    s.world
        .no_fly_zones
        .iter()
        .find(|z| z.zone.contains(p))
        .map(|z| z.name.clone())
}

/// Steps the episode to its end, checking every drone's reported position after each event.
fn observe_every_event(s: &Scenario) -> Result<usize, String> {
    let mut sim = Simulation::new(s, SimOptions::default()).map_err(|e| format!("{e:?}"))?;
    let mut policy = Greedy;
    let mut events = 0;
    while sim.step(&mut policy as &mut dyn Policy) {
        events += 1;
        let obs = sim.observation();
        for d in obs.drones() {
            if let Some(zone) = inside(s, &d.position) {
                return Err(format!(
                    "drone {} reported at ({:.1}, {:.1}) m inside zone {zone} at t = {:?}",
                    d.id.index(),
                    d.position.x,
                    d.position.y,
                    obs.now()
                ));
            }
        }
    }
    Ok(events)
}

fn zone() -> impl Strategy<Value = Zone> {
    prop_oneof![
        (-450.0f64..450.0, -450.0f64..450.0, 30.0f64..150.0).prop_map(|(x, y, r)| {
            Zone::Circle {
                center: point(x, y),
                radius_m: r,
            }
        }),
        (
            -450.0f64..450.0,
            -450.0f64..450.0,
            30.0f64..250.0,
            30.0f64..250.0
        )
            .prop_map(
                |(x, y, w, h)| Zone::Polygon(safegpt_engine::geometry::Polygon {
                    vertices: vec![
                        point(x, y),
                        point(x + w, y),
                        point(x + w, y + h),
                        point(x, y + h)
                    ],
                })
            ),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(48), ..ProptestConfig::default() })]

    #[test]
    fn no_reported_position_lies_inside_a_zone(
        zones in prop::collection::vec(zone(), 1..5),
        drones in 2u32..7,
        spots in prop::collection::vec((-480.0f64..480.0, -480.0f64..480.0), 1..25),
    ) {
        let home = point(0.0, 0.0);
        prop_assume!(!zones.iter().any(|z| z.contains(&home)));
        let s = world(zones, drones, &spots, 400);
        prop_assume!(!s.customers.explicit.is_empty());
        observe_every_event(&s).map_err(TestCaseError::fail)?;
    }
}

/// A leg that must go around a wall, cut by the horizon halfway: the drone ends on the
/// detour (off the straight line, outside the wall), and its position moves along the
/// corners as the horizon moves.
#[test]
fn a_leg_cut_mid_detour_ends_on_the_detour() {
    // A wall across the direct line from the warehouse to a customer 450 m north.
    let wall = Zone::Polygon(safegpt_engine::geometry::Polygon {
        vertices: vec![
            point(-250.0, 150.0),
            point(250.0, 150.0),
            point(250.0, 300.0),
            point(-250.0, 300.0),
        ],
    });
    let mut outside_line = 0;
    for steps in 1..60 {
        let s = world(vec![wall.clone()], 1, &[(0.0, 450.0)], steps);
        let mut sim = Simulation::new(&s, SimOptions::default()).expect("valid");
        let mut policy = Greedy;
        sim.run_until(SimTime(u64::MAX), &mut policy);
        let obs = sim.observation();
        let d = obs.drones().next().expect("one drone");
        assert!(
            inside(&s, &d.position).is_none(),
            "{steps} steps: at ({:.1}, {:.1}) m, inside the wall",
            d.position.x,
            d.position.y
        );
        if d.position.x.abs() > 1.0 {
            outside_line += 1;
        }
    }
    assert!(
        outside_line > 0,
        "the drone never left the straight line: the detour was not followed"
    );
}
