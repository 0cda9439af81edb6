//! The registry is the one list of policies: the scenario language accepts exactly its names,
//! `docs/scn.md` documents each, and its rows are consistent with one another.

use safegpt_policies::params::ParamFamilies;
use safegpt_policies::registry::{POLICIES, built_in_checkpoint, names};

#[test]
fn the_scenario_language_accepts_exactly_the_registered_policies() {
    let mut dsl: Vec<&str> = safegpt_dsl::KNOWN_POLICIES.to_vec();
    let mut registry = names();
    dsl.sort_unstable();
    registry.sort_unstable();
    assert_eq!(
        dsl, registry,
        "dsl/src/lower/policy.rs and the registry differ"
    );
}

#[test]
fn every_registered_policy_is_documented() {
    let doc = include_str!("../../docs/scn.md");
    for p in POLICIES {
        assert!(
            doc.contains(&format!("| `{}` |", p.name)),
            "`{}` has no row in docs/scn.md's policy table",
            p.name
        );
    }
}

#[test]
fn rows_agree_with_themselves() {
    let mut seen = std::collections::BTreeSet::new();
    for p in POLICIES {
        assert!(seen.insert(p.name), "{} listed twice", p.name);
        let learned = matches!(
            p.params,
            ParamFamilies::Learned | ParamFamilies::LlmAndLearned
        );
        let llm = matches!(p.params, ParamFamilies::Llm | ParamFamilies::LlmAndLearned);
        assert_eq!(
            learned, p.learned,
            "{}: parameters and learned layer",
            p.name
        );
        assert_eq!(llm, p.uses_llm, "{}: parameters and LLM use", p.name);
        assert!(
            !p.trainable || p.learned,
            "{}: trainable without a learned layer",
            p.name
        );
        if p.learned {
            let c = built_in_checkpoint(p.name).expect("a learned policy ships a checkpoint");
            assert_eq!(c.unwrap().policy, p.name);
        }
    }
    let colours: std::collections::BTreeSet<_> = POLICIES.iter().map(|p| p.colour).collect();
    assert_eq!(colours.len(), POLICIES.len(), "two policies share a colour");
}
