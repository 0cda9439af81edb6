//! `safegpt compare`: every policy on the same customers, measured with one yardstick, and
//! the paper's tables (delivery success, battery per drone, its mean and spread,
//! hallucinations per constraint) plus the safe-RL figures reviewers expect.
//!
//! Episode `j` of seed `s` runs the scenario with root seed `s` when one episode per seed is
//! asked for, else `stream_seed(s, "compare_episode", j)`; every policy sees exactly the same
//! customers. Confidence intervals are 95 % Student-t intervals over the per-seed means.
//!
//! This module schedules the episodes; [`episode`] measures one, [`summary`] reduces a
//! policy's episodes to its figures, [`paired`] gives each policy's per-seed difference
//! against a baseline, and [`markdown`] renders the tables.

pub mod bound;
pub mod episode;
mod markdown;
pub mod meter;
pub mod paired;
pub mod paper;
pub mod stats;
pub mod summary;

use crate::run::RunError;
pub use episode::{EpisodeMetrics, Overrides, measure};
use rayon::prelude::*;
use safegpt_engine::rng::stream_seed;
use safegpt_engine::scenario::Scenario;
use safegpt_engine::sim::SimOptions;
use safegpt_policies::{self as policy, PolicyContext};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;
pub use summary::PolicySummary;

/// What to compare.
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Policies, in the order of the tables.
    pub policies: Vec<String>,
    /// Root seeds.
    pub seeds: Vec<u64>,
    /// Episodes per seed.
    pub episodes: u64,
    /// Checkpoint files by policy name (others use their built-in checkpoint).
    pub checkpoints: BTreeMap<String, PathBuf>,
    /// Variants by label: a label in `policies` found here runs its policy with these
    /// parameters on top (an ablation, paired with the policy itself on the same seeds).
    pub variants: BTreeMap<String, Variant>,
}

/// A policy run with some of its parameters changed, under a label of its own.
#[derive(Clone, Debug, PartialEq)]
pub struct Variant {
    /// The registered policy.
    pub policy: String,
    /// Parameters set on top of the scenario's, as in a policy block.
    pub params: BTreeMap<String, serde_json::Value>,
}

impl Variant {
    /// Reads `LABEL=POLICY,KEY=VALUE,...` (for example `safegpt_g_off=safegpt,future_cost=false`);
    /// a value that is JSON (a number, `true`, a quoted string) is read as such, any other as
    /// text. The label must not be a registered policy's name.
    pub fn parse(spec: &str) -> Result<(String, Variant), String> {
        let hint =
            "write LABEL=POLICY,KEY=VALUE,... (e.g. safegpt_g_off=safegpt,future_cost=false)";
        let (label, rest) = spec
            .split_once('=')
            .ok_or_else(|| format!("`{spec}` names no policy; {hint}"))?;
        let label = label.trim();
        if label.is_empty() || policy::descriptor(label).is_some() {
            return Err(format!(
                "`{label}` cannot label a variant (empty, or a policy's own name); {hint}"
            ));
        }
        let mut parts = rest.split(',');
        let name = parts.next().unwrap_or("").trim();
        if policy::descriptor(name).is_none() {
            return Err(format!(
                "`{name}` is not a policy; available: {}",
                policy::registry::names().join(", ")
            ));
        }
        let mut params = BTreeMap::new();
        for kv in parts {
            let (k, v) = kv
                .split_once('=')
                .ok_or_else(|| format!("`{kv}` in `{spec}` is not KEY=VALUE; {hint}"))?;
            let v = v.trim();
            let value =
                serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.into()));
            params.insert(k.trim().to_string(), value);
        }
        Ok((
            label.to_string(),
            Variant {
                policy: name.to_string(),
                params,
            },
        ))
    }
}

fn run_one(
    base: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
    policy_name: &str,
    seed: u64,
    episode: u64,
) -> Result<EpisodeMetrics, RunError> {
    let variant = opts.variants.get(policy_name);
    let name = variant.map_or(policy_name, |v| v.policy.as_str());
    let mut scenario = for_policy(base, name, &opts.checkpoints);
    if let Some(v) = variant {
        scenario.policy.params.extend(v.params.clone());
    }
    scenario.seed = episode_seed(opts, seed, episode);
    let (mut m, _) = measure(&scenario, ctx, SimOptions::default(), seed, episode)?;
    m.policy = policy_name.to_string();
    Ok(m)
}

/// The scenario seed of episode `episode` of root seed `seed`.
fn episode_seed(opts: &CompareOptions, seed: u64, episode: u64) -> u64 {
    if opts.episodes <= 1 {
        seed
    } else {
        stream_seed(seed, "compare_episode", episode)
    }
}

/// `base` set up for `policy_name`: the policy named, the parameters of other policies
/// dropped (one scenario serves every policy), and the checkpoint from `checkpoints` if one
/// is given for it.
pub fn for_policy(
    base: &Scenario,
    policy_name: &str,
    checkpoints: &BTreeMap<String, PathBuf>,
) -> Scenario {
    let mut scenario = base.clone();
    scenario.policy.name = policy_name.to_string();
    scenario.policy.params = policy::params::restrict(policy_name, &base.policy.params);
    if let Some(path) = checkpoints.get(policy_name) {
        with_checkpoint(&mut scenario, path);
    }
    scenario
}

/// Names the checkpoint file `path` (made absolute) in `scenario`'s policy parameters.
pub fn with_checkpoint(scenario: &mut Scenario, path: &std::path::Path) {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    scenario.policy.params.insert(
        "checkpoint".into(),
        serde_json::Value::String(abs.display().to_string()),
    );
}

/// Every episode of a comparison, with what produced it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Scenario name.
    pub scenario: String,
    /// The scenario's decision cadence (`at_events` or `every_step`).
    #[serde(default = "default_cadence")]
    pub cadence: String,
    /// Root seeds.
    pub seeds: Vec<u64>,
    /// Episodes per seed.
    pub episodes_per_seed: u64,
    /// Policies in table order.
    pub policies: Vec<String>,
    /// Package version.
    pub safegpt_version: String,
    /// Backend of the LLM tiers (`synthetic`, `openai`, `adversary`).
    pub backend: String,
    /// How a cassette stood in for that backend (`replay`, `record`, `auto`), if one did;
    /// `None` when the backend was called directly. Under `replay` no model was called.
    #[serde(default)]
    pub cassette_mode: Option<String>,
    /// Whether the scenario is the paper's set-up (its world, aircraft, fleet, chargers,
    /// customers and horizon), so the paper's own figures may stand beside the results.
    #[serde(default)]
    pub paper_setup: bool,
    /// Every episode, in (policy, seed, episode) order.
    pub runs: Vec<EpisodeMetrics>,
}

/// The cassette's mode when one answers for the backend (`None` when calls go live).
pub(crate) fn cassette_mode(llm: &safegpt_llm::LlmConfig) -> Option<String> {
    match (&llm.cassette, llm.mode) {
        (None, _) | (Some(_), safegpt_llm::RecordMode::Live) => None,
        (Some(_), mode) => Some(format!("{mode:?}").to_lowercase()),
    }
}

/// Whether `s` is the paper's set-up: the paper's figures describe that world only, so they
/// are shown beside a comparison's results only then (the policy, seed and name may differ).
pub fn is_paper_setup(s: &Scenario) -> bool {
    let paper = Scenario::paper();
    s.world == paper.world
        && s.aircraft == paper.aircraft
        && s.fleet == paper.fleet
        && s.chargers == paper.chargers
        && s.customers == paper.customers
        && s.horizon == paper.horizon
}

fn default_cadence() -> String {
    "at_events".into()
}

/// Runs the comparison (episodes in parallel on the current rayon pool; the result does not
/// depend on the number of threads).
pub fn compare(
    scenario: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
) -> Result<Comparison, RunError> {
    compare_with_progress(scenario, ctx, opts, |_| {})
}

/// [`compare`], calling `progress` with the number of finished episodes after each one.
pub fn compare_with_progress(
    scenario: &Scenario,
    ctx: &PolicyContext,
    opts: &CompareOptions,
    progress: impl Fn(usize) + Sync,
) -> Result<Comparison, RunError> {
    let done = std::sync::atomic::AtomicUsize::new(0);
    let mut jobs = Vec::new();
    for p in &opts.policies {
        for &s in &opts.seeds {
            for e in 0..opts.episodes.max(1) {
                jobs.push((p.clone(), s, e));
            }
        }
    }
    let runs: Vec<Result<EpisodeMetrics, RunError>> = jobs
        .par_iter()
        .map(|(p, s, e)| {
            let r = run_one(scenario, ctx, opts, p, *s, *e);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            r
        })
        .collect();
    let mut runs: Vec<EpisodeMetrics> = runs.into_iter().collect::<Result<_, _>>()?;
    // The bound depends on the customers only: once per scenario seed, not per policy.
    let mut scenario_seeds: Vec<u64> = runs.iter().map(|r| r.scenario_seed).collect();
    scenario_seeds.sort_unstable();
    scenario_seeds.dedup();
    let bounds: BTreeMap<u64, Option<f64>> = scenario_seeds
        .par_iter()
        .map(|&seed| {
            let mut s = scenario.clone();
            s.seed = seed;
            (seed, bound::closed_trip_bound_m(&s))
        })
        .collect();
    for r in &mut runs {
        r.closed_distance_bound_m = bounds.get(&r.scenario_seed).copied().flatten();
    }
    Ok(Comparison {
        scenario: scenario.name.clone(),
        cadence: scenario.horizon.cadence.name().to_string(),
        seeds: opts.seeds.clone(),
        episodes_per_seed: opts.episodes.max(1),
        policies: opts.policies.clone(),
        safegpt_version: env!("CARGO_PKG_VERSION").to_string(),
        backend: format!("{:?}", ctx.llm.backend).to_lowercase(),
        cassette_mode: cassette_mode(&ctx.llm),
        paper_setup: is_paper_setup(scenario),
        runs,
    })
}
