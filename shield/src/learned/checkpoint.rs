//! Checkpoints: a trained learned layer as JSON text that `run`, `compare` and `train`
//! (to continue) can load. This module only parses and prints; reading and writing files is
//! `safegpt-policies`' job (`checkpoint_file`), so the shield does no IO.
//!
//! A checkpoint holds the three networks, the multipliers, the hyper-parameters, the reward
//! specification and where it came from (scenario and its fingerprint, seed, episodes,
//! version). Format 2 (issue 17) has four graded cost channels; format-1 files are refused
//! with a hint to retrain. Optimiser moments
//! and target networks are not stored: continuing from a checkpoint restarts them. Floats are
//! written in their shortest exact form and read back bit for bit.

use super::agent::Agent;
use super::features::RewardSpec;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use thiserror::Error;

/// Format tag written into every checkpoint.
pub const FORMAT: &str = "safegpt-checkpoint/2";

/// A trained learned layer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Always [`FORMAT`].
    pub format: String,
    /// Version of the safegpt package that wrote it.
    pub safegpt_version: String,
    /// The policy it was trained for (`safegpt` or `rl_only`).
    pub policy: String,
    /// Scenario trained on.
    pub scenario: String,
    /// Fingerprint of the scenario trained on, to tell when it is used on another one.
    pub trained_on: safegpt_engine::scenario::Fingerprint,
    /// Root seed of the training run.
    pub seed: u64,
    /// Episodes trained.
    pub episodes: u64,
    /// Reward and soft-cost definition used in training.
    pub reward: RewardSpec,
    /// Networks and multipliers.
    pub agent: Agent,
}

/// Why a checkpoint could not be read or written.
#[derive(Debug, Error)]
pub enum CheckpointError {
    /// The file could not be read.
    #[error("cannot read checkpoint {path}: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not a checkpoint of this format.
    #[error("{origin} is not a valid checkpoint: {message}")]
    Invalid {
        /// The file or `built-in`.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// The file could not be written.
    #[error("cannot write checkpoint {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl Checkpoint {
    /// Parses a checkpoint and checks its format and shapes. `origin` names it in errors.
    pub fn from_json(text: &str, origin: &str) -> Result<Checkpoint, CheckpointError> {
        let invalid = |message: String| CheckpointError::Invalid {
            origin: origin.to_string(),
            message,
        };
        let c: Checkpoint = serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
        if c.format != FORMAT {
            return Err(invalid(format!(
                "format `{}`, expected `{FORMAT}`",
                c.format
            )));
        }
        let a = &c.agent;
        let shapes_ok = a.actor.inputs() == super::features::FEATURES
            && a.q_reward.inputs() == super::features::FEATURES
            && a.q_cost.inputs() == super::features::FEATURES
            && a.actor.outputs() == 1
            && a.q_reward.outputs() == 1
            && a.q_cost.outputs() == super::features::COST_CHANNELS
            && a.lagrange.multipliers.len() == super::features::COST_CHANNELS;
        if !shapes_ok {
            return Err(invalid(
                "network shapes do not match this version's features; retrain with `safegpt train`"
                    .into(),
            ));
        }
        if !a.is_finite() {
            return Err(invalid("a weight is not finite".into()));
        }
        Ok(c)
    }

    /// Pretty JSON (stable field order).
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}
