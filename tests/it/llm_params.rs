//! Scenario policy parameters reach the LLM configuration; unknown ones are refused.

use safegpt_llm::LlmConfig;
use std::path::Path;

#[test]
fn the_documented_policy_block_is_accepted() {
    let docs = std::fs::read_to_string("docs/scn.md").unwrap();
    let block = docs
        .split("```scn\n")
        .find(|b| b.contains("name = gpt_only"))
        .and_then(|b| b.split("```").next())
        .expect("the gpt_only example in docs/scn.md");
    let paper = std::fs::read_to_string("scenarios/paper.scn").unwrap();
    let start = paper.find("policy {").unwrap();
    let end = start + paper[start..].find("\n}\n").unwrap() + 3;
    let text = format!("{}{}{}", &paper[..start], block, &paper[end..]);
    let loaded = safegpt_dsl::load_str("scenarios/paper.scn", &text, &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    let mut cfg = LlmConfig::default();
    cfg.apply_policy_params(&loaded.scenario.policy.params, Path::new("scenarios"))
        .unwrap();
    assert_eq!(cfg.global.model, "gpt-4o");
    assert_eq!(cfg.on_device.model, "gpt-4o-mini");
    assert!((cfg.synthetic.duplicate_visit - 0.0064).abs() < 1e-12);
    assert!((cfg.synthetic.battery_unsafe - 0.0024).abs() < 1e-12);
}

#[test]
fn unknown_parameters_are_refused_with_the_list() {
    let mut params = std::collections::BTreeMap::new();
    params.insert("strategic_model".to_string(), serde_json::json!("gpt-4o"));
    let err = LlmConfig::default()
        .apply_policy_params(&params, Path::new("."))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("strategic_model")
            && err.contains("`global`")
            && err.contains("`hallucination`"),
        "{err}"
    );
}
