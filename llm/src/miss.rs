//! What strict replay does with a call its cassette holds no reply for (`[llm]
//! on_cassette_miss`).
//!
//! - `strict` (default): the miss is an error ([`LlmError::CassetteMiss`], naming the request
//!   and the nearest recording) and the episode stops there.
//! - `stand_in`: the synthetic stand-in answers the miss instead (by default with this
//!   configuration's own `[llm.synthetic]` rates and `[llm.style]` habits, or with those of
//!   the profile `stand_in_profile` names, e.g. `configs/smollm2_profile.toml`, the stand-in
//!   `safegpt calibrate --fit` fitted to the recorded SmolLM2). Its replies carry
//!   `finish_reason` [`STAND_IN_FINISH`], so the GPT policies mark the decision in the trace
//!   (`"stand_in": true` in the decision's note), the cassette counts them
//!   (`backend_stats.stand_in_answers`) and the report's `backend` reads
//!   `cassette:NAME:replay+stand_in`. Nothing is recorded: the cassette file is never written.
//!
//! The stand-in is seeded with the episode's root seed and is asked only about the misses, so
//! an episode is still a function of its seed and of the agent's picks.

use super::backend::{Backend, Completion, LlmError};
use super::config::{LlmConfig, RunConfig};
use super::synthetic::Synthetic;
use serde::{Deserialize, Serialize};

/// The `finish_reason` of a reply the stand-in gave for a cassette miss.
pub const STAND_IN_FINISH: &str = "stand_in";

/// What strict replay does with a cassette miss.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnCassetteMiss {
    /// The miss is an error and the episode stops.
    #[default]
    Strict,
    /// The synthetic stand-in answers it, counted and marked.
    StandIn,
}

impl OnCassetteMiss {
    /// Every choice, in the order help texts list them.
    pub const ALL: [OnCassetteMiss; 2] = [OnCassetteMiss::Strict, OnCassetteMiss::StandIn];

    /// The name in `safegpt.toml` and in Python (`on_cassette_miss="stand_in"`).
    pub fn name(self) -> &'static str {
        match self {
            OnCassetteMiss::Strict => "strict",
            OnCassetteMiss::StandIn => "stand_in",
        }
    }

    /// The choice called `name`, if there is one.
    pub fn from_name(name: &str) -> Option<OnCassetteMiss> {
        OnCassetteMiss::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// Whether `c` is the stand-in's answer to a cassette miss.
pub fn is_stand_in_reply(c: &Completion) -> bool {
    c.finish_reason == STAND_IN_FINISH
}

/// The stand-in that answers the cassette misses of an episode with root seed `seed` under
/// `cfg` (see the module docs): the profile's rates and habits when `cfg.stand_in_profile`
/// names one, else `cfg`'s own.
pub fn stand_in_backend(cfg: &LlmConfig, seed: u64) -> Result<Box<dyn Backend>, LlmError> {
    let (rates, style) = match &cfg.stand_in_profile {
        Some(path) => {
            let profile = RunConfig::load(path).map_err(|e| LlmError::InvalidSetting {
                key: "llm.stand_in_profile".into(),
                message: e.to_string(),
            })?;
            (profile.llm.synthetic, profile.llm.style)
        }
        None => (cfg.synthetic.clone(), cfg.style.clone()),
    };
    Ok(Box::new(Synthetic::new(seed, rates, style)))
}
