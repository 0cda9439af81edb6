//! The native half of the `safegpt` Python package (`safegpt._native`): scenarios loaded with
//! the scenario language's diagnostics, and offline episodes whose reports come back as
//! Python dicts. The Python half (`python/safegpt/`) re-exports it with docstrings and type
//! stubs; `docs/python.md` says what is there and what is not built yet.
//!
//! Nothing here decides anything: loading is `safegpt_lab::load`, running is
//! `safegpt_lab::run`, so an episode from Python is the episode `safegpt run` flies.

use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyTypeError, PyUserWarning, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use safegpt_engine::scenario::Scenario as EngineScenario;
use safegpt_engine::sim::SimOptions;
use safegpt_policies::PolicyContext;
use std::path::{Path, PathBuf};

mod agent;
mod env;
mod seat;
mod tables;
mod vector;

create_exception!(
    _native,
    ScenarioError,
    PyException,
    "A scenario that does not load: `file`, `line`, `column` and `message` of its first \
     error, `problems` (every problem as a dict), and the rendered diagnostics as `str(e)`."
);

create_exception!(
    _native,
    EpisodeError,
    PyException,
    "An episode that could not be run (an invalid scenario for the engine, a policy that \
     cannot be built, a cassette or LLM fault)."
);

create_exception!(
    _native,
    ParamWarning,
    PyUserWarning,
    "Policy parameters left out because the policy was switched (`set={\"policy\": ...}`, \
     `policy=`, or a Python environment that flies its own policy): each belongs to the \
     policy the scenario names and not to the one flown."
);

/// A scenario loaded from a `.scn` file and checked as `safegpt check` checks it.
#[pyclass(module = "safegpt._native")]
#[derive(Clone)]
struct Scenario {
    inner: EngineScenario,
    /// The folder its relative paths (checkpoints, templates, cassettes) are resolved from.
    dir: PathBuf,
    /// SHA-256 over every file read.
    source_hash: String,
}

#[pymethods]
impl Scenario {
    /// Loads `path` with `set` overrides (`{"fleet.size": 5}` is `--set fleet.size=5`).
    #[staticmethod]
    #[pyo3(signature = (path, set = None))]
    fn load(py: Python<'_>, path: PathBuf, set: Option<Bound<'_, PyDict>>) -> PyResult<Scenario> {
        let sets = match set {
            Some(d) => set_strings(&d)?,
            None => Vec::new(),
        };
        let loaded = py
            .detach(|| safegpt_lab::load::load_scenario(&path, &sets, &[], false))
            .map_err(|d| scenario_error(py, &d))?;
        for p in loaded.warnings.problems() {
            let place = match &p.file {
                Some(f) => format!("{f}:{}:{}: ", p.line, p.column),
                None => String::new(),
            };
            let help = p
                .help
                .as_deref()
                .map_or(String::new(), |h| format!(" ({h})"));
            param_warning(py, &format!("{place}{}{help}", p.message))?;
        }
        Ok(Scenario {
            inner: loaded.scenario,
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            source_hash: loaded.source_hash,
        })
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// The root seed of every RNG stream.
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }

    #[setter]
    fn set_seed(&mut self, seed: u64) {
        self.inner.seed = seed;
    }

    /// The policy that flies it (`greedy`, `planner`, `safegpt`, ...).
    #[getter]
    fn policy(&self) -> String {
        self.inner.policy.name.clone()
    }

    #[setter]
    fn set_policy(&mut self, py: Python<'_>, name: String) -> PyResult<()> {
        self.set_policy_name(py, name)
    }

    /// The paper's scenario built into the engine (what `safegpt run` flies without a file;
    /// `scenarios/paper.scn` writes the same scenario out).
    #[staticmethod]
    fn paper() -> Scenario {
        Scenario {
            inner: EngineScenario::paper(),
            dir: PathBuf::new(),
            source_hash: String::from("built-in"),
        }
    }

    /// SHA-256 (hex) over every file read to load it.
    #[getter]
    fn source_hash(&self) -> String {
        self.source_hash.clone()
    }

    /// The lowered scenario (SI units) as JSON text.
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, seed={}, policy={:?})",
            self.inner.name, self.inner.seed, self.inner.policy.name
        )
    }
}

impl Scenario {
    /// Switches the policy, refusing a name the registry does not know. Parameters of the
    /// scenario's own policy that the new one does not take are left out, each with a
    /// [`ParamWarning`] (as `--set policy=...` does on the command line); any other problem
    /// with the parameters under the new policy is a `ValueError`, raised here rather than
    /// when an episode starts.
    pub(crate) fn set_policy_name(&mut self, py: Python<'_>, name: String) -> PyResult<()> {
        if safegpt_policies::descriptor(&name).is_none() {
            return Err(PyValueError::new_err(format!(
                "unknown policy `{name}`; known: {}",
                policy_names().join(", ")
            )));
        }
        if name == self.inner.policy.name {
            return Ok(());
        }
        let switched = safegpt_policies::CATALOG.switch(&self.inner.policy, &name, &|_| false);
        if !switched.problems.is_empty() {
            return Err(PyValueError::new_err(format!(
                "the scenario's policy parameters do not fit `{name}`: {}",
                safegpt_llm::config::problem_list(&switched.problems)
            )));
        }
        for p in &switched.ignored {
            param_warning(py, &format!("policy parameter {p}"))?;
        }
        self.inner.policy = switched.spec;
        Ok(())
    }
}

/// Issues a [`ParamWarning`] with `message` (raised instead when warnings are errors).
fn param_warning(py: Python<'_>, message: &str) -> PyResult<()> {
    let text = std::ffi::CString::new(message.replace('\0', " "))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    PyErr::warn(py, &py.get_type::<ParamWarning>(), &text, 2)
}

/// A scenario as the Python functions take it: a loaded [`Scenario`] (copied), or the path of
/// a `.scn` file (`str` or `os.PathLike`), loaded as `Scenario.load` loads it.
pub(crate) fn scenario_arg(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<Scenario> {
    if let Ok(s) = value.cast::<Scenario>() {
        return Ok(s.borrow().clone());
    }
    match value.extract::<PathBuf>() {
        Ok(path) => Scenario::load(py, path, None),
        Err(_) => Err(PyTypeError::new_err(format!(
            "scenario must be a safegpt.Scenario or the path of a .scn file (str or \
             os.PathLike), not {}",
            value.get_type().name()?
        ))),
    }
}

/// Runs one offline episode and returns its report as a dict, the same report `safegpt run
/// --out` writes as `report.json`. The LLM policies' GPT tiers are the synthetic stand-in, or
/// replay `cassette` strictly; `config` is a `safegpt.toml` (templates, tier settings).
#[pyfunction]
#[pyo3(signature = (scenario, policy = None, seed = None, cassette = None, config = None, on_cassette_miss = None, stand_in = None))]
#[allow(clippy::too_many_arguments)]
fn run<'py>(
    py: Python<'py>,
    scenario: &Bound<'py, PyAny>,
    policy: Option<String>,
    seed: Option<u64>,
    cassette: Option<PathBuf>,
    config: Option<PathBuf>,
    on_cassette_miss: Option<&str>,
    stand_in: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut s = scenario_arg(py, scenario)?;
    if let Some(name) = policy {
        s.set_policy_name(py, name)?;
    }
    if let Some(seed) = seed {
        s.inner.seed = seed;
    }
    let mut llm = llm_config(config.as_deref(), cassette)?;
    misses(&mut llm, on_cassette_miss, stand_in)?;
    let ctx = PolicyContext {
        llm,
        scenario_dir: s.dir.clone(),
    };
    let text = py
        .detach(|| {
            let outcome = safegpt_lab::run::run_episode(&s.inner, SimOptions::default(), &ctx)?;
            serde_json::to_string(&outcome.report).map_err(|e| e.to_string().into())
        })
        .map_err(|e: Box<dyn std::error::Error + Send + Sync>| {
            EpisodeError::new_err(e.to_string())
        })?;
    py.import("json")?.call_method1("loads", (text,))
}

/// The LLM settings of `config` (a `safegpt.toml`; default settings without one), with
/// `cassette` replayed strictly when given. Python runs are offline: whatever mode the config
/// names, a cassette is only replayed, and a config whose backend is a server needs one.
pub(crate) fn llm_config(
    config: Option<&Path>,
    cassette: Option<PathBuf>,
) -> PyResult<safegpt_llm::LlmConfig> {
    let mut llm = match config {
        Some(p) => {
            safegpt_llm::RunConfig::load(p)
                .map_err(|e| PyValueError::new_err(format!("{}: {e}", p.display())))?
                .llm
        }
        None => safegpt_llm::LlmConfig::default(),
    };
    llm.mode = safegpt_llm::RecordMode::Replay;
    llm.cassette = cassette;
    if llm.cassette.is_none() && llm.backend == safegpt_llm::BackendKind::Openai {
        return Err(PyValueError::new_err(
            "this config's LLM backend is a server, and Python runs offline: give the \
             cassette to replay (cassette=...), or record one with `safegpt run --record-mode`",
        ));
    }
    Ok(llm)
}

/// Sets what a cassette miss does (`"strict"` or `"stand_in"`, see `safegpt_llm::miss`;
/// `None` keeps the config's, strict by default) and the stand-in's profile.
pub(crate) fn misses(
    llm: &mut safegpt_llm::LlmConfig,
    on_cassette_miss: Option<&str>,
    stand_in: Option<PathBuf>,
) -> PyResult<()> {
    if let Some(name) = on_cassette_miss {
        llm.on_cassette_miss = safegpt_llm::OnCassetteMiss::from_name(name).ok_or_else(|| {
            PyValueError::new_err(format!(
                "on_cassette_miss must be \"strict\" or \"stand_in\", not {name:?}"
            ))
        })?;
    }
    if stand_in.is_some() {
        if llm.on_cassette_miss != safegpt_llm::OnCassetteMiss::StandIn {
            return Err(PyValueError::new_err(
                "stand_in= names the profile that answers cassette misses: it needs \
                 on_cassette_miss=\"stand_in\"",
            ));
        }
        llm.stand_in_profile = stand_in;
    }
    Ok(())
}

/// The registered policies, in the order the CLI lists them.
#[pyfunction]
fn policy_names() -> Vec<String> {
    safegpt_policies::registry::POLICIES
        .iter()
        .map(|d| d.name.to_string())
        .collect()
}

/// `{"fleet.size": 5, "policy": "planner"}` as `--set` strings (`fleet.size=5`,
/// `policy=planner`); a value that is not a string is written with `str()`.
pub(crate) fn set_strings(d: &Bound<'_, PyDict>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        let value: String = match v.extract::<String>() {
            Ok(s) => s,
            Err(_) => v.str()?.extract()?,
        };
        out.push(format!("{key}={value}"));
    }
    Ok(out)
}

/// The exception for diagnostics `d`, carrying the first error's position and every problem.
pub(crate) fn scenario_error(py: Python<'_>, d: &safegpt_dsl::Diagnostics) -> PyErr {
    let err = ScenarioError::new_err(d.render_human());
    let fill = || -> PyResult<()> {
        let value = err.value(py);
        let problems = PyList::empty(py);
        for p in d.problems() {
            let row = PyDict::new(py);
            row.set_item("code", p.code)?;
            let severity = match p.severity {
                safegpt_dsl::Severity::Error => "error",
                safegpt_dsl::Severity::Warning => "warning",
            };
            row.set_item("severity", severity)?;
            row.set_item("message", &p.message)?;
            row.set_item("file", &p.file)?;
            row.set_item("line", p.line)?;
            row.set_item("column", p.column)?;
            row.set_item("help", &p.help)?;
            problems.append(row)?;
        }
        let first = d
            .problems()
            .iter()
            .find(|p| p.severity == safegpt_dsl::Severity::Error)
            .or_else(|| d.problems().first());
        value.setattr("file", first.and_then(|p| p.file.clone()))?;
        value.setattr("line", first.map_or(0, |p| p.line))?;
        value.setattr("column", first.map_or(0, |p| p.column))?;
        value.setattr(
            "message",
            first.map_or(String::new(), |p| p.message.clone()),
        )?;
        value.setattr("problems", problems)?;
        Ok(())
    };
    match fill() {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// Panics on purpose, so a test can check that a Rust panic reaches Python as an exception
/// (`pyo3_runtime.PanicException`) instead of aborting the interpreter.
#[pyfunction]
fn _panic_for_tests() {
    panic!("a Rust panic provoked by safegpt._native._panic_for_tests");
}

/// The module `safegpt._native`.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Scenario>()?;
    m.add_class::<env::ShieldSession>()?;
    m.add_class::<vector::VectorSession>()?;
    m.add_class::<agent::BuiltinAgent>()?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(tables::compare_json, m)?)?;
    m.add_function(wrap_pyfunction!(tables::sweep_json, m)?)?;
    m.add_function(wrap_pyfunction!(policy_names, m)?)?;
    m.add_function(wrap_pyfunction!(_panic_for_tests, m)?)?;
    m.add("ScenarioError", m.py().get_type::<ScenarioError>())?;
    m.add("EpisodeError", m.py().get_type::<EpisodeError>())?;
    m.add("ParamWarning", m.py().get_type::<ParamWarning>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
