//! Python bindings of omnitrack (`import omnitrack`): scenarios read and checked exactly as
//! the program reads them, runs whose log is numpy arrays, a plant stepped from Python, the
//! scenario's controller on its own, batches on every core, the model's matrices.
//!
//! Everything here converts at the edge and calls the library the program calls
//! (`omnitrack_cli`), so a result from Python is the program's result: the same loader, the
//! same run, the same `summary.json` keys. The GIL is released while Rust runs a scenario or a
//! batch. Errors are Python exceptions with the program's messages: [`ConfigError`] (a
//! `ValueError`) for files and overrides, [`SimulationError`] (a `RuntimeError`) for runs.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray1, PyArray2};
use omnitrack_cli::batch::{Design, Outcome, Table};
use omnitrack_cli::config::overrides::{Override, ScenarioFiles};
use omnitrack_core::ModelVariant;
use omnitrack_sim::run::stepper::{ScenarioController, Stepper};
use omnitrack_sim::{RunOptions, RunResult, Scenario};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

pyo3::create_exception!(
    omnitrack,
    ConfigError,
    PyValueError,
    "A scenario or robot file, or an override, that cannot be used: the message names the file, the key and the allowed range, as the program's does."
);
pyo3::create_exception!(
    omnitrack,
    SimulationError,
    PyRuntimeError,
    "A run that could not be done or stopped (diverged, unstable step, a motion the supply cannot give): the program's message."
);

fn config_err(e: impl std::fmt::Display) -> PyErr {
    ConfigError::new_err(e.to_string())
}

fn sim_err(e: impl std::fmt::Display) -> PyErr {
    SimulationError::new_err(e.to_string())
}

mod convert;

use convert::{json_to_py, merged, overrides_from, toml_to_py, vec3, vec3_from};

/// A scenario file, with its robot files, read and checked as the program reads them; with
/// overrides of any of their keys.
#[pyclass(module = "omnitrack._omnitrack", name = "Scenario", frozen)]
#[derive(Clone)]
struct PyScenario {
    files: ScenarioFiles,
    overrides: Vec<Override>,
    scenario: Scenario,
}

impl PyScenario {
    fn make(files: ScenarioFiles, overrides: Vec<Override>) -> PyResult<Self> {
        let scenario = files.load(&overrides).map_err(config_err)?;
        Ok(Self { files, overrides, scenario })
    }
}

#[pymethods]
impl PyScenario {
    /// Reads a scenario file (TOML) and the robot files it names.
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let files = py.detach(|| ScenarioFiles::read(&path)).map_err(config_err)?;
        Self::make(files, Vec::new())
    }

    /// A copy with `overrides` ({dotted key: value}) set on top of this one's, checked as the
    /// files would be. Robot keys change the plant's robot; the controller keeps the file's.
    fn with_overrides(&self, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        Self::make(self.files.clone(), merged(&self.overrides, overrides_from(overrides)?))
    }

    /// Runs the scenario (the GIL released): a RunResult with `.log` (numpy arrays under
    /// log.csv's columns; `log=False` skips it) and `.summary` (summary.json's keys).
    #[pyo3(signature = (log = true))]
    fn run(&self, py: Python<'_>, log: bool) -> PyResult<PyRunResult> {
        let s = &self.scenario;
        let result = py.detach(|| s.run(RunOptions { record_log: log, ..Default::default() })).map_err(sim_err)?;
        let summary = omnitrack_cli::report::summary_json(s, &result);
        Ok(PyRunResult { result, summary: serde_json::to_string(&summary).unwrap_or_default() })
    }

    /// Its name.
    #[getter]
    fn name(&self) -> String {
        self.scenario.name.clone()
    }

    /// What it shows.
    #[getter]
    fn description(&self) -> String {
        self.scenario.description.clone()
    }

    /// Simulated time, s.
    #[getter]
    fn duration_s(&self) -> f64 {
        self.scenario.duration_s
    }

    /// The control period, s.
    #[getter]
    fn period_s(&self) -> f64 {
        self.scenario.timing.sample_period_s()
    }

    /// The plant's wheels.
    #[getter]
    fn wheel_count(&self) -> usize {
        self.scenario.robot.wheel_count()
    }

    /// The overrides set, {key: value}.
    #[getter]
    fn overrides<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for o in &self.overrides {
            d.set_item(&o.key, toml_to_py(py, &o.value)?)?;
        }
        Ok(d)
    }

    /// The scenario's file and every file it read, as the run's `inputs/` would hold them:
    /// [(name, text)], overridden files as changed.
    fn inputs(&self) -> PyResult<Vec<(String, String)>> {
        Ok(self.files.load_with_inputs(&self.overrides).map_err(config_err)?.1)
    }

    fn __repr__(&self) -> String {
        let o: Vec<String> = self.overrides.iter().map(|o| format!("{}={}", o.key, o.value)).collect();
        if o.is_empty() {
            format!("Scenario({:?})", self.files.name)
        } else {
            format!("Scenario({:?}, overrides: {})", self.files.name, o.join(", "))
        }
    }

    /// Pickled whole (its files' texts and its overrides), so it unpickles on a machine
    /// without the files (a Ray worker).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        let state = serde_json::to_string(&(&self.files, &self.overrides)).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let f = py.import("omnitrack._omnitrack")?.getattr("_scenario_from_state")?;
        Ok((f, (state,)))
    }
}

/// A pickled scenario back (see `Scenario.__reduce__`).
#[pyfunction]
fn _scenario_from_state(state: &str) -> PyResult<PyScenario> {
    let (files, overrides): (ScenarioFiles, Vec<Override>) =
        serde_json::from_str(state).map_err(|e| ConfigError::new_err(format!("not a pickled omnitrack scenario: {e}")))?;
    PyScenario::make(files, overrides)
}

/// What a run gave.
#[pyclass(module = "omnitrack._omnitrack", name = "RunResult", frozen)]
struct PyRunResult {
    result: RunResult,
    summary: String,
}

#[pymethods]
impl PyRunResult {
    /// Every sample: {column: numpy array}, log.csv's columns (`t`, `x`, …, `u1`…).
    #[getter]
    fn log<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let log = &self.result.log;
        let d = PyDict::new(py);
        for (j, name) in log.columns().iter().enumerate() {
            let col: Vec<f64> = (0..log.len()).map(|i| log.row(i)[j]).collect();
            d.set_item(name, PyArray1::from_vec(py, col))?;
        }
        Ok(d)
    }

    /// The figures and what the run was: summary.json's keys.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v: serde_json::Value = serde_json::from_str(&self.summary).map_err(|e| PyValueError::new_err(e.to_string()))?;
        json_to_py(py, &v)
    }

    /// What the user should know (an infeasible motion run anyway, the limit active).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.result.warnings.clone()
    }

    fn __repr__(&self) -> String {
        let s = &self.result.summary;
        format!(
            "RunResult(samples={}, rms_position_error_m={:.6e}, max_position_error_m={:.6e}, peak_voltage_v={:.3})",
            s.samples, s.rms_position_error_m, s.max_position_error_m, s.peak_voltage_v
        )
    }
}

/// A scenario's plant stepped from Python, one control period per `step(u)`, for a
/// controller written in Python (MuJoCo's loop: `reset()`, `step(u)`, `state`).
#[pyclass(module = "omnitrack._omnitrack", name = "Sim")]
struct PySim {
    inner: Mutex<Stepper>,
    scenario: Scenario,
}

impl PySim {
    fn with<R>(&self, f: impl FnOnce(&mut Stepper) -> R) -> R {
        let mut g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut g)
    }
}

#[pymethods]
impl PySim {
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        let stepper = Stepper::new(&scenario.scenario).map_err(sim_err)?;
        Ok(Self { inner: Mutex::new(stepper), scenario: scenario.scenario.clone() })
    }

    /// Back to time 0 at the scenario's start, or at `pose` (x, y, θ world) and `twist` (body).
    #[pyo3(signature = (pose = None, twist = None))]
    fn reset(&self, pose: Option<Vec<f64>>, twist: Option<Vec<f64>>) -> PyResult<()> {
        let (p, v) = (vec3_from(pose, "pose")?, vec3_from(twist, "twist")?);
        self.with(|s| s.reset(p, v));
        Ok(())
    }

    /// Records the sample at `t` with voltages `u` (V, one per wheel) and holds them one control
    /// period. Beyond the supply they are clipped and the period counted as saturated;
    /// `saturated=True` says the controller's own limit changed them.
    #[pyo3(signature = (u, saturated = false))]
    fn step(&self, u: Vec<f64>, saturated: bool) -> PyResult<()> {
        self.with(|s| s.step(&u, saturated)).map_err(sim_err)
    }

    /// Steps once per row of `controls` ((T, wheels) volts), the GIL released; returns the
    /// state after each step, (T, 6): x, y, θ, vx, vy, ω.
    fn rollout<'py>(&self, py: Python<'py>, controls: Vec<Vec<f64>>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = py.detach(|| {
            self.with(|s| {
                let mut rows = Vec::with_capacity(controls.len());
                for u in &controls {
                    s.step(u, false)?;
                    let (p, v) = (s.pose_world(), s.twist_body());
                    rows.push(vec![p.x, p.y, p.z, v.x, v.y, v.z]);
                }
                Ok::<_, omnitrack_sim::run::stepper::StepError>(rows)
            })
        });
        let rows = rows.map_err(sim_err)?;
        if rows.is_empty() {
            return Ok(PyArray2::zeros(py, [0, 6], false));
        }
        PyArray2::from_vec2(py, &rows).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// Time of the next sample, s.
    #[getter]
    fn t(&self) -> f64 {
        self.with(|s| s.t_s())
    }

    /// [x, y, θ, vx, vy, ω]: the true pose (world) and body twist.
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let (p, v) = self.with(|s| (s.pose_world(), s.twist_body()));
        PyArray1::from_vec(py, vec![p.x, p.y, p.z, v.x, v.y, v.z])
    }

    /// The true pose [x m, y m, θ rad], world frame.
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, vec3(self.with(|s| s.pose_world())).to_vec())
    }

    /// The true body twist [vx m/s, vy m/s, ω rad/s].
    #[getter]
    fn twist<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, vec3(self.with(|s| s.twist_body())).to_vec())
    }

    /// What the scenario's `[feedback]` shows a controller now, [x, y, θ, vx, vy, ω] (the
    /// sensors' odometry or fused estimate; the truth under truth feedback). Drawn once per
    /// sample as the loop draws it.
    #[getter]
    fn estimate<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (e, _) = self.with(|s| s.estimate()).map_err(sim_err)?;
        let (p, v) = (e.pose_world, e.twist_body);
        Ok(PyArray1::from_vec(py, vec![p.x, p.y, p.z, v.x, v.y, v.z]))
    }

    /// The wheels' spins as the encoders measured them now, rad/s (the truth under truth
    /// feedback).
    #[getter]
    fn measured_wheel_speeds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (_, w) = self.with(|s| s.estimate()).map_err(sim_err)?;
        Ok(PyArray1::from_vec(py, w))
    }

    /// The wheels' true spins, rad/s.
    #[getter]
    fn wheel_speeds<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.with(|s| s.wheel_speeds()))
    }

    /// Whether the end time's sample has been recorded (no more steps).
    #[getter]
    fn done(&self) -> bool {
        self.with(|s| s.done())
    }

    /// Wheels.
    #[getter]
    fn wheel_count(&self) -> usize {
        self.with(|s| s.wheel_count())
    }

    /// The control period, s.
    #[getter]
    fn period_s(&self) -> f64 {
        self.with(|s| s.period_s())
    }

    /// The supply's limit, V (inf for none).
    #[getter]
    fn voltage_limit_v(&self) -> f64 {
        self.with(|s| s.voltage_limit_v())
    }

    /// The figures of the samples so far, under summary.json's keys.
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let (summary, wheel_count, voltage_limit_v) = self.with(|s| (s.summary(), s.wheel_count(), s.voltage_limit_v()));
        let r = RunResult {
            log: Default::default(),
            summary,
            preflight: None,
            warnings: Vec::new(),
            wheel_count,
            voltage_limit_v,
            replans: None,
            intercept: None,
        };
        json_to_py(py, &omnitrack_cli::report::summary_json(&self.scenario, &r))
    }
}

/// A scenario's controller on its own: the state in, voltages out (to drive a `Sim`, or a
/// plant of your own).
#[pyclass(module = "omnitrack._omnitrack", name = "Controller")]
struct PyController {
    inner: Mutex<(ScenarioController, bool)>,
}

#[pymethods]
impl PyController {
    #[new]
    fn new(scenario: &PyScenario) -> PyResult<Self> {
        Ok(Self { inner: Mutex::new((ScenarioController::new(&scenario.scenario).map_err(sim_err)?, false)) })
    }

    /// The voltages at time `t` (s) for the pose [x, y, θ] (world) and body twist [vx, vy, ω]
    /// shown; `wheel_speeds` (rad/s) for a controller that detects slipping wheels.
    #[pyo3(signature = (t, pose, twist, wheel_speeds = None))]
    fn command<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        pose: Vec<f64>,
        twist: Vec<f64>,
        wheel_speeds: Option<Vec<f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let pose = vec3_from(Some(pose), "pose")?.unwrap_or_default();
        let twist = vec3_from(Some(twist), "twist")?.unwrap_or_default();
        let mut g = self.inner.lock().unwrap_or_else(|p| p.into_inner());
        let (u, sat) = g.0.command(t, pose, twist, wheel_speeds.as_deref()).map_err(|e| PyValueError::new_err(e.to_string()))?;
        g.1 = sat;
        Ok(PyArray1::from_vec(py, u))
    }

    /// Whether the voltage limit changed the last command.
    #[getter]
    fn saturated(&self) -> bool {
        self.inner.lock().unwrap_or_else(|p| p.into_inner()).1
    }

    /// The reference at `t`: {"pose", "velocity", "acceleration"}, world frame.
    fn reference<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.lock().unwrap_or_else(|p| p.into_inner()).0.reference(t);
        let d = PyDict::new(py);
        d.set_item("pose", PyArray1::from_vec(py, vec3(r.pose_world).to_vec()))?;
        d.set_item("velocity", PyArray1::from_vec(py, vec3(r.velocity_world).to_vec()))?;
        d.set_item("acceleration", PyArray1::from_vec(py, vec3(r.accel_world).to_vec()))?;
        Ok(d)
    }
}

/// The model's matrices of a robot file: {"G": (3, 3), "E": (3, 3), "H_prime": (3, N)} numpy
/// arrays, SI units, as `omnitrack model --json` prints them.
#[pyfunction]
#[pyo3(signature = (robot_path, variant = "consistent"))]
fn model<'py>(py: Python<'py>, robot_path: PathBuf, variant: &str) -> PyResult<Bound<'py, PyDict>> {
    let v = match variant {
        "no-slip" => ModelVariant::NoSlip,
        "paper" => ModelVariant::Paper,
        "consistent" => ModelVariant::Consistent,
        other => return Err(ConfigError::new_err(format!("variant `{other}`: one of \"no-slip\", \"paper\", \"consistent\""))),
    };
    let robot = omnitrack_cli::config::load_robot(&robot_path).map_err(config_err)?;
    let (g, e, h) = omnitrack_cli::report::model_rows(&robot, v).map_err(config_err)?;
    let d = PyDict::new(py);
    for (k, m) in [("G", g), ("E", e), ("H_prime", h)] {
        d.set_item(k, PyArray2::from_vec2(py, &m).map_err(|e| PyValueError::new_err(e.to_string()))?)?;
    }
    Ok(d)
}

/// Runs `scenario` once per set of overrides, in parallel on `threads` threads (None: every
/// core), the GIL released. `overrides`: a list of {key: value} dicts, one per run, or
/// {key: sequence} with one value per run. Returns a table {column: numpy array}: `run`, each
/// key, each number of summary.json (NaN where a run has none), and `error` (a list of str,
/// "" where the run finished). The same overrides give the same table whatever `threads`.
#[pyfunction]
#[pyo3(signature = (scenario, overrides, threads = None))]
fn batch<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    overrides: &Bound<'py, PyAny>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    if threads == Some(0) {
        return Err(PyValueError::new_err("threads = 0: at least one thread"));
    }
    // rows of Python values, one dict per run
    let rows: Vec<Bound<'py, PyDict>> = if let Ok(d) = overrides.cast::<PyDict>() {
        let cols: Vec<(Bound<'py, PyAny>, Vec<Bound<'py, PyAny>>)> =
            d.iter().map(|(k, v)| Ok((k, v.try_iter()?.collect::<PyResult<Vec<_>>>()?))).collect::<PyResult<_>>()?;
        let n = cols.first().map_or(0, |c| c.1.len());
        if let Some((k, c)) = cols.iter().find(|c| c.1.len() != n) {
            return Err(PyValueError::new_err(format!("overrides[{k}]: {} values, the first key has {n}", c.len())));
        }
        (0..n)
            .map(|i| {
                let row = PyDict::new(py);
                for (k, c) in &cols {
                    row.set_item(k, &c[i])?;
                }
                Ok(row)
            })
            .collect::<PyResult<_>>()?
    } else {
        overrides
            .try_iter()?
            .map(|r| {
                r.and_then(|r| {
                    r.cast_into::<PyDict>().map_err(|_| PyValueError::new_err("overrides: a list of dicts, or a dict of sequences"))
                })
            })
            .collect::<PyResult<_>>()?
    };
    let runs = rows.iter().map(|r| Ok(merged(&scenario.overrides, overrides_from(r)?))).collect::<PyResult<Vec<_>>>()?;
    let files = &scenario.files;
    let outcomes: Vec<Outcome> = py.detach(|| omnitrack_cli::batch::run_all(files, &runs, threads, &|| {})).map_err(sim_err)?;
    let table = Table::new(&Design { keys: Vec::new(), rows: vec![Vec::new(); outcomes.len()] }, &outcomes);
    let out = PyDict::new(py);
    out.set_item("run", PyArray1::from_vec(py, (0..outcomes.len() as i64).collect::<Vec<_>>()))?;
    // each key's column: numbers as an array, anything else as a list
    let mut keys: Vec<Bound<'py, PyAny>> = Vec::new();
    for r in &rows {
        for k in r.keys() {
            if !keys.iter().any(|x| x.eq(&k).unwrap_or(false)) {
                keys.push(k);
            }
        }
    }
    for k in &keys {
        let vals: Vec<Option<Bound<'py, PyAny>>> = rows.iter().map(|r| r.get_item(k).ok().flatten()).collect();
        let nums: Option<Vec<f64>> = vals.iter().map(|v| v.as_ref().and_then(|v| v.extract::<f64>().ok())).collect();
        match nums {
            Some(n) => out.set_item(k, PyArray1::from_vec(py, n))?,
            None => out.set_item(k, PyList::new(py, vals.iter().map(|v| v.clone().unwrap_or_else(|| py.None().into_bound(py))))?)?,
        }
    }
    for (i, name) in table.figures.iter().enumerate() {
        let col: Vec<f64> = table.rows.iter().map(|r| r.1[i]).collect();
        out.set_item(name, PyArray1::from_vec(py, col))?;
    }
    out.set_item("error", PyList::new(py, table.rows.iter().map(|r| r.2.clone()))?)?;
    Ok(out)
}

/// Seconds Rust alone takes for `omnitrack.batch(scenario, overrides, threads)` (a list of
/// dicts): the baseline of the Python overhead benchmark (crates/python/benches/overhead.py).
#[pyfunction]
#[pyo3(signature = (scenario, overrides, threads = None))]
fn _rust_batch_seconds(py: Python<'_>, scenario: &PyScenario, overrides: Vec<Bound<'_, PyDict>>, threads: Option<usize>) -> PyResult<f64> {
    let runs = overrides.iter().map(|r| Ok(merged(&scenario.overrides, overrides_from(r)?))).collect::<PyResult<Vec<_>>>()?;
    let files = &scenario.files;
    py.detach(|| {
        let t0 = std::time::Instant::now();
        omnitrack_cli::batch::run_all(files, &runs, threads, &|| {}).map(|_| t0.elapsed().as_secs_f64())
    })
    .map_err(sim_err)
}

/// The percentile used in statistics.json (numpy's linear one), for tests.
#[pyfunction]
fn _percentile(values: Vec<f64>, p: f64) -> f64 {
    let mut v = values;
    v.sort_by(f64::total_cmp);
    omnitrack_cli::batch::percentile(&v, p)
}

#[pymodule]
fn _omnitrack(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PyRunResult>()?;
    m.add_class::<PySim>()?;
    m.add_class::<PyController>()?;
    m.add_function(wrap_pyfunction!(model, m)?)?;
    m.add_function(wrap_pyfunction!(batch, m)?)?;
    m.add_function(wrap_pyfunction!(_scenario_from_state, m)?)?;
    m.add_function(wrap_pyfunction!(_percentile, m)?)?;
    m.add_function(wrap_pyfunction!(_rust_batch_seconds, m)?)?;
    m.add("ConfigError", m.py().get_type::<ConfigError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
