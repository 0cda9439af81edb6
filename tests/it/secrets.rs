//! The API key never leaves the environment variable the configuration names and the
//! `Authorization` header: `safegpt run` records against a local server that echoes every
//! request header back (in replies, in 5xx bodies, in a 401 body), with a sentinel key, and
//! every byte it writes (cassette, report, trace, manifest, stdout, stderr) is searched.
//! The sentinel does not look like a key (no `sk-` prefix, short), so only redaction of the
//! key's actual value can catch it. `tests/it/llm_cassette.rs` checks the in-process outputs
//! (cassette, trace, report, snapshot) of a recording with a well-behaved server.

use crate::common::{files_under, temp_dir as temp, words};
use safegpt_test_support::http::{read_request, respond};
use std::net::TcpListener;
use std::path::Path;
use std::process::{Command, Output};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

const SENTINEL: &str = "tok-3f9a1c-SENTINEL";
const OTHER: &str = "tok-77aa-OTHERVAR";

/// How the echoing server answers connection `i`.
#[derive(Clone, Copy)]
enum Echo {
    /// Mostly good answers, every third one with the request headers in the content, and the
    /// odd 500 whose body holds the headers (retried).
    Flaky,
    /// Always a 500 with the headers in the body.
    Failing,
    /// Always a 401 with the headers in the body.
    Rejecting,
}

struct EchoServer {
    base_url: String,
    headers: Arc<Mutex<Vec<String>>>,
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<()>>,
}

impl EchoServer {
    fn start(mode: Echo) -> EchoServer {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        listener.set_nonblocking(true).unwrap();
        let port = listener.local_addr().unwrap().port();
        let headers = Arc::new(Mutex::new(Vec::new()));
        let stop = Arc::new(AtomicBool::new(false));
        let (log, halt) = (headers.clone(), stop.clone());
        let handle = std::thread::spawn(move || {
            let count = AtomicUsize::new(0);
            while !halt.load(Ordering::Relaxed) {
                let Ok((mut stream, _)) = listener.accept() else {
                    std::thread::sleep(Duration::from_millis(2));
                    continue;
                };
                let i = count.fetch_add(1, Ordering::Relaxed);
                let _ = stream.set_nonblocking(false);
                let _ = stream.set_read_timeout(Some(Duration::from_secs(5)));
                let head = read_request(&stream).unwrap_or_default().head;
                log.lock().unwrap().push(head.clone());
                let good = "Decision: go_to_sector_east\nAction Plan: return_to_base()";
                let (status, body) = match (mode, i % 7) {
                    (Echo::Rejecting, _) => (401, head.clone()),
                    (Echo::Failing, _) | (Echo::Flaky, 5) => (500, head.clone()),
                    (Echo::Flaky, 1 | 4) => (200, completion(&format!("{good}\n{head}"))),
                    (Echo::Flaky, _) => (200, completion(good)),
                };
                respond(&mut stream, status, &body, &[]);
                let _ = stream.shutdown(std::net::Shutdown::Both);
            }
        });
        EchoServer {
            base_url: format!("http://127.0.0.1:{port}/v1"),
            headers,
            stop,
            handle: Some(handle),
        }
    }
}

impl Drop for EchoServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn completion(content: &str) -> String {
    serde_json::json!({
        "choices": [{"message": {"role": "assistant", "content": content}, "finish_reason": "stop"}],
        "usage": {"prompt_tokens": 10, "completion_tokens": 3},
    })
    .to_string()
}

/// Records the paper scenario (small) under `gpt_rules` against `server` with the sentinel in
/// `SAFEGPT_SECRET_KEYVAR` and another key in `OPENAI_API_KEY`.
fn record(dir: &Path, server: &EchoServer, key_env: &str, on_error: &str) -> Output {
    let config = dir.join("safegpt.toml");
    std::fs::write(
        &config,
        format!(
            "[llm]\nbackend = \"openai\"\non_error = \"{on_error}\"\n[llm.server]\nbase_url = \"{}\"\napi_key_env = \"{key_env}\"\nmax_retries = 1\nbackoff_ms = 1\ntimeout_s = 5.0\n",
            server.base_url
        ),
    )
    .unwrap();
    Command::new(env!("CARGO_BIN_EXE_safegpt"))
        .args([
            "run",
            "scenarios/paper.scn",
            "--set",
            "policy=gpt_rules",
            "--set",
            "fleet.size=3",
            "--set",
            "horizon=40 steps of 10 s",
            "--trace",
            "--format",
            "json",
            "--out",
            dir.join("out").to_str().unwrap(),
            "--config",
            config.to_str().unwrap(),
            "--cassette",
            dir.join("c.jsonl").to_str().unwrap(),
            "--record-mode",
            "record",
        ])
        .env("SAFEGPT_SECRET_KEYVAR", SENTINEL)
        .env("OPENAI_API_KEY", OTHER)
        .env("RUST_BACKTRACE", "1")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("the binary runs")
}

/// Every byte written: stdout, stderr and every file under `dir` (the config, which names
/// only the variable, included).
fn every_output(dir: &Path, out: &Output) -> Vec<(String, Vec<u8>)> {
    let mut all = vec![
        ("stdout".to_string(), out.stdout.clone()),
        ("stderr".to_string(), out.stderr.clone()),
    ];
    all.extend(files_under(dir));
    all
}

fn assert_no_secret(outputs: &[(String, Vec<u8>)]) {
    for (what, bytes) in outputs {
        let text = String::from_utf8_lossy(bytes).to_lowercase();
        // The echoed headers may name `Authorization`; only the keys' values matter, and
        // any 8-character piece of them.
        let pieces = [
            SENTINEL,
            OTHER,
            &SENTINEL[..8],
            &SENTINEL[SENTINEL.len() - 8..],
        ];
        for needle in pieces {
            assert!(
                !text.contains(&needle.to_lowercase()),
                "`{needle}` in {what}:\n{}",
                String::from_utf8_lossy(bytes)
            );
        }
    }
}

#[test]
fn a_recording_against_a_server_that_echoes_the_key_leaks_it_nowhere() {
    let dir = temp("flaky");
    let server = EchoServer::start(Echo::Flaky);
    let out = record(&dir, &server, "SAFEGPT_SECRET_KEYVAR", "fallback");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let headers = server.headers.lock().unwrap().clone();
    assert!(headers.len() > 10);
    // The key was sent, and only the one the configuration names.
    assert!(
        headers
            .iter()
            .all(|h| h.contains(&format!("Bearer {SENTINEL}")) && !h.contains(OTHER))
    );
    let outputs = every_output(&dir, &out);
    let names: Vec<&str> = outputs.iter().map(|(n, _)| n.as_str()).collect();
    for file in ["c.jsonl", "report.json", "trace.jsonl", "manifest.json"] {
        assert!(
            names.iter().any(|n| n.ends_with(file)),
            "{file} in {names:?}"
        );
    }
    // The echoed headers did reach the outputs (with the key cut out), so the search above
    // looks at real server text.
    let cassette = std::fs::read_to_string(dir.join("c.jsonl")).unwrap();
    assert!(cassette.contains("[redacted]"), "no echo was recorded");
    assert_no_secret(&outputs);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn error_messages_of_failing_and_rejecting_servers_carry_no_key() {
    for (name, mode, expect) in [
        ("failing", Echo::Failing, "failed 2 times"),
        ("rejecting", Echo::Rejecting, "HTTP 401"),
    ] {
        let dir = temp(name);
        let server = EchoServer::start(mode);
        let out = record(&dir, &server, "SAFEGPT_SECRET_KEYVAR", "stop");
        assert!(!out.status.success(), "{name}");
        let stderr = words(&out.stderr);
        assert!(stderr.contains(expect), "{name}: {stderr}");
        assert!(
            stderr.contains("[redacted]"),
            "{name}: the echo is shown, redacted: {stderr}"
        );
        assert_no_secret(&every_output(&dir, &out));
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn the_key_is_read_only_from_the_variable_the_configuration_names() {
    let dir = temp("unset");
    let server = EchoServer::start(Echo::Flaky);
    // The configuration names a variable that is not set; OPENAI_API_KEY is set but unnamed.
    let out = record(&dir, &server, "SAFEGPT_SECRET_UNSET_VAR", "fallback");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let headers = server.headers.lock().unwrap().clone();
    assert!(!headers.is_empty());
    for h in &headers {
        assert!(!h.to_lowercase().contains("authorization"), "{h}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn configurations_and_errors_never_format_a_key() {
    use safegpt_llm::client::OpenAiClient;
    use safegpt_llm::{LlmError, RunConfig};
    // SAFETY: this test alone uses this variable, and sets it before reading it.
    unsafe { std::env::set_var("SAFEGPT_SECRET_INPROC", SENTINEL) };
    let text = "[llm]\nbackend = \"openai\"\n[llm.server]\nbase_url = \"http://127.0.0.1:9/v1\"\napi_key_env = \"SAFEGPT_SECRET_INPROC\"\nrequire_key = true\nmax_retries = 0\n";
    let config = RunConfig::from_toml("x.toml", text).unwrap();
    let client = OpenAiClient::new(config.llm.server.clone()).expect("the key is found");
    let mut client = client;
    let request = safegpt_llm::request::ChatRequest {
        model: "m".into(),
        messages: vec![],
        temperature: 0.0,
        max_tokens: 1,
        seed: 0,
        response_format: None,
        grammar: None,
    };
    let err: LlmError = client.send(&request).unwrap_err();
    for shown in [
        format!("{config:?}"),
        format!("{err:?}"),
        err.to_string(),
        serde_json::to_string(&config).unwrap(),
        format!("{}", safegpt_llm::Backend::stats(&client)),
        safegpt_llm::Backend::describe(&client),
    ] {
        assert!(!shown.contains(SENTINEL), "{shown}");
    }
}
