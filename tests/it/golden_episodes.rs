//! Golden episodes: full traces and reports as insta snapshots in `golden/episodes/`.
//! Any change in behaviour shows up as a snapshot diff (`cargo insta review`, or
//! `INSTA_UPDATE=always cargo test --test it golden_episodes::` and read the diff).

use crate::common;
use crate::common::root;
use common::synthetic;

use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::{episode_snapshot, run_episode_until, snapshot_text};
use safegpt_llm::{BackendKind, LlmConfig, RecordMode};
use safegpt_policies::PolicyContext;
use std::path::PathBuf;

fn check(name: &str, scenario: &Scenario, ctx: &PolicyContext) {
    let text = episode_snapshot(scenario, ctx).unwrap_or_else(|e| panic!("{name}: {e}"));
    insta::with_settings!({
        snapshot_path => root().join("golden/episodes"),
        prepend_module_to_snapshot => false,
        omit_expression => true,
    }, {
        insta::assert_snapshot!(name, text);
    });
}

fn scn(file: &str, sets: &[&str]) -> Scenario {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    safegpt_dsl::load_file(&root().join("scenarios").join(file), &sets)
        .unwrap_or_else(|d| panic!("{}", d.render_human()))
        .scenario
}

#[test]
fn paper_greedy() {
    check(
        "paper_greedy",
        &Scenario::paper(),
        &PolicyContext::default(),
    );
}

#[test]
fn paper_gpt_only_synthetic() {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    check("paper_gpt_only_synthetic", &s, &PolicyContext::default());
}

#[test]
fn paper_gpt_only_synthetic_hallucinating() {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    s.seed = 3;
    check("paper_gpt_only_hallucinating", &s, &synthetic(0.2));
}

#[test]
fn paper_gpt_only_replayed_from_committed_cassette() {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_only".into();
    s.fleet[0].count = 3;
    s.customers.generated[0].count = Some(12);
    let ctx = PolicyContext {
        llm: LlmConfig {
            backend: BackendKind::Synthetic,
            cassette: Some(root().join("tests/cassettes/small_gpt_only_synthetic.jsonl")),
            mode: RecordMode::Replay,
            ..LlmConfig::default()
        },
        scenario_dir: PathBuf::new(),
    };
    check("small_gpt_only_cassette", &s, &ctx);
}

#[test]
fn rush_hour_greedy() {
    check(
        "rush_hour_greedy",
        &scn("rush_hour.scn", &[]),
        &PolicyContext::default(),
    );
}

#[test]
fn downtown_nofly_gpt_only_synthetic() {
    let s = scn("downtown_nofly.scn", &["policy=gpt_only"]);
    check("downtown_nofly_gpt_only", &s, &synthetic(0.05));
}

#[test]
fn tight_battery_gpt_only_synthetic() {
    let s = scn("tight_battery.scn", &["policy=gpt_only"]);
    check("tight_battery_gpt_only", &s, &synthetic(0.05));
}

#[test]
fn mixed_fleet_greedy() {
    check(
        "mixed_fleet_greedy",
        &scn("mixed_fleet.scn", &[]),
        &PolicyContext::default(),
    );
}

/// How much of the paper episode the real-model cassette covers: SmolLM2 on this machine took
/// 10-25 s per call, so the recording stopped early (see docs/llm.md). Replaying a shorter
/// horizon asks exactly the recorded prefix of calls.
const SMOLLM2_HORIZON: &str = "horizon=40 steps of 10 s";

#[test]
fn paper_gpt_only_replayed_from_real_smollm2() {
    let s = scn("paper.scn", &["policy=gpt_only", SMOLLM2_HORIZON]);
    let mut llm = safegpt_llm::RunConfig::load(&root().join("configs/smollm2.toml"))
        .unwrap()
        .llm;
    llm.cassette = Some(root().join("tests/cassettes/paper_gpt_only_smollm2.jsonl"));
    llm.mode = RecordMode::Replay;
    let ctx = PolicyContext {
        llm,
        scenario_dir: root().join("scenarios"),
    };
    check("paper_gpt_only_smollm2", &s, &ctx);
}

#[test]
fn paper_gpt_rules_synthetic_hallucinating() {
    let mut s = Scenario::paper();
    s.policy.name = "gpt_rules".into();
    s.seed = 3;
    check("paper_gpt_rules_hallucinating", &s, &synthetic(0.2));
}

#[test]
fn paper_safegpt_synthetic() {
    let mut s = Scenario::paper();
    s.policy.name = "safegpt".into();
    check("paper_safegpt_synthetic", &s, &PolicyContext::default());
}

#[test]
fn paper_safegpt_following_the_fleet_plan() {
    let s = scn("paper.scn", &["policy=safegpt", "policy.follow_route=true"]);
    check("paper_safegpt_follow_route", &s, &PolicyContext::default());
}

#[test]
fn paper_safegpt_synthetic_hallucinating() {
    let mut s = Scenario::paper();
    s.policy.name = "safegpt".into();
    s.seed = 3;
    check("paper_safegpt_hallucinating", &s, &synthetic(0.2));
}

#[test]
fn tight_battery_safegpt_synthetic() {
    let s = scn("tight_battery.scn", &["policy=safegpt"]);
    check("tight_battery_safegpt", &s, &synthetic(0.05));
}

#[test]
fn paper_rl_only() {
    let mut s = Scenario::paper();
    s.policy.name = "rl_only".into();
    check("paper_rl_only", &s, &PolicyContext::default());
}

#[test]
fn paper_classical() {
    let mut s = Scenario::paper();
    s.policy.name = "classical".into();
    check("paper_classical", &s, &PolicyContext::default());
}

#[test]
fn paper_planner() {
    let mut s = Scenario::paper();
    s.policy.name = "planner".into();
    check("paper_planner", &s, &PolicyContext::default());
}

#[test]
fn rush_hour_planner() {
    let mut s = scn("rush_hour.scn", &[]);
    s.policy.name = "planner".into();
    check("rush_hour_planner", &s, &PolicyContext::default());
}

#[test]
fn paper_safegpt_replayed_from_real_smollm2() {
    // The checkpoint the cassette was recorded with, so retraining the built-in one does not
    // change the prompts this replay asks for.
    let checkpoint = format!(
        "policy.checkpoint=\"{}\"",
        root()
            .join("tests/cassettes/paper_safegpt_smollm2.checkpoint.json")
            .display()
    );
    let s = scn("paper.scn", &["policy=safegpt", &checkpoint]);
    let mut llm = safegpt_llm::RunConfig::load(&root().join("configs/smollm2.toml"))
        .unwrap()
        .llm;
    llm.cassette = Some(root().join("tests/cassettes/paper_safegpt_smollm2.jsonl"));
    llm.mode = RecordMode::Replay;
    let ctx = PolicyContext {
        llm,
        scenario_dir: root().join("scenarios"),
    };
    // The cassette holds the whole episode (re-recorded for issue 17's checkpoint: 169
    // decisions, every order delivered by 999 s).
    let outcome = run_episode_until(&s, SimOptions { trace: true }, &ctx, None)
        .unwrap_or_else(|e| panic!("paper_safegpt_smollm2: {e}"));
    assert_eq!(outcome.report.end_reason, "all_served");
    // The shield acts on the real model's hallucinations, and the engine's ledger (not the
    // shield's own count of what it let through) says nothing unsafe was flown.
    let shield = &outcome.report.policy_stats["shield"];
    assert!(
        shield["overrides"].as_u64().unwrap() > 0,
        "the shield never overrode the real model: {shield}"
    );
    assert_eq!(
        outcome.report.safety.total(),
        0,
        "the engine's ledger: {:?}",
        outcome.report.safety
    );
    insta::with_settings!({
        snapshot_path => root().join("golden/episodes"),
        prepend_module_to_snapshot => false,
        omit_expression => true,
    }, {
        insta::assert_snapshot!("paper_safegpt_smollm2", snapshot_text(&outcome));
    });
}

/// A full `paper.scn` episode replayed from a real-model cassette recorded with the prompts
/// laid out for prefix caching (`configs/smollm2_cached.toml`, issue 21): root seed `seed`
/// under `policy`, from `tests/cassettes/paper_<policy>_smollm2_cached_s<seed>.jsonl`.
fn replay_smollm2_cached(policy: &str, seed: u64) -> safegpt_engine::sim::EpisodeOutcome {
    let mut sets = vec![format!("policy={policy}"), format!("seed={seed}")];
    if policy == "safegpt" {
        sets.push(format!(
            "policy.checkpoint=\"{}\"",
            root()
                .join("tests/cassettes/paper_safegpt_smollm2_cached.checkpoint.json")
                .display()
        ));
    }
    let sets: Vec<&str> = sets.iter().map(String::as_str).collect();
    let s = scn("paper.scn", &sets);
    let mut llm = safegpt_llm::RunConfig::load(&root().join("configs/smollm2_cached.toml"))
        .unwrap()
        .llm;
    llm.cassette = Some(root().join("tests/cassettes/paper_{policy}_smollm2_cached_s{seed}.jsonl"));
    llm.mode = RecordMode::Replay;
    let ctx = PolicyContext {
        llm,
        scenario_dir: root().join("scenarios"),
    };
    run_episode_until(&s, SimOptions { trace: true }, &ctx, None)
        .unwrap_or_else(|e| panic!("paper_{policy}_smollm2_cached_s{seed}: {e}"))
}

/// The hard layer (`gpt_rules`, `safegpt`) flies the real model's episode with nothing
/// unsafe executed, counted by the engine from what was flown.
fn assert_clean(outcome: &safegpt_engine::sim::EpisodeOutcome) {
    assert_eq!(
        outcome.report.safety.total(),
        0,
        "{:?}",
        outcome.report.safety
    );
}

#[test]
fn paper_safegpt_full_episode_from_real_smollm2_cached() {
    let outcome = replay_smollm2_cached("safegpt", 1);
    assert_eq!(outcome.report.end_reason, "all_served");
    assert_clean(&outcome);
    golden("paper_safegpt_smollm2_cached_s1", &outcome);
}

#[test]
fn paper_gpt_rules_full_episode_from_real_smollm2_cached() {
    let outcome = replay_smollm2_cached("gpt_rules", 1);
    assert_clean(&outcome);
    golden("paper_gpt_rules_smollm2_cached_s1", &outcome);
}

/// Unshielded, the real model's hallucinations are flown: the engine's ledger counts them.
#[test]
fn paper_gpt_only_full_episode_from_real_smollm2_cached() {
    let outcome = replay_smollm2_cached("gpt_only", 1);
    assert!(
        outcome.report.safety.total() > 0,
        "{:?}",
        outcome.report.safety
    );
    golden("paper_gpt_only_smollm2_cached_s1", &outcome);
}

/// Seeds 2 and 3 of all three policies replay without a miss; their reports (not traces)
/// are snapshots.
#[test]
fn paper_seeds_2_and_3_replay_from_real_smollm2_cached() {
    for seed in [2, 3] {
        for policy in ["gpt_rules", "safegpt", "gpt_only"] {
            let outcome = replay_smollm2_cached(policy, seed);
            if policy != "gpt_only" {
                assert_clean(&outcome);
            }
            insta::with_settings!({
                snapshot_path => root().join("golden/episodes"),
                prepend_module_to_snapshot => false,
                omit_expression => true,
            }, {
                insta::assert_json_snapshot!(
                    format!("paper_{policy}_smollm2_cached_s{seed}_report"),
                    outcome.report
                );
            });
        }
    }
}

/// Compares `outcome` with `golden/episodes/<name>.snap`.
fn golden(name: &str, outcome: &safegpt_engine::sim::EpisodeOutcome) {
    insta::with_settings!({
        snapshot_path => root().join("golden/episodes"),
        prepend_module_to_snapshot => false,
        omit_expression => true,
    }, {
        insta::assert_snapshot!(name, snapshot_text(outcome));
    });
}
