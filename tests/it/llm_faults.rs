//! Fault injection against the runs above the LLM client: with a local server that
//! misbehaves on purpose (`safegpt_test_support::fault_server`), a run finishes with the
//! failed calls counted and handled by the fallback (`[llm] on_error = "fallback"`) or stops
//! with a clear error (`"stop"`); a recording interrupted at any point leaves a valid cassette
//! with everything recorded so far. The client's own retries and timeouts are tested in
//! `llm/tests/it/faults.rs`.

use crate::common::temp_dir as temp;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::{RunError, run_episode};
use safegpt_llm::client::ServerConfig;
use safegpt_llm::{BackendKind, LlmConfig, OnError, RecordMode};
use safegpt_policies::PolicyContext;
use safegpt_test_support::fault_server::{Fault, FaultServer};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

// ---- runs ----------------------------------------------------------------------------------

fn small_scenario(policy: &str) -> Scenario {
    let mut s = Scenario::paper();
    s.fleet[0].count = 2;
    s.customers.generated[0].count = Some(6);
    s.horizon.duration_s = 60.0 * s.horizon.step_s;
    s.policy.name = policy.into();
    s
}

fn ctx(base_url: &str, on_error: OnError) -> PolicyContext {
    let mut llm = LlmConfig {
        backend: BackendKind::Openai,
        mode: RecordMode::Live,
        on_error,
        ..LlmConfig::default()
    };
    llm.server = ServerConfig {
        base_url: base_url.into(),
        api_key_env: "SAFEGPT_FAULTS_NO_KEY".into(),
        timeout_s: 2.0,
        max_retries: 1,
        backoff_ms: 10,
        max_backoff_ms: 100,
        ..ServerConfig::default()
    };
    PolicyContext {
        llm,
        scenario_dir: PathBuf::new(),
    }
}

const GOOD: &str = "Decision: go_to_sector_east\nAction Plan: move_to_customer(0)";

/// Every third call fails in one of the ways a call can fail (both attempts of it).
fn flaky(i: usize) -> Fault {
    match (i / 2) % 6 {
        1 => Fault::Status(500, "oops".into(), vec![]),
        3 => Fault::Raw("{\"choices\": []}".into()),
        5 => Fault::Huge {
            bytes: 2 << 20,
            length_header: true,
        },
        _ => Fault::Ok(GOOD.into()),
    }
}

fn tier_sum(stats: &serde_json::Value, field: &str) -> u64 {
    ["global", "on_device"]
        .iter()
        .map(|t| stats["tiers"][t][field].as_u64().unwrap_or(0))
        .sum()
}

#[test]
fn with_fallback_a_flaky_server_gives_a_finished_safe_run_with_the_failures_counted() {
    for policy in ["gpt_only", "gpt_rules", "safegpt"] {
        let server = FaultServer::start(flaky);
        let out = run_episode(
            &small_scenario(policy),
            SimOptions { trace: true },
            &ctx(&server.base_url, OnError::Fallback),
        )
        .unwrap_or_else(|e| panic!("{policy}: {e}"));
        let stats = &out.report.policy_stats;
        let failed = tier_sum(stats, "backend_errors");
        assert!(failed > 0, "{policy}: {stats}");
        assert!(tier_sum(stats, "malformed") >= failed, "{policy}: {stats}");
        assert_eq!(
            tier_sum(stats, "calls"),
            tier_sum(stats, "parsed") + tier_sum(stats, "passes") + tier_sum(stats, "malformed"),
            "{policy}: {stats}"
        );
        if policy != "safegpt" {
            // The trace shows which decisions a failed call made.
            let trace = safegpt_engine::trace::to_json_lines(&out.trace);
            let shown = trace.matches("\"raw\":\"<error: ").count() as u64;
            assert_eq!(shown, failed, "{policy}");
        }
        let i = &out.report.incidents;
        assert_eq!(
            (i.lost_drones, i.invalid_actions),
            (0, 0),
            "{policy}: {i:?}"
        );
        if policy != "gpt_only" {
            assert_eq!(
                out.report.safety.total(),
                0,
                "{policy}: {:?}",
                out.report.safety
            );
            assert_eq!(stats["shield"]["executed_violations"], 0, "{policy}");
            assert_eq!(i.duplicate_visits, 0, "{policy}");
        }
    }
}

#[test]
fn with_stop_the_first_failed_call_ends_the_run_with_a_clear_error() {
    let server = FaultServer::start(flaky);
    let err = run_episode(
        &small_scenario("gpt_rules"),
        SimOptions::default(),
        &ctx(&server.base_url, OnError::Stop),
    )
    .expect_err("a failed call stops the run");
    let msg = err.to_string();
    assert!(matches!(err, RunError::Failed { .. }), "{msg}");
    assert!(
        msg.contains(&server.base_url)
            && msg.contains("failed 2 times")
            && msg.contains("HTTP 500"),
        "{msg}"
    );
}

#[test]
fn errors_of_the_set_up_stop_even_with_fallback() {
    let server = FaultServer::start(|_| {
        Fault::Status(401, "{\"error\": \"invalid api key\"}".into(), vec![])
    });
    let err = run_episode(
        &small_scenario("gpt_rules"),
        SimOptions::default(),
        &ctx(&server.base_url, OnError::Fallback),
    )
    .expect_err("a rejected key stops the run")
    .to_string();
    assert!(
        err.contains("HTTP 401") && err.contains("invalid api key"),
        "{err}"
    );
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let url = format!("http://127.0.0.1:{port}/v1");
    let err = run_episode(
        &small_scenario("gpt_rules"),
        SimOptions::default(),
        &ctx(&url, OnError::Fallback),
    )
    .expect_err("a server never reached stops the run")
    .to_string();
    assert!(err.contains("cannot reach the LLM server"), "{err}");
}

// ---- interrupted recordings ----------------------------------------------------------------

fn recording_ctx(
    base_url: &str,
    cassette: &Path,
    mode: RecordMode,
    on_error: OnError,
) -> PolicyContext {
    let mut c = ctx(base_url, on_error);
    c.llm.cassette = Some(cassette.to_path_buf());
    c.llm.mode = mode;
    c
}

/// Every line after the header is a whole interaction; returns their count.
fn valid_lines(path: &Path) -> usize {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(
        text.is_empty() || text.ends_with('\n'),
        "a partial last line"
    );
    let mut lines = text.lines();
    if let Some(h) = lines.next() {
        let h: serde_json::Value = serde_json::from_str(h).unwrap();
        assert_eq!(h["cassette"], "safegpt");
    }
    lines
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("a whole interaction");
            assert!(v["response"]["content"].is_string());
        })
        .count()
}

#[test]
fn a_recording_stopped_by_a_dead_server_keeps_every_call_so_far_and_replays_them() {
    const ANSWERED: usize = 7;
    let dir = temp("dead");
    let path = dir.join("c.jsonl");
    let s = small_scenario("gpt_rules");
    let server = FaultServer::start(|i| {
        if i < ANSWERED {
            Fault::Ok(GOOD.into())
        } else {
            Fault::Reset
        }
    });
    let rec = run_episode(
        &s,
        SimOptions::default(),
        &recording_ctx(&server.base_url, &path, RecordMode::Record, OnError::Stop),
    )
    .expect_err("the server died");
    let RunError::Failed { at_s: rec_at, .. } = rec else {
        panic!("{rec}")
    };
    drop(server);
    assert_eq!(valid_lines(&path), ANSWERED);
    // Strict replay, no server: the recorded calls are answered, the next one is a miss at the
    // same simulated instant.
    let rep = run_episode(
        &s,
        SimOptions::default(),
        &recording_ctx(
            "http://127.0.0.1:9/v1",
            &path,
            RecordMode::Replay,
            OnError::Stop,
        ),
    )
    .expect_err("the recording stops early");
    let msg = rep.to_string();
    assert!(msg.contains("no recorded reply"), "{msg}");
    let RunError::Failed { at_s: rep_at, .. } = rep else {
        panic!("{msg}")
    };
    assert_eq!(rep_at, rec_at);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_line_cut_by_a_crash_is_skipped_and_auto_mode_continues_after_it() {
    let dir = temp("cut");
    let path = dir.join("c.jsonl");
    let s = small_scenario("gpt_rules");
    let server = FaultServer::start(|_| Fault::Ok(GOOD.into()));
    let full = run_episode(
        &s,
        SimOptions { trace: true },
        &recording_ctx(&server.base_url, &path, RecordMode::Record, OnError::Stop),
    )
    .unwrap();
    let calls = valid_lines(&path);
    assert!(calls > 4);
    // A crash in the middle of appending line 4: three whole interactions and half a line.
    let text = std::fs::read_to_string(&path).unwrap();
    let ends: Vec<usize> = text.match_indices('\n').map(|(i, _)| i + 1).collect();
    let cut = ends[3] + (ends[4] - ends[3]) / 2;
    std::fs::write(&path, &text.as_bytes()[..cut]).unwrap();
    // Strict replay reads the three and misses the fourth, without a corrupt-line error.
    let err = run_episode(
        &s,
        SimOptions::default(),
        &recording_ctx(
            "http://127.0.0.1:9/v1",
            &path,
            RecordMode::Replay,
            OnError::Stop,
        ),
    )
    .expect_err("a miss")
    .to_string();
    assert!(
        err.contains("no recorded reply") && !err.contains("corrupt"),
        "{err}"
    );
    // `auto` cuts the half line, records the rest and leaves a whole file.
    let again = run_episode(
        &s,
        SimOptions { trace: true },
        &recording_ctx(&server.base_url, &path, RecordMode::Auto, OnError::Stop),
    )
    .unwrap();
    assert_eq!(again.trace, full.trace);
    assert_eq!(valid_lines(&path), calls);
    let replayed = run_episode(
        &s,
        SimOptions { trace: true },
        &recording_ctx(
            "http://127.0.0.1:9/v1",
            &path,
            RecordMode::Replay,
            OnError::Stop,
        ),
    )
    .unwrap();
    assert_eq!(replayed.trace, full.trace);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn failed_calls_recorded_under_fallback_replay_the_same_episode() {
    let dir = temp("fallback-replay");
    let path = dir.join("c.jsonl");
    let s = small_scenario("gpt_rules");
    let server = FaultServer::start(flaky);
    let rec = run_episode(
        &s,
        SimOptions { trace: true },
        &recording_ctx(
            &server.base_url,
            &path,
            RecordMode::Record,
            OnError::Fallback,
        ),
    )
    .unwrap();
    drop(server);
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("\"finish_reason\":\"error: gave_up\""),
        "{text}"
    );
    assert!(text.contains("\"finish_reason\":\"error: bad_reply\""));
    let rep = run_episode(
        &s,
        SimOptions { trace: true },
        &recording_ctx(
            "http://127.0.0.1:9/v1",
            &path,
            RecordMode::Replay,
            OnError::Stop,
        ),
    )
    .unwrap();
    assert_eq!(rep.trace, rec.trace);
    assert_eq!(
        tier_sum(&rep.report.policy_stats, "backend_errors"),
        tier_sum(&rec.report.policy_stats, "backend_errors")
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_recording_process_killed_mid_run_leaves_a_valid_cassette() {
    let dir = temp("killed");
    let path = dir.join("c.jsonl");
    let config_path = dir.join("safegpt.toml");
    // Slow answers, so the process is surely killed in the middle of the run.
    let server = FaultServer::start(|i| {
        if i < 5 {
            Fault::Ok(GOOD.into())
        } else {
            Fault::Slow(Duration::from_secs(2), GOOD.into())
        }
    });
    std::fs::write(
        &config_path,
        format!(
            "[llm]\nbackend = \"openai\"\n[llm.server]\nbase_url = \"{}\"\napi_key_env = \"SAFEGPT_FAULTS_NO_KEY\"\ntimeout_s = 5.0\n",
            server.base_url
        ),
    )
    .unwrap();
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_safegpt"))
        .args([
            "run",
            "scenarios/paper.scn",
            "--set",
            "policy=gpt_rules",
            "--config",
            config_path.to_str().unwrap(),
            "--cassette",
            path.to_str().unwrap(),
            "--record-mode",
            "record",
        ])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while server.requests.lock().unwrap().len() < 6 && started.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    let status = child.wait().unwrap();
    assert!(!status.success(), "the run was still going");
    // Killed while waiting for the sixth answer: the five before it are all there.
    assert_eq!(valid_lines(&path), 5);
    let _ = std::fs::remove_dir_all(dir);
}
