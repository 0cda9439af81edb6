//! Chat-completion requests, their canonical form and their cassette key.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

/// Which planner tier a call is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tier {
    /// The Global GPT (sector assignment).
    Global,
    /// The On-Device GPT (next stop).
    OnDevice,
}

impl Tier {
    /// `global` or `on_device`.
    pub const fn name(self) -> &'static str {
        match self {
            Tier::Global => "global",
            Tier::OnDevice => "on_device",
        }
    }
}

/// How a tier's reply is constrained.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OutputFormat {
    /// Free text, parsed by [`super::parse`].
    #[default]
    Text,
    /// A GBNF grammar in the request's `grammar` field (llama.cpp servers).
    Grammar,
    /// `response_format: {type: json_schema, json_schema: {...}}` (OpenAI).
    JsonSchema,
    /// `response_format: {type: json_object, schema: {...}}` (llama-cpp-python).
    JsonObjectSchema,
}

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Message {
    /// `system`, `user` or `assistant`.
    pub role: String,
    /// The text.
    pub content: String,
}

/// A chat-completions request: only the fields that determine the reply.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChatRequest {
    /// Model name.
    pub model: String,
    /// The conversation.
    pub messages: Vec<Message>,
    /// Sampling temperature (>= 0).
    pub temperature: f64,
    /// Most tokens in the reply.
    pub max_tokens: u32,
    /// Sampling seed (always sent when recording).
    pub seed: u64,
    /// `response_format`, if constrained.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub response_format: Option<serde_json::Value>,
    /// A GBNF grammar, if constrained that way.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub grammar: Option<String>,
}

/// SHA-256 of `bytes` as lower-case hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let digest = Sha256::digest(bytes);
    let mut s = String::with_capacity(64);
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    s
}

impl ChatRequest {
    /// Canonical JSON: keys sorted, temperature quantised to 1e-6, no insignificant spaces.
    pub fn canonical_json(&self) -> String {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(t) = v.get_mut("temperature") {
            let q = (self.temperature * 1e6).round() / 1e6;
            *t = serde_json::json!(q);
        }
        // serde_json's Map is a BTreeMap here (no `preserve_order`), so keys come out sorted.
        serde_json::to_string(&v).unwrap_or_default()
    }

    /// The cassette key: SHA-256 of the canonical JSON.
    pub fn key(&self) -> String {
        sha256_hex(self.canonical_json().as_bytes())
    }

    /// The body sent to an OpenAI-compatible server.
    pub fn wire_body(&self) -> serde_json::Value {
        let mut v = serde_json::to_value(self).unwrap_or_default();
        if let Some(map) = v.as_object_mut() {
            map.insert("stream".into(), serde_json::Value::Bool(false));
        }
        v
    }
}

/// The constraint for a Global GPT reply listing `actions` (e.g. `go_to_sector_east`, `idle`).
pub fn global_constraint(
    format: OutputFormat,
    actions: &[String],
) -> (Option<serde_json::Value>, Option<String>) {
    let schema = serde_json::json!({
        "type": "object",
        "properties": {"decision": {"type": "string", "enum": actions_with_pass(actions)}},
        "required": ["decision"],
        "additionalProperties": false,
    });
    constraint(format, schema, || {
        let alts: Vec<String> = actions_with_pass(actions)
            .iter()
            .map(|a| format!("\"{a}\""))
            .collect();
        format!("root ::= \"Decision: \" ({})", alts.join(" | "))
    })
}

/// The constraint for an On-Device GPT reply choosing among `customer_ids`; with
/// `follow_route` (the prompt offers the fleet plan's next stop) `follow_route()` is allowed
/// too. Without it the constraint is exactly what it was before the plan existed, so older
/// recordings keep their keys.
pub fn on_device_constraint(
    format: OutputFormat,
    customer_ids: &[u32],
    follow_route: bool,
) -> (Option<serde_json::Value>, Option<String>) {
    let mut actions = vec!["move_to_customer", "return_to_base", "idle", "<pass>"];
    if follow_route {
        actions.push("follow_route");
    }
    // Every property is required and `customer` may be null: OpenAI's strict structured
    // outputs refuse a schema with an optional property, and vLLM, Ollama and llama.cpp
    // accept this form too.
    let schema = serde_json::json!({
        "type": "object",
        "properties": {
            "action": {"type": "string", "enum": actions},
            "customer": {"anyOf": [{"type": "integer"}, {"type": "null"}]},
        },
        "required": ["action", "customer"],
        "additionalProperties": false,
    });
    constraint(format, schema, || {
        let ids = if customer_ids.is_empty() {
            "[0-9]+".to_string()
        } else {
            customer_ids
                .iter()
                .map(|c| format!("\"{c}\""))
                .collect::<Vec<_>>()
                .join(" | ")
        };
        let plan = if follow_route {
            " | \"follow_route()\""
        } else {
            ""
        };
        format!(
            "root ::= \"Action Plan: \" (\"move_to_customer(\" id \")\" | \"return_to_base()\" | \"idle()\" | \"<pass>\"{plan})\nid ::= {ids}"
        )
    })
}

fn actions_with_pass(actions: &[String]) -> Vec<String> {
    let mut v = actions.to_vec();
    v.push("<pass>".into());
    v
}

fn constraint(
    format: OutputFormat,
    schema: serde_json::Value,
    grammar: impl FnOnce() -> String,
) -> (Option<serde_json::Value>, Option<String>) {
    match format {
        OutputFormat::Text => (None, None),
        OutputFormat::Grammar => (None, Some(grammar())),
        OutputFormat::JsonSchema => (
            Some(serde_json::json!({
                "type": "json_schema",
                "json_schema": {"name": "reply", "strict": true, "schema": schema},
            })),
            None,
        ),
        OutputFormat::JsonObjectSchema => (
            Some(serde_json::json!({"type": "json_object", "schema": schema})),
            None,
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn req(t: f64) -> ChatRequest {
        ChatRequest {
            model: "m".into(),
            messages: vec![Message {
                role: "user".into(),
                content: "hi".into(),
            }],
            temperature: t,
            max_tokens: 32,
            seed: 42,
            response_format: None,
            grammar: None,
        }
    }

    #[test]
    fn canonical_json_is_sorted_and_stable() {
        let r = req(0.0);
        assert_eq!(
            r.canonical_json(),
            r#"{"max_tokens":32,"messages":[{"content":"hi","role":"user"}],"model":"m","seed":42,"temperature":0.0}"#
        );
        assert_eq!(r.key(), req(0.0).key());
        assert_eq!(
            req(0.1 + 0.2).key(),
            req(0.3).key(),
            "temperature quantised"
        );
        assert_ne!(req(0.5).key(), r.key());
    }

    #[test]
    fn a_changed_prompt_changes_the_key() {
        let mut r = req(0.0);
        let k = r.key();
        r.messages[0].content.push(' ');
        assert_ne!(r.key(), k);
    }

    #[test]
    fn the_plan_is_offered_only_when_the_prompt_offers_it() {
        let (_, without) = on_device_constraint(OutputFormat::Grammar, &[3, 7], false);
        assert_eq!(
            without.unwrap(),
            "root ::= \"Action Plan: \" (\"move_to_customer(\" id \")\" | \"return_to_base()\" | \"idle()\" | \"<pass>\")\nid ::= \"3\" | \"7\"",
            "recorded cassettes hold this grammar"
        );
        let (_, with) = on_device_constraint(OutputFormat::Grammar, &[3, 7], true);
        assert!(with.unwrap().contains("| \"follow_route()\")"));
        let (schema, _) = on_device_constraint(OutputFormat::JsonSchema, &[3], true);
        let actions = &schema.unwrap()["json_schema"]["schema"]["properties"]["action"]["enum"];
        assert!(
            actions
                .as_array()
                .unwrap()
                .iter()
                .any(|a| a == "follow_route")
        );
    }
}
