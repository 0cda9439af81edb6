//! Checkpoints: a trained learned layer as JSON text that `run`, `compare` and `train`
//! (to continue) can load. This module only parses and prints; reading and writing files is
//! `safegpt-policies`' job (`checkpoint_file`), so the shield does no IO.
//!
//! A checkpoint holds the three networks, the multipliers, the hyper-parameters, the reward
//! specification and where it came from (scenario and its fingerprint, seed, episodes,
//! version). Format 3 adds deadlines: four slack features and the `lateness` channel. A
//! format-2 file (four channels, 23 features) still loads, upgraded: its networks read the new
//! features with zero weights and its cost critic's lateness output is 0, so its decisions do
//! not change; the lateness channel is off and a late delivery earns the full reward, as it
//! did when it was trained. [`Checkpoint::upgraded_from`] says so, for a warning. Format-1
//! files are refused with a hint to retrain. Optimiser moments
//! and target networks are not stored: continuing from a checkpoint restarts them. Floats are
//! written in their shortest exact form and read back bit for bit.

use super::agent::Agent;
use super::features::RewardSpec;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use thiserror::Error;

/// Format tag written into every checkpoint.
pub const FORMAT: &str = "safegpt-checkpoint/3";

/// The previous format, which [`Checkpoint::from_json`] upgrades.
pub const FORMAT_2: &str = "safegpt-checkpoint/2";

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
    /// The format the file was written in, when it was upgraded on loading (never written).
    #[serde(skip)]
    pub upgraded_from: Option<String>,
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
        let mut value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| invalid(e.to_string()))?;
        let upgraded_from = if value.get("format").and_then(|f| f.as_str()) == Some(FORMAT_2) {
            upgrade_from_2(&mut value).map_err(invalid)?;
            Some(FORMAT_2.to_string())
        } else {
            None
        };
        let mut c: Checkpoint =
            serde_json::from_value(value).map_err(|e| invalid(e.to_string()))?;
        c.upgraded_from = upgraded_from;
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

/// Rewrites a format-2 checkpoint as format 3 in place (see the module docs): zero input
/// weights for the deadline features, a zero lateness output of the cost critic, a zero
/// lateness multiplier, the channel off and late deliveries rewarded in full.
fn upgrade_from_2(c: &mut serde_json::Value) -> Result<(), String> {
    use super::features::{COST_CHANNELS, FEATURES, LATENESS};
    use serde_json::{Value, json};
    let old_features = FEATURES - 4;
    let agent = c.get_mut("agent").ok_or("no `agent`")?;
    for net in ["actor", "q_reward", "q_cost"] {
        pad_columns(&mut agent[net]["w1"], old_features, FEATURES)?;
    }
    pad_rows(&mut agent["q_cost"]["w2"], COST_CHANNELS - 1, COST_CHANNELS)?;
    pad_rows(&mut agent["q_cost"]["b2"], COST_CHANNELS - 1, COST_CHANNELS)?;
    let budget = super::agent::AgentConfig::default().budgets[LATENESS];
    let config = agent.get_mut("config").ok_or("no `agent.config`")?;
    config["lateness_channel"] = Value::Bool(false);
    config["work_conserving"] = Value::Bool(false);
    if let Some(b) = config.get_mut("budgets").and_then(Value::as_array_mut) {
        b.push(json!(budget));
    }
    if let Some(m) = agent["lagrange"]
        .get_mut("multipliers")
        .and_then(Value::as_array_mut)
    {
        m.push(json!({"value": 0.0, "budget": budget, "integral": 0.0,
            "error_ema": 0.0, "cost_ema": 0.0, "cost_history": []}));
    }
    c["reward"]["late_delivery"] = json!(1.0);
    c["format"] = json!(FORMAT);
    Ok(())
}

/// The `dim` and `data` of an ndarray serialised by serde.
fn array_parts(
    a: &mut serde_json::Value,
) -> Result<(Vec<usize>, &mut Vec<serde_json::Value>), String> {
    let dim: Vec<usize> = a
        .get("dim")
        .and_then(|d| serde_json::from_value(d.clone()).ok())
        .ok_or("an array without `dim`")?;
    let data = a
        .get_mut("data")
        .and_then(serde_json::Value::as_array_mut)
        .ok_or("an array without `data`")?;
    Ok((dim, data))
}

/// Widens a `rows × from` matrix to `rows × to` with zero columns on the right.
fn pad_columns(a: &mut serde_json::Value, from: usize, to: usize) -> Result<(), String> {
    let (dim, data) = array_parts(a)?;
    if dim.len() != 2 || dim[1] != from || data.len() != dim[0] * from {
        return Err(format!(
            "a weight matrix of shape {dim:?}, expected [_, {from}]"
        ));
    }
    let rows: Vec<serde_json::Value> = data
        .chunks(from)
        .flat_map(|row| row.iter().cloned().chain((from..to).map(|_| 0.0.into())))
        .collect();
    *data = rows;
    a["dim"] = serde_json::json!([dim[0], to]);
    Ok(())
}

/// Lengthens a vector or a `from × cols` matrix to `to` rows with zeros.
fn pad_rows(a: &mut serde_json::Value, from: usize, to: usize) -> Result<(), String> {
    let (mut dim, data) = array_parts(a)?;
    let width: usize = dim.iter().skip(1).product();
    if dim.first() != Some(&from) || data.len() != from * width {
        return Err(format!(
            "an output layer of shape {dim:?}, expected [{from}, ..]"
        ));
    }
    data.extend((0..(to - from) * width).map(|_| 0.0.into()));
    dim[0] = to;
    a["dim"] = serde_json::json!(dim);
    Ok(())
}
