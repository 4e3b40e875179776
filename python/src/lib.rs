//! `ecoswarm._ecoswarm`: the native half of the Python package. Scenario loading, whole runs
//! (summary as JSON, rows as columns of bytes that `ecoswarm/__init__.py` makes into a NumPy
//! structured array), the paper's reproduction, and `Session`, a run stepped tick by tick with
//! the followers' sensing chosen from Python (`ecoswarm.env.SensingEnv`).

use std::path::PathBuf;
use std::sync::Arc;

use ecoswarm::experiments::Stop;
use ecoswarm::policy::{ExternalSensing, OBSERVATION_LEN, Observations, Policy, outcomes};
use ecoswarm::prelude::{Assets, LoadedScenario, ScenarioError, Simulation};
use ecoswarm::telemetry::columns::{ColumnValues, agent_columns};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// A scenario file, loaded and checked, with its hardware profile.
#[pyclass(name = "Scenario", frozen)]
struct PyScenario {
    loaded: LoadedScenario,
    path: String,
}

#[pymethods]
impl PyScenario {
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.scenario.name
    }
    /// Where it was read from (a file, or the bundled scenario's name).
    #[getter]
    fn path(&self) -> &str {
        &self.path
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.loaded.scenario.seed
    }
    /// The file's sensing policy.
    #[getter]
    fn policy(&self) -> &'static str {
        self.loaded.scenario.policy.name()
    }
    /// The longest the mission runs, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.loaded.scenario.duration_s
    }
    /// One tick, s.
    #[getter]
    fn dt_s(&self) -> f64 {
        1.0 / f64::from(self.loaded.scenario.ticks_per_second)
    }
    #[getter]
    fn agents(&self) -> u64 {
        self.loaded.scenario.agent_count()
    }
    fn __repr__(&self) -> String {
        format!("Scenario({:?}, {} agents, {} s)", self.loaded.scenario.name, self.agents(), self.duration_s())
    }
}

fn scenario_error(e: ScenarioError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

fn assets(dir: Option<PathBuf>) -> Assets {
    Assets::resolve(dir)
}

/// Loads a scenario file, or a bundled scenario by name (`paper/dynamic_s1`); hardware profiles
/// from `assets` (a folder holding `hardware/`), else `$ECOSWARM_ASSETS`, else the bundled ones.
#[pyfunction]
#[pyo3(signature = (path, assets_dir=None))]
fn load(path: PathBuf, assets_dir: Option<PathBuf>) -> PyResult<PyScenario> {
    let loaded = ecoswarm::scenario::load(&path, &assets(assets_dir)).map_err(scenario_error)?;
    Ok(PyScenario { loaded, path: path.to_string_lossy().into_owned() })
}

fn policy_named(name: &str) -> PyResult<Policy> {
    Policy::from_name(name).ok_or_else(|| {
        let known: Vec<&str> = Policy::ALL.iter().map(|p| p.name()).collect();
        PyValueError::new_err(format!("unknown policy {name:?} (known: {})", known.join(", ")))
    })
}

fn le_bytes<T: Copy, const N: usize>(values: &[T], to: fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|&v| to(v)).collect()
}

/// The rows as `(name, numpy dtype, bytes or list of names)`, in `agents.csv`'s order.
fn columns_of(py: Python<'_>, rows: &[ecoswarm::telemetry::AgentRow]) -> PyResult<Vec<(&'static str, &'static str, Py<PyAny>)>> {
    agent_columns(rows)
        .into_iter()
        .map(|c| {
            let bytes = |b: Vec<u8>| PyBytes::new(py, &b).into_any().unbind();
            let (dtype, data) = match c.values {
                ColumnValues::F64(v) => ("<f8", bytes(le_bytes(&v, f64::to_le_bytes))),
                ColumnValues::F32(v) => ("<f4", bytes(le_bytes(&v, f32::to_le_bytes))),
                // Missing (a leader's slot error) is NaN.
                ColumnValues::OptF32(v) => ("<f4", bytes(v.into_iter().flat_map(|x| x.unwrap_or(f32::NAN).to_le_bytes()).collect())),
                ColumnValues::U32(v) => ("<u4", bytes(le_bytes(&v, u32::to_le_bytes))),
                ColumnValues::Bool(v) => ("?", bytes(v.into_iter().map(u8::from).collect())),
                ColumnValues::Text(v) => ("U", v.into_pyobject(py)?.into_any().unbind()),
            };
            Ok((c.name, dtype, data))
        })
        .collect()
}

/// A whole run under a built-in policy: `(summary JSON, row columns, events JSONL)`.
#[pyfunction]
#[pyo3(signature = (scenario, policy=None, seed=None))]
#[allow(clippy::type_complexity)]
fn run_native(
    py: Python<'_>,
    scenario: &PyScenario,
    policy: Option<&str>,
    seed: Option<u64>,
) -> PyResult<(String, Vec<(&'static str, &'static str, Py<PyAny>)>, String)> {
    let policy = policy.map(policy_named).transpose()?;
    let mut sim = Simulation::new(&scenario.loaded, policy, seed);
    // A numerical failure ends the run early: the summary says so in `stopped`, and the rows so
    // far are returned.
    sim.run();
    finished_run(py, &mut sim)
}

#[allow(clippy::type_complexity)]
fn finished_run(py: Python<'_>, sim: &mut Simulation) -> PyResult<(String, Vec<(&'static str, &'static str, Py<PyAny>)>, String)> {
    let outputs = sim.outputs().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let rows = &sim.world.resource::<ecoswarm::telemetry::Recorder>().rows;
    let columns = columns_of(py, rows)?;
    let text = |b: Vec<u8>| String::from_utf8(b).map_err(|e| PyRuntimeError::new_err(e.to_string()));
    Ok((text(outputs.summary_json)?, columns, text(outputs.events_jsonl)?))
}

/// The paper's six cases (Figure 8) from the bundled scenarios, as JSON.
#[pyfunction]
fn reproduce_native() -> PyResult<String> {
    let r = ecoswarm::experiments::reproduce(None, &Assets::Bundled, Stop::never(), |_| {}).map_err(scenario_error)?;
    serde_json::to_string(&r).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// A run stepped tick by tick, each follower's sensing chosen from Python: `observe()` runs the
/// tick up to the decisions and returns what every follower knows; `step(choices)` applies the
/// choices and finishes the tick.
#[pyclass(unsendable)]
struct Session {
    sim: Simulation,
    choices: Arc<ExternalSensing>,
    followers: Vec<u32>,
}

#[pymethods]
impl Session {
    #[new]
    #[pyo3(signature = (scenario, seed=None))]
    fn new(scenario: &PyScenario, seed: Option<u64>) -> Self {
        let loaded = &scenario.loaded;
        let choices = Arc::new(ExternalSensing::new(loaded.scenario.agent_count() as usize));
        let builder = Simulation::builder(loaded).shared_policy(choices.clone()).stepped_in_halves();
        let mut sim = match seed {
            Some(seed) => builder.seed(seed),
            None => builder,
        }
        .build();
        let followers = ecoswarm::policy::outcomes(&mut sim.world).iter().map(|o| o.agent).collect();
        Self { sim, choices, followers }
    }

    /// Follower ids, in the order of every array this session returns.
    #[getter]
    fn followers(&self) -> Vec<u32> {
        self.followers.clone()
    }

    /// Values per follower in `observe()`'s features.
    #[classattr]
    fn observation_len() -> usize {
        OBSERVATION_LEN
    }

    /// Runs the tick up to the decisions (once per tick) and returns `(features, adaptive,
    /// link_alive)`: float32 bytes of `followers × observation_len`, and one byte per follower
    /// for what the paper's rule would choose and whether its leader link is alive.
    fn observe(&mut self, py: Python<'_>) -> PyResult<(Py<PyBytes>, Py<PyBytes>, Py<PyBytes>)> {
        if self.sim.finished() {
            return Err(PyRuntimeError::new_err("the mission is over"));
        }
        self.sim.begin_tick();
        let rows = &self.sim.world.resource::<Observations>().rows;
        if rows.len() != self.followers.len() {
            return Err(PyRuntimeError::new_err("followers changed during the run"));
        }
        let features: Vec<u8> = rows.iter().flat_map(|o| o.features.iter().flat_map(|f| f.to_le_bytes())).collect();
        let adaptive: Vec<u8> = rows.iter().map(|o| u8::from(o.adaptive)).collect();
        let alive: Vec<u8> = rows.iter().map(|o| u8::from(o.link_alive)).collect();
        Ok((PyBytes::new(py, &features).unbind(), PyBytes::new(py, &adaptive).unbind(), PyBytes::new(py, &alive).unbind()))
    }

    /// Finishes the tick with `choices`, one per follower in `followers` order: 1 sensor on, 0
    /// off, -1 the paper's rule. Returns per follower `(sensor_mwh, obstacle_contact,
    /// agent_contact, near_miss, danger_sensor_off, lost)` of the tick.
    #[allow(clippy::type_complexity)]
    fn step(&mut self, choices: Vec<i8>) -> PyResult<(Vec<f64>, Vec<bool>, Vec<bool>, Vec<bool>, Vec<bool>, Vec<bool>)> {
        if self.sim.finished() {
            return Err(PyRuntimeError::new_err("the mission is over"));
        }
        if choices.len() != self.followers.len() {
            return Err(PyValueError::new_err(format!("{} choices for {} followers", choices.len(), self.followers.len())));
        }
        for (&agent, &c) in self.followers.iter().zip(&choices) {
            self.choices.set(agent, (c >= 0).then_some(c > 0));
        }
        self.sim.end_tick();
        let out = outcomes(&mut self.sim.world);
        Ok((
            out.iter().map(|o| o.sensor_mwh).collect(),
            out.iter().map(|o| o.obstacle_contact).collect(),
            out.iter().map(|o| o.agent_contact).collect(),
            out.iter().map(|o| o.near_miss).collect(),
            out.iter().map(|o| o.danger_sensor_off).collect(),
            out.iter().map(|o| o.lost).collect(),
        ))
    }

    /// The mission is over (its last tick, its `until`, or a numerical failure).
    fn finished(&self) -> bool {
        self.sim.finished()
    }

    #[getter]
    fn ticks_run(&self) -> u64 {
        self.sim.ticks_run()
    }

    #[getter]
    fn total_ticks(&self) -> u64 {
        self.sim.total_ticks()
    }

    /// The run so far: `(summary JSON, row columns, events JSONL)`, as `run_native`.
    #[allow(clippy::type_complexity)]
    fn results(&mut self, py: Python<'_>) -> PyResult<(String, Vec<(&'static str, &'static str, Py<PyAny>)>, String)> {
        finished_run(py, &mut self.sim)
    }
}

/// Names of the observation's values, in order (`ecoswarm.env`).
#[pyfunction]
fn observation_names() -> Vec<String> {
    let mut names: Vec<String> = [
        "sensor_on",
        "high_conscious",
        "dynamic",
        "threatened",
        "mismatched",
        "unseen_ahead",
        "moving_in_range",
        "leader_reports_mover",
        "detections_heard",
        "heard_age_s",
        "battery",
        "vx_mps",
        "vy_mps",
        "slot_dx_m",
        "slot_dy_m",
    ]
    .map(String::from)
    .to_vec();
    for k in 0..ecoswarm::policy::OBSERVED_OBSTACLES {
        for v in ["present", "dx_m", "dy_m", "vx_mps", "vy_mps"] {
            names.push(format!("obstacle{k}_{v}"));
        }
    }
    names
}

/// The scenarios bundled with ecoswarm, by the name `load` takes.
#[pyfunction]
fn bundled_scenarios() -> Vec<&'static str> {
    ecoswarm::scenario::scenario_names()
}

#[pymodule]
fn _ecoswarm(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<Session>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(run_native, m)?)?;
    m.add_function(wrap_pyfunction!(reproduce_native, m)?)?;
    m.add_function(wrap_pyfunction!(observation_names, m)?)?;
    m.add_function(wrap_pyfunction!(bundled_scenarios, m)?)?;
    m.add("OBSERVATION_LEN", OBSERVATION_LEN)?;
    m.add("OBSERVED_OBSTACLES", ecoswarm::policy::OBSERVED_OBSTACLES)?;
    Ok(())
}
