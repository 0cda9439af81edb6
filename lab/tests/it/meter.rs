//! The comparison's meter reads each decision's typed note: the overrides it counts are the
//! ones the shielded policies report themselves, and a replaced proposal that broke no safety
//! rule is a false override.

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::{SimOptions, Simulation};
use safegpt_lab::compare::meter::Meter;
use safegpt_llm::synthetic::HallucinationRates;
use safegpt_policies::{PolicyContext, PolicyStats};
use safegpt_shield::learned::features::Scale;

/// The meter's override count and the policy's own, over one episode of `policy`.
fn overrides(policy: &str, seed: u64) -> (u64, u64, u64) {
    let mut s = Scenario::paper();
    s.policy.name = policy.into();
    s.seed = seed;
    let ctx = PolicyContext::synthetic(HallucinationRates::uniform(0.3));
    let inner = safegpt_policies::build(&s, &ctx).unwrap();
    let mut meter = Meter::new(inner, Scale::of(&s));
    let out = Simulation::new(&s, SimOptions::default())
        .unwrap()
        .run_to_end(&mut meter);
    let stats = PolicyStats::of(out.policy_stats.as_ref()).unwrap();
    let own = match &stats.overrides {
        Some(o) => o.rule + o.critic + o.actor,
        None => stats.shield.as_ref().unwrap().overrides,
    };
    (meter.metered.overrides, own, meter.metered.false_overrides)
}

#[test]
fn the_meter_counts_the_overrides_the_hard_layer_reports() {
    let (metered, own, false_overrides) = overrides("gpt_rules", 3);
    assert!(own > 0, "a 30 % hallucination rate must be overridden");
    assert_eq!(metered, own);
    assert!(false_overrides <= metered);
}

#[test]
fn the_meter_counts_the_overrides_of_every_safegpt_layer() {
    let (metered, own, false_overrides) = overrides("safegpt", 3);
    assert!(own > 0);
    assert_eq!(metered, own);
    assert!(false_overrides <= metered);
}
