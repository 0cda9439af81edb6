//! What each policy says about the decision it just returned
//! ([`safegpt_engine::policy::Policy::decision_note`]): one typed note per family, written
//! into the trace as JSON by the engine and read back typed by wrappers above the policies
//! (the comparison's meter) through [`shield_override`].

use safegpt_engine::policy::PolicyData;
use safegpt_llm::request::Tier;
use safegpt_shield::learned::agent::Picked;
use serde::Serialize;

/// `gpt_only`: the model's answer and whether it fell back.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GptNote {
    /// The tier that answered.
    pub tier: Tier,
    /// The model's raw text.
    pub raw: String,
    /// Whether the raw reply was the stand-in's answer to a cassette miss
    /// (`on_cassette_miss = "stand_in"`); written only when it was.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub stand_in: bool,
    /// The proposal as parsed (`pass`, `malformed` or the action).
    pub proposal: String,
    /// Whether the proposal could not be flown as given (a pass or a malformed reply).
    pub fallback: bool,
}

/// `gpt_rules`: the model's answer and what the hard layer made of it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RulesNote {
    /// The tier that answered.
    pub tier: Tier,
    /// The model's raw text.
    pub raw: String,
    /// Whether the raw reply was the stand-in's answer to a cassette miss
    /// (`on_cassette_miss = "stand_in"`); written only when it was.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub stand_in: bool,
    /// The proposal as parsed.
    pub proposal: String,
    /// The rules the proposal broke, by name.
    pub violations: Vec<&'static str>,
    /// Whether the hard layer replaced the proposal.
    pub overridden: bool,
    /// The action flown.
    pub executed: String,
}

/// `safegpt`: the model's answer, the rules it broke and which layer (if any) replaced it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SafeGptNote {
    /// The tier that answered.
    pub tier: Tier,
    /// The model's raw text.
    pub raw: String,
    /// Whether the raw reply was the stand-in's answer to a cassette miss
    /// (`on_cassette_miss = "stand_in"`); written only when it was.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub stand_in: bool,
    /// The proposal as parsed.
    pub proposal: String,
    /// The rules the proposal broke, by name.
    pub violations: Vec<&'static str>,
    /// The layer that replaced the proposal (`rule`, `critic`, `actor`), if one did.
    #[serde(rename = "override")]
    pub layer: Option<&'static str>,
    /// The action flown.
    pub executed: String,
    /// The safety critic's expected cost of the action flown, rounded to 4 decimals.
    pub q_cost: f64,
}

/// `rl_only`: what the learned layer picked and its expected cost.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LearnedNote {
    /// Which part of the learned layer picked the action.
    pub picked: Picked,
    /// The safety critic's expected cost of the action flown, rounded to 4 decimals.
    pub q_cost: f64,
}

/// If a shield replaced the decision a note describes, the rules the replaced proposal broke
/// (empty when a learned layer replaced a proposal that broke none); `None` when nothing was
/// replaced or the note is not a shielded policy's.
pub fn shield_override(note: &PolicyData) -> Option<&[&'static str]> {
    if let Some(n) = note.downcast_ref::<RulesNote>() {
        return n.overridden.then_some(n.violations.as_slice());
    }
    if let Some(n) = note.downcast_ref::<SafeGptNote>() {
        return n.layer.map(|_| n.violations.as_slice());
    }
    None
}

/// Rounds a critic's expected cost to 4 decimals, as the notes carry it.
pub(crate) fn rounded_cost(q: f64) -> f64 {
    (q * 1e4).round() / 1e4
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules(overridden: bool) -> RulesNote {
        RulesNote {
            tier: Tier::OnDevice,
            raw: String::new(),
            stand_in: false,
            proposal: "move_to_customer(3)".into(),
            violations: vec!["battery_unsafe"],
            overridden,
            executed: "return_to_base()".into(),
        }
    }

    #[test]
    fn an_override_is_read_from_either_shielded_note() {
        let r = PolicyData::new(rules(true));
        assert_eq!(shield_override(&r), Some(&["battery_unsafe"][..]));
        assert_eq!(shield_override(&PolicyData::new(rules(false))), None);
        let s = SafeGptNote {
            tier: Tier::Global,
            raw: String::new(),
            stand_in: false,
            proposal: "go_to_sector(1)".into(),
            violations: Vec::new(),
            layer: Some("actor"),
            executed: "go_to_sector(2)".into(),
            q_cost: 0.0,
        };
        assert_eq!(shield_override(&PolicyData::new(s)), Some(&[][..]));
        let g = GptNote {
            tier: Tier::Global,
            raw: String::new(),
            stand_in: false,
            proposal: "pass".into(),
            fallback: true,
        };
        assert_eq!(shield_override(&PolicyData::new(g)), None);
    }

    #[test]
    fn notes_keep_the_trace_field_names() {
        let j = PolicyData::new(rules(true)).to_json();
        let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "executed",
                "overridden",
                "proposal",
                "raw",
                "tier",
                "violations"
            ]
        );
    }
}
