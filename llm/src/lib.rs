//! The two-tier LLM planner's plumbing: state, prompts, parsing, backends and cassettes.

pub mod adversary;
pub mod backend;
pub mod cassette;
pub mod client;
pub mod config;
pub mod gate;
pub mod io;
pub mod memory;
pub mod miss;
pub mod on_error;
pub mod params;
pub mod parse;
pub mod prompt;
pub mod request;
pub mod route;
pub mod state;
pub mod synthetic;

pub use backend::{Backend, Call, Completion, LlmError, TierSettings, TierState};
pub use cassette::{CassetteBackend, RecordMode};
pub use config::{BackendKind, LlmConfig, RunConfig};
pub use miss::OnCassetteMiss;
pub use on_error::OnError;
