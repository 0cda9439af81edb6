//! The policy registry: the list of every policy's descriptor. Each policy's own file holds
//! its [`PolicyDescriptor`] (name, family, builders); every other place (the scenario
//! language's names, the CLI's lists, `compare`, `sweep`, `train`, the plots, the Python
//! environments, the docs test) reads it from here. Adding a policy means its file, one line
//! in [`POLICIES`] and its page in the docs (`docs/architecture.md`, "Adding a policy").

use crate::params::{ParamFamilies, PolicyParams};
use crate::{PolicyContext, PolicyError};
use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::Scenario;
use safegpt_shield::learned::features::Screen;
use safegpt_shield::learned::seat::Seat;

/// What a policy's builder is given: the scenario, its parameters (parsed and checked once,
/// by [`crate::build`]) and the context.
#[derive(Clone, Copy, Debug)]
pub struct Build<'a> {
    /// The scenario the policy will fly.
    pub scenario: &'a Scenario,
    /// The scenario's policy parameters, typed.
    pub params: &'a PolicyParams,
    /// LLM settings and the scenario's folder.
    pub ctx: &'a PolicyContext,
}

/// How a policy is built.
pub type BuildFn = fn(&Build<'_>) -> Result<Box<dyn Policy>, PolicyError>;

/// How a learned policy is built with an agent seated in its learned layer, among candidates
/// screened as given (the Python environments). The policy is `Send`.
pub type SeatFn =
    fn(&Build<'_>, Box<dyn Seat>, Screen) -> Result<Box<dyn Policy + Send>, PolicyError>;

/// What kind of policy it is; everything else the project asks of a policy's kind (does it
/// call the LLM, which parameters it takes, can it be trained) follows from this.
#[derive(Clone, Copy, Debug)]
pub enum Family {
    /// No LLM and nothing learned.
    Baseline {
        /// Whether it flies the fleet plan and takes `dispatch { }` parameters.
        dispatch: bool,
    },
    /// The two GPT tiers decide.
    Llm {
        /// Whether the shield's hard layer filters their proposals and takes `shield { }`
        /// parameters.
        hard_layer: bool,
    },
    /// A learned layer (trained by `safegpt train`) decides or overrides.
    Learned {
        /// Whether it overrides the GPT tiers' proposals (`safegpt`) or decides alone.
        over_llm: bool,
        /// The checkpoint built into the binary (JSON text), trained on
        /// `scenarios/paper.scn`.
        built_in_checkpoint: &'static str,
        /// Builds it with an agent seated in its learned layer.
        seat: SeatFn,
    },
}

/// Everything the rest of the project needs to know about one policy.
#[derive(Clone, Copy)]
pub struct PolicyDescriptor {
    /// The name used in `.scn` files, on the command line and in reports.
    pub name: &'static str,
    /// One line for `--help` and the docs.
    pub summary: &'static str,
    /// Its kind.
    pub family: Family,
    /// Its colour in every figure, sRGB (Okabe-Ito, distinguishable with the common
    /// colour-vision deficiencies).
    pub colour: (u8, u8, u8),
    /// Builds it.
    pub build: BuildFn,
}

impl PolicyDescriptor {
    /// Whether it asks the LLM tiers (so sweeps record a backend and cassettes apply).
    pub const fn uses_llm(&self) -> bool {
        matches!(
            self.family,
            Family::Llm { .. } | Family::Learned { over_llm: true, .. }
        )
    }

    /// Whether it has a learned layer, and so takes `checkpoint`, `override_threshold` and `future_cost`.
    pub const fn learned(&self) -> bool {
        matches!(self.family, Family::Learned { .. })
    }

    /// Whether `safegpt train` can train it (every policy with a learned layer).
    pub const fn trainable(&self) -> bool {
        self.learned()
    }

    /// Whether its hard layer takes `shield { }` parameters (`safegpt`'s hard layer keeps
    /// only the safety rules and leaves the rest to its learned layer).
    pub const fn hard_layer(&self) -> bool {
        matches!(self.family, Family::Llm { hard_layer: true })
    }

    /// Whether it flies the fleet plan and takes `dispatch { }` parameters.
    pub const fn dispatch(&self) -> bool {
        matches!(self.family, Family::Baseline { dispatch: true })
    }

    /// The parameter families its `policy { }` block takes (see [`crate::params`]).
    pub const fn params(&self) -> ParamFamilies {
        match self.family {
            Family::Baseline { .. } => ParamFamilies::None,
            Family::Llm { .. } => ParamFamilies::Llm,
            Family::Learned { over_llm: true, .. } => ParamFamilies::LlmAndLearned,
            Family::Learned {
                over_llm: false, ..
            } => ParamFamilies::Learned,
        }
    }

    /// The checkpoint built into the binary (JSON text), if it has a learned layer.
    pub const fn built_in_checkpoint(&self) -> Option<&'static str> {
        match self.family {
            Family::Learned {
                built_in_checkpoint,
                ..
            } => Some(built_in_checkpoint),
            _ => None,
        }
    }

    /// Builds it with an agent seated in its learned layer, if it has one.
    pub const fn seat(&self) -> Option<SeatFn> {
        match self.family {
            Family::Learned { seat, .. } => Some(seat),
            _ => None,
        }
    }

    /// Whether it may run with the hard layer left out of the learned layer's screen: only
    /// a learned layer that decides alone (over the GPT tiers, the hard layer also filters
    /// their proposals).
    pub const fn may_drop_hard_layer(&self) -> bool {
        matches!(
            self.family,
            Family::Learned {
                over_llm: false,
                ..
            }
        )
    }
}

impl std::fmt::Debug for PolicyDescriptor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PolicyDescriptor")
            .field("name", &self.name)
            .field("family", &self.family)
            .finish_non_exhaustive()
    }
}

/// Every policy, in the order shown to users.
pub const POLICIES: &[PolicyDescriptor] = &[
    crate::greedy::DESCRIPTOR,
    crate::classical::DESCRIPTOR,
    crate::planner::DESCRIPTOR,
    crate::gpt::DESCRIPTOR,
    crate::gpt_rules::DESCRIPTOR,
    crate::safegpt::DESCRIPTOR,
    crate::rl_only::DESCRIPTOR,
];

/// The policy that flies the fleet planner's plan: the yardstick `compare` measures closed-trip
/// distance against.
pub const FLEET_PLANNER: &PolicyDescriptor = &crate::planner::DESCRIPTOR;

/// The GPT tiers unshielded: what `safegpt calibrate` fits the stand-in's rates to.
pub const UNSHIELDED_GPT: &PolicyDescriptor = &crate::gpt::DESCRIPTOR;

/// The policy `safegpt train` trains when none is named.
pub const DEFAULT_TRAINED: &PolicyDescriptor = &crate::safegpt::DESCRIPTOR;

/// The names of [`POLICIES`], computed at compile time: the list the scenario language is
/// handed (see [`crate::catalog`]).
pub const NAMES: [&str; POLICIES.len()] = {
    let mut names = [""; POLICIES.len()];
    let mut i = 0;
    while i < names.len() {
        names[i] = POLICIES[i].name;
        i += 1;
    }
    names
};

/// The descriptor of `name`, if it is a policy.
pub fn descriptor(name: &str) -> Option<&'static PolicyDescriptor> {
    POLICIES.iter().find(|p| p.name == name)
}

/// Every policy name, in registry order.
pub fn names() -> Vec<&'static str> {
    NAMES.to_vec()
}

/// The names of the trainable policies.
pub fn trainable_names() -> Vec<&'static str> {
    POLICIES
        .iter()
        .filter(|p| p.trainable())
        .map(|p| p.name)
        .collect()
}

/// The names of the policies an agent can be seated in (a learned layer), in registry order.
pub fn seatable_names() -> Vec<&'static str> {
    POLICIES
        .iter()
        .filter(|p| p.seat().is_some())
        .map(|p| p.name)
        .collect()
}

/// Whether `name` uses the LLM tiers; unknown names are taken to (so a backend is recorded).
pub fn uses_llm(name: &str) -> bool {
    descriptor(name).is_none_or(|p| p.uses_llm())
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
    let text = descriptor(policy)?.built_in_checkpoint()?;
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
