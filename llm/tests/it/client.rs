//! The HTTP client against a misbehaving local server: retries, timeouts, clear errors.

use safegpt_llm::LlmError;
use safegpt_llm::client::{OpenAiClient, ServerConfig};
use safegpt_llm::request::{ChatRequest, Message};
use safegpt_test_support::fake_llm::{FakeLlm, Reply};
use std::time::{Duration, Instant};

fn config(base_url: &str) -> ServerConfig {
    ServerConfig {
        base_url: base_url.into(),
        api_key_env: "SAFEGPT_TEST_NO_SUCH_KEY".into(),
        require_key: false,
        timeout_s: 1.0,
        max_retries: 2,
        backoff_ms: 10,
        max_backoff_ms: 50,
        max_body_bytes: 64 * 1024,
        concurrency: 1,
        source: None,
    }
}

pub(crate) fn request() -> ChatRequest {
    ChatRequest {
        model: "smollm2".into(),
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

#[test]
fn retries_429_with_retry_after_and_5xx_then_succeeds() {
    let server = FakeLlm::start(
        vec![
            Reply::Status(429, "{}".into(), vec![("Retry-After".into(), "0".into())]),
            Reply::Status(503, "busy".into(), vec![]),
        ],
        Some("Decision: idle".into()),
        3,
    );
    let mut client = OpenAiClient::new(config(&server.base_url)).unwrap();
    let reply = client.send(&request()).unwrap();
    assert_eq!(reply.content, "Decision: idle");
    assert_eq!(client.usage().retries, 2);
    assert_eq!(client.usage().prompt_tokens, 100);
    let received = server.received.lock().unwrap().clone();
    assert_eq!(received.len(), 3);
    let body: serde_json::Value = serde_json::from_str(&received[2].1).unwrap();
    assert_eq!(body["seed"], 42);
    assert_eq!(body["temperature"], 0.0);
    server.join();
}

#[test]
fn gives_up_after_the_retry_bound() {
    let server = FakeLlm::start(vec![Reply::Status(500, "oops".into(), vec![]); 3], None, 3);
    let mut client = OpenAiClient::new(config(&server.base_url)).unwrap();
    match client.send(&request()) {
        Err(LlmError::GaveUp { attempts, last, .. }) => {
            assert_eq!(attempts, 3);
            assert!(last.contains("500"), "{last}");
        }
        other => panic!("{other:?}"),
    }
    server.join();
}

#[test]
fn a_hung_server_times_out() {
    let server = FakeLlm::start(vec![Reply::Hang(Duration::from_millis(2500)); 3], None, 3);
    let mut cfg = config(&server.base_url);
    cfg.timeout_s = 0.3;
    cfg.max_retries = 1;
    let mut client = OpenAiClient::new(cfg).unwrap();
    let started = Instant::now();
    let err = client.send(&request()).unwrap_err();
    assert!(
        started.elapsed() < Duration::from_secs(3),
        "{:?}",
        started.elapsed()
    );
    assert!(err.to_string().contains("timed out"), "{err}");
}

#[test]
fn bad_replies_are_clear_errors() {
    for (reply, expect) in [
        (
            Reply::Raw("{\"choices\": [".into()),
            "not a chat completion",
        ),
        (Reply::Raw("{\"choices\": []}".into()), "no choices"),
        (Reply::Raw("x".repeat(200 * 1024)), "larger than"),
        (
            Reply::Status(401, "{\"error\":\"bad key\"}".into(), vec![]),
            "HTTP 401",
        ),
        // No key was sent: the error names the unset variable.
        (
            Reply::Status(401, "{\"error\":\"bad key\"}".into(), vec![]),
            "`SAFEGPT_TEST_NO_SUCH_KEY` is not set",
        ),
    ] {
        let server = FakeLlm::start(vec![reply], None, 1);
        let mut client = OpenAiClient::new(config(&server.base_url)).unwrap();
        let err = client.send(&request()).unwrap_err().to_string();
        assert!(err.contains(expect), "{err}");
        server.join();
    }
}

#[test]
fn an_unreachable_server_is_named() {
    let port = {
        let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        l.local_addr().unwrap().port()
    };
    let url = format!("http://127.0.0.1:{port}/v1");
    let mut client = OpenAiClient::new(config(&url)).unwrap();
    let err = client.send(&request()).unwrap_err();
    assert!(matches!(err, LlmError::Unreachable { .. }), "{err:?}");
    assert!(err.to_string().contains(&url), "{err}");
    // Built-in defaults: no file to blame, and the unset key is named.
    assert!(
        err.to_string().contains("no configuration file was read"),
        "{err}"
    );
    assert!(
        err.to_string()
            .contains("`SAFEGPT_TEST_NO_SUCH_KEY` is not set"),
        "{err}"
    );
}

#[test]
fn a_required_key_that_is_missing_is_an_error() {
    let mut cfg = config("http://127.0.0.1:9/v1");
    cfg.require_key = true;
    let err = OpenAiClient::new(cfg).err().expect("missing key");
    assert!(err.to_string().contains("SAFEGPT_TEST_NO_SUCH_KEY"));
}
