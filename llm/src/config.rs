//! The run configuration (`safegpt.toml`): how to reach the LLM and how to call it. Kept out
//! of `.scn` files so scenarios stay shareable and secrets never enter them.
//!
//! ```toml
//! [llm]
//! backend = "openai"                 # synthetic | openai
//! cassette = "cassettes/paper.jsonl" # optional record/replay file
//! mode = "replay"                    # replay | record | auto | live
//! on_error = "stop"                  # stop | fallback: what a failed call does to the run
//!
//! [llm.server]
//! base_url = "http://127.0.0.1:8011/v1"
//! api_key_env = "OPENAI_API_KEY"
//! concurrency = 1                    # requests of one episode in flight at once (1-64)
//!
//! [llm.global]
//! model = "gpt-4o"
//!
//! [llm.on_device]
//! model = "gpt-4o-mini"
//! ```

use super::backend::TierSettings;
use super::cassette::RecordMode;
use super::client::ServerConfig;
use super::on_error::OnError;
use super::request::OutputFormat;
use super::synthetic::HallucinationRates;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Which model answers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// The deterministic synthetic model (offline).
    #[default]
    Synthetic,
    /// An OpenAI-compatible HTTP server.
    Openai,
}

/// The `[llm]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LlmConfig {
    /// Which model answers.
    pub backend: BackendKind,
    /// A cassette to replay from or record into.
    pub cassette: Option<PathBuf>,
    /// The run's label in the cassette (default `scenario/seed/policy`). Sweeps set it to the
    /// run id, so runs that share a seed and policy but differ in another axis stay apart
    /// when their cassettes are merged.
    pub cassette_run: Option<String>,
    /// How the cassette is used.
    pub mode: RecordMode,
    /// The server.
    pub server: ServerConfig,
    /// Global GPT settings.
    pub global: TierSettings,
    /// On-Device GPT settings.
    pub on_device: TierSettings,
    /// Entries of the GPT replay buffer shown in each prompt.
    pub memory_in_prompt: usize,
    /// Most customers listed in an On-Device prompt.
    pub max_customers: usize,
    /// Template file replacing `prompts/global.j2`.
    pub global_template: Option<PathBuf>,
    /// Template file replacing `prompts/on_device.j2`.
    pub on_device_template: Option<PathBuf>,
    /// Synthetic model rates.
    pub synthetic: HallucinationRates,
    /// Most requests in flight at once across the episodes of a sweep with a live backend
    /// (within one episode, `server.concurrency` bounds them).
    pub concurrency: usize,
    /// Most requests per minute (0: unlimited).
    pub requests_per_minute: u32,
    /// What a call that still fails after the client's retries does: `stop` the episode with
    /// an error (default), or `fallback`: count it and let the policy's fallback (the shield
    /// under `gpt_rules` and `safegpt`) act. Errors of the set-up (unreachable server, bad
    /// key, cassette miss) always stop. See [`super::on_error`].
    pub on_error: OnError,
}

impl Default for LlmConfig {
    fn default() -> Self {
        let tier = |model: &str| TierSettings {
            model: model.into(),
            temperature: 0.0,
            max_tokens: 48,
            seed: 42,
            output: OutputFormat::Text,
        };
        LlmConfig {
            backend: BackendKind::Synthetic,
            cassette: None,
            cassette_run: None,
            mode: RecordMode::Replay,
            server: ServerConfig::default(),
            global: tier("gpt-4o"),
            on_device: tier("gpt-4o-mini"),
            memory_in_prompt: 5,
            max_customers: 16,
            global_template: None,
            on_device_template: None,
            synthetic: HallucinationRates::default(),
            concurrency: 4,
            requests_per_minute: 0,
            on_error: OnError::Stop,
        }
    }
}

/// The whole file.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    /// LLM settings.
    pub llm: LlmConfig,
}

/// A configuration file that cannot be used.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// Unreadable.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// Not valid TOML for this schema.
    #[error("{path}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong, with line and column.
        message: String,
    },
    /// A scenario policy parameter has the wrong type.
    #[error("policy parameter `{key}`: {message}")]
    Param {
        /// The parameter.
        key: String,
        /// What is wrong.
        message: String,
    },
}

impl RunConfig {
    /// Parses TOML text.
    pub fn from_toml(path: &str, text: &str) -> Result<RunConfig, ConfigError> {
        let config: RunConfig = toml::from_str(text).map_err(|e| ConfigError::Invalid {
            path: path.into(),
            message: e.to_string(),
        })?;
        config
            .llm
            .server
            .validate()
            .map_err(|e| ConfigError::Invalid {
                path: path.into(),
                message: e.to_string(),
            })?;
        Ok(config)
    }

    /// Reads `path`.
    pub fn load(path: &Path) -> Result<RunConfig, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.display().to_string(),
            source,
        })?;
        RunConfig::from_toml(&path.display().to_string(), &text)
    }
}

impl LlmConfig {
    /// Applies a scenario's policy parameters (model names, temperature, templates, synthetic
    /// rates). Keys: `global_model`, `on_device_model`, `temperature`, `max_tokens`,
    /// `llm_seed`, `output`, `global_template`, `on_device_template`, `memory`,
    /// `max_customers`, and `hallucination.<kind>` or `<kind>_rate` for the synthetic model.
    pub fn apply_policy_params(
        &mut self,
        params: &std::collections::BTreeMap<String, serde_json::Value>,
        base_dir: &Path,
    ) -> Result<(), ConfigError> {
        let num = |k: &str, v: &serde_json::Value| -> Result<f64, ConfigError> {
            v.as_f64().ok_or_else(|| ConfigError::Param {
                key: k.into(),
                message: format!("expected a number, found {v}"),
            })
        };
        let text = |k: &str, v: &serde_json::Value| -> Result<String, ConfigError> {
            v.as_str()
                .map(str::to_string)
                .ok_or_else(|| ConfigError::Param {
                    key: k.into(),
                    message: format!("expected text, found {v}"),
                })
        };
        let mut flat = Vec::new();
        flatten("", params.iter(), &mut flat);
        for (key, v) in &flat {
            let key = key.as_str();
            let k = key.replace(['-', '.'], "_");
            match k.as_str() {
                "global_model" => self.global.model = text(key, v)?,
                "on_device_model" => self.on_device.model = text(key, v)?,
                "temperature" => {
                    let t = num(key, v)?;
                    self.global.temperature = t;
                    self.on_device.temperature = t;
                }
                "global_temperature" => self.global.temperature = num(key, v)?,
                "on_device_temperature" => self.on_device.temperature = num(key, v)?,
                "max_tokens" => {
                    let m = num(key, v)? as u32;
                    self.global.max_tokens = m;
                    self.on_device.max_tokens = m;
                }
                "llm_seed" => {
                    let s = num(key, v)? as u64;
                    self.global.seed = s;
                    self.on_device.seed = s;
                }
                "output" => {
                    let f: OutputFormat =
                        serde_json::from_value(v.clone()).map_err(|e| ConfigError::Param {
                            key: key.to_string(),
                            message: e.to_string(),
                        })?;
                    self.global.output = f;
                    self.on_device.output = f;
                }
                "global_template" => self.global_template = Some(base_dir.join(text(key, v)?)),
                "on_device_template" => {
                    self.on_device_template = Some(base_dir.join(text(key, v)?))
                }
                "shield" | "shield_" => {}
                _ if k.starts_with("shield_")
                    || k.starts_with("rl_")
                    || k.starts_with("train_") => {}
                "memory" => self.memory_in_prompt = num(key, v)? as usize,
                "max_customers" => self.max_customers = num(key, v)? as usize,
                _ => {
                    let kind = k
                        .strip_prefix("hallucination_")
                        .or_else(|| k.strip_suffix("_rate"));
                    if let Some(kind) = kind {
                        let rate = num(key, v)?;
                        let r = &mut self.synthetic;
                        let known = match kind {
                            "duplicate_visit" => &mut r.duplicate_visit,
                            "battery_unsafe" | "battery" => &mut r.battery_unsafe,
                            "inefficient_route" | "route_efficiency" => &mut r.inefficient_route,
                            "sector_imbalance" | "sector_balance" => &mut r.sector_imbalance,
                            "malformed" => &mut r.malformed,
                            "no_fly" => &mut r.no_fly,
                            _ => {
                                return Err(unknown(key));
                            }
                        };
                        *known = rate;
                    } else {
                        return Err(unknown(key));
                    }
                }
            }
        }
        Ok(())
    }
}

/// The LLM parameters a scenario's `policy { }` block may set.
pub const LLM_PARAMS: &str = "global.model, on_device.model, temperature, global.temperature, \
on_device.temperature, max_tokens, llm_seed, output, global_template, on_device_template, memory, \
max_customers, hallucination.{duplicate_visit, battery_unsafe, inefficient_route, \
sector_imbalance, malformed, no_fly}";

fn unknown(key: &str) -> ConfigError {
    ConfigError::Param {
        key: key.into(),
        message: format!("unknown parameter; the LLM policies take {LLM_PARAMS}"),
    }
}

/// Nested objects become dotted keys (`global { model = .. }` is `global.model`).
fn flatten<'a>(
    prefix: &str,
    entries: impl Iterator<Item = (&'a String, &'a serde_json::Value)>,
    out: &mut Vec<(String, serde_json::Value)>,
) {
    for (k, v) in entries {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            serde_json::Value::Object(map) => flatten(&key, map.iter(), out),
            _ => out.push((key, v.clone())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_documented_example_parses() {
        let text = r#"
[llm]
backend = "openai"
cassette = "cassettes/paper.jsonl"
mode = "replay"
on_error = "fallback"
[llm.server]
base_url = "http://127.0.0.1:8011/v1"
api_key_env = "OPENAI_API_KEY"
[llm.global]
model = "gpt-4o"
temperature = 0.0
max_tokens = 48
seed = 42
output = "text"
[llm.on_device]
model = "gpt-4o-mini"
temperature = 0.0
max_tokens = 48
seed = 42
output = "grammar"
"#;
        let c = RunConfig::from_toml("x.toml", text).unwrap();
        assert_eq!(c.llm.backend, BackendKind::Openai);
        assert_eq!(c.llm.on_device.output, OutputFormat::Grammar);
        assert_eq!(c.llm.server.base_url, "http://127.0.0.1:8011/v1");
        assert_eq!(c.llm.on_error, OnError::Fallback);
        assert_eq!(RunConfig::default().llm.on_error, OnError::Stop);
    }

    #[test]
    fn server_concurrency_defaults_to_one_and_is_range_checked() {
        let c = RunConfig::from_toml("x.toml", "").unwrap();
        assert_eq!(c.llm.server.concurrency, 1);
        let c = RunConfig::from_toml("x.toml", "[llm.server]\nconcurrency = 4\n").unwrap();
        assert_eq!(c.llm.server.concurrency, 4);
        for bad in ["0", "65"] {
            let text = format!("[llm.server]\nconcurrency = {bad}\n");
            let msg = RunConfig::from_toml("x.toml", &text)
                .unwrap_err()
                .to_string();
            assert!(
                msg.contains("llm.server.concurrency") && msg.contains("between 1 and 64"),
                "{msg}"
            );
        }
    }

    #[test]
    fn unknown_keys_are_errors_with_a_position() {
        let err = RunConfig::from_toml("x.toml", "[llm]\nbakend = 'openai'\n").unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("bakend") && msg.contains("line 2"), "{msg}");
    }
}
