//! A blocking client for OpenAI-compatible chat-completions servers (OpenAI, vLLM,
//! llama.cpp, Ollama), with timeouts and bounded retries. Several independent calls can be
//! in flight at once (`concurrency`), each on its own scoped thread; answers are always
//! returned in call order.

use super::backend::{Backend, Call, Completion, LlmError};
use super::request::ChatRequest;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

/// Largest accepted [`ServerConfig::concurrency`].
pub const MAX_CONCURRENCY: usize = 64;

/// How to reach the server (from `safegpt.toml`, never from scenario files).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServerConfig {
    /// Base URL up to `/v1`, e.g. `https://api.openai.com/v1` or `http://127.0.0.1:8011/v1`.
    pub base_url: String,
    /// Name of the environment variable that holds the API key (the key itself is never
    /// written anywhere). Unset or empty variable: no `Authorization` header is sent.
    pub api_key_env: String,
    /// Whether a missing key is an error (true for OpenAI; false for local servers).
    pub require_key: bool,
    /// Time allowed for one HTTP exchange, seconds.
    pub timeout_s: f64,
    /// Retries after the first attempt on 429, 5xx, timeouts and connection errors.
    pub max_retries: u32,
    /// First back-off, milliseconds; doubles each retry (a `Retry-After` header wins).
    pub backoff_ms: u64,
    /// Longest back-off, milliseconds.
    pub max_backoff_ms: u64,
    /// Largest reply body accepted, bytes.
    pub max_body_bytes: u64,
    /// Most requests of one episode in flight at once, 1 to [`MAX_CONCURRENCY`]. Default 1:
    /// one request after another. Above 1, the decisions that fall at one simulated instant
    /// are planned from one snapshot and sent together, which changes the prompts: a cassette
    /// recorded this way replays the same way (see `docs/llm.md`).
    pub concurrency: usize,
    /// The file these settings came from (`None`: the built-in defaults); named in errors.
    #[serde(skip)]
    pub source: Option<String>,
}

impl ServerConfig {
    /// Checks the ranges serde cannot express.
    pub fn validate(&self) -> Result<(), LlmError> {
        if !(1..=MAX_CONCURRENCY).contains(&self.concurrency) {
            return Err(LlmError::InvalidSetting {
                key: "llm.server.concurrency".into(),
                message: format!(
                    "must be between 1 and {MAX_CONCURRENCY} (requests in flight at once), found {}",
                    self.concurrency
                ),
            });
        }
        Ok(())
    }
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            base_url: "https://api.openai.com/v1".into(),
            api_key_env: "OPENAI_API_KEY".into(),
            require_key: false,
            timeout_s: 60.0,
            max_retries: 4,
            backoff_ms: 500,
            max_backoff_ms: 20_000,
            max_body_bytes: 1 << 20,
            concurrency: 1,
            source: None,
        }
    }
}

/// Token counts so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TokenUsage {
    /// Calls answered.
    pub calls: u64,
    /// Prompt tokens.
    pub prompt_tokens: u64,
    /// Completion tokens.
    pub completion_tokens: u64,
    /// Retries made.
    pub retries: u64,
}

/// The HTTP backend.
pub struct OpenAiClient {
    config: ServerConfig,
    agent: ureq::Agent,
    key: Option<String>,
    usage: TokenUsage,
    gate: Option<std::sync::Arc<super::gate::Gate>>,
}

/// One request's outcome and the retries it took.
struct Exchange {
    result: Result<Completion, LlmError>,
    retries: u64,
}

enum Attempt {
    Done(Completion),
    Retry {
        why: String,
        after: Option<Duration>,
    },
    Fail(LlmError),
}

impl OpenAiClient {
    /// What to check when the server cannot be reached: the `base_url` of the file that set
    /// it, and the key variable when it is unset.
    fn unreachable_hint(&self) -> String {
        let from = match &self.config.source {
            Some(f) => format!("check `base_url` in {f}"),
            None => "no configuration file was read: pass `--config FILE` or write \
                     safegpt.toml with `[llm.server] base_url`"
                .to_string(),
        };
        let key = if self.key.is_none() {
            format!(
                "; `{}` is not set, so no API key would be sent",
                self.config.api_key_env
            )
        } else {
            String::new()
        };
        format!("is it running? {from}{key}")
    }

    /// A client for `config`, reading the key from the environment variable it names.
    pub fn new(config: ServerConfig) -> Result<OpenAiClient, LlmError> {
        config.validate()?;
        let key = std::env::var(&config.api_key_env)
            .ok()
            .filter(|k| !k.trim().is_empty());
        if key.is_none() && config.require_key {
            return Err(LlmError::MissingKey(config.api_key_env.clone()));
        }
        // ring's provider has no post-quantum key exchange (rustls 0.23.48 deprecates it for
        // that); aws-lc-rs has one but doubles the HTTP stack's cold build (measured in
        // docs/dependencies.md). Classical X25519/ECDHE is accepted by every
        // OpenAI-compatible server.
        #[allow(deprecated, reason = "ring lacks post-quantum key exchange; see above")]
        let provider = rustls::crypto::ring::default_provider();
        let tls = ureq::tls::TlsConfig::builder()
            .unversioned_rustls_crypto_provider(std::sync::Arc::new(provider))
            .build();
        let agent: ureq::Agent = ureq::Agent::config_builder()
            .tls_config(tls)
            .timeout_global(Some(Duration::from_secs_f64(config.timeout_s.max(0.001))))
            .http_status_as_error(false)
            .build()
            .into();
        Ok(OpenAiClient {
            config,
            agent,
            key,
            usage: TokenUsage::default(),
            gate: None,
        })
    }

    /// Sends every request through `gate` (shared with the process's other clients of the
    /// same server; see [`super::gate`]).
    pub fn with_gate(mut self, gate: std::sync::Arc<super::gate::Gate>) -> OpenAiClient {
        self.gate = Some(gate);
        self
    }

    /// Tokens and calls so far.
    pub fn usage(&self) -> TokenUsage {
        self.usage
    }

    fn url(&self) -> String {
        format!(
            "{}/chat/completions",
            self.config.base_url.trim_end_matches('/')
        )
    }

    /// Sends `request`, retrying within the configured bounds.
    pub fn send(&mut self, request: &ChatRequest) -> Result<Completion, LlmError> {
        let url = self.url();
        let exchange = self.exchange(&url, request, self.usage.calls);
        self.count(exchange)
    }

    /// Sends several requests with at most `concurrency` in flight; answers in request order.
    pub fn send_many(&mut self, requests: &[ChatRequest]) -> Vec<Result<Completion, LlmError>> {
        let limit = self.config.concurrency.clamp(1, MAX_CONCURRENCY);
        if limit == 1 || requests.len() < 2 {
            return requests.iter().map(|r| self.send(r)).collect();
        }
        let url = self.url();
        let answered_before = self.usage.calls;
        let next = AtomicUsize::new(0);
        let mut exchanges: Vec<Option<Exchange>> = (0..requests.len()).map(|_| None).collect();
        let this = &*self;
        std::thread::scope(|scope| {
            let workers: Vec<_> = (0..limit.min(requests.len()))
                .map(|_| {
                    scope.spawn(|| {
                        // Each worker takes the next request not yet started, so they start in
                        // request order and at most `limit` are in flight.
                        let mut done = Vec::new();
                        loop {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            let Some(request) = requests.get(i) else {
                                break;
                            };
                            done.push((i, this.exchange(&url, request, answered_before)));
                        }
                        done
                    })
                })
                .collect();
            for worker in workers {
                // A worker that panicked leaves its slots empty; they become errors below.
                if let Ok(done) = worker.join() {
                    for (i, exchange) in done {
                        exchanges[i] = Some(exchange);
                    }
                }
            }
        });
        exchanges
            .into_iter()
            .map(|exchange| match exchange {
                Some(exchange) => self.count(exchange),
                None => Err(LlmError::BadReply {
                    url: url.clone(),
                    detail: "the request thread stopped unexpectedly".into(),
                }),
            })
            .collect()
    }

    /// Adds one finished exchange to the usage totals.
    fn count(&mut self, exchange: Exchange) -> Result<Completion, LlmError> {
        self.usage.retries += exchange.retries;
        if let Ok(c) = &exchange.result {
            self.usage.calls += 1;
            self.usage.prompt_tokens += c.prompt_tokens;
            self.usage.completion_tokens += c.completion_tokens;
        }
        exchange.result
    }

    /// One request with its retries. `answered_before` (calls answered so far) tells an
    /// unreachable server from one that stopped answering.
    fn exchange(&self, url: &str, request: &ChatRequest, answered_before: u64) -> Exchange {
        let mut delay = Duration::from_millis(self.config.backoff_ms);
        let max_delay = Duration::from_millis(self.config.max_backoff_ms);
        let mut last = String::new();
        let mut retries = 0;
        for attempt in 0..=self.config.max_retries {
            match self.attempt(url, request) {
                Attempt::Done(c) => {
                    return Exchange {
                        result: Ok(c),
                        retries,
                    };
                }
                Attempt::Fail(e) => {
                    return Exchange {
                        result: Err(e),
                        retries,
                    };
                }
                Attempt::Retry { why, after } => {
                    last = why;
                    if attempt == self.config.max_retries {
                        break;
                    }
                    retries += 1;
                    std::thread::sleep(after.unwrap_or(delay).min(max_delay));
                    delay = (delay * 2).min(max_delay);
                }
            }
        }
        let url = url.to_string();
        let result = if last.starts_with("connection") && answered_before == 0 {
            Err(LlmError::Unreachable {
                url,
                detail: last,
                hint: self.unreachable_hint(),
            })
        } else {
            Err(LlmError::GaveUp {
                url,
                attempts: self.config.max_retries + 1,
                last,
            })
        };
        Exchange { result, retries }
    }

    fn attempt(&self, url: &str, request: &ChatRequest) -> Attempt {
        let _permit = self.gate.as_ref().map(|g| g.enter());
        let mut req = self
            .agent
            .post(url)
            .header("Content-Type", "application/json");
        if let Some(key) = &self.key {
            req = req.header("Authorization", &format!("Bearer {key}"));
        }
        let mut response = match req.send_json(request.wire_body()) {
            Ok(r) => r,
            Err(ureq::Error::Timeout(_)) => {
                return Attempt::Retry {
                    why: "timed out".into(),
                    after: None,
                };
            }
            Err(e) => {
                return Attempt::Retry {
                    why: format!("connection failed: {}", self.scrub(&e.to_string())),
                    after: None,
                };
            }
        };
        let status = response.status().as_u16();
        let retry_after = response
            .headers()
            .get("retry-after")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.trim().parse::<f64>().ok())
            // `NaN`, `inf` and negative values are ignored (the back-off applies); an HTTP
            // date is ignored too. The wait is capped by `max_backoff_ms` in `exchange`.
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map(|s| Duration::from_secs_f64(s.min(600.0)));
        let body = response
            .body_mut()
            .with_config()
            .limit(self.config.max_body_bytes)
            .read_to_string();
        let body = match body {
            Ok(b) => b,
            Err(ureq::Error::Timeout(_)) => {
                return Attempt::Retry {
                    why: "timed out reading the reply".into(),
                    after: None,
                };
            }
            Err(ureq::Error::BodyExceedsLimit(limit)) => {
                return Attempt::Fail(LlmError::BadReply {
                    url: url.into(),
                    detail: format!("reply larger than {limit} bytes"),
                });
            }
            Err(e) => {
                return Attempt::Retry {
                    why: format!(
                        "connection failed while reading: {}",
                        self.scrub(&e.to_string())
                    ),
                    after: None,
                };
            }
        };
        match status {
            200..=299 => match parse_completion(&body) {
                Ok(mut c) => {
                    // A server that echoes the key must not get it into cassettes or traces.
                    if let Some(k) = &self.key {
                        if c.content.contains(k.as_str()) {
                            c.content = c.content.replace(k.as_str(), "[redacted]");
                        }
                    }
                    Attempt::Done(c)
                }
                Err(detail) => Attempt::Fail(LlmError::BadReply {
                    url: url.into(),
                    detail: self.scrub(&detail),
                }),
            },
            429 | 500..=599 => Attempt::Retry {
                why: format!("HTTP {status}: {}", excerpt(&self.scrub(&body))),
                after: retry_after,
            },
            _ => Attempt::Fail(LlmError::Refused {
                url: url.into(),
                status,
                body: excerpt(&self.scrub(&body)),
                hint: match (status, &self.key) {
                    (401 | 403, None) => format!(
                        " (no API key was sent: `{}` is not set)",
                        self.config.api_key_env
                    ),
                    _ => String::new(),
                },
            }),
        }
    }
}

impl OpenAiClient {
    /// Removes the key itself, and anything that looks like a key, from a text that may be
    /// shown or stored (error messages, replies).
    fn scrub(&self, s: &str) -> String {
        let s = match &self.key {
            Some(k) => s.replace(k.as_str(), "[redacted]"),
            None => s.to_string(),
        };
        redact(&s)
    }
}

/// Removes anything that looks like a key from an error text.
fn redact(s: &str) -> String {
    let mut out = Vec::new();
    for word in s.split(' ') {
        if word.starts_with("sk-") || word.len() > 40 && !word.contains('/') {
            out.push("[redacted]");
        } else {
            out.push(word);
        }
    }
    out.join(" ")
}

fn excerpt(body: &str) -> String {
    let b: String = body.chars().take(300).collect();
    redact(b.trim())
}

/// Reads the first choice of a chat-completions reply.
pub fn parse_completion(body: &str) -> Result<Completion, String> {
    #[derive(Deserialize)]
    struct Reply {
        choices: Vec<Choice>,
        usage: Option<Usage>,
    }
    #[derive(Deserialize)]
    struct Choice {
        message: Option<ChoiceMessage>,
        finish_reason: Option<String>,
    }
    #[derive(Deserialize)]
    struct ChoiceMessage {
        content: Option<String>,
    }
    #[derive(Deserialize)]
    struct Usage {
        prompt_tokens: Option<u64>,
        completion_tokens: Option<u64>,
    }
    let reply: Reply =
        serde_json::from_str(body).map_err(|e| format!("not a chat completion ({e})"))?;
    let choice = reply
        .choices
        .into_iter()
        .next()
        .ok_or_else(|| "the reply has no choices".to_string())?;
    Ok(Completion {
        content: choice.message.and_then(|m| m.content).unwrap_or_default(),
        finish_reason: choice.finish_reason.unwrap_or_else(|| "unknown".into()),
        prompt_tokens: reply
            .usage
            .as_ref()
            .and_then(|u| u.prompt_tokens)
            .unwrap_or(0),
        completion_tokens: reply
            .usage
            .as_ref()
            .and_then(|u| u.completion_tokens)
            .unwrap_or(0),
    })
}

impl Backend for OpenAiClient {
    fn describe(&self) -> String {
        format!("openai:{}", self.config.base_url)
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        let request = call.request()?;
        self.send(&request)
    }

    fn concurrency(&self) -> usize {
        self.config.concurrency.clamp(1, MAX_CONCURRENCY)
    }

    fn complete_many(&mut self, calls: &[Call<'_>]) -> Vec<Result<Completion, LlmError>> {
        // Render on this thread (the calls borrow the templates), then send what rendered.
        let mut requests = Vec::with_capacity(calls.len());
        let mut failed: Vec<Option<LlmError>> = Vec::with_capacity(calls.len());
        for call in calls {
            match call.request() {
                Ok(r) => {
                    requests.push(r);
                    failed.push(None);
                }
                Err(e) => failed.push(Some(e.into())),
            }
        }
        let mut answers = self.send_many(&requests).into_iter();
        failed
            .into_iter()
            .map(|f| match f {
                Some(e) => Err(e),
                None => answers.next().unwrap_or_else(|| {
                    Err(LlmError::BadReply {
                        url: self.url(),
                        detail: "a request went unanswered".into(),
                    })
                }),
            })
            .collect()
    }

    fn stats(&self) -> serde_json::Value {
        serde_json::to_value(self.usage).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn completion_bodies_parse_or_say_why_not() {
        let ok = r#"{"id":"x","choices":[{"message":{"role":"assistant","content":"Decision: idle"},"finish_reason":"stop"}],"usage":{"prompt_tokens":12,"completion_tokens":3}}"#;
        let c = parse_completion(ok).unwrap();
        assert_eq!(c.content, "Decision: idle");
        assert_eq!((c.prompt_tokens, c.completion_tokens), (12, 3));
        assert!(
            parse_completion(r#"{"choices":[]}"#)
                .unwrap_err()
                .contains("no choices")
        );
        assert!(
            parse_completion("{\"choi")
                .unwrap_err()
                .contains("not a chat completion")
        );
    }

    #[test]
    fn keys_are_redacted_from_error_texts() {
        assert!(!redact("bad key sk-abcdef123").contains("sk-abc"));
    }
}
