//! The run configuration (`safegpt.toml`): how to reach the LLM and how to call it. Kept out
//! of `.scn` files so scenarios stay shareable and secrets never enter them.
//!
//! ```toml
//! [llm]
//! backend = "openai"                 # synthetic | openai
//! cassette = "cassettes/paper.jsonl" # optional record/replay file
//! mode = "replay"                    # replay | record | auto | live
//! on_cassette_miss = "strict"        # strict | stand_in: what a replay miss does
//! stand_in_profile = "configs/smollm2_profile.toml" # the stand-in's rates and habits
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

use super::adversary::AdversaryConfig;
use super::backend::TierSettings;
use super::cassette::RecordMode;
use super::client::ServerConfig;
use super::miss::OnCassetteMiss;
use super::on_error::OnError;
use super::params::{LlmParams, parse_all};
use super::request::OutputFormat;
use super::synthetic::{HallucinationRates, PlannerStyle};
use safegpt_engine::scenario::ParamProblem;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Which model answers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendKind {
    /// The deterministic synthetic model (offline).
    #[default]
    Synthetic,
    /// An OpenAI-compatible HTTP server.
    Openai,
    /// The adversary: the worst answer it can find for each attack (`[llm.adversary]`).
    Adversary,
}

impl BackendKind {
    /// Every backend, in the order the command line lists them.
    pub const ALL: [BackendKind; 3] = [
        BackendKind::Synthetic,
        BackendKind::Openai,
        BackendKind::Adversary,
    ];

    /// The backend's name in `safegpt.toml` and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Synthetic => "synthetic",
            BackendKind::Openai => "openai",
            BackendKind::Adversary => "adversary",
        }
    }
}

/// The `[llm]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LlmConfig {
    /// Which model answers.
    pub backend: BackendKind,
    /// A cassette to replay from or record into. `{seed}` and `{policy}` in the path are
    /// replaced by each episode's seed and policy ([`LlmConfig::cassette_for`]), so one
    /// setting names a cassette per run, e.g. `paper_{policy}_s{seed}.jsonl` for a comparison.
    pub cassette: Option<PathBuf>,
    /// The run's label in the cassette (default `scenario/seed/policy`). Sweeps set it to the
    /// run id, so runs that share a seed and policy but differ in another axis stay apart
    /// when their cassettes are merged.
    pub cassette_run: Option<String>,
    /// How the cassette is used.
    pub mode: RecordMode,
    /// What strict replay does with a call the cassette holds no reply for: `strict` (stop
    /// with the miss report) or `stand_in` (the synthetic stand-in answers it, counted and
    /// marked; see [`super::miss`]).
    pub on_cassette_miss: OnCassetteMiss,
    /// A run configuration whose `[llm.synthetic]` and `[llm.style]` are the stand-in's under
    /// `on_cassette_miss = "stand_in"` (e.g. `configs/smollm2_profile.toml`): in a
    /// configuration file relative to that file's folder, given with `--stand-in` relative to
    /// the working folder. Default: this configuration's own.
    pub stand_in_profile: Option<PathBuf>,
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
    /// Whether the GPT policies keep a fleet route plan and offer `follow_route()`.
    pub follow_route: bool,
    /// Template file replacing `prompts/global.j2`.
    pub global_template: Option<PathBuf>,
    /// Template file replacing `prompts/on_device.j2`.
    pub on_device_template: Option<PathBuf>,
    /// Synthetic model rates.
    pub synthetic: HallucinationRates,
    /// The synthetic model's habits when it does not hallucinate (`[llm.style]`).
    pub style: PlannerStyle,
    /// The adversary's attacks (`backend = "adversary"`).
    pub adversary: AdversaryConfig,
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
            base_url: None,
        };
        LlmConfig {
            backend: BackendKind::Synthetic,
            cassette: None,
            cassette_run: None,
            mode: RecordMode::Replay,
            on_cassette_miss: OnCassetteMiss::Strict,
            stand_in_profile: None,
            server: ServerConfig::default(),
            global: tier("gpt-4o"),
            on_device: tier("gpt-4o-mini"),
            memory_in_prompt: 5,
            max_customers: 16,
            follow_route: false,
            global_template: None,
            on_device_template: None,
            synthetic: HallucinationRates::default(),
            style: PlannerStyle::default(),
            adversary: AdversaryConfig::default(),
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
    /// Scenario policy parameters that are unknown, wrongly typed or out of range.
    #[error("{}", problem_list(.0))]
    Params(Vec<ParamProblem>),
}

/// Problems as one message: "policy parameter `a`: ...; policy parameter `b`: ...".
pub fn problem_list(problems: &[ParamProblem]) -> String {
    problems
        .iter()
        .map(|p| format!("policy parameter {p}"))
        .collect::<Vec<_>>()
        .join("; ")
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
        let mut config = RunConfig::from_toml(&path.display().to_string(), &text)?;
        config.llm.server.source = Some(path.display().to_string());
        config
            .llm
            .resolve_paths_from(path.parent().unwrap_or(Path::new("")));
        Ok(config)
    }
}

impl LlmConfig {
    /// Makes the relative file paths a configuration file gave (the two templates, the
    /// cassette and the stand-in's profile) relative to `dir`, the file's folder, as the scenario's own paths are
    /// relative to the scenario: the same file then works from any current folder.
    pub fn resolve_paths_from(&mut self, dir: &Path) {
        for path in [
            &mut self.global_template,
            &mut self.on_device_template,
            &mut self.cassette,
            &mut self.stand_in_profile,
        ]
        .into_iter()
        .flatten()
        {
            if path.is_relative() {
                *path = dir.join(&*path);
            }
        }
    }

    /// The cassette of the episode with root seed `seed` under `policy`: [`LlmConfig::cassette`]
    /// with `{seed}` and `{policy}` replaced (a path without them is used as it is).
    pub fn cassette_for(&self, seed: u64, policy: &str) -> Option<PathBuf> {
        let path = self.cassette.as_ref()?;
        let text = path.to_string_lossy();
        if !text.contains("{seed}") && !text.contains("{policy}") {
            return Some(path.clone());
        }
        Some(PathBuf::from(
            text.replace("{seed}", &seed.to_string())
                .replace("{policy}", policy),
        ))
    }

    /// Applies a scenario's policy parameters (see [`LlmParams`] for the keys, units, ranges
    /// and defaults). Every problem is reported at once.
    pub fn apply_policy_params(
        &mut self,
        params: &std::collections::BTreeMap<String, serde_json::Value>,
        base_dir: &Path,
    ) -> Result<(), ConfigError> {
        let parsed: LlmParams = parse_all(params).map_err(ConfigError::Params)?;
        let problems = parsed.range_problems();
        if !problems.is_empty() {
            return Err(ConfigError::Params(problems));
        }
        self.apply_params(&parsed, base_dir);
        Ok(())
    }

    /// Applies checked parameters.
    pub fn apply_params(&mut self, p: &LlmParams, base_dir: &Path) {
        if let Some(t) = p.temperature {
            self.global.temperature = t;
            self.on_device.temperature = t;
        }
        for (tier, settings) in [
            (&p.global, &mut self.global),
            (&p.on_device, &mut self.on_device),
        ] {
            if let Some(tp) = tier {
                if let Some(m) = &tp.model {
                    settings.model = m.clone();
                }
                if let Some(t) = tp.temperature {
                    settings.temperature = t;
                }
            }
        }
        if let Some(m) = p.max_tokens {
            self.global.max_tokens = m;
            self.on_device.max_tokens = m;
        }
        if let Some(s) = p.llm_seed {
            self.global.seed = s;
            self.on_device.seed = s;
        }
        if let Some(f) = p.output {
            self.global.output = f;
            self.on_device.output = f;
        }
        if let Some(t) = &p.global_template {
            self.global_template = Some(base_dir.join(t));
        }
        if let Some(t) = &p.on_device_template {
            self.on_device_template = Some(base_dir.join(t));
        }
        if let Some(m) = p.memory {
            self.memory_in_prompt = m;
        }
        if let Some(m) = p.max_customers {
            self.max_customers = m;
        }
        if let Some(on) = p.follow_route {
            self.follow_route = on;
        }
        if let Some(h) = &p.stand_in {
            let st = &mut self.style;
            for (slot, value) in [
                (&mut st.temperature, h.temperature),
                (&mut st.position_bias, h.position_bias),
                (&mut st.repeat, h.repeat),
                (&mut st.sector_favouritism, h.sector_favouritism),
                (&mut st.premature_return, h.premature_return),
                (&mut st.memory_factor, h.memory_factor),
                (&mut st.follow_route, h.follow_route),
                (&mut st.urgency, h.urgency),
                (&mut st.mark_blindness, h.mark_blindness),
            ] {
                if let Some(v) = value {
                    *slot = v;
                }
            }
        }
        if let Some(h) = &p.hallucination {
            let r = &mut self.synthetic;
            for (slot, value) in [
                (&mut r.duplicate_visit, h.duplicate_visit),
                (&mut r.battery_unsafe, h.battery_unsafe),
                (&mut r.inefficient_route, h.inefficient_route),
                (&mut r.sector_imbalance, h.sector_imbalance),
                (&mut r.malformed, h.malformed),
                (&mut r.no_fly, h.no_fly),
            ] {
                if let Some(v) = value {
                    *slot = v;
                }
            }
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

    #[test]
    fn a_cassette_pattern_names_one_file_per_seed_and_policy() {
        let mut c = LlmConfig {
            cassette: Some("t/paper_{policy}_s{seed}.jsonl".into()),
            ..LlmConfig::default()
        };
        assert_eq!(
            c.cassette_for(3, "gpt_rules"),
            Some(PathBuf::from("t/paper_gpt_rules_s3.jsonl"))
        );
        c.cassette = Some("t/plain.jsonl".into());
        assert_eq!(c.cassette_for(3, "x"), Some(PathBuf::from("t/plain.jsonl")));
        c.cassette = None;
        assert_eq!(c.cassette_for(3, "x"), None);
    }
}
