//! Fault injection against the LLM client: a loopback server that misbehaves on purpose
//! (`safegpt_test_support::fault_server`). The client retries within its bounds, honours
//! `Retry-After` up to its cap, times out, and refuses huge or unusable bodies.
//! `client.rs` has the basic cases; `tests/it/llm_faults.rs` (root) the runs above the client.

use super::client::request;
use safegpt_llm::LlmError;
use safegpt_llm::client::{OpenAiClient, ServerConfig};
use safegpt_test_support::fault_server::{Fault, FaultServer};
use std::time::{Duration, Instant};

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
