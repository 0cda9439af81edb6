//! `ShieldSession`: the native half of `safegpt.envs.ShieldEnv`. One episode at a time, the
//! agent in the learned layer's seat (see [`crate::seat`]); observations are numpy arrays.

use crate::seat::{Episode, Message, Pending};
use crate::{EpisodeError, Scenario, scenario_arg};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use safegpt_engine::policy::{DecisionKind, SectorDecision};
use safegpt_engine::report::SafetyLedger;
use safegpt_policies::PolicyContext;
use safegpt_shield::learned::agent::{Choice, Picked};
use safegpt_shield::learned::features::{
    Action, COST_CHANNELS, COSTS, FEATURES, Screen, max_candidates,
};

/// What `step` does with an action the mask forbids.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum MaskedAction {
    /// Raise `ValueError`.
    Raise,
    /// Execute [`Pending::replacement`] instead and say so in `info` (the default, so that
    /// Gymnasium's checker and learners that do not mask can step the environment).
    Replace,
}

/// Refuses a policy without a learned layer.
pub(crate) fn check_seatable(name: &str) -> PyResult<()> {
    if safegpt_policies::descriptor(name).is_some_and(|d| d.seat().is_some()) {
        return Ok(());
    }
    Err(PyValueError::new_err(format!(
        "policy `{name}` has no learned layer to seat an agent in; use {}",
        quoted(&safegpt_policies::registry::seatable_names())
    )))
}

/// `"a" or "b"`: names as Python users write them.
fn quoted(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("\"{n}\""))
        .collect::<Vec<_>>()
        .join(" or ")
}

/// Refuses `hard_layer=False` for a policy whose hard layer also filters the GPT's proposals.
pub(crate) fn check_droppable_hard_layer(name: &str) -> PyResult<()> {
    if safegpt_policies::descriptor(name).is_some_and(|d| d.may_drop_hard_layer()) {
        return Ok(());
    }
    let droppable: Vec<&str> = safegpt_policies::POLICIES
        .iter()
        .filter(|p| p.may_drop_hard_layer())
        .map(|p| p.name)
        .collect();
    Err(PyValueError::new_err(format!(
        "hard_layer=False needs policy {}: under \"{name}\" the hard layer also filters the GPT's proposals",
        quoted(&droppable)
    )))
}

/// `"raise"` or `"replace"`.
pub(crate) fn parse_masked(text: &str) -> PyResult<MaskedAction> {
    match text {
        "raise" => Ok(MaskedAction::Raise),
        "replace" => Ok(MaskedAction::Replace),
        other => Err(PyValueError::new_err(format!(
            "masked_action must be \"raise\" or \"replace\", not {other:?}"
        ))),
    }
}

/// Where the session is.
enum Phase {
    /// No episode yet: call `reset`.
    Idle,
    /// Waiting for the agent's pick at this decision.
    Deciding(Episode, Box<Pending>),
    /// The episode ended; its report (JSON text).
    Ended(String),
    /// The episode failed with this error (raised when it happened).
    Failed(String),
}

/// One learned-layer seat over episodes of a scenario.
/// Not shared between Python threads (its episode lives on the thread that made it).
#[pyclass(module = "safegpt._native", unsendable)]
pub(crate) struct ShieldSession {
    scenario: Scenario,
    ctx: PolicyContext,
    width: usize,
    masked: MaskedAction,
    phase: Phase,
    replaced: u64,
    /// A finished episode's stack, for the next one.
    stack: Option<crate::seat::DefaultStack>,
    screen: Screen,
}

#[pymethods]
impl ShieldSession {
    /// A session over `scenario` flown by `policy` (`safegpt` or `rl_only`), with the GPT
    /// tiers answered by `cassette` (strict replay) when given, else the synthetic stand-in.
    /// The policy is built once here, so parameters, a checkpoint or a cassette that cannot
    /// serve it are refused at construction rather than at the first `reset`.
    #[new]
    #[pyo3(signature = (scenario, policy = None, cassette = None, config = None, masked_action = "replace", hard_layer = true, on_cassette_miss = None, stand_in = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        policy: Option<String>,
        cassette: Option<std::path::PathBuf>,
        config: Option<std::path::PathBuf>,
        masked_action: &str,
        hard_layer: bool,
        on_cassette_miss: Option<&str>,
        stand_in: Option<std::path::PathBuf>,
    ) -> PyResult<ShieldSession> {
        let mut s = scenario_arg(py, scenario)?;
        if let Some(name) = policy {
            s.set_policy_name(py, name)?;
        }
        check_seatable(&s.inner.policy.name)?;
        let masked = parse_masked(masked_action)?;
        if !hard_layer {
            check_droppable_hard_layer(&s.inner.policy.name)?;
        }
        let mut llm = crate::llm_config(config.as_deref(), cassette)?;
        crate::misses(&mut llm, on_cassette_miss, stand_in)?;
        let width = max_candidates(s.inner.world.sectors.len());
        let screen = if hard_layer {
            Screen::HardLayer
        } else {
            Screen::Unscreened
        };
        let ctx = PolicyContext {
            llm,
            scenario_dir: s.dir.clone(),
        };
        crate::seat::check_buildable(&s.inner, &ctx, screen).map_err(EpisodeError::new_err)?;
        Ok(ShieldSession {
            ctx,
            scenario: s,
            width,
            masked,
            phase: Phase::Idle,
            replaced: 0,
            stack: None,
            screen,
        })
    }

    /// Rows of the observation (the most candidates any decision can have).
    #[getter]
    fn max_candidates(&self) -> usize {
        self.width
    }

    /// Features per candidate.
    #[getter]
    fn features(&self) -> usize {
        FEATURES
    }

    /// The soft cost channels, in the order of `info["costs"]`.
    #[getter]
    fn cost_names(&self) -> Vec<&'static str> {
        COSTS.to_vec()
    }

    /// Whether the hard layer screens the candidates.
    #[getter]
    fn hard_layer(&self) -> bool {
        self.screen == Screen::HardLayer
    }

    /// Drones in the fleet.
    #[getter]
    fn drones(&self) -> usize {
        self.scenario
            .inner
            .fleet
            .iter()
            .map(|g| g.count as usize)
            .sum()
    }

    /// The policy flown.
    #[getter]
    fn policy(&self) -> String {
        self.scenario.inner.policy.name.clone()
    }

    /// Starts an episode with root seed `seed`: `(obs, mask, info)` of its first decision.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        self.phase = Phase::Idle;
        self.replaced = 0;
        let mut scenario = self.scenario.inner.clone();
        scenario.seed = seed;
        let stack = self.stack.take();
        let mut episode = Episode::start(scenario, self.ctx.clone(), self.screen, stack)
            .map_err(EpisodeError::new_err)?;
        let first = episode.first();
        let (obs, mask, info, reward, done) = self.advance(py, episode, first)?;
        info.set_item("reward", reward)?;
        if done {
            return Err(EpisodeError::new_err(
                "the episode ended before its first decision (nothing for the agent to decide)",
            ));
        }
        Ok((obs, mask, info).into_pyobject(py)?.into_any())
    }

    /// Executes candidate `action` at the pending decision: `(obs, mask, reward, terminated,
    /// info)`. `attribution` (`(picked, actor_qc, actor_immediate, by_future_cost)`) comes with
    /// a pick made by the built-in agent, so its critic overrides are counted as in
    /// `safegpt run`.
    #[pyo3(signature = (action, attribution = None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: i64,
        attribution: Option<(String, f64, f64, bool)>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (mut episode, pending) = match std::mem::replace(&mut self.phase, Phase::Idle) {
            Phase::Deciding(e, p) => (e, p),
            Phase::Idle => {
                return Err(PyRuntimeError::new_err(
                    "step() before reset(): call reset() to start an episode",
                ));
            }
            Phase::Ended(report) => {
                self.phase = Phase::Ended(report);
                return Err(PyRuntimeError::new_err(
                    "step() after the episode terminated: call reset() to start another",
                ));
            }
            Phase::Failed(why) => {
                let message = format!("step() after the episode failed ({why}): call reset()");
                self.phase = Phase::Failed(why);
                return Err(PyRuntimeError::new_err(message));
            }
        };
        let n = pending.actions.len();
        let index = match usize::try_from(action) {
            Ok(i) if i < self.width => i,
            _ => {
                self.phase = Phase::Deciding(episode, pending);
                return Err(PyIndexError::new_err(format!(
                    "action {action} is outside the action space 0..{}",
                    self.width
                )));
            }
        };
        let mut replaced = false;
        let picked = index;
        let index = if index < n {
            index
        } else if self.masked == MaskedAction::Replace {
            replaced = true;
            self.replaced += 1;
            pending.replacement()
        } else {
            self.phase = Phase::Deciding(episode, pending);
            let valid = match n {
                1 => "1 candidate, index 0".to_string(),
                n => format!("{n} candidates, indices 0 to {}", n - 1),
            };
            return Err(PyValueError::new_err(format!(
                "action {index} is masked: this decision has {valid}; sample with \
                 info[\"action_mask\"]"
            )));
        };
        let choice = match attribution {
            Some((picked, actor_qc, actor_immediate, by_future_cost)) if !replaced => Choice {
                index,
                picked: if picked == "critic_override" {
                    Picked::CriticOverride
                } else {
                    Picked::Actor
                },
                actor_qc,
                actor_immediate,
                by_future_cost,
            },
            _ => pending.own_choice(index),
        };
        let next = episode.pick(choice, Some(pending));
        let (obs, mask, info, reward, done) = self.advance(py, episode, next)?;
        info.set_item("replaced", replaced)?;
        info.set_item("masked_action_replaced", replaced)?;
        if replaced {
            info.set_item("masked_action", picked)?;
            info.set_item("replaced_by", index)?;
        }
        Ok((obs, mask, reward, done, info)
            .into_pyobject(py)?
            .into_any())
    }

    /// Runs episodes for `seeds` in Rust alone, picking candidate 0 at every decision (what
    /// `step(0)` does): `(decisions, seconds)`. The benchmarks' baseline.
    fn bench_rust_loop(&self, py: Python<'_>, seeds: Vec<u64>) -> PyResult<(u64, f64)> {
        let (scenario, ctx) = (&self.scenario.inner, &self.ctx);
        py.detach(|| crate::seat::rust_loop(scenario, ctx, &seeds))
            .map_err(EpisodeError::new_err)
    }

    /// The episode's report (the dict `safegpt run` writes as `report.json`), once it ended.
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        match &self.phase {
            Phase::Ended(text) => py.import("json")?.call_method1("loads", (text,)),
            _ => Err(PyRuntimeError::new_err(
                "no report yet: the episode has not terminated",
            )),
        }
    }

    /// The candidates of the pending decision, as the engine names its actions
    /// (`move_to_customer(12)`, `return_to_base()`, `idle()`), a sector by its name in the
    /// scenario (`go_to_sector(east)`); with `names=False` by its index (`go_to_sector(1)`).
    #[pyo3(signature = (names = true))]
    fn candidate_actions(&self, names: bool) -> Vec<String> {
        let sectors = &self.scenario.inner.world.sectors;
        let sector_name = |i: usize| sectors.get(i).map(|s| s.name.as_str()).filter(|_| names);
        match &self.phase {
            Phase::Deciding(_, p) => p
                .actions
                .iter()
                .map(|a| action_name(a, sector_name))
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The feature rows of the pending decision, unpadded (`n × features`).
    fn candidate_features<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows = match &self.phase {
            Phase::Deciding(_, p) => p.features.as_slice(),
            _ => &[],
        };
        padded(rows, rows.len()).into_pyarray(py)
    }
}

impl ShieldSession {
    /// Takes in what the episode handed out: the next decision, or its end.
    #[allow(clippy::type_complexity)]
    fn advance<'py>(
        &mut self,
        py: Python<'py>,
        episode: Episode,
        message: Message,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray1<i8>>,
        Bound<'py, PyDict>,
        f64,
        bool,
    )> {
        let info = PyDict::new(py);
        match message {
            Message::Decision(p) => {
                let obs = padded(&p.features, self.width).into_pyarray(py);
                let mut mask = Array1::<i8>::zeros(self.width);
                mask.iter_mut().take(p.actions.len()).for_each(|m| *m = 1);
                let mask = mask.into_pyarray(py);
                info.set_item("action_mask", mask.clone())?;
                fill_costs(py, &info, &p.costs)?;
                info.set_item("by_drone", shares(&p.by_drone))?;
                info.set_item("drone", p.drone)?;
                info.set_item(
                    "kind",
                    match p.kind {
                        DecisionKind::Sector => "sector",
                        DecisionKind::Stop => "stop",
                    },
                )?;
                info.set_item("time_s", p.now_s)?;
                info.set_item("candidates", p.actions.len())?;
                info.set_item("proposal", p.proposal.map_or(-1, |i| i as i64))?;
                info.set_item("hard_override", p.hard_override)?;
                info.set_item("safety", ledger(py, &p.safety)?)?;
                let reward = p.reward;
                self.phase = Phase::Deciding(episode, p);
                Ok((obs, mask, info, reward, false))
            }
            Message::Ended(end) => {
                self.stack = episode.into_stack();
                let text = match end.report {
                    Ok(text) => text,
                    Err(why) => {
                        self.phase = Phase::Failed(why.clone());
                        return Err(EpisodeError::new_err(why));
                    }
                };
                let report: serde_json::Value = serde_json::from_str(&text)
                    .map_err(|e| EpisodeError::new_err(e.to_string()))?;
                let obs = Array2::<f64>::zeros((self.width, FEATURES)).into_pyarray(py);
                let mask = Array1::<i8>::zeros(self.width).into_pyarray(py);
                info.set_item("action_mask", mask.clone())?;
                fill_costs(py, &info, &end.costs)?;
                info.set_item("by_drone", shares(&end.by_drone))?;
                let safety: SafetyLedger = report
                    .get("safety")
                    .cloned()
                    .and_then(|v| serde_json::from_value(v).ok())
                    .unwrap_or_default();
                info.set_item("safety", ledger(py, &safety)?)?;
                info.set_item("replaced_total", self.replaced)?;
                info.set_item(
                    "end_reason",
                    report.get("end_reason").and_then(|v| v.as_str()),
                )?;
                self.phase = Phase::Ended(text);
                Ok((obs, mask, info, end.reward, true))
            }
        }
    }
}

/// `(drone, reward, cost)` per drone.
fn shares(by_drone: &[crate::seat::DroneShare]) -> Vec<(u32, f64, f64)> {
    by_drone
        .iter()
        .map(|s| (s.drone, s.reward, s.cost))
        .collect()
}

fn padded(rows: &[[f64; FEATURES]], width: usize) -> Array2<f64> {
    let mut obs = Array2::<f64>::zeros((width, FEATURES));
    for (mut out, row) in obs.rows_mut().into_iter().zip(rows) {
        out.iter_mut().zip(row).for_each(|(o, v)| *o = *v);
    }
    obs
}

fn fill_costs(
    py: Python<'_>,
    info: &Bound<'_, PyDict>,
    costs: &[f64; COST_CHANNELS],
) -> PyResult<()> {
    let by_name = PyDict::new(py);
    for (name, c) in COSTS.iter().zip(costs) {
        by_name.set_item(name, c)?;
    }
    info.set_item("cost", costs.iter().sum::<f64>())?;
    info.set_item("costs", by_name)
}

fn ledger<'py>(py: Python<'py>, l: &SafetyLedger) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, v) in SafetyLedger::NAMES.iter().zip(l.counts()) {
        d.set_item(name, v)?;
    }
    Ok(d)
}

/// `a` as the engine writes it, a sector by `sector_name(index)` when that gives a name.
fn action_name<'a>(a: &Action, sector_name: impl Fn(usize) -> Option<&'a str>) -> String {
    match a {
        Action::Sector(d @ SectorDecision::Sector(s)) => match sector_name(s.index()) {
            Some(name) => format!("go_to_sector({name})"),
            None => d.to_string(),
        },
        Action::Sector(s) => s.to_string(),
        Action::Stop(s) => s.to_string(),
    }
}
