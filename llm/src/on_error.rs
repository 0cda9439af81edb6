//! What a run does when one LLM call fails after the client's retries (`[llm] on_error`).
//!
//! - `stop` (default): the episode stops at the failed call, and the run ends with an error
//!   that names the server and the last failure.
//! - `fallback`: the failed call becomes a reply with no text and `finish_reason`
//!   `"error: <kind>"` ([`ERROR_FINISH_PREFIX`]). The planner counts it (`backend_errors` in
//!   the tier counts of `policy_stats`) and treats it as a malformed proposal, which the
//!   policy's fallback (and under `gpt_rules` / `safegpt` the shield) replaces. The wrapper
//!   sits below the cassette, so a recording keeps the failed calls too and replays the same
//!   episode offline.
//!
//! Only failures of one call follow `on_error`: a server that kept failing or timing out
//! ([`LlmError::GaveUp`]), an unusable reply ([`LlmError::BadReply`]: invalid or truncated
//! JSON, no choices, a body over `max_body_bytes`) and a refused request other than 401, 403
//! and 404. Errors of the set-up always stop, whatever `on_error` says: a server that was
//! never reached, a missing or rejected key, an unknown model or URL, a cassette miss or a
//! corrupt cassette, a template error, an invalid setting.

use super::backend::{Backend, Call, Completion, LlmError};
use serde::{Deserialize, Serialize};

/// The start of the `finish_reason` of a failed call turned into a reply.
pub const ERROR_FINISH_PREFIX: &str = "error";

/// What a failed call does to the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnError {
    /// Stop the episode with a clear error.
    #[default]
    Stop,
    /// Count the call and let the policy's fallback act.
    Fallback,
}

impl LlmError {
    /// Whether this is the failure of one call (which `on_error = "fallback"` may absorb)
    /// rather than an error of the set-up (which always stops). See the module docs.
    pub fn is_call_failure(&self) -> bool {
        match self {
            LlmError::GaveUp { .. } | LlmError::BadReply { .. } => true,
            LlmError::Refused { status, .. } => !matches!(status, 401 | 403 | 404),
            LlmError::Prompt(_)
            | LlmError::Unreachable { .. }
            | LlmError::CassetteMiss(_)
            | LlmError::Cassette { .. }
            | LlmError::MissingKey(_)
            | LlmError::InvalidSetting { .. } => false,
        }
    }

    /// A short, stable name of the failure for the `finish_reason` of a fallback reply (no
    /// URL, port or server text, so recordings and traces do not depend on them).
    pub fn kind_name(&self) -> String {
        match self {
            LlmError::Prompt(_) => "prompt".into(),
            LlmError::Unreachable { .. } => "unreachable".into(),
            LlmError::GaveUp { .. } => "gave_up".into(),
            LlmError::Refused { status, .. } => format!("refused_{status}"),
            LlmError::BadReply { .. } => "bad_reply".into(),
            LlmError::CassetteMiss(_) => "cassette_miss".into(),
            LlmError::Cassette { .. } => "cassette".into(),
            LlmError::MissingKey(_) => "missing_key".into(),
            LlmError::InvalidSetting { .. } => "invalid_setting".into(),
        }
    }
}

/// Whether a completion is a failed call turned into a reply by [`ErrorsAsReplies`].
pub fn is_error_reply(c: &Completion) -> bool {
    c.finish_reason.starts_with(ERROR_FINISH_PREFIX)
}

/// The reply standing for a failed call.
fn error_reply(e: &LlmError) -> Completion {
    Completion {
        content: String::new(),
        finish_reason: format!("{ERROR_FINISH_PREFIX}: {}", e.kind_name()),
        prompt_tokens: 0,
        completion_tokens: 0,
    }
}

/// A live backend whose call failures become error replies (`on_error = "fallback"`).
pub struct ErrorsAsReplies {
    inner: Box<dyn Backend>,
    absorbed: u64,
}

impl ErrorsAsReplies {
    /// Wraps `inner`.
    pub fn new(inner: Box<dyn Backend>) -> ErrorsAsReplies {
        ErrorsAsReplies { inner, absorbed: 0 }
    }

    fn absorb(&mut self, result: Result<Completion, LlmError>) -> Result<Completion, LlmError> {
        match result {
            Err(e) if e.is_call_failure() => {
                self.absorbed += 1;
                Ok(error_reply(&e))
            }
            other => other,
        }
    }
}

impl Backend for ErrorsAsReplies {
    fn describe(&self) -> String {
        self.inner.describe()
    }

    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError> {
        let result = self.inner.complete(call);
        self.absorb(result)
    }

    fn concurrency(&self) -> usize {
        self.inner.concurrency()
    }

    fn complete_many(&mut self, calls: &[Call<'_>]) -> Vec<Result<Completion, LlmError>> {
        let results = self.inner.complete_many(calls);
        results.into_iter().map(|r| self.absorb(r)).collect()
    }

    fn finish(&mut self) -> Result<(), LlmError> {
        self.inner.finish()
    }

    fn stats(&self) -> serde_json::Value {
        let mut v = self.inner.stats();
        match v.as_object_mut() {
            Some(map) => {
                map.insert("failed_calls".into(), self.absorbed.into());
                v
            }
            None => serde_json::json!({ "inner": v, "failed_calls": self.absorbed }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_call_failures_are_absorbed() {
        let gave_up = LlmError::GaveUp {
            url: "u".into(),
            attempts: 3,
            last: "HTTP 500".into(),
        };
        assert!(gave_up.is_call_failure());
        assert_eq!(error_reply(&gave_up).finish_reason, "error: gave_up");
        assert!(is_error_reply(&error_reply(&gave_up)));
        for status in [401, 403, 404] {
            let e = LlmError::Refused {
                url: "u".into(),
                status,
                body: String::new(),
                hint: String::new(),
            };
            assert!(!e.is_call_failure(), "{status}");
        }
        let e = LlmError::Refused {
            url: "u".into(),
            status: 400,
            body: String::new(),
            hint: String::new(),
        };
        assert!(e.is_call_failure());
        assert!(
            !LlmError::Unreachable {
                url: "u".into(),
                detail: String::new(),
                hint: String::new(),
            }
            .is_call_failure()
        );
        assert!(!LlmError::CassetteMiss("m".into()).is_call_failure());
    }
}
