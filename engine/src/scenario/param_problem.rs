//! Problems with a policy's parameters, as the layer that owns the policies reports them.
//! The engine does not interpret policy parameters; this type lets that layer (which checks
//! them) and the scenario language (which knows where each was written) meet without either
//! depending on the other.

use super::PolicySpec;

/// What is wrong with one policy parameter.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParamProblem {
    /// Where, inside the policy block: `["hallucination", "battery_unsafe"]` for
    /// `policy { hallucination { battery_unsafe = ... } }`; empty for the block itself.
    pub path: Vec<String>,
    /// Whether the key itself is unknown (the key is wrong) or its value is (the value is wrong).
    pub unknown_key: bool,
    /// What is wrong, in one sentence.
    pub message: String,
    /// How to fix it.
    pub help: Option<String>,
    /// For an unknown key: the keys accepted at that place, for a "did you mean" suggestion.
    pub expected: Vec<String>,
}

impl ParamProblem {
    /// The path as written with dots (`hallucination.battery_unsafe`).
    pub fn dotted(&self) -> String {
        self.path.join(".")
    }
}

impl std::fmt::Display for ParamProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.path.is_empty() {
            write!(f, "{}", self.message)?;
        } else {
            write!(f, "`{}`: {}", self.dotted(), self.message)?;
        }
        if self.unknown_key && !self.expected.is_empty() {
            let list: Vec<String> = self.expected.iter().map(|e| format!("`{e}`")).collect();
            write!(f, "; known here: {}", list.join(", "))?;
        } else if let Some(h) = &self.help {
            write!(f, " ({h})")?;
        }
        Ok(())
    }
}

/// Checks a policy's parameters; every problem is returned, not only the first. The flag says
/// whether the parameters are shared by several policies (a sweep or comparison over
/// policies), in which case a key is accepted when any policy takes it.
pub type ParamCheck = fn(&PolicySpec, bool) -> Vec<ParamProblem>;

/// What the layer that runs policies tells the scenario language about them: the names a
/// `policy { name = ... }` may take and the check of their parameters. The engine does not
/// interpret policies, so it holds no list of its own.
#[derive(Clone, Copy, Debug)]
pub struct PolicyCatalog {
    /// Every policy name, in the order help texts list them.
    pub names: &'static [&'static str],
    /// The check of a policy's parameters.
    pub check: ParamCheck,
}
