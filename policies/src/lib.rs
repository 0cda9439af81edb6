//! Policies: who decides where each drone goes, and the registry that lists them.
//!
//! [`registry::POLICIES`] is the one list of policies; [`build`] builds the one a scenario
//! names, after [`params::parse`] has checked its parameters.
//!
//! Invariant: file IO here is limited to reading what a scenario names (checkpoints, prompt
//! templates) and the cassettes the LLM crate opens; results are written by `safegpt-lab`.

pub mod checkpoint_file;
mod classical;
mod gpt;
mod gpt_rules;
mod greedy;
pub mod params;
mod planner;
pub mod registry;
mod rl_only;
mod safegpt;
pub mod stats;

pub use classical::{Classical, ClassicalParams};
pub use gpt::{GptOnly, GptPlanner, LastProposal, Proposal, TierCounts};
pub use gpt_rules::GptRules;
pub use greedy::Greedy;
pub use planner::Planner;
pub use registry::{POLICIES, PolicyDescriptor, descriptor};
pub use rl_only::RlOnly;
pub use safegpt::{OverrideCounts, SafeGpt};
pub use stats::PolicyStats;

use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use safegpt_llm::cassette::CassetteBackend;
use safegpt_llm::client::OpenAiClient;
use safegpt_llm::config::ConfigError;
use safegpt_llm::on_error::{ErrorsAsReplies, OnError};
use safegpt_llm::prompt::{PromptError, PromptSet};
use safegpt_llm::synthetic::Synthetic;
use safegpt_llm::{Backend, BackendKind, LlmConfig, LlmError, RecordMode};
use std::path::PathBuf;
use thiserror::Error;

/// Why a policy could not be built.
#[derive(Debug, Error)]
pub enum PolicyError {
    /// The name is unknown.
    #[error("unknown policy `{name}`; available: {}", registry::names().join(", "))]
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
    /// The learned layer's checkpoint could not be loaded.
    #[error(transparent)]
    Checkpoint(#[from] safegpt_shield::learned::checkpoint::CheckpointError),
    /// Policy parameters that are unknown, wrongly typed or out of range (all of them).
    #[error("{}", safegpt_llm::config::problem_list(.0))]
    Params(Vec<safegpt_engine::scenario::ParamProblem>),
    /// The checkpoint cannot serve this policy.
    #[error("{0}")]
    CheckpointKind(String),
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
        let backend: Box<dyn Backend> = match cfg.backend {
            BackendKind::Synthetic => Box::new(Synthetic::new(
                scenario.seed,
                cfg.synthetic.clone(),
                cfg.style.clone(),
            )),
            BackendKind::Adversary => Box::new(safegpt_llm::adversary::Adversary::new(
                scenario.seed,
                &cfg.adversary,
            )),
            BackendKind::Openai => {
                let client = |base_url: &str| -> Result<Box<dyn Backend>, LlmError> {
                    let mut server = cfg.server.clone();
                    server.base_url = base_url.to_string();
                    Ok(Box::new(OpenAiClient::new(server)?.with_gate(
                        safegpt_llm::gate::Gate::shared(
                            base_url,
                            cfg.concurrency,
                            cfg.requests_per_minute,
                        ),
                    )))
                };
                let default = cfg.server.base_url.as_str();
                match (&cfg.global.base_url, &cfg.on_device.base_url) {
                    (None, None) => client(default)?,
                    (g, d) => Box::new(safegpt_llm::route::TierRouter::new(
                        client(g.as_deref().unwrap_or(default))?,
                        client(d.as_deref().unwrap_or(default))?,
                    )),
                }
            }
        };
        // Below the cassette, so failed calls are recorded and replay the same way.
        Ok(match cfg.on_error {
            OnError::Stop => backend,
            OnError::Fallback => Box::new(ErrorsAsReplies::new(backend)),
        })
    };
    let cassette = cfg.cassette_for(scenario.seed, &scenario.policy.name);
    match (&cassette, cfg.mode) {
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
                &cfg.cassette_run
                    .clone()
                    .unwrap_or_else(|| run_label(scenario)),
                hashes,
            )?))
        }
        _ => live(),
    }
}

/// Builds the policy a scenario names (see [`registry::POLICIES`]).
pub fn build(scenario: &Scenario, ctx: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    (checked_descriptor(scenario)?.build)(scenario, ctx)
}

/// The registry entry of the policy `scenario` names, after its parameters are checked.
fn checked_descriptor(scenario: &Scenario) -> Result<&'static PolicyDescriptor, PolicyError> {
    let name = scenario.policy.name.as_str();
    let descriptor = registry::descriptor(name).ok_or_else(|| PolicyError::Unknown {
        name: name.to_string(),
    })?;
    params::parse(name, descriptor.params, &scenario.policy.params).map_err(PolicyError::Params)?;
    Ok(descriptor)
}

fn build_greedy(_: &Scenario, _: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    Ok(Box::new(Greedy))
}

fn build_classical(_: &Scenario, _: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    Ok(Box::new(Classical::new()))
}

fn build_fleet_planner(
    scenario: &Scenario,
    _: &PolicyContext,
) -> Result<Box<dyn Policy>, PolicyError> {
    let typed = params::parse(
        "planner",
        params::ParamFamilies::None,
        &scenario.policy.params,
    )
    .map_err(PolicyError::Params)?;
    let hold_s = typed
        .dispatch
        .hold
        .unwrap_or(params::DispatchParams::DEFAULT_HOLD_S);
    Ok(Box::new(Planner::with_hold(hold_s)))
}

fn build_gpt_only_boxed(
    scenario: &Scenario,
    ctx: &PolicyContext,
) -> Result<Box<dyn Policy>, PolicyError> {
    Ok(Box::new(build_gpt_only(scenario, ctx)?))
}

fn build_gpt_rules(
    scenario: &Scenario,
    ctx: &PolicyContext,
) -> Result<Box<dyn Policy>, PolicyError> {
    let typed = params::parse(
        "gpt_rules",
        params::ParamFamilies::Llm,
        &scenario.policy.params,
    )
    .map_err(PolicyError::Params)?;
    let mut planner_scenario = scenario.clone();
    planner_scenario.policy.params.remove("shield");
    let mut rules = safegpt_shield::hard::RuleSet::default();
    if let Some(on) = typed.shield.no_progress {
        rules.no_progress = on;
    }
    Ok(Box::new(GptRules::with_rules(
        build_planner(&planner_scenario, ctx)?,
        rules,
    )))
}

fn build_safegpt(scenario: &Scenario, ctx: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    Ok(Box::new(safegpt_over(
        scenario,
        ctx,
        build_learned(scenario, ctx)?,
    )?))
}

fn safegpt_over(
    scenario: &Scenario,
    ctx: &PolicyContext,
    layer: safegpt_shield::learned::LearnedLayer,
) -> Result<SafeGpt, PolicyError> {
    let mut llm_scenario = scenario.clone();
    llm_scenario.policy.params = llm_params(&scenario.policy.params);
    Ok(SafeGpt::new(build_planner(&llm_scenario, ctx)?, layer))
}

fn build_rl_only(scenario: &Scenario, ctx: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    Ok(Box::new(RlOnly::new(build_learned(scenario, ctx)?)))
}

/// Builds the policy `scenario` names, which must have a learned layer (`safegpt` or
/// `rl_only`), with `seat` picking in the layer's place (the Python environments' agent) among
/// candidates screened by `screen` (only `rl_only` may go without the hard layer: `safegpt`'s
/// hard layer also filters the GPT's proposals). The policy is `Send`: the Python
/// environments rely on it.
pub fn build_with_seat(
    scenario: &Scenario,
    ctx: &PolicyContext,
    seat: Box<dyn safegpt_shield::learned::seat::Seat>,
    screen: safegpt_shield::learned::features::Screen,
) -> Result<Box<dyn Policy + Send>, PolicyError> {
    let name = checked_descriptor(scenario)?.name;
    let screened = screen == safegpt_shield::learned::features::Screen::HardLayer;
    match name {
        "safegpt" if !screened => {
            return Err(PolicyError::CheckpointKind(
                "the hard layer can be left out only under `rl_only` (under `safegpt` it also \
                 filters the GPT's proposals)"
                    .into(),
            ));
        }
        "safegpt" | "rl_only" => {}
        other => {
            return Err(PolicyError::CheckpointKind(format!(
                "`{other}` has no learned layer to seat an agent in; use `safegpt` or `rl_only`"
            )));
        }
    }
    let layer = build_learned(scenario, ctx)?
        .with_seat(seat)
        .with_screen(screen);
    Ok(if name == "safegpt" {
        Box::new(safegpt_over(scenario, ctx, layer)?)
    } else {
        Box::new(RlOnly::new(layer))
    })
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
            let mut planner = GptPlanner::new(
                backend,
                prompts,
                cfg.global.clone(),
                cfg.on_device.clone(),
                cfg.memory_in_prompt,
                cfg.max_customers,
            );
            if cfg.follow_route {
                planner = planner.with_fleet_plan();
            }
            Ok(planner)
        }
    }
}

/// The policy parameters that are not the learned layer's (see [`params::LEARNED_KEYS`]).
pub fn llm_params(
    params: &std::collections::BTreeMap<String, serde_json::Value>,
) -> std::collections::BTreeMap<String, serde_json::Value> {
    params
        .iter()
        .filter(|(k, _)| !params::LEARNED_KEYS.contains(&k.as_str()))
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}

/// The learned layer of `safegpt` or `rl_only`: the checkpoint the scenario names
/// (`checkpoint = "file.json"`, relative to the scenario's folder), else the built-in one
/// trained on `scenarios/paper.scn`; `override_threshold` replaces its `b`. A checkpoint
/// trained for another policy is refused; one trained on another scenario is used, and the
/// parts that differ are recorded in the layer's stats (`checkpoint_trained_on`).
pub fn build_learned(
    scenario: &Scenario,
    ctx: &PolicyContext,
) -> Result<safegpt_shield::learned::LearnedLayer, PolicyError> {
    let name = scenario.policy.name.as_str();
    let families = registry::descriptor(name).map_or(params::ParamFamilies::Learned, |d| d.params);
    let typed = params::parse(name, families, &scenario.policy.params)
        .map_err(PolicyError::Params)?
        .learned;
    let mut checkpoint = match &typed.checkpoint {
        Some(path) => checkpoint_file::load(&ctx.scenario_dir.join(path))?,
        None => registry::built_in_checkpoint(name).ok_or_else(|| {
            PolicyError::CheckpointKind(format!(
                "`{name}` has no built-in checkpoint; name one with `checkpoint = \"file.json\"`"
            ))
        })??,
    };
    if checkpoint.policy != name {
        return Err(PolicyError::CheckpointKind(format!(
            "the checkpoint {} was trained for `{}`, not `{name}`; train one with `safegpt train --policy {name}`",
            typed.checkpoint.as_deref().unwrap_or("(built-in)"),
            checkpoint.policy
        )));
    }
    if let Some(b) = typed.override_threshold {
        checkpoint.agent.config.override_threshold = b;
    }
    let differs = checkpoint
        .trained_on
        .differences(&safegpt_engine::scenario::Fingerprint::of(scenario))
        .into_iter()
        .map(String::from)
        .collect();
    let trained_on = safegpt_shield::learned::TrainedOn {
        scenario: checkpoint.scenario.clone(),
        differs,
    };
    Ok(safegpt_shield::learned::LearnedLayer::new(
        std::sync::Arc::new(checkpoint.agent),
        checkpoint.reward,
        safegpt_shield::learned::features::Scale::of(scenario),
    )
    .trained_on(trained_on))
}
