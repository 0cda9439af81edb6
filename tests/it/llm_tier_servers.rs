//! One server per tier (`[llm.global] base_url`, `route::TierRouter`): the Global tier's
//! calls reach its own server and the On-Device tier's the shared one, none crossing over.

use crate::common;

use common::fake_llm::FakeLlm;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::run_episode;
use safegpt_llm::{BackendKind, LlmConfig, RecordMode};
use safegpt_policies::PolicyContext;

#[test]
fn each_tier_talks_to_its_own_server() {
    let on_device = FakeLlm::start(vec![], Some("Action Plan: return_to_base()".into()), 10_000);
    let global = FakeLlm::start(vec![], Some("Decision: go_to_sector_east".into()), 10_000);
    let mut llm = LlmConfig {
        backend: BackendKind::Openai,
        mode: RecordMode::Live,
        ..LlmConfig::default()
    };
    llm.server.base_url = on_device.base_url.clone();
    llm.global.base_url = Some(global.base_url.clone());
    let ctx = PolicyContext {
        llm,
        scenario_dir: concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios").into(),
    };
    let s = safegpt_lab::load::load_scenario(
        std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/paper.scn")),
        &["policy=gpt_only".into(), "horizon=6 steps of 10 s".into()],
        &[],
        false,
    )
    .unwrap()
    .scenario;
    let report = run_episode(&s, SimOptions::default(), &ctx).unwrap().report;
    let bodies = |server: &FakeLlm| -> Vec<String> {
        server
            .received
            .lock()
            .unwrap()
            .iter()
            .map(|(_, body)| body.clone())
            .collect()
    };
    let (g, d) = (bodies(&global), bodies(&on_device));
    assert!(
        !g.is_empty() && !d.is_empty(),
        "{} global, {} on-device",
        g.len(),
        d.len()
    );
    assert!(
        g.iter()
            .all(|b| b.contains("Decision:") && !b.contains("Action Plan:"))
    );
    assert!(d.iter().all(|b| b.contains("Action Plan:")));
    let tiers = &report.policy_stats["tiers"];
    assert_eq!(
        tiers["global"]["calls"].as_u64(),
        Some(g.len() as u64),
        "{tiers}"
    );
    assert_eq!(
        tiers["on_device"]["calls"].as_u64(),
        Some(d.len() as u64),
        "{tiers}"
    );
}
