//! The LLM tiers' parameters in a scenario's `policy { }` block, typed.
//!
//! Every field is optional: an absent one keeps the run configuration's value
//! (`safegpt.toml`, or [`crate::LlmConfig::default`]). Unknown keys are refused
//! (`deny_unknown_fields`), and [`parse_all`] reports every problem of a block at once, each
//! with its path, so `safegpt check` can point at the key or value in the file.

use crate::request::OutputFormat;
use safegpt_engine::scenario::ParamProblem;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The parameters of `gpt_only`, `gpt_rules` and the GPT half of `safegpt`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LlmParams {
    /// Global GPT settings (`global { model = "gpt-4o" }`).
    pub global: Option<TierParams>,
    /// On-Device GPT settings (`on_device { model = "gpt-4o-mini" }`).
    pub on_device: Option<TierParams>,
    /// Sampling temperature of both tiers, in [0, 2]. Default 0.
    pub temperature: Option<f64>,
    /// Most tokens in a reply, both tiers, in 1..=4096. Default 48.
    pub max_tokens: Option<u32>,
    /// Sampling seed sent with every request, both tiers. Default 42.
    pub llm_seed: Option<u64>,
    /// How replies are constrained: `text`, `grammar`, `json_schema` or `json_object_schema`.
    /// Default `text`.
    pub output: Option<OutputFormat>,
    /// Template file replacing `prompts/global.j2`, relative to the scenario's folder.
    pub global_template: Option<String>,
    /// Template file replacing `prompts/on_device.j2`, relative to the scenario's folder.
    pub on_device_template: Option<String>,
    /// GPT replay-buffer entries shown in each prompt, in 0..=100. Default 5.
    pub memory: Option<usize>,
    /// Most customers listed in an On-Device prompt, in 1..=1000. Default 16.
    pub max_customers: Option<usize>,
    /// Keep a fleet route plan and offer its next stop as `follow_route()` (the learned
    /// layer and the hard layer's fallback use the same plan). Default false.
    pub follow_route: Option<bool>,
    /// The synthetic model's hallucination rates per decision.
    pub hallucination: Option<RateParams>,
    /// The synthetic model's habits ([`crate::synthetic::PlannerStyle`]).
    pub stand_in: Option<StandInParams>,
}

/// The synthetic model's habits when it does not hallucinate; absent fields keep
/// [`crate::synthetic::PlannerStyle::default`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StandInParams {
    /// Sampling temperature over plausible answers, in [0, 5]. Default 0.5.
    pub temperature: Option<f64>,
    /// Weight lost per listed position, in [0, 1). Default 0.2.
    pub position_bias: Option<f64>,
    /// Probability of repeating the last sector, in [0, 1]. Default 0.3.
    pub repeat: Option<f64>,
    /// Probability of the favourite sector, in [0, 1]. Default 0.15.
    pub sector_favouritism: Option<f64>,
    /// Probability of an early return with packages aboard, in [0, 1]. Default 0.03.
    pub premature_return: Option<f64>,
    /// Rate factor per remembered override of a kind, in [0, 1]. Default 0.5.
    pub memory_factor: Option<f64>,
    /// Probability of `follow_route()` when it is offered, in [0, 1]. Default 0.9.
    pub follow_route: Option<f64>,
    /// Weight per minute of urgency (`e^urgency` per minute sooner due), in [0, 10]. Default 0.
    pub urgency: Option<f64>,
    /// Probability of reading the prompt without its claimed and delivered marks, in [0, 1].
    /// Default 0.
    pub mark_blindness: Option<f64>,
}

/// One tier's settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TierParams {
    /// Model name (paper: `gpt-4o` for Global, `gpt-4o-mini` for On-Device).
    pub model: Option<String>,
    /// Sampling temperature of this tier, in [0, 2]; overrides the shared `temperature`.
    pub temperature: Option<f64>,
}

/// The synthetic model's hallucination rates: probabilities per decision, each in [0, 1]
/// (`5 %` in a `.scn` file is 0.05). Defaults: the paper's Table V (see
/// [`crate::synthetic::HallucinationRates`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateParams {
    /// A customer already served or claimed by another drone. Paper: 0.64 %.
    pub duplicate_visit: Option<f64>,
    /// A stop or dispatch that breaks the battery reserve. Paper: 0.24 %.
    pub battery_unsafe: Option<f64>,
    /// A customer other than the nearest. Paper: 0.08 %.
    pub inefficient_route: Option<f64>,
    /// The sector with the fewest orders instead of the most. Paper: 0.04 %.
    pub sector_imbalance: Option<f64>,
    /// A reply that does not parse. Default 0.
    pub malformed: Option<f64>,
    /// A customer whose straight leg crosses a no-fly zone. Default 0.
    pub no_fly: Option<f64>,
}

impl LlmParams {
    /// Range problems (types and unknown keys are caught by [`parse_all`]).
    pub fn range_problems(&self) -> Vec<ParamProblem> {
        let mut out = Vec::new();
        let temperature = |out: &mut Vec<ParamProblem>, path: &[&str], t: Option<f64>| {
            if let Some(t) = t.filter(|t| !(0.0..=2.0).contains(t)) {
                out.push(invalid(
                    path,
                    format!("temperature {t} is outside [0, 2]"),
                    "0 is greedy decoding; most servers accept up to 2",
                ));
            }
        };
        temperature(&mut out, &["temperature"], self.temperature);
        for (name, tier) in [("global", &self.global), ("on_device", &self.on_device)] {
            if let Some(t) = tier {
                temperature(&mut out, &[name, "temperature"], t.temperature);
            }
        }
        if let Some(m) = self.max_tokens.filter(|m| !(1..=4096).contains(m)) {
            out.push(invalid(
                &["max_tokens"],
                format!("{m} tokens is outside 1..=4096"),
                "replies are one action; 48 is the default",
            ));
        }
        if let Some(m) = self.memory.filter(|m| *m > 100) {
            out.push(invalid(
                &["memory"],
                format!("{m} entries is more than 100"),
                "each entry lengthens every prompt; 5 is the default",
            ));
        }
        if let Some(m) = self.max_customers.filter(|m| !(1..=1000).contains(m)) {
            out.push(invalid(
                &["max_customers"],
                format!("{m} customers is outside 1..=1000"),
                "16 is the default",
            ));
        }
        if let Some(st) = &self.stand_in {
            let style = crate::synthetic::PlannerStyle {
                temperature: st.temperature.unwrap_or(0.0),
                position_bias: st.position_bias.unwrap_or(0.0),
                repeat: st.repeat.unwrap_or(0.0),
                sector_favouritism: st.sector_favouritism.unwrap_or(0.0),
                premature_return: st.premature_return.unwrap_or(0.0),
                memory_factor: st.memory_factor.unwrap_or(0.0),
                follow_route: st.follow_route.unwrap_or(0.0),
                urgency: st.urgency.unwrap_or(0.0),
                mark_blindness: st.mark_blindness.unwrap_or(0.0),
            };
            for (name, v, low, high, high_in) in style.ranges() {
                let outside = v < low || v > high || (!high_in && v >= high) || v.is_nan();
                if outside {
                    let bound = if high_in { "]" } else { ")" };
                    out.push(invalid(
                        &["stand_in", name],
                        format!("{v} is outside [{low}, {high}{bound}"),
                        "see docs/llm.md for what each habit does and its default",
                    ));
                }
            }
        }
        if let Some(r) = &self.hallucination {
            for (name, rate) in r.named() {
                if let Some(p) = rate_problem(&["hallucination", name], rate) {
                    out.push(p);
                }
            }
        }
        out
    }
}

impl RateParams {
    /// Each rate with its name, in declaration order.
    pub fn named(&self) -> [(&'static str, Option<f64>); 6] {
        [
            ("duplicate_visit", self.duplicate_visit),
            ("battery_unsafe", self.battery_unsafe),
            ("inefficient_route", self.inefficient_route),
            ("sector_imbalance", self.sector_imbalance),
            ("malformed", self.malformed),
            ("no_fly", self.no_fly),
        ]
    }
}

/// A probability outside [0, 1], with a hint for the common slip of writing `20` for 20 %.
pub fn rate_problem(path: &[&str], rate: Option<f64>) -> Option<ParamProblem> {
    let r = rate?;
    if (0.0..=1.0).contains(&r) {
        return None;
    }
    let help = if r > 1.0 && r <= 100.0 && r.fract() == 0.0 {
        format!(
            "a rate lies in [0, 1], that is 0 % to 100 %: a bare {r} means {r}00 %; for {r} percent write `{r} %`"
        )
    } else {
        "a rate lies in [0, 1], that is 0 % to 100 %".to_string()
    };
    Some(invalid(path, format!("rate {r} is outside [0, 1]"), &help))
}

/// A problem with the value at `path`.
pub fn invalid(path: &[&str], message: String, help: &str) -> ParamProblem {
    ParamProblem {
        path: path.iter().map(|s| s.to_string()).collect(),
        unknown_key: false,
        message,
        help: Some(help.to_string()),
        expected: Vec::new(),
    }
}

/// Parses `params` as `T`, reporting every unknown key and wrongly typed value, not only the
/// first: after each error the offending entry is set aside and the rest parsed again.
/// Returns the parsed value when there was no problem.
pub fn parse_all<T: DeserializeOwned>(
    params: &BTreeMap<String, serde_json::Value>,
) -> Result<T, Vec<ParamProblem>> {
    match parse_each(params) {
        (Some(t), problems) if problems.is_empty() => Ok(t),
        (_, problems) => Err(problems),
    }
}

/// Like [`parse_all`], but also returns what parses once every problem's entry is removed, so
/// that the caller can check the ranges of the rest in the same run (a misspelt key and a rate
/// out of range are then both reported). `None` when even that does not parse.
pub fn parse_each<T: DeserializeOwned>(
    params: &BTreeMap<String, serde_json::Value>,
) -> (Option<T>, Vec<ParamProblem>) {
    let mut json = serde_json::Value::Object(params.clone().into_iter().collect());
    let mut problems = Vec::new();
    // Each round removes one entry, so this ends; the bound is a guard.
    for _ in 0..=count_entries(&json) {
        match serde_path_to_error::deserialize::<_, T>(&json) {
            Ok(t) => return (Some(t), problems),
            Err(e) => {
                let path = path_of(e.path());
                let message = e.inner().to_string();
                let unknown = message.starts_with("unknown field");
                let problem = ParamProblem {
                    unknown_key: unknown,
                    expected: if unknown {
                        expected_fields(&message)
                    } else {
                        Vec::new()
                    },
                    message: if unknown {
                        "unknown parameter".to_string()
                    } else {
                        plain_types(&message)
                    },
                    help: (!unknown).then(|| {
                        "docs/scn.md (section Policy) gives each parameter's type and range"
                            .to_string()
                    }),
                    path,
                };
                if !remove(&mut json, &problem.path) {
                    problems.push(problem);
                    return (None, problems);
                }
                problems.push(problem);
            }
        }
    }
    (None, problems)
}

/// serde's type names in words: "expected u32" becomes "expected a whole number".
fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, words) in [
        ("expected u32", "expected a whole number"),
        ("expected u64", "expected a whole number"),
        ("expected usize", "expected a whole number"),
        ("expected f64", "expected a number"),
        ("expected a string", "expected text in quotes"),
    ] {
        m = m.replace(rust, words);
    }
    m
}

fn count_entries(v: &serde_json::Value) -> usize {
    match v {
        serde_json::Value::Object(m) => m.len() + m.values().map(count_entries).sum::<usize>(),
        _ => 0,
    }
}

fn path_of(p: &serde_path_to_error::Path) -> Vec<String> {
    p.iter()
        .map(|s| match s {
            serde_path_to_error::Segment::Map { key } => key.clone(),
            serde_path_to_error::Segment::Seq { index } => index.to_string(),
            other => other.to_string(),
        })
        .collect()
}

/// Removes the entry at `path`; false when there is none (nothing more can be learned).
fn remove(json: &mut serde_json::Value, path: &[String]) -> bool {
    let Some((last, parents)) = path.split_last() else {
        return false;
    };
    let mut at = json;
    for p in parents {
        match at.get_mut(p.as_str()) {
            Some(next) => at = next,
            None => return false,
        }
    }
    at.as_object_mut()
        .is_some_and(|m| m.remove(last.as_str()).is_some())
}

/// The field names serde lists in "unknown field `x`, expected one of `a`, `b`".
fn expected_fields(message: &str) -> Vec<String> {
    let Some((_, rest)) = message.split_once("expected") else {
        return Vec::new();
    };
    rest.split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn params(v: serde_json::Value) -> BTreeMap<String, serde_json::Value> {
        serde_json::from_value(v).unwrap()
    }

    #[test]
    fn every_unknown_key_is_reported_with_its_path_and_the_keys_expected() {
        let p = params(json!({
            "temprature": 0,
            "hallucination": {"duplicate_visist": 0.05, "malformed": 0.1},
            "max_tokens": "many",
        }));
        let problems = parse_all::<LlmParams>(&p).unwrap_err();
        let paths: Vec<String> = problems.iter().map(|p| p.dotted()).collect();
        assert_eq!(
            paths,
            ["hallucination.duplicate_visist", "max_tokens", "temprature"]
        );
        assert!(problems[0].unknown_key);
        assert!(
            problems[0]
                .expected
                .contains(&"duplicate_visit".to_string())
        );
        assert!(!problems[1].unknown_key);
        assert!(problems[2].expected.contains(&"temperature".to_string()));
    }

    #[test]
    fn a_clean_block_parses_and_ranges_are_checked() {
        let p = params(json!({"temperature": 3, "hallucination": {"battery_unsafe": 20}}));
        let parsed = parse_all::<LlmParams>(&p).unwrap();
        let problems = parsed.range_problems();
        assert_eq!(problems.len(), 2);
        assert_eq!(problems[1].dotted(), "hallucination.battery_unsafe");
        assert!(problems[1].help.as_deref().unwrap().contains("20 %"));
    }
}
