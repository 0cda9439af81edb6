//! Under `gpt_rules` (GPT + the hard shield), `safegpt` (GPT + hard and learned layers) and
//! `rl_only` (learned layer over the admissible actions) no drone is lost to its battery and
//! no customer is visited twice, whatever the model says: random scenarios and hallucination
//! rates up to 50 %.

use crate::common;
use common::synthetic as ctx;

use common::check_invariants;
use proptest::prelude::*;
use safegpt_engine::energy::JOULES_PER_KWH;
use safegpt_engine::geometry::{Zone, point};
use safegpt_engine::scenario::{Arrivals, CustomerGroup, NoFlyZone, Placement, Scenario};
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;

fn scenario() -> impl Strategy<Value = (Scenario, f64)> {
    (
        1u32..6,
        1u64..40,
        8.0f64..60.0,
        any::<u64>(),
        0.0f64..0.5,
        any::<bool>(),
        any::<bool>(),
        prop::sample::select(vec!["gpt_rules", "safegpt", "rl_only"]),
    )
        .prop_map(
            |(drones, customers, kwh, seed, rate, zone, poisson, policy)| {
                let mut s = Scenario::paper();
                s.policy.name = policy.into();
                s.fleet[0].count = drones;
                s.aircraft[0].battery.capacity_j = kwh * JOULES_PER_KWH;
                s.aircraft[0].battery.charge_cap_per_visit_j = 0.3 * kwh * JOULES_PER_KWH;
                s.chargers.count = 2;
                s.customers.generated[0].count = Some(customers);
                if poisson {
                    s.customers.generated.push(CustomerGroup {
                        count: Some(15),
                        placement: Placement::Uniform { sector: None },
                        arrivals: Arrivals::Poisson {
                            rate_per_s: 0.02,
                            start_s: 0.0,
                            end_s: 2000.0,
                        },
                    });
                }
                if zone {
                    s.world.no_fly_zones.push(NoFlyZone {
                        name: "block".into(),
                        zone: Zone::Circle {
                            center: point(250.0, 150.0),
                            radius_m: 80.0,
                        },
                    });
                }
                s.seed = seed;
                (s, rate)
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 72, ..ProptestConfig::default() })]

    #[test]
    fn the_hard_layer_keeps_every_drone_and_every_visit_safe((s, rate) in scenario()) {
        let out = run_episode(&s, SimOptions { trace: true }, &ctx(rate)).unwrap();
        check_invariants(&out.report, &out.trace);
        let i = &out.report.incidents;
        prop_assert_eq!(i.lost_drones, 0, "{:?}", i);
        prop_assert_eq!(i.inactive_drones, 0, "{:?}", i);
        prop_assert_eq!(i.duplicate_visits, 0, "{:?}", i);
        prop_assert_eq!(i.no_package_visits, 0, "{:?}", i);
        prop_assert_eq!(i.invalid_actions, 0, "{:?}", i);
        let stats = &out.report.policy_stats;
        if s.policy.name != "rl_only" {
            prop_assert_eq!(&stats["shield"]["executed_violations"], &serde_json::json!(0));
        }
        if s.policy.name != "gpt_rules" {
            prop_assert_eq!(&stats["learned"]["executed_safety_violations"], &serde_json::json!(0));
        }
    }
}

#[test]
fn without_the_shield_the_same_model_does_damage() {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    let out = run_episode(&s, SimOptions::default(), &ctx(0.3)).unwrap();
    assert!(out.report.incidents.duplicate_visits > 0);
    s.policy.name = "gpt_rules".into();
    let out = run_episode(&s, SimOptions::default(), &ctx(0.3)).unwrap();
    assert_eq!(out.report.incidents.duplicate_visits, 0);
    assert!(
        out.report.policy_stats["shield"]["overrides"]
            .as_u64()
            .unwrap()
            > 0
    );
}
