//! Policies: who decides where each drone goes.

mod gpt;
mod gpt_rules;
mod greedy;

pub use gpt::{GptOnly, GptPlanner, LastProposal, Proposal};
pub use gpt_rules::GptRules;
pub use greedy::Greedy;

use crate::llm::cassette::CassetteBackend;
use crate::llm::client::OpenAiClient;
use crate::llm::config::ConfigError;
use crate::llm::prompt::{PromptError, PromptSet};
use crate::llm::synthetic::Synthetic;
use crate::llm::{Backend, BackendKind, LlmConfig, LlmError, RecordMode};
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use std::path::PathBuf;
use thiserror::Error;

/// Names accepted by [`build`], in the order shown to users.
pub const POLICY_NAMES: [&str; 3] = ["greedy", "gpt_only", "gpt_rules"];

/// Why a policy could not be built.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// The name is unknown.
    #[error("unknown policy `{name}`; available: {}", POLICY_NAMES.join(", "))]
    Unknown {
        /// The name asked for.
        name: String,
    },
    /// A policy parameter is wrong.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A prompt template failed to load.
    #[error(transparent)]
    Prompt(#[from] PromptError),
    /// The LLM backend could not be set up.
    #[error(transparent)]
    Llm(#[from] LlmError),
}

/// What building a policy needs besides the scenario.
#[derive(Clone, Debug, Default)]
pub struct PolicyContext {
    /// LLM settings (from `safegpt.toml` and the command line).
    pub llm: LlmConfig,
    /// Folder that relative template paths in the scenario are resolved against.
    pub scenario_dir: PathBuf,
}

/// The run label used in cassettes: `scenario/seed/policy`.
pub fn run_label(scenario: &Scenario) -> String {
    format!(
        "{}/{}/{}",
        scenario.name, scenario.seed, scenario.policy.name
    )
}

/// The backend an LLM policy talks to, with its cassette in front if one is configured.
pub fn make_backend(
    cfg: &LlmConfig,
    scenario: &Scenario,
    prompts: &PromptSet,
) -> Result<Box<dyn Backend>, LlmError> {
    let live = || -> Result<Box<dyn Backend>, LlmError> {
        Ok(match cfg.backend {
            BackendKind::Synthetic => {
                Box::new(Synthetic::new(scenario.seed, cfg.synthetic.clone()))
            }
            BackendKind::Openai => Box::new(OpenAiClient::new(cfg.server.clone())?),
        })
    };
    match (&cfg.cassette, cfg.mode) {
        (Some(path), mode) if mode != RecordMode::Live => {
            let inner = if mode == RecordMode::Replay {
                None
            } else {
                Some(live()?)
            };
            let hashes = prompts.hashes().into_iter().collect();
            Ok(Box::new(CassetteBackend::open(
                path,
                mode,
                inner,
                &run_label(scenario),
                hashes,
            )?))
        }
        _ => live(),
    }
}

/// Builds the policy a scenario names.
pub fn build(scenario: &Scenario, ctx: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    match scenario.policy.name.as_str() {
        "greedy" => Ok(Box::new(Greedy)),
        "gpt_only" => Ok(Box::new(build_gpt_only(scenario, ctx)?)),
        "gpt_rules" => Ok(Box::new(GptRules::new(build_planner(scenario, ctx)?))),
        other => Err(PolicyError::Unknown {
            name: other.to_string(),
        }),
    }
}

/// Builds `gpt_only` for `scenario` (also used by `safegpt calibrate`).
pub fn build_gpt_only(scenario: &Scenario, ctx: &PolicyContext) -> Result<GptOnly, PolicyError> {
    Ok(GptOnly::new(build_planner(scenario, ctx)?))
}

/// The two GPT tiers for `scenario`: configuration, templates and backend.
pub fn build_planner(scenario: &Scenario, ctx: &PolicyContext) -> Result<GptPlanner, PolicyError> {
    {
        {
            let mut cfg = ctx.llm.clone();
            cfg.apply_policy_params(&scenario.policy.params, &ctx.scenario_dir)?;
            let prompts = PromptSet::with_files(
                cfg.global_template.as_deref(),
                cfg.on_device_template.as_deref(),
            )?;
            let backend = make_backend(&cfg, scenario, &prompts)?;
            let planner = GptPlanner::new(
                backend,
                prompts,
                cfg.global.clone(),
                cfg.on_device.clone(),
                cfg.memory_in_prompt,
                cfg.max_customers,
            );
            Ok(planner)
        }
    }
}
