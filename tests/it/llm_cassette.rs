//! Cassettes: record, replay, misses, corruption, secrets; gpt_only end to end.

use crate::common;
use crate::common::temp_dir as temp;

use common::fake_llm::{FakeLlm, completion_body};
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::{RunError, run_episode};
use safegpt_llm::{BackendKind, LlmConfig, RecordMode};
use safegpt_policies::PolicyContext;
use std::path::PathBuf;

fn small_gpt_scenario() -> Scenario {
    let mut s = Scenario::paper();
    s.fleet[0].count = 2;
    s.customers.generated[0].count = Some(6);
    s.policy.name = "gpt_only".into();
    s
}

fn ctx(
    backend: BackendKind,
    cassette: Option<PathBuf>,
    mode: RecordMode,
    base_url: &str,
) -> PolicyContext {
    let mut llm = LlmConfig {
        backend,
        cassette,
        mode,
        ..LlmConfig::default()
    };
    llm.server.base_url = base_url.into();
    llm.server.api_key_env = "SAFEGPT_SENTINEL_KEY".into();
    llm.server.max_retries = 0;
    llm.server.timeout_s = 5.0;
    PolicyContext {
        llm,
        scenario_dir: PathBuf::new(),
    }
}

/// A fake model that always answers sensibly enough to finish: go east, then return.
fn scripted_server(limit: usize) -> FakeLlm {
    FakeLlm::start(
        Vec::new(),
        Some("Decision: go_to_sector_east\nAction Plan: return_to_base()".into()),
        limit,
    )
}

#[test]
fn synthetic_record_then_strict_replay_gives_the_same_episode() {
    let dir = temp("synthetic");
    let path = dir.join("c.jsonl");
    let s = small_gpt_scenario();
    let rec = run_episode(
        &s,
        SimOptions { trace: true },
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Record,
            "",
        ),
    )
    .unwrap();
    let rep = run_episode(
        &s,
        SimOptions { trace: true },
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Replay,
            "",
        ),
    )
    .unwrap();
    assert_eq!(rec.trace, rep.trace);
    assert_eq!(rec.report.delivered, rep.report.delivered);
    // Stable layout: a header, then one line per call in call order.
    let text = std::fs::read_to_string(&path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].contains("\"cassette\":\"safegpt\""));
    let ns: Vec<u64> = lines[1..]
        .iter()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["n"]
                .as_u64()
                .unwrap()
        })
        .collect();
    assert!(ns.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(ns.len() as u64, rec.report.decisions);
    // The report counts what this run recorded, read after the episode's end has flushed the
    // file (the flush empties the buffer of fresh interactions, not the count).
    let recorded_now = |r: &safegpt_engine::sim::EpisodeOutcome| {
        r.report.policy_stats["backend_stats"]["recorded_now"].as_u64()
    };
    assert_eq!(recorded_now(&rec), Some(ns.len() as u64));
    assert_eq!(recorded_now(&rep), Some(0));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_miss_in_strict_replay_names_the_request_and_the_nearest_recording() {
    let dir = temp("miss");
    let path = dir.join("c.jsonl");
    let s = small_gpt_scenario();
    run_episode(
        &s,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Record,
            "",
        ),
    )
    .unwrap();
    let mut other = s.clone();
    other.seed = 99;
    let err = run_episode(
        &other,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Replay,
            "",
        ),
    )
    .expect_err("a miss");
    let msg = err.to_string();
    assert!(matches!(err, RunError::Failed { .. }));
    assert!(
        msg.contains("no recorded reply")
            && msg.contains("Nearest recorded")
            && msg.contains("wanted:"),
        "{msg}"
    );
    // auto mode fills the gap and keeps what was there.
    let before = std::fs::read_to_string(&path).unwrap().lines().count();
    run_episode(
        &other,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Auto,
            "",
        ),
    )
    .unwrap();
    let after = std::fs::read_to_string(&path).unwrap().lines().count();
    assert!(after > before);
    run_episode(
        &other,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Replay,
            "",
        ),
    )
    .unwrap();
    run_episode(
        &s,
        SimOptions::default(),
        &ctx(BackendKind::Synthetic, Some(path), RecordMode::Replay, ""),
    )
    .unwrap();
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_corrupt_line_is_reported_with_its_number_and_nothing_is_lost() {
    let dir = temp("corrupt");
    let path = dir.join("c.jsonl");
    let s = small_gpt_scenario();
    run_episode(
        &s,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Record,
            "",
        ),
    )
    .unwrap();
    let good = std::fs::read_to_string(&path).unwrap();
    let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
    lines[3] = lines[3][..lines[3].len() / 2].to_string();
    let broken = lines.join("\n") + "\n";
    std::fs::write(&path, &broken).unwrap();
    let err = run_episode(
        &s,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Replay,
            "",
        ),
    )
    .expect_err("an error")
    .to_string();
    assert!(err.contains("line 4") && err.contains("corrupt"), "{err}");
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        broken,
        "the file was not touched"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn api_keys_never_reach_cassettes_traces_or_reports() {
    const SENTINEL: &str = "sk-SENTINEL-7f3a9c-do-not-leak";
    // SAFETY: set before any thread of this test reads the environment; no other test uses
    // this variable.
    unsafe { std::env::set_var("SAFEGPT_SENTINEL_KEY", SENTINEL) };
    let server = scripted_server(400);
    let dir = temp("secret");
    let path = dir.join("c.jsonl");
    let s = small_gpt_scenario();
    let out = run_episode(
        &s,
        SimOptions { trace: true },
        &ctx(
            BackendKind::Openai,
            Some(path.clone()),
            RecordMode::Record,
            &server.base_url,
        ),
    )
    .unwrap();
    let received = server.received.lock().unwrap().clone();
    assert!(!received.is_empty());
    assert!(
        received[0].0.contains(&format!("Bearer {SENTINEL}")),
        "the key was sent to the server"
    );
    let cassette = std::fs::read_to_string(&path).unwrap();
    let trace = safegpt_engine::trace::to_json_lines(&out.trace);
    let report = serde_json::to_string(&out.report).unwrap();
    let snapshot = safegpt_lab::run::snapshot_text(&out);
    for (what, text) in [
        ("cassette", &cassette),
        ("trace", &trace),
        ("report", &report),
        ("snapshot", &snapshot),
    ] {
        assert!(!text.contains("SENTINEL"), "the key leaked into the {what}");
        assert!(
            !text.to_lowercase().contains("authorization"),
            "a header leaked into the {what}"
        );
    }
    // The recorded episode replays offline, with no server.
    let rep = run_episode(
        &s,
        SimOptions { trace: true },
        &ctx(
            BackendKind::Openai,
            Some(path),
            RecordMode::Replay,
            "http://127.0.0.1:9/v1",
        ),
    )
    .unwrap();
    assert_eq!(rep.trace, out.trace);
    let _ = std::fs::remove_dir_all(dir);
    let _ = completion_body;
}

#[test]
fn an_unreachable_server_stops_the_run_with_a_clear_error() {
    let s = small_gpt_scenario();
    let err = run_episode(
        &s,
        SimOptions::default(),
        &ctx(
            BackendKind::Openai,
            None,
            RecordMode::Live,
            "http://127.0.0.1:9/v1",
        ),
    )
    .expect_err("an error")
    .to_string();
    assert!(
        err.contains("cannot reach the LLM server at http://127.0.0.1:9/v1"),
        "{err}"
    );
}

#[test]
fn a_miss_with_the_stand_in_is_answered_counted_and_marked_and_strict_still_fails() {
    use safegpt_engine::trace::to_json_lines;
    use safegpt_llm::OnCassetteMiss;
    let dir = temp("stand_in_miss");
    let path = dir.join("c.jsonl");
    let s = small_gpt_scenario();
    let replay = |miss: OnCassetteMiss| {
        let mut c = ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Replay,
            "",
        );
        c.llm.on_cassette_miss = miss;
        c
    };
    run_episode(
        &s,
        SimOptions::default(),
        &ctx(
            BackendKind::Synthetic,
            Some(path.clone()),
            RecordMode::Record,
            "",
        ),
    )
    .unwrap();
    let recorded = std::fs::read(&path).unwrap();
    let mut other = s.clone();
    other.seed = 99;
    // Strict replay (the default) stops at the first miss.
    assert_eq!(
        LlmConfig::default().on_cassette_miss,
        OnCassetteMiss::Strict
    );
    let err = run_episode(
        &other,
        SimOptions::default(),
        &replay(OnCassetteMiss::Strict),
    )
    .expect_err("a miss");
    assert!(err.to_string().contains("no recorded reply"), "{err}");
    // With the stand-in the episode finishes; each answer it gave is counted and marked.
    let run = || {
        run_episode(
            &other,
            SimOptions { trace: true },
            &replay(OnCassetteMiss::StandIn),
        )
        .unwrap()
    };
    let a = run();
    let stats = &a.report.policy_stats["backend_stats"];
    let answers = stats["stand_in_answers"].as_u64().unwrap();
    assert!(answers > 0, "{stats}");
    assert!(answers <= stats["calls"].as_u64().unwrap(), "{stats}");
    assert!(
        a.report.policy_stats["backend"]
            .as_str()
            .unwrap()
            .ends_with("replay+stand_in"),
        "{}",
        a.report.policy_stats["backend"]
    );
    let lines = to_json_lines(&a.trace);
    let marked = lines.matches("\"stand_in\":true").count() as u64;
    assert!(marked > 0 && marked <= answers, "{marked} of {answers}");
    // The same seed gives the same episode, and nothing is written to the cassette.
    assert_eq!(to_json_lines(&run().trace), lines);
    assert_eq!(std::fs::read(&path).unwrap(), recorded);
    // Where the cassette holds every reply, the stand-in answers none and the episode is
    // strict replay's.
    let strict = run_episode(
        &s,
        SimOptions { trace: true },
        &replay(OnCassetteMiss::Strict),
    )
    .unwrap();
    let full = run_episode(
        &s,
        SimOptions { trace: true },
        &replay(OnCassetteMiss::StandIn),
    )
    .unwrap();
    assert_eq!(
        full.report.policy_stats["backend_stats"]["stand_in_answers"],
        0
    );
    assert_eq!(to_json_lines(&full.trace), to_json_lines(&strict.trace));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_cli_answers_a_real_model_cassettes_misses_with_the_fitted_stand_in() {
    use crate::common::{ok, safegpt};
    let args = |extra: &[&'static str]| {
        let mut a = vec![
            "run",
            "scenarios/paper.scn",
            "--set",
            "policy=gpt_only",
            "--cassette",
            "tests/cassettes/paper_gpt_only_smollm2_cached_s1.jsonl",
            "--config",
            "configs/smollm2_cached.toml",
            "--seed",
            "2",
            "--format",
            "json",
        ];
        a.extend_from_slice(extra);
        a
    };
    // Seed 2 was not recorded: strict replay (the default) stops at the first miss.
    let out = safegpt(&args(&[]));
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("no recorded reply"));
    let out = safegpt(&args(&[
        "--on-cassette-miss",
        "stand_in",
        "--stand-in",
        "configs/smollm2_profile.toml",
    ]));
    let report: serde_json::Value = serde_json::from_str(&ok(&out)).unwrap();
    let answers = report["policy_stats"]["backend_stats"]["stand_in_answers"]
        .as_u64()
        .unwrap();
    assert!(answers > 0, "{}", report["policy_stats"]);
}
