//! The paper's regime (`scenarios/paper_regime.scn`: deadlines, flight-dominated energy, a busy
//! fleet): the unshielded GPT misses deliveries, its whole 95 % interval below 100 %, and the
//! scenario's own checkpoints were trained on it.

use crate::common::root;
use safegpt_lab::compare::{CompareOptions, compare};
use safegpt_policies::PolicyContext;
use std::collections::BTreeMap;

#[test]
fn gpt_only_misses_deliveries_in_the_paper_regime() {
    let loaded = safegpt_dsl::load_file(&root().join("scenarios/paper_regime.scn"), &[])
        .unwrap_or_else(|d| panic!("{}", d.render_human()));
    let mut checkpoints = BTreeMap::new();
    checkpoints.insert(
        "safegpt".to_string(),
        root().join("checkpoints/paper_regime_safegpt.json"),
    );
    let opts = CompareOptions {
        policies: vec!["gpt_only".into(), "safegpt".into()],
        seeds: (1..=10).collect(),
        episodes: 1,
        checkpoints,
        variants: Default::default(),
    };
    let c = compare(&loaded.scenario, &PolicyContext::default(), &opts).expect("compares");
    let s = c.summaries();
    let gpt = s.iter().find(|p| p.policy == "gpt_only").unwrap();
    let upper = gpt.success_pct.mean + gpt.success_pct.ci95.unwrap();
    assert!(
        upper < 100.0,
        "gpt_only success {:.1} ± {:.1} %",
        gpt.success_pct.mean,
        gpt.success_pct.ci95.unwrap()
    );
    for r in c.runs.iter().filter(|r| r.policy == "safegpt") {
        assert_eq!(r.checkpoint_warning, None, "the regime's own checkpoint");
    }
}
