//! `BuiltinAgent`: the shipped learned layer's agent as a policy over `ShieldEnv`'s
//! observations, so a user's agent can be set beside ours on the same decisions.

use numpy::PyReadonlyArray2;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use safegpt_engine::policy::StopDecision;
use safegpt_policies::PolicyContext;
use safegpt_shield::learned::Agent;
use safegpt_shield::learned::agent::Picked;
use safegpt_shield::learned::features::{
    Action, COST_CHANNELS, COST_FEATURES, Candidate, FEATURES,
};
use std::sync::Arc;

/// The agent of `scenario`'s learned layer (its checkpoint, or the built-in one, with the
/// scenario's `override_threshold`): actor, safety critic and the `Q_c > b` override.
#[pyclass(module = "safegpt._native", frozen)]
pub(crate) struct BuiltinAgent {
    agent: Arc<Agent>,
}

#[pymethods]
impl BuiltinAgent {
    /// The agent `policy` (`safegpt` or `rl_only`; default: the scenario's) flies `scenario`
    /// with.
    #[new]
    #[pyo3(signature = (scenario, policy = None))]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        policy: Option<String>,
    ) -> PyResult<BuiltinAgent> {
        let mut s = crate::scenario_arg(py, scenario)?;
        if let Some(name) = policy {
            s.set_policy_name(py, name)?;
        }
        let ctx = PolicyContext {
            llm: safegpt_llm::LlmConfig::default(),
            scenario_dir: s.dir.clone(),
        };
        let layer = safegpt_policies::build_learned(&s.inner, &ctx)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(BuiltinAgent {
            agent: layer.agent().clone(),
        })
    }

    /// The pick among the first `n` rows of `obs`: `(index, picked, actor_qc,
    /// actor_immediate, by_future_cost)`, `picked` being `"actor"` or `"critic_override"`.
    fn choose(
        &self,
        py: Python<'_>,
        obs: PyReadonlyArray2<'_, f64>,
        n: usize,
    ) -> PyResult<(usize, &'static str, f64, f64, bool)> {
        let view = obs.as_array();
        if view.ncols() != FEATURES || n == 0 || n > view.nrows() {
            return Err(PyValueError::new_err(format!(
                "expected at least {n} rows of {FEATURES} features and n >= 1, got {:?}",
                view.shape()
            )));
        }
        let cands: Vec<Candidate> = view
            .rows()
            .into_iter()
            .take(n)
            .map(|row| {
                let mut features = [0.0; FEATURES];
                features.iter_mut().zip(row).for_each(|(f, v)| *f = *v);
                let mut costs = [0.0; COST_CHANNELS];
                costs
                    .iter_mut()
                    .zip(&features[COST_FEATURES])
                    .for_each(|(c, v)| *c = *v);
                Candidate {
                    action: Action::Stop(StopDecision::Idle),
                    features,
                    reward: 0.0,
                    costs,
                    is_proposal: features[12] > 0.5,
                }
            })
            .collect();
        let choice = py.detach(|| self.agent.choose(&cands, None));
        let picked = match choice.picked {
            Picked::Actor => "actor",
            Picked::CriticOverride => "critic_override",
        };
        Ok((
            choice.index,
            picked,
            choice.actor_qc,
            choice.actor_immediate,
            choice.by_future_cost,
        ))
    }

    /// The override threshold `b`.
    #[getter]
    fn threshold(&self) -> f64 {
        self.agent.config.override_threshold
    }
}
