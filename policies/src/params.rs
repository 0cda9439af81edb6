//! Each policy's parameters, typed: which keys a `policy { }` block may hold for it, with
//! their units, ranges and defaults, and the check `safegpt check` runs on them.

use safegpt_engine::scenario::{ParamProblem, PolicySpec};
use safegpt_llm::params::{LlmParams, invalid, parse_all, parse_each};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Parameters of the learned layer (`safegpt`, `rl_only`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnedParams {
    /// A checkpoint file (JSON, from `safegpt train`), relative to the scenario's folder.
    /// Default: the policy's built-in checkpoint, trained on `scenarios/paper.scn`.
    pub checkpoint: Option<String>,
    /// The learned override's threshold `b` on the summed cost-to-go `Q_c`, ≥ 0, in cost
    /// units. Default: the checkpoint's.
    pub override_threshold: Option<f64>,
    /// Whether the safety critic uses its learned cost-to-go `G` (`Q_c = c + max(0, G)`);
    /// `false` makes it the immediate cost alone, the ablation that shows what `G` changes in
    /// a trained checkpoint's decisions. Default: true.
    pub future_cost: Option<bool>,
    /// The share of the delivery reward a late delivery earns, in [0, 1] (only with a
    /// deadline). `safegpt train` trains with it; in a run it only changes the reported return.
    /// Default: 0 for training, the checkpoint's in a run.
    pub late_reward: Option<f64>,
}

/// The keys of [`LearnedParams`].
pub const LEARNED_KEYS: [&str; 4] = [
    "checkpoint",
    "override_threshold",
    "future_cost",
    "late_reward",
];

impl LearnedParams {
    fn range_problems(&self) -> Vec<ParamProblem> {
        let mut out = Vec::new();
        if let Some(b) = self
            .override_threshold
            .filter(|b| !(b.is_finite() && *b >= 0.0))
        {
            out.push(invalid(
                &["override_threshold"],
                format!("threshold {b} is not a finite number ≥ 0"),
                "the override fires when the critic's cost-to-go exceeds it",
            ));
        }
        if let Some(f) = self.late_reward.filter(|f| !(0.0..=1.0).contains(f)) {
            out.push(invalid(
                &["late_reward"],
                format!("{f} is not a share in [0, 1]"),
                "a late delivery earns this share of an on-time one; 0 is the default",
            ));
        }
        out
    }
}

/// Parameters of the shield's hard layer (`gpt_rules`), in `shield { }`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldParams {
    /// Whether a return with packages aboard while a servable order waits is overridden
    /// (`no_progress`). Default: true.
    pub no_progress: Option<bool>,
}

/// When the `planner` sends a drone off, in `dispatch { }`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DispatchParams {
    /// How long a drone at the warehouse waits for more orders when the trip it would board
    /// carries fewer than its packages: it leaves once any order on the trip was seen this
    /// many seconds ago (or the trip fills), seconds, in [0, 3600]. Default 120 (`2 min`).
    pub hold: Option<f64>,
}

impl DispatchParams {
    /// The default hold, seconds (measured on `paper_regime.scn`, `docs/routing.md`).
    pub const DEFAULT_HOLD_S: f64 = 120.0;

    fn range_problems(&self) -> Vec<ParamProblem> {
        match self.hold {
            Some(h) if !(h.is_finite() && (0.0..=3600.0).contains(&h)) => vec![invalid(
                &["dispatch", "hold"],
                format!("hold {h} s is not in 0 s ..= 1 h"),
                "a drone waits at most this long for a trip to fill; 0 sends it at once",
            )],
            _ => Vec::new(),
        }
    }
}

/// A policy without parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoParams {}

/// Which parameter families a policy takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ParamFamilies {
    /// None: any key is an error.
    None,
    /// The LLM tiers' ([`LlmParams`]).
    Llm,
    /// The learned layer's ([`LearnedParams`]).
    Learned,
    /// Both.
    LlmAndLearned,
}

impl ParamFamilies {
    fn llm(self) -> bool {
        matches!(self, ParamFamilies::Llm | ParamFamilies::LlmAndLearned)
    }

    fn learned(self) -> bool {
        matches!(self, ParamFamilies::Learned | ParamFamilies::LlmAndLearned)
    }
}

/// The parameters of one policy, checked and typed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PolicyParams {
    /// The LLM tiers' (all absent for a policy without them).
    pub llm: LlmParams,
    /// The learned layer's (all absent for a policy without one).
    pub learned: LearnedParams,
    /// The hard layer's (all absent for a policy without one).
    pub shield: ShieldParams,
    /// The fleet plan's dispatch (all absent for a policy that does not fly it).
    pub dispatch: DispatchParams,
}

/// The learned keys of `params` and the rest.
fn split(
    params: &BTreeMap<String, serde_json::Value>,
) -> (
    BTreeMap<String, serde_json::Value>,
    BTreeMap<String, serde_json::Value>,
) {
    params
        .clone()
        .into_iter()
        .partition(|(k, _)| LEARNED_KEYS.contains(&k.as_str()))
}

/// Parses and checks `params` for a policy taking `families`; every problem is returned.
pub fn parse(
    policy: &str,
    families: ParamFamilies,
    params: &BTreeMap<String, serde_json::Value>,
) -> Result<PolicyParams, Vec<ParamProblem>> {
    let d = crate::descriptor(policy);
    let blocks = Blocks {
        shield: d.is_some_and(|d| d.hard_layer()),
        dispatch: d.is_some_and(|d| d.dispatch()),
    };
    parse_with(policy, families, blocks, params)
}

/// Which nested parameter blocks a policy (or, in a comparison, any policy) takes.
#[derive(Clone, Copy)]
struct Blocks {
    shield: bool,
    dispatch: bool,
}

fn parse_with(
    policy: &str,
    families: ParamFamilies,
    blocks: Blocks,
    params: &BTreeMap<String, serde_json::Value>,
) -> Result<PolicyParams, Vec<ParamProblem>> {
    let (hard_layer, dispatches) = (blocks.shield, blocks.dispatch);
    let mut params = params.clone();
    let shield = if hard_layer {
        params.remove("shield")
    } else {
        None
    };
    let dispatch = if dispatches {
        params.remove("dispatch")
    } else {
        None
    };
    let (learned_map, llm_map) = if families.learned() {
        split(&params)
    } else {
        (BTreeMap::new(), params.clone())
    };
    let mut problems = Vec::new();
    let mut out = PolicyParams::default();
    let nested: BTreeMap<String, serde_json::Value> = [("shield", shield), ("dispatch", dispatch)]
        .into_iter()
        .filter_map(|(k, v)| Some((k.to_string(), v?)))
        .collect();
    if !nested.is_empty() {
        /// The nested blocks a policy took, parsed together so each problem keeps its path.
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Nested {
            #[serde(default)]
            shield: ShieldParams,
            #[serde(default)]
            dispatch: DispatchParams,
        }
        let (parsed, p) = parse_each::<Nested>(&nested);
        problems.extend(p);
        if let Some(n) = parsed {
            problems.extend(n.dispatch.range_problems());
            out.shield = n.shield;
            out.dispatch = n.dispatch;
        }
    }
    if families.learned() {
        let (parsed, p) = parse_each::<LearnedParams>(&learned_map);
        problems.extend(p);
        if let Some(p) = parsed {
            problems.extend(p.range_problems());
            out.learned = p;
        }
    }
    if families.llm() {
        let (parsed, mut p) = parse_each::<LlmParams>(&llm_map);
        for x in &mut p {
            if x.unknown_key && x.path.len() == 1 && families.learned() {
                x.expected.extend(LEARNED_KEYS.map(String::from));
            }
            if x.unknown_key && x.path.len() == 1 && hard_layer {
                x.expected.push("shield".to_string());
            }
        }
        problems.extend(p);
        if let Some(p) = parsed {
            problems.extend(p.range_problems());
            out.llm = p;
        }
    } else if let Err(mut p) = parse_all::<NoParams>(&llm_map) {
        for x in &mut p {
            if families.learned() {
                x.expected = LEARNED_KEYS.map(String::from).to_vec();
            } else if dispatches && x.unknown_key && x.path.len() == 1 {
                x.expected = vec!["dispatch".to_string()];
            } else {
                x.help = Some(format!(
                    "`{policy}` takes no parameters; remove it, or name a policy that takes it"
                ));
            }
        }
        problems.extend(p);
    }
    problems.sort_by(|a, b| a.path.cmp(&b.path));
    if problems.is_empty() {
        Ok(out)
    } else {
        Err(problems)
    }
}

/// The check `safegpt check` runs on a scenario's policy (a
/// [`safegpt_engine::scenario::ParamCheck`]): against the policy's own parameters, or, when
/// they are `shared` by several policies, against every policy's (typos and ranges are still
/// errors; [`restrict`] then hands each policy its own). Unknown policy names are the scenario
/// language's to report.
pub fn check(spec: &PolicySpec, shared: bool) -> Vec<ParamProblem> {
    match crate::descriptor(&spec.name) {
        Some(d) if shared => {
            let every = Blocks {
                shield: true,
                dispatch: true,
            };
            parse_with(d.name, ParamFamilies::LlmAndLearned, every, &spec.params)
                .err()
                .unwrap_or_default()
        }
        Some(d) => parse(d.name, d.params(), &spec.params)
            .err()
            .unwrap_or_default(),
        None => Vec::new(),
    }
}

/// `params` reduced to the families `policy` takes, so one scenario can serve every policy
/// of a comparison (the LLM rates of `gpt_only` are not an error for `greedy` there).
pub fn restrict(
    policy: &str,
    params: &BTreeMap<String, serde_json::Value>,
) -> BTreeMap<String, serde_json::Value> {
    let Some(d) = crate::descriptor(policy) else {
        return params.clone();
    };
    params
        .iter()
        .filter(|(k, _)| {
            let learned = LEARNED_KEYS.contains(&k.as_str());
            if k.as_str() == "shield" {
                return d.hard_layer();
            }
            if k.as_str() == "dispatch" {
                return d.dispatch();
            }
            (learned && d.params().learned()) || (!learned && d.params().llm())
        })
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect()
}
