//! Policies: who decides where each drone goes.

mod greedy;

pub use greedy::Greedy;

use safegpt_engine::policy::Policy;
use safegpt_engine::scenario::PolicySpec;
use thiserror::Error;

/// Names accepted by [`build`], in the order shown to users.
pub const POLICY_NAMES: [&str; 1] = ["greedy"];

/// A policy name that is not (yet) available.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("unknown policy `{name}`; available: {}", POLICY_NAMES.join(", "))]
pub struct UnknownPolicy {
    /// The name asked for.
    pub name: String,
}

/// Builds the policy a scenario names.
pub fn build(spec: &PolicySpec) -> Result<Box<dyn Policy>, UnknownPolicy> {
    match spec.name.as_str() {
        "greedy" => Ok(Box::new(Greedy)),
        other => Err(UnknownPolicy {
            name: other.to_string(),
        }),
    }
}
