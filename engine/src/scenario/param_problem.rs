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

/// A policy block flown by another policy than the one it was written for (see
/// [`PolicyCatalog::switch`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SwitchedPolicy {
    /// The block under the new policy's name, without the keys that were ignored.
    pub spec: PolicySpec,
    /// The keys left out: each belongs to the policy the block was written for and not to the
    /// new one. Warnings, not errors.
    pub ignored: Vec<ParamProblem>,
    /// What is still wrong under the new policy (errors).
    pub problems: Vec<ParamProblem>,
}

impl PolicyCatalog {
    /// `written` (a policy block as a scenario wrote it, for the policy it names) flown by
    /// policy `to` instead, the policy having been switched from outside the file (`--set
    /// policy=...`, Python's `policy=`). A key `to` does not take is ignored, with a warning,
    /// when `written.name` takes it and it was not `pinned` (set for this run, e.g. by a
    /// `--set policy.KEY=...`); any other problem stays an error, so a key that belongs to
    /// no policy of the switch, or that the file's own policy does not take either, is still
    /// reported as the file's mistake.
    pub fn switch(
        &self,
        written: &PolicySpec,
        to: &str,
        pinned: &dyn Fn(&[String]) -> bool,
    ) -> SwitchedPolicy {
        let mut spec = PolicySpec {
            name: to.to_string(),
            params: written.params.clone(),
        };
        let own = (self.check)(written, false);
        let overlaps = |a: &[String], b: &[String]| a.starts_with(b) || b.starts_with(a);
        let (mut ignored, mut problems) = (Vec::new(), Vec::new());
        for p in (self.check)(&spec, false) {
            let foreign = p.unknown_key
                && !p.path.is_empty()
                && !pinned(&p.path)
                && !own.iter().any(|q| overlaps(&q.path, &p.path));
            if foreign {
                ignored.push(p);
            } else {
                problems.push(p);
            }
        }
        for p in &mut ignored {
            remove_path(&mut spec.params, &p.path);
            p.message = format!(
                "ignored: a parameter of `{}`, the policy the file names, but not of `{to}`",
                written.name
            );
            p.help = Some(format!(
                "the policy was switched to `{to}` for this run; to silence this, remove the key or name `{to}` in the file"
            ));
            p.expected.clear();
        }
        SwitchedPolicy {
            spec,
            ignored,
            problems,
        }
    }
}

/// Removes the parameter at `path` (a key, or a key inside nested blocks).
fn remove_path(
    params: &mut std::collections::BTreeMap<String, serde_json::Value>,
    path: &[String],
) {
    let Some((first, rest)) = path.split_first() else {
        return;
    };
    if rest.is_empty() {
        params.remove(first);
        return;
    }
    let mut at = params.get_mut(first);
    for (i, key) in rest.iter().enumerate() {
        let Some(serde_json::Value::Object(map)) = at else {
            return;
        };
        if i + 1 == rest.len() {
            map.remove(key);
            return;
        }
        at = map.get_mut(key);
    }
}
