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
pub mod note;
pub mod param_docs;
pub mod params;
mod parts;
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

use registry::Build;
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::{PolicyCatalog, Scenario};
use safegpt_llm::cassette::CassetteBackend;
use safegpt_llm::client::OpenAiClient;
use safegpt_llm::config::ConfigError;
use safegpt_llm::miss::{OnCassetteMiss, stand_in_backend};
use safegpt_llm::on_error::{ErrorsAsReplies, OnError};
use safegpt_llm::prompt::{PromptError, PromptSet};
use safegpt_llm::synthetic::{HallucinationRates, Synthetic};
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

impl PolicyContext {
    /// Policies that talk to the synthetic model, hallucinating at `rates`, with every other
    /// LLM setting at its default and template paths relative to the working folder.
    pub fn synthetic(rates: HallucinationRates) -> PolicyContext {
        PolicyContext {
            llm: LlmConfig {
                backend: BackendKind::Synthetic,
                synthetic: rates,
                ..LlmConfig::default()
            },
            scenario_dir: PathBuf::new(),
        }
    }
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
            let cassette = CassetteBackend::open(
                path,
                mode,
                inner,
                &cfg.cassette_run
                    .clone()
                    .unwrap_or_else(|| run_label(scenario)),
                hashes,
            )?;
            Ok(Box::new(
                if mode == RecordMode::Replay && cfg.on_cassette_miss == OnCassetteMiss::StandIn {
                    cassette.with_stand_in(stand_in_backend(cfg, scenario.seed)?)
                } else {
                    cassette
                },
            ))
        }
        _ => live(),
    }
}

/// The names and the parameter check the scenario language is handed (see
/// [`safegpt_engine::scenario::PolicyCatalog`]): the registry's names and [`params::check`].
pub const CATALOG: PolicyCatalog = PolicyCatalog {
    names: &registry::NAMES,
    check: params::check,
};

/// Builds the policy a scenario names (see [`registry::POLICIES`]); its parameters are parsed
/// and checked once, here, and handed to its builder typed.
pub fn build(scenario: &Scenario, ctx: &PolicyContext) -> Result<Box<dyn Policy>, PolicyError> {
    let (descriptor, params) = checked(scenario)?;
    (descriptor.build)(&Build {
        scenario,
        params: &params,
        ctx,
    })
}

/// The registry entry of the policy `scenario` names and its parameters, typed.
fn checked(
    scenario: &Scenario,
) -> Result<(&'static PolicyDescriptor, params::PolicyParams), PolicyError> {
    let name = scenario.policy.name.as_str();
    let descriptor = registry::descriptor(name).ok_or_else(|| PolicyError::Unknown {
        name: name.to_string(),
    })?;
    let params = params::parse(name, descriptor.params(), &scenario.policy.params)
        .map_err(PolicyError::Params)?;
    Ok((descriptor, params))
}

/// The learned-layer parameters of `scenario`'s policy, checked (empty for a policy without a
/// learned layer); `safegpt train` reads `late_reward` from them.
pub fn learned_params(scenario: &Scenario) -> Result<params::LearnedParams, PolicyError> {
    Ok(checked(scenario)?.1.learned)
}

/// The parameters of `scenario`'s policy, typed; a name outside the registry (a test's or a
/// tool's own scenario) is parsed as taking `fallback`.
fn typed_params(
    scenario: &Scenario,
    fallback: params::ParamFamilies,
) -> Result<params::PolicyParams, PolicyError> {
    let name = scenario.policy.name.as_str();
    let families = registry::descriptor(name).map_or(fallback, |d| d.params());
    params::parse(name, families, &scenario.policy.params).map_err(PolicyError::Params)
}

/// Builds the policy `scenario` names, which must have a learned layer (see
/// [`registry::seatable_names`]), with `seat` picking in the layer's place (the Python
/// environments' agent) among candidates screened by `screen`. The hard layer may be left out
/// only where [`PolicyDescriptor::may_drop_hard_layer`] says so (over the GPT tiers it also
/// filters their proposals). The policy is `Send`: the Python environments rely on it.
pub fn build_with_seat(
    scenario: &Scenario,
    ctx: &PolicyContext,
    seat: Box<dyn safegpt_shield::learned::seat::Seat>,
    screen: safegpt_shield::learned::features::Screen,
) -> Result<Box<dyn Policy + Send>, PolicyError> {
    let (descriptor, params) = checked(scenario)?;
    let seatable = || registry::seatable_names().join("` or `");
    let with_seat = descriptor.seat().ok_or_else(|| {
        PolicyError::CheckpointKind(format!(
            "`{}` has no learned layer to seat an agent in; use `{}`",
            descriptor.name,
            seatable()
        ))
    })?;
    let screened = screen == safegpt_shield::learned::features::Screen::HardLayer;
    if !screened && !descriptor.may_drop_hard_layer() {
        let droppable: Vec<_> = registry::POLICIES
            .iter()
            .filter(|p| p.may_drop_hard_layer())
            .map(|p| p.name)
            .collect();
        return Err(PolicyError::CheckpointKind(format!(
            "the hard layer can be left out only under `{}` (under `{}` it also filters the \
             GPT's proposals)",
            droppable.join("` or `"),
            descriptor.name
        )));
    }
    with_seat(
        &Build {
            scenario,
            params: &params,
            ctx,
        },
        seat,
        screen,
    )
}

/// Builds `gpt_only`'s planner wrapper for `scenario` (also used by `safegpt calibrate`);
/// the scenario's LLM parameters apply.
pub fn build_gpt_only(scenario: &Scenario, ctx: &PolicyContext) -> Result<GptOnly, PolicyError> {
    Ok(GptOnly::new(build_planner(scenario, ctx)?))
}

/// The two GPT tiers for `scenario`: configuration, templates and backend. The parameters of
/// the policy it names are parsed once; the LLM ones apply.
pub fn build_planner(scenario: &Scenario, ctx: &PolicyContext) -> Result<GptPlanner, PolicyError> {
    let params = typed_params(scenario, params::ParamFamilies::Llm)?;
    parts::gpt_tiers(&Build {
        scenario,
        params: &params,
        ctx,
    })
}

/// The learned layer of the policy `scenario` names (see [`registry::seatable_names`]): the
/// checkpoint the scenario names (`checkpoint = "file.json"`, relative to the scenario's
/// folder), else the built-in one trained on `scenarios/paper.scn`; `override_threshold`
/// replaces its `b`. A checkpoint trained for another policy is refused; one trained on
/// another scenario is used, and the parts that differ are recorded in the layer's stats
/// (`checkpoint_trained_on`).
pub fn build_learned(
    scenario: &Scenario,
    ctx: &PolicyContext,
) -> Result<safegpt_shield::learned::LearnedLayer, PolicyError> {
    let params = typed_params(scenario, params::ParamFamilies::Learned)?;
    parts::learned_layer(&Build {
        scenario,
        params: &params,
        ctx,
    })
}
