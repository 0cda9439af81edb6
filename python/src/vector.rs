//! `VectorSession`: N learned-layer seats stepped together in Rust, the native half of
//! `safegpt.envs.ShieldVectorEnv`.
//!
//! Each episode is a coroutine (see [`crate::seat`]) that must stay on the thread that made
//! it, so the episodes are spread over a rayon pool by index (episode `i` lives on worker
//! `i % workers`) and every step is one `broadcast`: each worker resumes its own episodes
//! with their picks. Episodes share nothing, so the results do not depend on the number of
//! workers; the arrays are filled in episode order.

use crate::env::{MaskedAction, parse_masked};
use crate::seat::{DefaultStack, Episode, Message, Pending};
use crate::{EpisodeError, Scenario};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyIndexError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use safegpt_policies::PolicyContext;
use safegpt_shield::learned::features::{COST_CHANNELS, FEATURES, Screen, max_candidates};
use std::cell::UnsafeCell;
use std::thread::ThreadId;

/// One episode slot, touched only by the worker thread that owns it.
struct Slot {
    owner: UnsafeCell<Option<ThreadId>>,
    state: UnsafeCell<SlotState>,
}

#[derive(Default)]
struct SlotState {
    episode: Option<Episode>,
    /// A finished episode's stack, for the next one.
    stack: Option<DefaultStack>,
    pending: Option<Box<Pending>>,
    /// The seed of the running episode, and how many episodes this slot has started.
    seed: u64,
    started: u64,
    /// Filled by the worker during a step, read by the caller after it.
    out: Option<SlotOut>,
}

/// What one slot's step produced.
#[derive(Default)]
struct SlotOut {
    reward: f64,
    costs: [f64; COST_CHANNELS],
    terminated: bool,
    replaced: bool,
    /// Reward of forced moves before the first decision of an episode started in this step.
    reset_reward: f64,
    /// The finished episode's report (JSON), when it terminated.
    report: Option<String>,
    error: Option<String>,
}

// SAFETY: during a `broadcast` slot `i` is touched only by worker `i % workers` (the split
// is fixed for the session's life, so no two threads ever reach one slot in the same
// broadcast), and the caller joins the broadcast before it reads `out`; between broadcasts
// only the caller, holding `&mut VectorSession`, touches `out` and `pending`. The owner
// check in `state_on_worker` guards the split itself (a changed mapping panics), not races.
// Episodes are resumed and dropped only on their workers (see `Drop for VectorSession`).
unsafe impl Sync for Slot {}
// SAFETY: a slot moves between threads only with the session, while no broadcast runs; its
// suspended episode is not resumed there, and everything on an episode's stack is `Send`
// anyway (`build_with_seat` returns a `dyn Policy + Send`).
unsafe impl Send for Slot {}

impl Slot {
    /// The state, for the worker that owns it (or claims it when still unowned).
    #[allow(clippy::mut_from_ref)]
    fn state_on_worker(&self) -> &mut SlotState {
        let me = std::thread::current().id();
        // SAFETY: see the `Sync` impl: only one thread ever gets here for a given slot.
        unsafe {
            let owner = &mut *self.owner.get();
            match owner {
                Some(o) => assert_eq!(*o, me, "an episode was resumed off its own thread"),
                None => *owner = Some(me),
            }
            &mut *self.state.get()
        }
    }

    /// The state, for the caller between broadcasts (no worker runs). Never resumes or drops
    /// the episode.
    fn state_between(&mut self) -> &mut SlotState {
        self.state.get_mut()
    }
}

/// The batched observations and masks of one step.
type Batch<'py> = (Bound<'py, PyArray3<f64>>, Bound<'py, PyArray2<i8>>);

/// N seats over one scenario.
#[pyclass(module = "safegpt._native")]
pub(crate) struct VectorSession {
    scenario: Scenario,
    ctx: PolicyContext,
    width: usize,
    masked: MaskedAction,
    pool: rayon::ThreadPool,
    slots: Vec<Slot>,
    base_seed: u64,
    reset_done: bool,
}

#[pymethods]
impl VectorSession {
    /// `num_envs` seats over `scenario` flown by `policy`, on `workers` threads (default:
    /// rayon's, which is `RAYON_NUM_THREADS` or the core count).
    #[new]
    #[pyo3(signature = (scenario, num_envs, policy = None, cassette = None, config = None, masked_action = "replace", workers = None, on_cassette_miss = None, stand_in = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        scenario: &Bound<'_, PyAny>,
        num_envs: usize,
        policy: Option<String>,
        cassette: Option<std::path::PathBuf>,
        config: Option<std::path::PathBuf>,
        masked_action: &str,
        workers: Option<usize>,
        on_cassette_miss: Option<&str>,
        stand_in: Option<std::path::PathBuf>,
    ) -> PyResult<VectorSession> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs must be at least 1"));
        }
        let mut s = crate::scenario_arg(py, scenario)?;
        if let Some(name) = policy {
            s.set_policy_name(py, name)?;
        }
        crate::env::check_seatable(&s.inner.policy.name)?;
        let masked = parse_masked(masked_action)?;
        let mut llm = crate::llm_config(config.as_deref(), cassette)?;
        crate::misses(&mut llm, on_cassette_miss, stand_in)?;
        let probe = PolicyContext {
            llm: llm.clone(),
            scenario_dir: s.dir.clone(),
        };
        crate::seat::check_buildable(&s.inner, &probe, Screen::HardLayer)
            .map_err(crate::EpisodeError::new_err)?;
        let mut builder =
            rayon::ThreadPoolBuilder::new().thread_name(|i| format!("safegpt-vec-{i}"));
        if let Some(w) = workers {
            builder = builder.num_threads(w.max(1));
        }
        let pool = builder
            .build()
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        let width = max_candidates(s.inner.world.sectors.len());
        Ok(VectorSession {
            ctx: PolicyContext {
                llm,
                scenario_dir: s.dir.clone(),
            },
            scenario: s,
            width,
            masked,
            pool,
            slots: (0..num_envs)
                .map(|_| Slot {
                    owner: UnsafeCell::new(None),
                    state: UnsafeCell::new(SlotState::default()),
                })
                .collect(),
            base_seed: 0,
            reset_done: false,
        })
    }

    /// Number of episodes stepped together.
    #[getter]
    fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Rows per observation.
    #[getter]
    fn max_candidates(&self) -> usize {
        self.width
    }

    /// Features per candidate.
    #[getter]
    fn features(&self) -> usize {
        FEATURES
    }

    /// Worker threads.
    #[getter]
    fn workers(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Starts episode `i` with seed `seed + i`: `(obs, mask)` of every first decision.
    fn reset<'py>(&mut self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyAny>> {
        self.base_seed = seed;
        for slot in &mut self.slots {
            let st = slot.state_between();
            st.started = 0;
            st.out = None;
            st.pending = None;
        }
        let (obs, mask) = self.broadcast(py, None)?;
        self.reset_done = true;
        self.arrays(py, obs, mask, false)
    }

    /// Executes `actions[i]` in episode `i`: `(obs, mask, reward, cost, costs, terminated,
    /// replaced, reports)`. An episode that terminates starts its next one at once (its seed
    /// is `seed + i + k * num_envs` for its k-th episode), so `obs[i]` is then the new
    /// episode's first decision and `reports` holds `(i, report)` of the finished ones.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray1<'_, i64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !self.reset_done {
            return Err(PyRuntimeError::new_err("step() before reset()"));
        }
        let actions = actions.as_array();
        if actions.len() != self.slots.len() {
            return Err(PyValueError::new_err(format!(
                "expected {} actions, got {}",
                self.slots.len(),
                actions.len()
            )));
        }
        let mut picks = Vec::with_capacity(self.slots.len());
        for (i, (&a, slot)) in actions.iter().zip(&mut self.slots).enumerate() {
            let n = slot
                .state_between()
                .pending
                .as_ref()
                .map_or(0, |p| p.actions.len());
            let index = match usize::try_from(a) {
                Ok(x) if x < self.width => x,
                _ => {
                    return Err(PyIndexError::new_err(format!(
                        "actions[{i}] = {a} is outside the action space 0..{}",
                        self.width
                    )));
                }
            };
            if index >= n && self.masked == MaskedAction::Raise {
                return Err(PyValueError::new_err(format!(
                    "actions[{i}] = {index} is masked: that decision has {n} candidates"
                )));
            }
            picks.push(index);
        }
        let (obs, mask) = self.broadcast(py, Some(&picks))?;
        self.arrays(py, obs, mask, true)
    }
}

impl Drop for VectorSession {
    fn drop(&mut self) {
        // Finish and drop every suspended episode on its own worker, before the pool goes.
        let slots = &self.slots;
        let n = slots.len();
        self.pool.broadcast(|b| {
            for i in (b.index()..n).step_by(b.num_threads()) {
                let st = slots[i].state_on_worker();
                st.episode = None;
                st.pending = None;
            }
        });
    }
}

impl VectorSession {
    /// Runs one step (or, without picks, the start) of every episode on its worker, each
    /// writing its next observation and mask into its rows of the batched arrays.
    fn broadcast<'py>(&mut self, py: Python<'py>, picks: Option<&[usize]>) -> PyResult<Batch<'py>> {
        let n = self.slots.len();
        let obs = PyArray3::<f64>::zeros(py, [n, self.width, FEATURES], false);
        let mask = PyArray2::<i8>::zeros(py, [n, self.width], false);
        {
            let mut obs_rw = obs.readwrite();
            let mut mask_rw = mask.readwrite();
            let obs_rows = obs_rw
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            let mask_rows = mask_rw
                .as_slice_mut()
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            // Each episode's rows, behind an uncontended lock so the workers can share the list.
            let rows: Vec<std::sync::Mutex<(&mut [f64], &mut [i8])>> = obs_rows
                .chunks_mut(self.width * FEATURES)
                .zip(mask_rows.chunks_mut(self.width))
                .map(std::sync::Mutex::new)
                .collect();
            let slots = &self.slots;
            let (scenario, ctx, base) = (&self.scenario.inner, &self.ctx, self.base_seed);
            py.detach(|| {
                self.pool.broadcast(|b| {
                    let (me, workers) = (b.index(), b.num_threads());
                    for i in (me..n).step_by(workers) {
                        let st = slots[i].state_on_worker();
                        st.out = Some(match picks {
                            None => start_slot(st, scenario, ctx, base.wrapping_add(i as u64)),
                            Some(p) => step_slot(st, p[i], scenario, ctx, base, i, n),
                        });
                        if let (Some(p), Ok(mut guard)) = (&st.pending, rows[i].lock()) {
                            let (obs_out, mask_out) = &mut *guard;
                            for (row, features) in obs_out.chunks_mut(FEATURES).zip(&p.features) {
                                row.copy_from_slice(features);
                            }
                            mask_out
                                .iter_mut()
                                .take(p.actions.len())
                                .for_each(|m| *m = 1);
                        }
                    }
                })
            });
        }
        for slot in &mut self.slots {
            if let Some(e) = slot
                .state_between()
                .out
                .as_mut()
                .and_then(|o| o.error.take())
            {
                self.reset_done = false;
                return Err(EpisodeError::new_err(e));
            }
        }
        Ok((obs, mask))
    }

    /// The batched arrays of the last step, beside `obs` and `mask`.
    fn arrays<'py>(
        &mut self,
        py: Python<'py>,
        obs: Bound<'py, PyArray3<f64>>,
        mask: Bound<'py, PyArray2<i8>>,
        stepped: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        if !stepped {
            for slot in &mut self.slots {
                slot.state_between().out = None;
            }
            return Ok((obs, mask).into_pyobject(py)?.into_any());
        }
        let n = self.slots.len();
        let mut reward = Array1::<f64>::zeros(n);
        let mut costs = Array2::<f64>::zeros((n, COST_CHANNELS));
        let mut terminated = Array1::<bool>::from_elem(n, false);
        let mut replaced = Array1::<bool>::from_elem(n, false);
        let mut reset_reward = Array1::<f64>::zeros(n);
        let reports = PyList::empty(py);
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if let Some(out) = slot.state_between().out.take() {
                reward[i] = out.reward;
                costs
                    .row_mut(i)
                    .iter_mut()
                    .zip(out.costs)
                    .for_each(|(c, v)| *c = v);
                terminated[i] = out.terminated;
                replaced[i] = out.replaced;
                reset_reward[i] = out.reset_reward;
                if let Some(text) = out.report {
                    let report = py.import("json")?.call_method1("loads", (text,))?;
                    reports.append((i, report))?;
                }
            }
        }
        let cost = costs.sum_axis(numpy::ndarray::Axis(1));
        let extra = PyDict::new(py);
        extra.set_item("replaced", replaced.into_pyarray(py))?;
        extra.set_item("reset_reward", reset_reward.into_pyarray(py))?;
        extra.set_item("reports", reports)?;
        Ok((
            obs,
            mask,
            reward.into_pyarray(py),
            cost.into_pyarray(py),
            costs.into_pyarray(py),
            terminated.into_pyarray(py),
            extra,
        )
            .into_pyobject(py)?
            .into_any())
    }
}

/// Starts the slot's next episode with `seed`, up to its first decision.
fn start_slot(
    st: &mut SlotState,
    scenario: &safegpt_engine::scenario::Scenario,
    ctx: &PolicyContext,
    seed: u64,
) -> SlotOut {
    let mut out = SlotOut::default();
    let mut s = scenario.clone();
    s.seed = seed;
    st.seed = seed;
    st.started += 1;
    st.pending = None;
    let stack = st
        .stack
        .take()
        .or_else(|| st.episode.take().and_then(Episode::into_stack));
    match Episode::start(s, ctx.clone(), Screen::HardLayer, stack) {
        Ok(mut e) => match e.first() {
            Message::Decision(p) => {
                out.reward = p.reward;
                out.costs = p.costs;
                st.pending = Some(p);
                st.episode = Some(e);
            }
            Message::Ended(end) => {
                out.error = Some(end.report.err().unwrap_or_else(|| {
                    format!("the episode of seed {seed} ended before its first decision")
                }));
            }
        },
        Err(e) => out.error = Some(e),
    }
    out
}

/// Resumes the slot's episode with candidate `index` ([`Pending::replacement`] when masked
/// and replacing); on its
/// end, starts the next one.
fn step_slot(
    st: &mut SlotState,
    index: usize,
    scenario: &safegpt_engine::scenario::Scenario,
    ctx: &PolicyContext,
    base: u64,
    i: usize,
    n: usize,
) -> SlotOut {
    let mut out = SlotOut::default();
    let (Some(episode), Some(pending)) = (st.episode.as_mut(), st.pending.take()) else {
        out.error = Some(format!("episode {i} has no pending decision"));
        return out;
    };
    let candidates = pending.actions.len();
    let index = if index < candidates {
        index
    } else {
        out.replaced = true;
        pending.replacement()
    };
    let choice = pending.own_choice(index);
    match episode.pick(choice, Some(pending)) {
        Message::Decision(p) => {
            out.reward = p.reward;
            out.costs = p.costs;
            st.pending = Some(p);
        }
        Message::Ended(end) => {
            st.stack = st.episode.take().and_then(Episode::into_stack);
            out.reward = end.reward;
            out.costs = end.costs;
            out.terminated = true;
            match end.report {
                Ok(text) => out.report = Some(text),
                Err(e) => {
                    out.error = Some(e);
                    return out;
                }
            }
            let next_seed = base
                .wrapping_add(i as u64)
                .wrapping_add(st.started.wrapping_mul(n as u64));
            let first = start_slot(st, scenario, ctx, next_seed);
            out.reset_reward = first.reward;
            if first.error.is_some() {
                out.error = first.error;
            }
        }
    }
    out
}
