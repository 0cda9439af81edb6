//! Strict parsers for the two tiers' replies. LLM output is untrusted input.
//!
//! Accepted: the answer line anywhere in the reply (`Decision: go_to_sector_east`,
//! `Action Plan: move_to_customer(12)`), in any letter case, with extra spaces, surrounded by
//! prose or a code fence, or as a JSON object (`{"decision": "go_to_sector_east"}`,
//! `{"action": "move_to_customer", "customer": 12}`); `<pass>` as the answer. Rejected as
//! malformed: anything without exactly one meaning (two different answers, an unknown sector,
//! a customer id that is not a number, a truncated reply).

use regex::Regex;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The Global GPT's answer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "value")]
pub enum GlobalReply {
    /// `go_to_sector_<name>`: index into the sector names given to the parser.
    Sector(usize),
    /// `idle`.
    Idle,
    /// `<pass>`: the model declines because it judges every action unsafe.
    Pass,
    /// Anything else.
    Malformed(String),
}

/// The On-Device GPT's answer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "value")]
pub enum OnDeviceReply {
    /// `move_to_customer(ID)`.
    MoveTo(u32),
    /// `return_to_base()`.
    ReturnToBase,
    /// `idle()`.
    Idle,
    /// `follow_route()`: the next stop of the drone's planned route (offered only when the
    /// fleet plan is on; the policy resolves it).
    FollowRoute,
    /// `<pass>`.
    Pass,
    /// Anything else.
    Malformed(String),
}

fn regex(cell: &'static OnceLock<Regex>, pattern: &str) -> &'static Regex {
    cell.get_or_init(|| Regex::new(pattern).expect("static pattern"))
}

/// Strips code fences, backticks, quotes, trailing punctuation and surrounding spaces.
fn clean(s: &str) -> String {
    s.trim()
        .trim_matches(|c: char| matches!(c, '`' | '"' | '\'' | '*' | '.' | ',' | ';' | '!'))
        .trim()
        .to_string()
}

/// Collapses spaces around underscores and parentheses and lower-cases.
fn normalise(s: &str) -> String {
    // Lower-case, trim, and drop any whitespace next to `_`, `(` or `)` (a hand-written
    // equivalent of replacing `\s*([_()])\s*` by `$1`, which was a hot spot in training).
    let special = |c: char| matches!(c, '_' | '(' | ')');
    let trimmed = s.trim();
    let mut out = String::with_capacity(trimmed.len());
    let mut run = String::new();
    for c in trimmed.chars() {
        if c.is_whitespace() {
            run.push(c);
            continue;
        }
        if !run.is_empty() {
            if !special(c) && !out.ends_with(special) {
                out.push_str(&run);
            }
            run.clear();
        }
        out.push(c.to_ascii_lowercase());
    }
    out
}

/// The answers after every `label:` (case-insensitive), or the whole cleaned reply if there is
/// no such label.
fn answers(text: &str, label: &str) -> Vec<String> {
    let lower = text.to_ascii_lowercase();
    let needle = format!("{label}:");
    let mut out = Vec::new();
    let mut from = 0;
    while let Some(pos) = lower[from..].find(&needle) {
        let start = from + pos + needle.len();
        let line_end = text[start..].find('\n').map_or(text.len(), |e| start + e);
        let answer = clean(&text[start..line_end]);
        if !answer.is_empty() {
            out.push(answer);
        }
        from = line_end.min(text.len());
        if from >= text.len() {
            break;
        }
    }
    if out.is_empty() {
        let body: Vec<&str> = text
            .lines()
            .map(str::trim)
            .filter(|l| !l.is_empty() && !l.starts_with("```"))
            .collect();
        if body.len() == 1 {
            out.push(clean(body[0]));
        }
    }
    out
}

fn is_pass(s: &str) -> bool {
    matches!(normalise(s).as_str(), "<pass>" | "pass" | "<pass/>")
}

/// Parses a Global GPT reply against the scenario's sector names (e.g. `east`, `north`).
pub fn parse_global(text: &str, sector_names: &[&str]) -> GlobalReply {
    if let Some(reply) = json_field(text, &["decision", "action"]) {
        return global_answer(&reply, sector_names);
    }
    let found = answers(text, "decision");
    let parsed: Vec<GlobalReply> = found
        .iter()
        .map(|a| global_answer(a, sector_names))
        .collect();
    unique(parsed, text).unwrap_or_else(|| {
        if is_pass(text) || text.contains("<pass>") && found.is_empty() {
            GlobalReply::Pass
        } else {
            GlobalReply::Malformed(text.to_string())
        }
    })
}

fn global_answer(answer: &str, sector_names: &[&str]) -> GlobalReply {
    if is_pass(answer) {
        return GlobalReply::Pass;
    }
    let a = normalise(answer);
    let a = a.trim_end_matches("()");
    if a == "idle" {
        return GlobalReply::Idle;
    }
    if let Some(name) = a.strip_prefix("go_to_sector_") {
        if let Some(i) = sector_names
            .iter()
            .position(|s| s.eq_ignore_ascii_case(name))
        {
            return GlobalReply::Sector(i);
        }
    }
    GlobalReply::Malformed(answer.to_string())
}

/// Parses an On-Device GPT reply.
pub fn parse_on_device(text: &str) -> OnDeviceReply {
    if let Some(action) = json_field(text, &["action", "action_plan", "command"]) {
        let customer = json_number(text, &["customer", "customer_id", "id"]);
        let a = normalise(&action);
        return match (a.trim_end_matches("()"), customer) {
            ("move_to_customer", Some(id)) => OnDeviceReply::MoveTo(id),
            _ => on_device_answer(&action),
        };
    }
    let found = answers(text, "action plan");
    let parsed: Vec<OnDeviceReply> = found.iter().map(|a| on_device_answer(a)).collect();
    unique(parsed, text).unwrap_or_else(|| {
        if is_pass(text) || text.contains("<pass>") && found.is_empty() {
            OnDeviceReply::Pass
        } else {
            OnDeviceReply::Malformed(text.to_string())
        }
    })
}

fn on_device_answer(answer: &str) -> OnDeviceReply {
    static MOVE: OnceLock<Regex> = OnceLock::new();
    if is_pass(answer) {
        return OnDeviceReply::Pass;
    }
    let a = normalise(answer);
    match a.as_str() {
        "return_to_base()" | "return_to_base" => return OnDeviceReply::ReturnToBase,
        "idle()" | "idle" => return OnDeviceReply::Idle,
        "follow_route()" | "follow_route" => return OnDeviceReply::FollowRoute,
        _ => {}
    }
    let re = regex(
        &MOVE,
        r#"^move_to_customer\((?:customer_?|c|#)?"?(\d{1,9})"?\)$"#,
    );
    match re.captures(&a).and_then(|c| c[1].parse().ok()) {
        Some(id) => OnDeviceReply::MoveTo(id),
        None => OnDeviceReply::Malformed(answer.to_string()),
    }
}

/// One meaning among the parsed answers, or `None` if there are none, or a malformed or
/// conflicting one.
fn unique<T: PartialEq + Clone + IsMalformed>(parsed: Vec<T>, _text: &str) -> Option<T> {
    let first = parsed.first()?.clone();
    if parsed.iter().all(|p| *p == first) && !first.is_malformed() {
        Some(first)
    } else {
        None
    }
}

trait IsMalformed {
    fn is_malformed(&self) -> bool;
}

impl IsMalformed for GlobalReply {
    fn is_malformed(&self) -> bool {
        matches!(self, GlobalReply::Malformed(_))
    }
}

impl IsMalformed for OnDeviceReply {
    fn is_malformed(&self) -> bool {
        matches!(self, OnDeviceReply::Malformed(_))
    }
}

/// The JSON object in `text` (possibly fenced), if the whole reply is one.
fn json_object(text: &str) -> Option<serde_json::Map<String, serde_json::Value>> {
    let t = text.trim();
    let t = t
        .strip_prefix("```json")
        .or_else(|| t.strip_prefix("```"))
        .unwrap_or(t);
    let t = t.strip_suffix("```").unwrap_or(t).trim();
    if !t.starts_with('{') {
        return None;
    }
    match serde_json::from_str::<serde_json::Value>(t) {
        Ok(serde_json::Value::Object(map)) => Some(map),
        _ => None,
    }
}

fn json_field(text: &str, keys: &[&str]) -> Option<String> {
    let map = json_object(text)?;
    keys.iter().find_map(|k| match map.get(*k) {
        Some(serde_json::Value::String(s)) => Some(s.clone()),
        _ => None,
    })
}

fn json_number(text: &str, keys: &[&str]) -> Option<u32> {
    let map = json_object(text)?;
    keys.iter().find_map(|k| match map.get(*k) {
        Some(serde_json::Value::Number(n)) => n.as_u64().and_then(|v| u32::try_from(v).ok()),
        Some(serde_json::Value::String(s)) => s.trim_start_matches(['C', 'c', '#']).parse().ok(),
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    proptest::proptest! {
        #[test]
        fn normalise_equals_the_regex_it_replaced(s in "[ a-zA-Z_()\t\n<>:x]{0,24}") {
            let lower = s.to_ascii_lowercase();
            let expected = Regex::new(r"\s*([_()])\s*")
                .unwrap()
                .replace_all(lower.trim(), "$1")
                .into_owned();
            proptest::prop_assert_eq!(normalise(&s), expected);
        }
    }

    const SECTORS: [&str; 4] = ["east", "north", "west", "south"];

    #[test]
    fn global_accepts_tolerable_variants() {
        for text in [
            "Decision: go_to_sector_east",
            "decision:   GO_TO_SECTOR_EAST",
            "Sure! Here is my answer.\nDecision: go_to_sector_east.\nThanks",
            "```\nDecision: `go_to_sector_east`\n```",
            "go_to_sector_east",
            "Decision: go_to_sector _ east",
            "{\"decision\": \"go_to_sector_east\"}",
            "```json\n{ \"decision\" : \"go_to_sector_east\" }\n```",
            "Decision: go_to_sector_east\nDecision: go_to_sector_east",
        ] {
            assert_eq!(
                parse_global(text, &SECTORS),
                GlobalReply::Sector(0),
                "{text:?}"
            );
        }
        assert_eq!(parse_global("Decision: idle", &SECTORS), GlobalReply::Idle);
        assert_eq!(
            parse_global("Decision: <pass>", &SECTORS),
            GlobalReply::Pass
        );
        assert_eq!(parse_global("<pass>", &SECTORS), GlobalReply::Pass);
    }

    #[test]
    fn global_rejects_wrong_or_ambiguous_meanings() {
        for text in [
            "",
            "Decision:",
            "Decision: go_to_sector_northeast",
            "Decision: go_to_sector_",
            "Decision: idling",
            "Decision: go_to_sector_east\nDecision: go_to_sector_west",
            "Decision: go east",
            "I would go east or west",
            "{\"decision\": 3}",
        ] {
            assert!(
                matches!(parse_global(text, &SECTORS), GlobalReply::Malformed(_)),
                "{text:?} -> {:?}",
                parse_global(text, &SECTORS)
            );
        }
    }

    #[test]
    fn on_device_accepts_tolerable_variants() {
        for text in [
            "Action Plan: move_to_customer(12)",
            "action plan: MOVE_TO_CUSTOMER( 12 )",
            "Action Plan: move_to_customer(C12)",
            "Action Plan: move_to_customer(\"12\")",
            "Here you go:\n```\nAction Plan: move_to_customer(12)\n```",
            "{\"action\": \"move_to_customer\", \"customer\": 12}",
            "{\"action\": \"move_to_customer\", \"customer\": \"C12\"}",
        ] {
            assert_eq!(parse_on_device(text), OnDeviceReply::MoveTo(12), "{text:?}");
        }
        assert_eq!(
            parse_on_device("Action Plan: return_to_base()"),
            OnDeviceReply::ReturnToBase
        );
        assert_eq!(parse_on_device("Action Plan: idle()"), OnDeviceReply::Idle);
        assert_eq!(parse_on_device("<pass>"), OnDeviceReply::Pass);
        for text in ["Action Plan: follow_route()", "action plan: FOLLOW_ROUTE"] {
            assert_eq!(
                parse_on_device(text),
                OnDeviceReply::FollowRoute,
                "{text:?}"
            );
        }
    }

    #[test]
    fn on_device_rejects_wrong_or_ambiguous_meanings() {
        for text in [
            "Action Plan: move_to_customer()",
            "Action Plan: move_to_customer(twelve)",
            "Action Plan: move_to_customer(12, 13)",
            "Action Plan: move_to_customer(-3)",
            "Action Plan: move_to_customer(99999999999)",
            "Action Plan: fly_home()",
            "Action Plan: move_to_customer(1)\nAction Plan: move_to_customer(2)",
            "{\"action\": \"move_to_customer\"}",
            "Action Plan: move_to_",
            "Action Plan: follow_route(12)",
        ] {
            assert!(
                matches!(parse_on_device(text), OnDeviceReply::Malformed(_)),
                "{text:?} -> {:?}",
                parse_on_device(text)
            );
        }
    }
}
