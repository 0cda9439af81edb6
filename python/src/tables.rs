//! `compare` and `sweep` from Python: the lab's own functions, their tables handed back as
//! JSON rows (the Python half turns them into lists of dicts or pandas DataFrames).

use crate::{EpisodeError, scenario_error, set_strings};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safegpt_lab::compare::{CompareOptions, compare as compare_policies};
use safegpt_lab::sweep::{SweepOptions, SweepPlan, run_sweep, write_outputs};
use safegpt_policies::PolicyContext;
use serde_json::{Map, Value, json};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// Compares `policies` on `seeds` (`episodes` per seed) as `safegpt compare` does, on
/// `jobs` threads (results do not depend on it): JSON `{"summary": [...], "episodes": [...],
/// "comparison": {...}}`, a row per policy and a row per episode.
#[pyfunction]
#[pyo3(signature = (scenario, policies, seeds, episodes = 1, checkpoints = None, cassette = None, config = None, jobs = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn compare_json(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    policies: Vec<String>,
    seeds: Vec<u64>,
    episodes: u64,
    checkpoints: Option<BTreeMap<String, PathBuf>>,
    cassette: Option<PathBuf>,
    config: Option<PathBuf>,
    jobs: Option<usize>,
) -> PyResult<String> {
    let scenario = crate::scenario_arg(py, scenario)?;
    for p in &policies {
        if safegpt_policies::descriptor(p).is_none() {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "unknown policy `{p}`; known: {}",
                crate::policy_names().join(", ")
            )));
        }
    }
    let ctx = PolicyContext {
        llm: crate::llm_config(config.as_deref(), cassette)?,
        scenario_dir: scenario.dir.clone(),
    };
    let opts = CompareOptions {
        policies,
        seeds,
        episodes,
        checkpoints: checkpoints.unwrap_or_default(),
        variants: Default::default(),
    };
    let pool = pool(jobs)?;
    let comparison = py
        .detach(|| pool.install(|| compare_policies(&scenario.inner, &ctx, &opts)))
        .map_err(|e| EpisodeError::new_err(e.to_string()))?;
    let summary: Vec<Value> = comparison
        .summaries()
        .iter()
        .map(|s| flatten(serde_json::to_value(s).unwrap_or(Value::Null)))
        .collect();
    let episodes: Vec<Value> = comparison
        .runs
        .iter()
        .map(|r| serde_json::to_value(r).unwrap_or(Value::Null))
        .collect();
    let mut header = serde_json::to_value(&comparison).unwrap_or(Value::Null);
    if let Some(h) = header.as_object_mut() {
        h.remove("runs");
    }
    Ok(json!({ "summary": summary, "episodes": episodes, "comparison": header }).to_string())
}

/// Runs the sweep declared in `path` (with `set` overrides and extra `axes`, as
/// `safegpt sweep` takes them) into the folder `out`: JSON `{"runs": [...], "out": ...}`, a
/// row per run with its axis values and metrics.
#[pyfunction]
#[pyo3(signature = (path, out, set = None, axes = None, resume = false, cassette = None, config = None, jobs = None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sweep_json(
    py: Python<'_>,
    path: PathBuf,
    out: PathBuf,
    set: Option<Bound<'_, PyDict>>,
    axes: Option<Vec<String>>,
    resume: bool,
    cassette: Option<PathBuf>,
    config: Option<PathBuf>,
    jobs: Option<usize>,
) -> PyResult<String> {
    let sets = match set {
        Some(d) => set_strings(&d)?,
        None => Vec::new(),
    };
    let axes = axes.unwrap_or_default();
    let loaded = safegpt_lab::load::load_scenario(&path, &sets, &axes, false)
        .map_err(|d| scenario_error(py, &d))?;
    let plan = SweepPlan::new(&loaded, &path).map_err(|d| scenario_error(py, &d))?;
    let ctx = PolicyContext {
        llm: crate::llm_config(config.as_deref(), cassette)?,
        scenario_dir: path.parent().map(PathBuf::from).unwrap_or_default(),
    };
    let opts = SweepOptions {
        resume,
        ..SweepOptions::default()
    };
    let pool = pool(jobs)?;
    let records = py
        .detach(|| {
            pool.install(|| {
                let outcome = run_sweep(&plan, &ctx, &opts, &out, |_| {})?;
                let manifest = plan.manifest(None, &ctx, None, opts.records);
                write_outputs(&out, &manifest, &outcome.records)?;
                Ok::<_, safegpt_lab::sweep::SweepError>(outcome.records)
            })
        })
        .map_err(|e| EpisodeError::new_err(e.to_string()))?;
    let runs: Vec<Value> = records
        .iter()
        .map(|r| {
            let mut row = Map::new();
            row.insert("id".into(), json!(r.id));
            row.insert("index".into(), json!(r.index));
            for (axis, value) in &r.point {
                row.insert(axis.clone(), json!(value));
            }
            if let Value::Object(m) = serde_json::to_value(&r.metrics).unwrap_or(Value::Null) {
                for (k, v) in m {
                    row.entry(k).or_insert(v);
                }
            }
            Value::Object(row)
        })
        .collect();
    Ok(json!({ "runs": runs, "out": out.display().to_string() }).to_string())
}

fn pool(jobs: Option<usize>) -> PyResult<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// `{"success_pct": {"mean": m, "std": s, "ci95": c, "n": n}}` as `success_pct`,
/// `success_pct_std`, `success_pct_ci95`, `n`; lists and maps stay as they are.
fn flatten(v: Value) -> Value {
    let Value::Object(m) = v else { return v };
    let mut out = Map::new();
    for (k, v) in m {
        match v {
            Value::Object(e) if e.contains_key("mean") && e.contains_key("std") => {
                out.insert(k.clone(), e.get("mean").cloned().unwrap_or(Value::Null));
                out.insert(
                    format!("{k}_std"),
                    e.get("std").cloned().unwrap_or(Value::Null),
                );
                out.insert(
                    format!("{k}_ci95"),
                    e.get("ci95").cloned().unwrap_or(Value::Null),
                );
                if let Some(n) = e.get("n") {
                    out.entry("n".to_string()).or_insert_with(|| n.clone());
                }
            }
            other => {
                out.insert(k, other);
            }
        }
    }
    Value::Object(out)
}
