//! Fault injection against the LLM client and the runs above it: a local server on 127.0.0.1
//! that misbehaves on purpose (429 with `Retry-After`, 5xx, resets, stalled and truncated
//! bodies, invalid JSON, an empty choice list, a 10 MB body). The client retries within its
//! bounds and times out; a run then finishes with the failed calls counted and handled by
//! the fallback (`[llm] on_error = "fallback"`) or stops with a clear error (`"stop"`); a
//! recording interrupted at any point leaves a valid cassette with everything recorded so
//! far. `llm/tests/it/client.rs` has the basic client cases this file does not repeat.

use crate::common::temp_dir as temp;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_lab::run::{RunError, run_episode};
use safegpt_llm::client::{OpenAiClient, ServerConfig};
use safegpt_llm::request::{ChatRequest, Message};
use safegpt_llm::{BackendKind, LlmConfig, LlmError, OnError, RecordMode};
use safegpt_policies::PolicyContext;
use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// What the server does with one connection.
#[derive(Clone, Debug)]
enum Fault {
    /// A chat completion answering this text.
    Ok(String),
    /// A status, a body and extra headers.
    Status(u16, String, Vec<(&'static str, String)>),
    /// Close without reading the request or answering (a reset).
    Reset,
    /// Send the headers and half the body, then stall for this long.
    StallMidBody(Duration),
    /// Promise a body, send half of it and close.
    Truncated,
    /// A 200 with this raw body.
    Raw(String),
    /// A 200 with a body of this many bytes, with or without `Content-Length`.
    Huge { bytes: usize, length_header: bool },
    /// Read the request, wait this long, then answer with this text.
    Slow(Duration, String),
}

fn completion_body(content: &str) -> String {
    serde_json::json!({
        "id": "chatcmpl-1", "object": "chat.completion", "created": 1,
        "choices": [{"index": 0, "message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 100, "completion_tokens": 7, "total_tokens": 107},
    })
    .to_string()
}

/// A misbehaving server: connection `i` gets `plan(i)`. Every connection is served on its
/// own thread, so a stalled one does not hold up the next. Stops when dropped.
struct FaultServer {
    base_url: String,
    /// Connections accepted so far.
    connections: Arc<AtomicUsize>,
    /// Request bodies read, in order of arrival.
    requests: Arc<Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<()>>,
}

impl FaultServer {
    fn start(plan: impl Fn(usize) -> Fault + Send + Sync + 'static) -> FaultServer {
        let listener = TcpListener::bind("127.0.0.1:0").expect("bind loopback");
        listener.set_nonblocking(true).unwrap();
        let port = listener.local_addr().unwrap().port();
        let connections = Arc::new(AtomicUsize::new(0));
        let requests = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (count, log, halt) = (connections.clone(), requests.clone(), stop.clone());
        let plan = Arc::new(plan);
        let handle = std::thread::spawn(move || {
            while !halt.load(Ordering::Relaxed) {
                let stream = match listener.accept() {
                    Ok((s, _)) => s,
                    Err(_) => {
                        std::thread::sleep(Duration::from_millis(2));
                        continue;
                    }
                };
                let i = count.fetch_add(1, Ordering::SeqCst);
                let fault = plan(i);
                let log = log.clone();
                std::thread::spawn(move || serve(stream, fault, &log));
            }
        });
        FaultServer {
            base_url: format!("http://127.0.0.1:{port}/v1"),
            connections,
            requests,
            stop,
            handle: Some(handle),
        }
    }

    fn connections(&self) -> usize {
        self.connections.load(Ordering::SeqCst)
    }
}

impl Drop for FaultServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn read_request(stream: &TcpStream) -> Option<String> {
    let mut reader = BufReader::new(stream.try_clone().ok()?);
    let mut length = 0usize;
    loop {
        let mut line = String::new();
        if reader.read_line(&mut line).ok()? == 0 || line == "\r\n" {
            break;
        }
        if let Some(v) = line.to_ascii_lowercase().strip_prefix("content-length:") {
            length = v.trim().parse().unwrap_or(0);
        }
    }
    let mut body = vec![0; length];
    reader.read_exact(&mut body).ok()?;
    Some(String::from_utf8_lossy(&body).into_owned())
}

fn head(status: u16, length: Option<usize>, extra: &[(&str, String)]) -> String {
    let mut h =
        format!("HTTP/1.1 {status} X\r\nContent-Type: application/json\r\nConnection: close\r\n");
    if let Some(n) = length {
        h.push_str(&format!("Content-Length: {n}\r\n"));
    }
    for (k, v) in extra {
        h.push_str(&format!("{k}: {v}\r\n"));
    }
    h.push_str("\r\n");
    h
}

fn serve(mut stream: TcpStream, fault: Fault, log: &Mutex<Vec<String>>) {
    let _ = stream.set_nonblocking(false);
    let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
    if matches!(fault, Fault::Reset) {
        // Closing with the request unread makes the kernel answer with a reset.
        return;
    }
    let Some(body) = read_request(&stream) else {
        return;
    };
    log.lock().unwrap().push(body);
    let send = |stream: &mut TcpStream, status: u16, body: &str, extra: &[(&str, String)]| {
        let _ = stream.write_all(head(status, Some(body.len()), extra).as_bytes());
        let _ = stream.write_all(body.as_bytes());
    };
    match fault {
        Fault::Ok(content) => send(&mut stream, 200, &completion_body(&content), &[]),
        Fault::Slow(d, content) => {
            std::thread::sleep(d);
            send(&mut stream, 200, &completion_body(&content), &[]);
        }
        Fault::Status(code, body, extra) => send(&mut stream, code, &body, &extra),
        Fault::Raw(body) => send(&mut stream, 200, &body, &[]),
        Fault::Reset => {}
        Fault::StallMidBody(d) => {
            let body = completion_body("Decision: idle");
            let _ = stream.write_all(head(200, Some(body.len()), &[]).as_bytes());
            let _ = stream.write_all(&body.as_bytes()[..body.len() / 2]);
            let _ = stream.flush();
            std::thread::sleep(d);
        }
        Fault::Truncated => {
            let body = completion_body("Decision: idle");
            let _ = stream.write_all(head(200, Some(body.len()), &[]).as_bytes());
            let _ = stream.write_all(&body.as_bytes()[..body.len() / 2]);
        }
        Fault::Huge {
            bytes,
            length_header,
        } => {
            let _ = stream.write_all(head(200, length_header.then_some(bytes), &[]).as_bytes());
            let chunk = vec![b'x'; 64 * 1024];
            let mut sent = 0;
            while sent < bytes {
                let n = chunk.len().min(bytes - sent);
                if stream.write_all(&chunk[..n]).is_err() {
                    break; // the client stopped reading
                }
                sent += n;
            }
        }
    }
    let _ = stream.shutdown(std::net::Shutdown::Both);
}

fn config(base_url: &str) -> ServerConfig {
    ServerConfig {
        base_url: base_url.into(),
        api_key_env: "SAFEGPT_FAULTS_NO_KEY".into(),
        require_key: false,
        timeout_s: 2.0,
        max_retries: 2,
        backoff_ms: 10,
        max_backoff_ms: 100,
        max_body_bytes: 1 << 20,
        concurrency: 1,
        source: None,
    }
}

fn request() -> ChatRequest {
    ChatRequest {
        model: "m".into(),
        messages: vec![Message {
            role: "user".into(),
            content: "Decision:".into(),
        }],
        temperature: 0.0,
        max_tokens: 16,
        seed: 42,
        response_format: None,
        grammar: None,
    }
}

fn send(server: &FaultServer, cfg: ServerConfig) -> (Result<String, LlmError>, u64, Duration) {
    let _ = server;
    let mut client = OpenAiClient::new(cfg).unwrap();
    let started = Instant::now();
    let result = client.send(&request()).map(|c| c.content);
    (result, client.usage().retries, started.elapsed())
}

#[test]
fn retry_after_is_honoured_up_to_the_back_off_cap() {
    // One second asked, a 2 s cap: the client waits the second.
    let server = FaultServer::start(|i| match i {
        0 => Fault::Status(429, "{}".into(), vec![("Retry-After", "1".into())]),
        _ => Fault::Ok("Decision: idle".into()),
    });
    let mut cfg = config(&server.base_url);
    cfg.max_backoff_ms = 2_000;
    let (result, retries, took) = send(&server, cfg);
    assert_eq!(result.unwrap(), "Decision: idle");
    assert_eq!(retries, 1);
    assert!(took >= Duration::from_millis(950), "{took:?}");
    // An hour asked, a 100 ms cap: the cap wins.
    let server = FaultServer::start(|i| match i {
        0 => Fault::Status(429, "{}".into(), vec![("Retry-After", "3600".into())]),
        _ => Fault::Ok("Decision: idle".into()),
    });
    let (result, _, took) = send(&server, config(&server.base_url));
    assert!(result.is_ok());
    assert!(took < Duration::from_secs(2), "{took:?}");
}

#[test]
fn odd_retry_after_values_fall_back_to_the_back_off() {
    for value in [
        "NaN",
        "-5",
        "inf",
        "soon",
        "Wed, 21 Oct 2015 07:28:00 GMT",
        "",
    ] {
        let v = value.to_string();
        let server = FaultServer::start(move |i| match i {
            0 => Fault::Status(429, "{}".into(), vec![("Retry-After", v.clone())]),
            _ => Fault::Ok("Decision: idle".into()),
        });
        let (result, retries, took) = send(&server, config(&server.base_url));
        assert!(result.is_ok(), "Retry-After: {value}: {result:?}");
        assert_eq!(retries, 1, "{value}");
        assert!(took < Duration::from_secs(2), "{value}: {took:?}");
    }
}

#[test]
fn server_errors_are_retried_exactly_within_the_bound() {
    let server = FaultServer::start(|i| match i {
        0 => Fault::Status(500, "oops".into(), vec![]),
        1 => Fault::Status(502, "bad gateway".into(), vec![]),
        2 => Fault::Status(503, "busy".into(), vec![]),
        _ => Fault::Ok("Decision: idle".into()),
    });
    let mut cfg = config(&server.base_url);
    cfg.max_retries = 3;
    let (result, retries, _) = send(&server, cfg);
    assert_eq!(result.unwrap(), "Decision: idle");
    assert_eq!((retries, server.connections()), (3, 4));

    let server = FaultServer::start(|_| Fault::Status(503, "busy".into(), vec![]));
    let (result, retries, _) = send(&server, config(&server.base_url));
    match result {
        Err(LlmError::GaveUp { attempts, last, .. }) => {
            assert_eq!(attempts, 3);
            assert!(last.contains("HTTP 503") && last.contains("busy"), "{last}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(retries, 2);
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(server.connections(), 3, "no attempt beyond the bound");
}

#[test]
fn resets_and_truncated_bodies_are_retried() {
    let server = FaultServer::start(|i| match i {
        0 => Fault::Reset,
        1 => Fault::Truncated,
        _ => Fault::Ok("Decision: idle".into()),
    });
    let (result, retries, _) = send(&server, config(&server.base_url));
    assert_eq!(result.unwrap(), "Decision: idle");
    assert_eq!(retries, 2);
    // A server that only ever resets, after answering once: it stopped answering.
    let server = FaultServer::start(|i| match i {
        0 => Fault::Ok("Decision: idle".into()),
        _ => Fault::Reset,
    });
    let mut client = OpenAiClient::new(config(&server.base_url)).unwrap();
    client.send(&request()).unwrap();
    let err = client.send(&request()).unwrap_err();
    assert!(
        matches!(err, LlmError::GaveUp { attempts: 3, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains(&server.base_url), "{err}");
}

#[test]
fn a_body_that_stalls_times_out_within_the_bound() {
    let server = FaultServer::start(|_| Fault::StallMidBody(Duration::from_secs(8)));
    let mut cfg = config(&server.base_url);
    cfg.timeout_s = 0.4;
    cfg.max_retries = 1;
    let (result, retries, took) = send(&server, cfg);
    let err = result.unwrap_err();
    assert!(err.to_string().contains("timed out"), "{err}");
    assert_eq!(retries, 1);
    // Two attempts of 0.4 s and one short back-off.
    assert!(took < Duration::from_secs(3), "{took:?}");
}

#[test]
fn a_10_mb_body_is_refused_without_reading_it_all() {
    for length_header in [true, false] {
        let server = FaultServer::start(move |_| Fault::Huge {
            bytes: 10 << 20,
            length_header,
        });
        let (result, retries, took) = send(&server, config(&server.base_url));
        match result {
            Err(LlmError::BadReply { detail, .. }) => {
                assert!(detail.contains("larger than 1048576 bytes"), "{detail}")
            }
            other => panic!("length header {length_header}: {other:?}"),
        }
        assert_eq!(retries, 0, "a reply too large is not asked again");
        assert!(took < Duration::from_secs(3), "{took:?}");
    }
}

#[test]
fn invalid_json_and_empty_choices_are_unusable_replies() {
    for (body, expect) in [
        ("<html>502 Bad Gateway</html>", "not a chat completion"),
        ("{\"choices\": [], \"usage\": {}}", "no choices"),
        ("{\"choices\": {\"0\": 1}}", "not a chat completion"),
        ("", "not a chat completion"),
    ] {
        let b = body.to_string();
        let server = FaultServer::start(move |_| Fault::Raw(b.clone()));
        let (result, _, _) = send(&server, config(&server.base_url));
        match result {
            Err(e @ LlmError::BadReply { .. }) => {
                assert!(e.to_string().contains(expect), "{body}: {e}");
                assert!(e.is_call_failure());
            }
            other => panic!("{body}: {other:?}"),
        }
    }
}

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
    llm.server = config(base_url);
    llm.server.max_retries = 1;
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
