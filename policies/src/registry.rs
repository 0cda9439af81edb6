//! The policy registry: one descriptor per policy, and every other place (the CLI's lists,
//! `compare`, `sweep`, `train`, the plots, the docs test) reads it. Adding a policy means one
//! row here, the policy's own file and its page in the docs.

use crate::params::ParamFamilies;
use crate::{PolicyContext, PolicyError};
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;

/// How a policy is built from a scenario and its context.
pub type BuildFn = fn(&Scenario, &PolicyContext) -> Result<Box<dyn Policy>, PolicyError>;

/// Everything the rest of the project needs to know about one policy.
#[derive(Clone, Copy)]
pub struct PolicyDescriptor {
    /// The name used in `.scn` files, on the command line and in reports.
    pub name: &'static str,
    /// One line for `--help` and the docs.
    pub summary: &'static str,
    /// Whether it asks the LLM tiers (so sweeps record a backend and cassettes apply).
    pub uses_llm: bool,
    /// Whether it has a learned layer, and so takes `checkpoint` and `override_threshold`.
    pub learned: bool,
    /// The parameters its `policy { }` block takes (see [`crate::params`]).
    pub params: ParamFamilies,
    /// Whether its hard layer takes `shield { }` parameters (`gpt_rules`; `safegpt`'s hard
    /// layer keeps only the safety rules and leaves the rest to its learned layer).
    pub hard_layer: bool,
    /// Whether it flies the fleet plan and takes `dispatch { }` parameters (`planner`).
    pub dispatch: bool,
    /// Whether `safegpt train` can train it.
    pub trainable: bool,
    /// The checkpoint built into the binary (JSON text), trained on `scenarios/paper.scn`.
    pub built_in_checkpoint: Option<&'static str>,
    /// Its colour in every figure, sRGB (Okabe-Ito, distinguishable with the common
    /// colour-vision deficiencies).
    pub colour: (u8, u8, u8),
    /// Builds it.
    pub build: BuildFn,
}

impl std::fmt::Debug for PolicyDescriptor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolicyDescriptor")
            .field("name", &self.name)
            .field("uses_llm", &self.uses_llm)
            .field("learned", &self.learned)
            .field("trainable", &self.trainable)
            .finish_non_exhaustive()
    }
}

const SAFEGPT_PAPER: &str = include_str!("../../checkpoints/paper_safegpt.json");
const RL_ONLY_PAPER: &str = include_str!("../../checkpoints/paper_rl_only.json");

/// Every policy, in the order shown to users.
pub const POLICIES: &[PolicyDescriptor] = &[
    PolicyDescriptor {
        name: "greedy",
        hard_layer: false,
        dispatch: false,
        params: ParamFamilies::None,
        summary: "nearest waiting customer of the drone's sector; no LLM",
        uses_llm: false,
        learned: false,
        trainable: false,
        built_in_checkpoint: None,
        colour: (230, 159, 0),
        build: crate::build_greedy,
    },
    PolicyDescriptor {
        name: "classical",
        hard_layer: false,
        dispatch: false,
        params: ParamFamilies::None,
        summary: "per-sector exact or 2-opt tours; no LLM",
        uses_llm: false,
        learned: false,
        trainable: false,
        built_in_checkpoint: None,
        colour: (86, 180, 233),
        build: crate::build_classical,
    },
    PolicyDescriptor {
        name: "planner",
        hard_layer: false,
        dispatch: true,
        params: ParamFamilies::None,
        summary: "the fleet planner's multi-trip plan across sectors; no LLM",
        uses_llm: false,
        learned: false,
        trainable: false,
        built_in_checkpoint: None,
        colour: (0, 0, 0),
        build: crate::build_fleet_planner,
    },
    PolicyDescriptor {
        name: "gpt_only",
        hard_layer: false,
        dispatch: false,
        params: ParamFamilies::Llm,
        summary: "both GPT tiers decide and the engine executes, unshielded",
        uses_llm: true,
        learned: false,
        trainable: false,
        built_in_checkpoint: None,
        colour: (213, 94, 0),
        build: crate::build_gpt_only_boxed,
    },
    PolicyDescriptor {
        name: "gpt_rules",
        hard_layer: true,
        dispatch: false,
        params: ParamFamilies::Llm,
        summary: "the GPT tiers behind the shield's hard layer",
        uses_llm: true,
        learned: false,
        trainable: false,
        built_in_checkpoint: None,
        colour: (0, 158, 115),
        build: crate::build_gpt_rules,
    },
    PolicyDescriptor {
        name: "safegpt",
        hard_layer: false,
        dispatch: false,
        params: ParamFamilies::LlmAndLearned,
        summary: "the GPT tiers behind both shield layers (hard rules and the learned layer)",
        uses_llm: true,
        learned: true,
        trainable: true,
        built_in_checkpoint: Some(SAFEGPT_PAPER),
        colour: (0, 114, 178),
        build: crate::build_safegpt,
    },
    PolicyDescriptor {
        name: "rl_only",
        hard_layer: false,
        dispatch: false,
        params: ParamFamilies::Learned,
        summary: "the learned layer alone behind the hard layer; no LLM",
        uses_llm: false,
        learned: true,
        trainable: true,
        built_in_checkpoint: Some(RL_ONLY_PAPER),
        colour: (204, 121, 167),
        build: crate::build_rl_only,
    },
];

/// The descriptor of `name`, if it is a policy.
pub fn descriptor(name: &str) -> Option<&'static PolicyDescriptor> {
    POLICIES.iter().find(|p| p.name == name)
}

/// Every policy name, in registry order.
pub fn names() -> Vec<&'static str> {
    POLICIES.iter().map(|p| p.name).collect()
}

/// The names of the trainable policies.
pub fn trainable_names() -> Vec<&'static str> {
    POLICIES
        .iter()
        .filter(|p| p.trainable)
        .map(|p| p.name)
        .collect()
}

/// Whether `name` uses the LLM tiers; unknown names are taken to (so a backend is recorded).
pub fn uses_llm(name: &str) -> bool {
    descriptor(name).is_none_or(|p| p.uses_llm)
}

/// The built-in checkpoint of `policy`, parsed, if it has one. Parsed once per process and
/// cloned after that (the environments start thousands of episodes).
pub fn built_in_checkpoint(
    policy: &str,
) -> Option<
    Result<
        safegpt_shield::learned::Checkpoint,
        safegpt_shield::learned::checkpoint::CheckpointError,
    >,
> {
    type Parsed = std::collections::BTreeMap<String, safegpt_shield::learned::Checkpoint>;
    static PARSED: std::sync::Mutex<Parsed> = std::sync::Mutex::new(Parsed::new());
    let text = descriptor(policy)?.built_in_checkpoint?;
    if let Some(c) = PARSED.lock().ok().and_then(|m| m.get(policy).cloned()) {
        return Some(Ok(c));
    }
    let parsed = safegpt_shield::learned::Checkpoint::from_json(
        text,
        &format!("built-in {policy} checkpoint"),
    );
    if let (Ok(c), Ok(mut m)) = (&parsed, PARSED.lock()) {
        m.insert(policy.to_string(), c.clone());
    }
    Some(parsed)
}
