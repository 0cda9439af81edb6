//! The interface every LLM backend implements, and the call it receives.

use super::prompt::{self, PromptError, PromptSet};
use super::request::{
    ChatRequest, Message, OutputFormat, Tier, global_constraint, on_device_constraint,
};
use super::state::{GlobalState, OnDeviceState};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Per-tier request settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TierSettings {
    /// Model name (paper: `gpt-4o` for Global, `gpt-4o-mini` for On-Device).
    pub model: String,
    /// Sampling temperature (>= 0). Recordings use a fixed value.
    pub temperature: f64,
    /// Most tokens in a reply (>= 48 recommended with grammars).
    pub max_tokens: u32,
    /// Sampling seed, always sent.
    pub seed: u64,
    /// How the reply is constrained.
    pub output: OutputFormat,
    /// This tier's own server (`[llm.server] base_url` otherwise): one server per tier keeps
    /// each tier's prompt prefix cached on a local server (see `route`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_url: Option<String>,
}

impl Default for TierSettings {
    fn default() -> Self {
        TierSettings {
            model: "gpt-4o-mini".into(),
            temperature: 0.0,
            max_tokens: 48,
            seed: 42,
            output: OutputFormat::Text,
            base_url: None,
        }
    }
}

/// What a tier is asked about.
#[derive(Clone, Debug)]
pub enum TierState {
    /// A sector for a ready drone.
    Global(GlobalState),
    /// The next stop of an airborne drone.
    OnDevice(OnDeviceState),
}

impl TierState {
    /// The tier.
    pub fn tier(&self) -> Tier {
        match self {
            TierState::Global(_) => Tier::Global,
            TierState::OnDevice(_) => Tier::OnDevice,
        }
    }
}

/// One question to a backend. Text backends render the prompt with [`Call::request`]; the
/// synthetic model reads the structured state directly and never renders.
#[derive(Clone, Copy)]
pub struct Call<'a> {
    /// The state shown.
    pub state: &'a TierState,
    /// The templates.
    pub prompts: &'a PromptSet,
    /// The tier's settings.
    pub settings: &'a TierSettings,
}

impl Call<'_> {
    /// Renders the chat request for this call.
    pub fn request(&self) -> Result<ChatRequest, PromptError> {
        let (content, (response_format, grammar)) = match self.state {
            TierState::Global(s) => (
                self.prompts.render(prompt::GLOBAL, s)?,
                global_constraint(self.settings.output, &s.actions),
            ),
            TierState::OnDevice(s) => {
                let ids: Vec<u32> = s.customers.iter().map(|c| c.id).collect();
                (
                    self.prompts.render(prompt::ON_DEVICE, s)?,
                    on_device_constraint(self.settings.output, &ids, s.route_next.is_some()),
                )
            }
        };
        Ok(ChatRequest {
            model: self.settings.model.clone(),
            messages: vec![Message {
                role: "user".into(),
                content,
            }],
            temperature: self.settings.temperature,
            max_tokens: self.settings.max_tokens,
            seed: self.settings.seed,
            response_format,
            grammar,
        })
    }
}

/// A backend's answer.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Completion {
    /// The reply text.
    pub content: String,
    /// `stop`, `length`, ... (`length` means truncated: treated as malformed).
    pub finish_reason: String,
    /// Tokens in the prompt (0 if the backend does not say).
    pub prompt_tokens: u64,
    /// Tokens in the reply.
    pub completion_tokens: u64,
}

impl Completion {
    /// A complete reply of `content` from a backend that counts no tokens (the synthetic model,
    /// the adversary).
    pub fn without_usage(content: String) -> Completion {
        Completion {
            content,
            finish_reason: "stop".into(),
            prompt_tokens: 0,
            completion_tokens: 0,
        }
    }
}

/// Why a backend could not answer.
#[derive(Debug, Error)]
pub enum LlmError {
    /// A template failed.
    #[error(transparent)]
    Prompt(#[from] PromptError),
    /// The server could not be reached.
    #[error("cannot reach the LLM server at {url}: {detail} ({hint})")]
    Unreachable {
        /// The endpoint.
        url: String,
        /// What the connection said.
        detail: String,
        /// What to check: the configuration file that set `base_url`, and an unset key.
        hint: String,
    },
    /// The server kept failing or timing out after all retries.
    #[error("the LLM server at {url} failed {attempts} times; last: {last}")]
    GaveUp {
        /// The endpoint.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
    /// The server answered with a client error (bad key, bad model, bad request).
    #[error("the LLM server at {url} refused the request with HTTP {status}: {body}{hint}")]
    Refused {
        /// The endpoint.
        url: String,
        /// HTTP status.
        status: u16,
        /// The start of the body.
        body: String,
        /// For 401 and 403 without a key: which variable is unset (else empty).
        hint: String,
    },
    /// The reply could not be understood as a chat completion.
    #[error("the LLM server at {url} sent an unusable reply: {detail}")]
    BadReply {
        /// The endpoint.
        url: String,
        /// What is wrong.
        detail: String,
    },
    /// Strict replay found no recorded interaction.
    #[error("{0}")]
    CassetteMiss(String),
    /// The cassette file is unreadable or corrupt.
    #[error("cassette {path}: {detail}")]
    Cassette {
        /// The file.
        path: String,
        /// What is wrong (with the line number for a corrupt line).
        detail: String,
    },
    /// No API key where the configuration says it is.
    #[error("the API key variable `{0}` is not set")]
    MissingKey(String),
    /// A setting is out of its range, or contradicts how a cassette was recorded.
    #[error("`{key}`: {message}")]
    InvalidSetting {
        /// The setting, as written in `safegpt.toml` (e.g. `llm.server.concurrency`).
        key: String,
        /// What is wrong.
        message: String,
    },
}

/// Something that answers tier questions.
pub trait Backend: Send {
    /// A short description for manifests (`synthetic`, `openai:http://...`, `cassette:...`).
    fn describe(&self) -> String;

    /// Answers one call.
    fn complete(&mut self, call: &Call<'_>) -> Result<Completion, LlmError>;

    /// Most calls [`Backend::complete_many`] has in flight at once (at least 1). Above 1 the
    /// GPT planner asks for the decisions of one simulated instant together (`docs/llm.md`).
    /// The default, 1, means one call after another.
    fn concurrency(&self) -> usize {
        1
    }

    /// Answers several independent calls; the answers are in the order of `calls`, whatever
    /// order they arrived in, and each call succeeds or fails on its own. The default answers
    /// them one after another with [`Backend::complete`].
    fn complete_many(&mut self, calls: &[Call<'_>]) -> Vec<Result<Completion, LlmError>> {
        calls.iter().map(|c| self.complete(c)).collect()
    }

    /// Flushes anything buffered (cassettes); called once at the end of an episode.
    fn finish(&mut self) -> Result<(), LlmError> {
        Ok(())
    }

    /// Backend-specific totals for the report (tokens, injected hallucinations).
    fn stats(&self) -> serde_json::Value {
        serde_json::Value::Null
    }
}
