//! The learned layer's parameters reach the agent they configure: `override_threshold` its
//! `b`, `future_cost = false` the safety critic without its cost-to-go `G`.

use safegpt_engine::scenario::Scenario;
use safegpt_policies::{PolicyContext, build_learned};

fn layer_with(params: &[(&str, serde_json::Value)]) -> safegpt_shield::learned::LearnedLayer {
    let mut s = Scenario::paper();
    s.policy.name = "safegpt".into();
    for (k, v) in params {
        s.policy.params.insert((*k).into(), v.clone());
    }
    build_learned(&s, &PolicyContext::default()).unwrap()
}

#[test]
fn future_cost_false_switches_g_off_and_the_default_keeps_it() {
    assert!(layer_with(&[]).agent().future_cost());
    let off = layer_with(&[("future_cost", serde_json::json!(false))]);
    assert!(!off.agent().future_cost());
    let on = layer_with(&[("future_cost", serde_json::json!(true))]);
    assert!(on.agent().future_cost());
}

#[test]
fn override_threshold_sets_b() {
    let l = layer_with(&[("override_threshold", serde_json::json!(0.5))]);
    assert_eq!(l.agent().config.override_threshold, 0.5);
}

#[test]
fn a_future_cost_that_is_not_a_boolean_is_refused() {
    let mut s = Scenario::paper();
    s.policy.name = "safegpt".into();
    s.policy
        .params
        .insert("future_cost".into(), serde_json::json!("off"));
    let Err(e) = build_learned(&s, &PolicyContext::default()) else {
        panic!("a string for future_cost was accepted");
    };
    assert!(e.to_string().contains("future_cost"), "{e}");
}
