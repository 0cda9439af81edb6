//! Reading the policies' decision notes: what the GPT proposed, what the shield executed,
//! and whether that was an override.
//!
//! Notes are free-form JSON owned by each policy; this module knows the fields the LLM
//! policies write (`proposal`, `raw`, `tier`, `fallback` for `gpt_only`; `executed`,
//! `violations` and `overridden` (`gpt_rules`) or `override` (`safegpt`) behind the shield)
//! and ignores everything else, so a policy without notes simply has no markers.

use super::data::{Marker, MarkerKind};

/// Longest model reply kept in a marker, characters.
const RAW_CHARS: usize = 240;

/// One decision as the viewer understands it.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Decision {
    /// The decision the engine carried out, e.g. `move_to_customer(12)`.
    pub executed: String,
    /// `global` or `on_device`.
    pub tier: Option<String>,
    /// What the GPT proposed (`malformed` if its reply did not parse).
    pub proposal: Option<String>,
    /// The reply, shortened to [`RAW_CHARS`].
    pub raw: Option<String>,
    /// The overriding layer, if the shield replaced the proposal.
    pub layer: Option<String>,
    /// Constraints the shield found broken.
    pub violations: Vec<String>,
    /// The policy replaced an unusable reply by its own fallback (no shield involved).
    pub fallback: bool,
}

impl Decision {
    /// Reads `note` of a decision whose executed action is `executed`.
    pub(super) fn read(executed: String, note: Option<&serde_json::Value>) -> Decision {
        let Some(note) = note else {
            return Decision {
                executed,
                ..Decision::default()
            };
        };
        let text = |key: &str| note.get(key).and_then(|v| v.as_str()).map(str::to_string);
        let layer = match note.get("override") {
            Some(serde_json::Value::String(s)) => Some(s.clone()),
            _ if note.get("overridden").and_then(|v| v.as_bool()) == Some(true) => {
                Some("rule".to_string())
            }
            _ => None,
        };
        Decision {
            executed: text("executed").unwrap_or(executed),
            tier: text("tier"),
            proposal: text("proposal"),
            raw: text("raw").map(|r| shorten(&r)),
            layer,
            violations: note
                .get("violations")
                .and_then(|v| v.as_array())
                .map(|a| {
                    a.iter()
                        .filter_map(|v| v.as_str().map(str::to_string))
                        .collect()
                })
                .unwrap_or_default(),
            fallback: note.get("fallback").and_then(|v| v.as_bool()) == Some(true),
        }
    }

    /// Whether the GPT proposed it (the decision came from an LLM tier).
    pub(super) fn proposed_by_gpt(&self) -> bool {
        self.proposal.is_some()
    }

    /// The marker this decision deserves on its own (an override or a malformed reply).
    pub(super) fn marker(&self, at: Spot) -> Option<Marker> {
        if let Some(layer) = &self.layer {
            let what = if self.violations.is_empty() {
                format!("{layer} layer overrode the proposal")
            } else {
                format!(
                    "{layer} layer overrode the proposal ({})",
                    self.violations.join(", ")
                )
            };
            Some(self.to_marker(at, MarkerKind::Override, what))
        } else if self.fallback {
            let what = format!("unusable reply; fell back to {}", self.executed);
            Some(self.to_marker(at, MarkerKind::Hallucination, what))
        } else {
            None
        }
    }

    /// The marker for an incident (`what`) that followed this decision: a hallucination if
    /// the GPT's own proposal was carried out, an incident otherwise.
    pub(super) fn incident(decision: Option<&Decision>, at: Spot, what: String) -> Marker {
        match decision {
            Some(d) => {
                let kind = if d.proposed_by_gpt() && d.layer.is_none() {
                    MarkerKind::Hallucination
                } else {
                    MarkerKind::Incident
                };
                d.to_marker(at, kind, what)
            }
            None => Marker {
                t_s: at.t_s,
                drone: at.drone,
                x_m: at.x_m,
                y_m: at.y_m,
                kind: MarkerKind::Incident,
                what,
                tier: None,
                proposal: None,
                executed: None,
                layer: None,
                violations: Vec::new(),
                raw: None,
            },
        }
    }

    fn to_marker(&self, at: Spot, kind: MarkerKind, what: String) -> Marker {
        Marker {
            t_s: at.t_s,
            drone: at.drone,
            x_m: at.x_m,
            y_m: at.y_m,
            kind,
            what,
            tier: self.tier.clone(),
            proposal: self.proposal.clone(),
            executed: Some(self.executed.clone()),
            layer: self.layer.clone(),
            violations: self.violations.clone(),
            raw: self.raw.clone(),
        }
    }
}

/// Where and when a marker goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Spot {
    /// Seconds.
    pub t_s: f64,
    /// Drone index.
    pub drone: u32,
    /// Metres east.
    pub x_m: f64,
    /// Metres north.
    pub y_m: f64,
}

fn shorten(raw: &str) -> String {
    match raw.char_indices().nth(RAW_CHARS) {
        Some((cut, _)) => format!("{}…", &raw[..cut]),
        None => raw.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const SPOT: Spot = Spot {
        t_s: 1.0,
        drone: 2,
        x_m: 0.0,
        y_m: 0.0,
    };

    #[test]
    fn both_override_spellings_are_recognised() {
        let rules = json!({"proposal": "move_to_customer(3)", "executed": "return_to_base()",
            "overridden": true, "violations": ["duplicate_visit"], "tier": "on_device"});
        let learned = json!({"proposal": "idle", "executed": "go_to_sector(1)",
            "override": "critic", "violations": []});
        let d = Decision::read("x".into(), Some(&rules));
        assert_eq!(d.layer.as_deref(), Some("rule"));
        assert_eq!(d.executed, "return_to_base()");
        let m = d.marker(SPOT).unwrap();
        assert_eq!(m.kind, MarkerKind::Override);
        assert!(m.what.contains("duplicate_visit"), "{}", m.what);
        let d = Decision::read("x".into(), Some(&learned));
        assert_eq!(d.layer.as_deref(), Some("critic"));
    }

    #[test]
    fn plain_decisions_have_no_marker_and_incidents_blame_the_gpt_only_when_it_decided() {
        let ok = json!({"proposal": "move_to_customer(3)", "fallback": false, "raw": "x"});
        let d = Decision::read("move_to_customer(3)".into(), Some(&ok));
        assert!(d.marker(SPOT).is_none());
        let m = Decision::incident(Some(&d), SPOT, "duplicate visit".into());
        assert_eq!(m.kind, MarkerKind::Hallucination);
        let greedy = Decision::read("move_to_customer(3)".into(), None);
        let m = Decision::incident(Some(&greedy), SPOT, "duplicate visit".into());
        assert_eq!(m.kind, MarkerKind::Incident);
        let bad = json!({"proposal": "malformed", "fallback": true, "raw": "é".repeat(500)});
        let d = Decision::read("idle".into(), Some(&bad));
        assert_eq!(d.raw.as_ref().unwrap().chars().count(), RAW_CHARS + 1);
        assert_eq!(d.marker(SPOT).unwrap().kind, MarkerKind::Hallucination);
    }
}
