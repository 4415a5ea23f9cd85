//! `quadsim.run`, `quadsim.lab`, `quadsim.sweep`, `quadsim.vehicles` and flights with a Python
//! controller: the simulator's results as NumPy arrays.
//!
//! A result's arrays take the trajectory's buffers as they are (no copy: the row-major state
//! buffer is a rows × states C array) and are read-only, so that `save_mat` writes what the
//! arrays hold.

use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use quadsim::control::{Controller, FlatOutput, Observation, Timing};
use quadsim::lab::{self as qlab, LabConfig};
use quadsim::model::{quad3d, Column, Dynamics, Quad1d, Quad2d, Thrusts, Vehicle};
use quadsim::reference::ThrustRatios;
use quadsim::report::figure::Format;
use quadsim::report::info::ControllerInfo;
use quadsim::report::mat::{Layout, MatValue, TrajectoryMat};
use quadsim::report::{DataFormat, RunInfo};
use quadsim::scenario::{ModelChoice, Scenario};
use quadsim::sim::{fly, Flight, SimError};
use quadsim::trajectory::Trajectory;

use crate::errors::{anyhow_error, scenario_error, sim_error};
use crate::ode::floats;

/// The trajectory's arrays, read-only, without copying its buffers.
struct Arrays {
    t: Py<PyArray1<f64>>,
    x: Py<PyArray2<f64>>,
    u: Py<PyArray2<f64>>,
}

fn read_only<'py, T: numpy::Element, D: numpy::ndarray::Dimension>(
    a: Bound<'py, numpy::PyArray<T, D>>,
) -> PyResult<Bound<'py, numpy::PyArray<T, D>>> {
    let kw = PyDict::new(a.py());
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(a)
}

fn arrays(py: Python<'_>, traj: &mut Trajectory) -> PyResult<Arrays> {
    let rows = traj.len();
    let (d, k) = (traj.dim(), traj.input_columns.len());
    let t = std::mem::take(&mut traj.t);
    let x = Array2::from_shape_vec((rows, d), std::mem::take(&mut traj.x))
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let u = if k == 0 {
        Array2::zeros((rows, 0))
    } else {
        Array2::from_shape_vec((rows, k), std::mem::take(&mut traj.u))
            .map_err(|e| PyValueError::new_err(e.to_string()))?
    };
    Ok(Arrays {
        t: read_only(PyArray1::from_vec(py, t))?.unbind(),
        x: read_only(x.into_pyarray(py))?.unbind(),
        u: read_only(u.into_pyarray(py))?.unbind(),
    })
}

fn names(c: &[Column]) -> Vec<&'static str> {
    c.iter().map(|c| c.name).collect()
}

/// One simulated run: `t` (rows), `x` (rows × states), `u` (rows × inputs), the columns' names,
/// labels and units, the method; `save_mat(path)` writes the CLI's MAT-file of it.
#[pyclass(module = "quadsim", frozen)]
pub struct RunResult {
    arrays: Arrays,
    /// The trajectory without its rows (columns, method), to rebuild it for `save_mat`.
    meta: Trajectory,
    name: String,
    /// MAT-file conventions of the run's kind (the lab's or `quadsim run`'s).
    mat: TrajectoryMat,
    /// The MAT-file's `info` struct.
    info: MatValue,
    description: String,
    files: Vec<String>,
}

impl RunResult {
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        mut traj: Trajectory,
        name: String,
        mat: TrajectoryMat,
        info: MatValue,
        description: String,
        files: Vec<PathBuf>,
    ) -> PyResult<RunResult> {
        let arrays = arrays(py, &mut traj)?;
        Ok(RunResult {
            arrays,
            meta: traj,
            name,
            mat,
            info,
            description,
            files: files.iter().map(|p| p.display().to_string()).collect(),
        })
    }

    /// The trajectory again, from the arrays (copied).
    fn trajectory(&self, py: Python<'_>) -> PyResult<Trajectory> {
        let mut tr = self.meta.clone();
        tr.t = self.arrays.t.bind(py).readonly().as_array().to_vec();
        tr.x = self
            .arrays
            .x
            .bind(py)
            .readonly()
            .as_array()
            .iter()
            .copied()
            .collect();
        tr.u = self
            .arrays
            .u
            .bind(py)
            .readonly()
            .as_array()
            .iter()
            .copied()
            .collect();
        Ok(tr)
    }
}

#[pymethods]
impl RunResult {
    /// Output times [s].
    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.arrays.t.clone_ref(py)
    }
    /// States, rows × states (see `columns` and `units`).
    #[getter]
    fn x(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.arrays.x.clone_ref(py)
    }
    /// Recorded inputs (commands), rows × inputs (0 columns when the run records none).
    #[getter]
    fn u(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.arrays.u.clone_ref(py)
    }
    /// State column names ("x", "vz", "qw", ...).
    #[getter]
    fn columns(&self) -> Vec<&'static str> {
        names(&self.meta.columns)
    }
    /// State column labels ("Height z").
    #[getter]
    fn labels(&self) -> Vec<&'static str> {
        self.meta.columns.iter().map(|c| c.label).collect()
    }
    /// State column units ("m", "m/s").
    #[getter]
    fn units(&self) -> Vec<&'static str> {
        self.meta.columns.iter().map(|c| c.unit).collect()
    }
    /// Input column names.
    #[getter]
    fn input_columns(&self) -> Vec<&'static str> {
        names(&self.meta.input_columns)
    }
    /// Input column labels.
    #[getter]
    fn input_labels(&self) -> Vec<&'static str> {
        self.meta.input_columns.iter().map(|c| c.label).collect()
    }
    /// Input column units.
    #[getter]
    fn input_units(&self) -> Vec<&'static str> {
        self.meta.input_columns.iter().map(|c| c.unit).collect()
    }
    /// The method ("RK4 (dt = 0.002 s)", "ode45").
    #[getter]
    fn method(&self) -> &str {
        &self.meta.method
    }
    /// The run's name (the scenario's, or the lab run's file stem).
    #[getter]
    fn name(&self) -> &str {
        &self.name
    }
    /// Right-hand-side evaluations used.
    #[getter]
    fn function_evaluations(&self) -> usize {
        self.meta.function_evaluations
    }
    /// The MAT-file's `info` struct as Python values (docs/mat-files.md): a struct is a dict, a
    /// cell array or struct array a list, text a str, a 1×1 double a float, `[]` None, a row
    /// of doubles a list of floats.
    #[getter]
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        mat_to_py(py, &self.info)
    }
    /// Files written (empty unless an output folder was given).
    #[getter]
    fn files(&self) -> Vec<String> {
        self.files.clone()
    }
    /// The streams recorded besides the rows, each at its own times (the wind, each sensor's
    /// measurements, the estimate: docs/scenarios.md), by name ("wind", "imu", "mocap",
    /// "baro", "estimate"): a dict with `t` (samples) [s], `values` (samples × columns),
    /// `columns`, `labels` and `units` (new read-only arrays at each call). Empty for an
    /// ideal flight.
    #[getter]
    fn streams<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        for s in &self.meta.streams {
            let e = PyDict::new(py);
            let values = Array2::from_shape_vec((s.t.len(), s.columns.len()), s.values.clone())
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            e.set_item("t", read_only(PyArray1::from_vec(py, s.t.clone()))?)?;
            e.set_item("values", read_only(values.into_pyarray(py))?)?;
            e.set_item("columns", names(&s.columns))?;
            e.set_item(
                "labels",
                s.columns.iter().map(|c| c.label).collect::<Vec<_>>(),
            )?;
            e.set_item(
                "units",
                s.columns.iter().map(|c| c.unit).collect::<Vec<_>>(),
            )?;
            out.set_item(s.name, e)?;
        }
        Ok(out)
    }

    /// Writes the run's MAT-file (Level 5, as `quadsim run` / `quadsim lab` write it) to `path`,
    /// atomically.
    fn save_mat(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let traj = self.trajectory(py)?;
        let run = RunInfo {
            stem: &self.name,
            description: &self.description,
            info: &self.info,
        };
        let bytes = self
            .mat
            .encode(&run, &traj)
            .map_err(|e| PyOSError::new_err(e.to_string()))?;
        quadsim::report::write_atomic(&path, &bytes)
            .map_err(|e| PyOSError::new_err(e.to_string()))?;
        Ok(())
    }

    /// The run as a `pandas.DataFrame`: `t`, the states, the inputs; units in `df.attrs["units"]`
    /// (needs pandas).
    fn to_pandas<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        slf.py()
            .import("quadsim._frames")?
            .call_method1("run_frame", (slf,))
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "RunResult(name={:?}, method={:?}, rows={}, columns={:?}, inputs={:?})",
            self.name,
            self.meta.method,
            self.arrays.t.bind(py).len()?,
            names(&self.meta.columns),
            names(&self.meta.input_columns)
        ))
    }
}

/// A MAT value as Python values (see `RunResult.info`).
fn mat_to_py<'py>(py: Python<'py>, v: &MatValue) -> PyResult<Bound<'py, PyAny>> {
    Ok(match v {
        MatValue::Double { data, .. } if data.is_empty() => py.None().into_bound(py),
        MatValue::Double {
            rows: 1,
            cols: 1,
            data,
        } => data[0].into_pyobject(py)?.into_any(),
        MatValue::Double { data, .. } => PyList::new(py, data)?.into_any(),
        MatValue::Char(s) => s.into_pyobject(py)?.into_any(),
        MatValue::Struct(fields) => {
            let d = PyDict::new(py);
            for (name, value) in fields {
                d.set_item(name, mat_to_py(py, value)?)?;
            }
            d.into_any()
        }
        MatValue::Cell { cells, .. } => {
            let items = cells
                .iter()
                .map(|c| mat_to_py(py, c))
                .collect::<PyResult<Vec<_>>>()?;
            PyList::new(py, items)?.into_any()
        }
        MatValue::StructArray { fields, elements } => {
            let mut items = Vec::with_capacity(elements.len());
            for e in elements {
                let d = PyDict::new(py);
                for (name, value) in fields.iter().zip(e) {
                    d.set_item(name, mat_to_py(py, value)?)?;
                }
                items.push(d);
            }
            PyList::new(py, items)?.into_any()
        }
    })
}

/// A TOML value from a Python value (bool, int, float, str, list, tuple, dict).
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(v.extract()?));
    }
    if v.is_instance_of::<PyInt>() {
        return v.extract::<i64>().map(toml::Value::Integer).map_err(|_| {
            PyValueError::new_err(format!("{key}: the integer does not fit 64 bits"))
        });
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(v.extract()?));
    }
    if v.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(v.extract()?));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, val) in d.iter() {
            let k: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!("{key}: scenario keys must be strings"))
            })?;
            let sub = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            t.insert(k, toml_value(&val, &sub)?);
        }
        return Ok(toml::Value::Table(t));
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = Vec::new();
        for (i, item) in v.try_iter()?.enumerate() {
            a.push(toml_value(&item?, &format!("{key}[{i}]"))?);
        }
        return Ok(toml::Value::Array(a));
    }
    // NumPy scalars and arrays.
    if v.hasattr("tolist")? {
        return toml_value(&v.call_method0("tolist")?, key);
    }
    Err(PyTypeError::new_err(format!(
        "{key}: a scenario value must be a bool, number, string, list or dict, got {}",
        v.get_type().name()?
    )))
}

/// The scenario's TOML text and the name it goes by in errors: a dict is written as TOML
/// (named `<dict>`), a string is TOML text (`<string>`).
pub(crate) fn scenario_text(v: &Bound<'_, PyAny>) -> PyResult<(String, PathBuf)> {
    if let Ok(d) = v.cast::<PyDict>() {
        let value = toml_value(d.as_any(), "")?;
        let text = toml::to_string(&value).map_err(|e| {
            PyValueError::new_err(format!("the scenario dict cannot be written as TOML: {e}"))
        })?;
        return Ok((text, PathBuf::from("<dict>")));
    }
    Ok((v.extract::<String>()?, PathBuf::from("<string>")))
}

/// A scenario dict as TOML text (what `quadsim.sweep` writes to a file for the sweep).
#[pyfunction]
pub fn _toml_text(d: &Bound<'_, PyDict>) -> PyResult<String> {
    Ok(scenario_text(d.as_any())?.0)
}

/// The scenario from a path (`kind = "path"`) or TOML text / a dict.
fn load(py: Python<'_>, scenario: &Bound<'_, PyAny>, is_path: bool) -> PyResult<Scenario> {
    let r = if is_path {
        let p: PathBuf = scenario.extract()?;
        quadsim::scenario::load(&p)
    } else {
        let (text, name) = scenario_text(scenario)?;
        quadsim::scenario::parse(&text, &name)
    };
    r.map_err(|e| scenario_error(py, &e))
}

/// The result of a scenario's run, with its MAT-file's `info` and description.
fn run_result(
    py: Python<'_>,
    s: &Scenario,
    traj: Trajectory,
    files: Vec<PathBuf>,
    info: MatValue,
    description: String,
) -> PyResult<RunResult> {
    RunResult::new(
        py,
        traj,
        s.name.clone(),
        TrajectoryMat {
            layout: Layout::TimeDown,
        },
        info,
        description,
        files,
    )
}

/// The controller of a flight with a Python controller, as `info.controller` describes it.
fn python_controller(s: &Scenario) -> ControllerInfo {
    ControllerInfo {
        name: "python".into(),
        key: "python".into(),
        rate_hz: match s.timing {
            Timing::Periodic { rate_hz } => Some(rate_hz),
            Timing::Continuous => None,
        },
        gains: Vec::new(),
    }
}

/// Flies a scenario (`is_path`: `scenario` is a file path; else TOML text or a dict), writing
/// its figures and data into `out` when given. The GIL is released while it flies.
#[pyfunction]
#[pyo3(signature = (scenario, is_path, out=None))]
pub fn run(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    is_path: bool,
    out: Option<PathBuf>,
) -> PyResult<RunResult> {
    let s = load(py, scenario, is_path)?;
    let (traj, files) = match out {
        None => (
            py.detach(|| s.simulate()).map_err(|e| sim_error(&e))?,
            vec![],
        ),
        Some(dir) => {
            let r = py
                .detach(|| quadsim::scenario::run::run_scenario(&s, &dir))
                .map_err(|e| match e {
                    quadsim::scenario::run::RunError::Sim(e) => sim_error(&e),
                    e => PyOSError::new_err(e.to_string()),
                })?;
            (r.traj, r.files)
        }
    };
    let description = quadsim::scenario::run::description(&s);
    let info = quadsim::scenario::run::info(
        &s,
        &traj,
        &description,
        quadsim::scenario::run::controller(&s),
    );
    run_result(py, &s, traj, files, info, description)
}

/// Checks a scenario (as `quadsim check`) and returns a one-line description of it.
#[pyfunction]
pub fn check(py: Python<'_>, scenario: &Bound<'_, PyAny>, is_path: bool) -> PyResult<String> {
    let s = load(py, scenario, is_path)?;
    Ok(format!(
        "{}: {} model, {}, {}, {} s",
        s.name,
        s.kind().label(),
        s.vehicle.name,
        s.plan.controller_label(),
        s.plan.duration()
    ))
}

/// The vehicle presets: name, description, parameters with units, source.
#[pyfunction]
pub fn vehicles(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for (name, desc) in Vehicle::presets() {
        let v = Vehicle::preset(name).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let d = PyDict::new(py);
        d.set_item("name", name)?;
        d.set_item("description", desc)?;
        d.set_item("mass_kg", v.mass)?;
        d.set_item("Ixx_kg_m2", v.ixx)?;
        d.set_item("Iyy_kg_m2", v.iyy)?;
        d.set_item("Izz_kg_m2", v.izz)?;
        d.set_item("arm_m", v.arm)?;
        d.set_item("kF_N_per_rad2_s2", v.k_f)?;
        d.set_item("kM_Nm_per_rad2_s2", v.k_m)?;
        d.set_item("motor_time_constant_s", v.motor_time_constant)?;
        d.set_item("omega_min_rad_s", v.omega_min)?;
        d.set_item("omega_max_rad_s", v.omega_max)?;
        d.set_item("source", v.source)?;
        list.append(d)?;
    }
    Ok(list)
}

fn format_of(s: &str) -> PyResult<Format> {
    match s {
        "png" => Ok(Format::Png),
        "svg" => Ok(Format::Svg),
        _ => Err(PyValueError::new_err(format!(
            "figure format must be 'png' or 'svg', got {s:?}"
        ))),
    }
}

/// The lab (docs/spec/lab.md): every run as a `RunResult` keyed by its file stem, and the
/// per-motor speed of each mode; files only when `out` is given.
#[pyfunction]
#[pyo3(signature = (out=None, *, vehicle="crazyflie", euler_dt=None, euler_steps=None, ascend=None, hover=None, descend=None, formats=None, roll_deg=0.0))]
#[allow(clippy::too_many_arguments)]
pub fn lab<'py>(
    py: Python<'py>,
    out: Option<PathBuf>,
    vehicle: &str,
    euler_dt: Option<f64>,
    euler_steps: Option<usize>,
    ascend: Option<f64>,
    hover: Option<f64>,
    descend: Option<f64>,
    formats: Option<Vec<String>>,
    roll_deg: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let vehicle = Vehicle::preset(vehicle).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let euler_dt = match (euler_dt, euler_steps) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "give euler_dt or euler_steps, not both",
            ))
        }
        (Some(dt), None) if dt.is_finite() && dt > 0.0 && dt <= 5.0 => dt,
        (Some(dt), None) => {
            return Err(PyValueError::new_err(format!(
                "euler_dt must be a number of seconds in (0, 5], got {dt}"
            )))
        }
        (None, Some(0)) => return Err(PyValueError::new_err("euler_steps must be at least 1")),
        (None, Some(n)) => 5.0 / n as f64,
        (None, None) => 0.05,
    };
    let d = ThrustRatios::default();
    let mut cfg = LabConfig {
        vehicle,
        euler_dt,
        ratios: ThrustRatios {
            ascend: ascend.unwrap_or(d.ascend),
            hover: hover.unwrap_or(d.hover),
            descend: descend.unwrap_or(d.descend),
        },
        initial_roll_deg: roll_deg,
        ..LabConfig::default()
    };
    if let Some(f) = formats {
        cfg.formats = f.iter().map(|s| format_of(s)).collect::<PyResult<_>>()?;
    }
    let lab_err = |e: qlab::LabError| match e {
        qlab::LabError::Output(e) => PyOSError::new_err(e.to_string()),
        e => PyValueError::new_err(e.to_string()),
    };
    let (runs, files) = match out {
        Some(dir) => {
            cfg.out_dir = dir;
            let r = py.detach(|| qlab::run_lab(&cfg)).map_err(lab_err)?;
            (r.runs, r.files)
        }
        None => (
            py.detach(|| qlab::simulate_lab(&cfg)).map_err(lab_err)?,
            vec![],
        ),
    };
    let result = PyDict::new(py);
    let runs_d = PyDict::new(py);
    for run in runs {
        let stem = run.stem();
        let info = qlab::info(&cfg, &run);
        let layout = qlab::layout(&run);
        let description = qlab::description(&run);
        let r = RunResult::new(
            py,
            run.traj,
            stem.clone(),
            TrajectoryMat { layout },
            info,
            description,
            vec![],
        )?;
        runs_d.set_item(stem, Py::new(py, r)?)?;
    }
    result.set_item("runs", runs_d)?;
    let speeds = PyDict::new(py);
    for (mode, w) in qlab::motor_speeds(&cfg) {
        speeds.set_item(mode, w)?;
    }
    result.set_item("motor_speeds_rad_s", speeds)?;
    result.set_item(
        "files",
        files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>(),
    )?;
    Ok(result)
}

/// Reads a sweep summary CSV: its column names and columns (the provenance and end lines are
/// comments).
fn read_summary(path: &Path) -> PyResult<(Vec<String>, Vec<Vec<f64>>)> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines
        .next()
        .ok_or_else(|| PyValueError::new_err(format!("{}: no header", path.display())))?
        .split(',')
        .map(str::to_string)
        .collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        for (c, f) in cols.iter_mut().zip(l.split(',')) {
            c.push(f.trim().parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    Ok((header, cols))
}

/// Runs a sweep of the scenario file `path` (see `quadsim sweep`) into `out`, and returns
/// `(names, columns, aggregates, files, samples, failed, failures)`. Ctrl-C stops it
/// (`KeyboardInterrupt`, after the partial summary is written).
#[pyfunction]
#[pyo3(signature = (path, out, samples=None, seed=None, jobs=None, keep=0, progress=false))]
#[allow(clippy::too_many_arguments)]
pub fn sweep<'py>(
    py: Python<'py>,
    path: PathBuf,
    out: PathBuf,
    samples: Option<usize>,
    seed: Option<u64>,
    jobs: Option<usize>,
    keep: usize,
    progress: bool,
) -> PyResult<Bound<'py, PyDict>> {
    use quadsim_cli::sweep as sw;
    if samples.is_some_and(|n| n == 0 || n > sw::MAX_SAMPLES) {
        return Err(PyValueError::new_err(format!(
            "samples must be 1 to {}",
            sw::MAX_SAMPLES
        )));
    }
    if jobs.is_some_and(|n| n == 0 || n > sw::MAX_JOBS) {
        return Err(PyValueError::new_err(format!(
            "jobs must be 1 to {}",
            sw::MAX_JOBS
        )));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let opts = sw::SweepOptions {
        samples,
        seed,
        jobs,
        keep,
        out_dir: out,
        progress,
        shard: None,
        resume: false,
        stop: Some(stop.clone()),
    };
    // The sweep runs on a thread of its own; this one waits for it without the GIL and looks
    // for Ctrl-C every 50 ms (Python's handler only sets a flag that `check_signals` reads).
    let report = std::thread::scope(|scope| {
        let worker = scope.spawn(|| sw::run_sweep(&path, &opts));
        loop {
            if worker.is_finished() {
                break;
            }
            py.detach(|| std::thread::sleep(std::time::Duration::from_millis(50)));
            if py.check_signals().is_err() {
                stop.store(true, Ordering::Relaxed);
            }
        }
        worker.join()
    })
    .map_err(|_| pyo3::exceptions::PyRuntimeError::new_err("the sweep thread panicked"))?
    .map_err(|e| anyhow_error(py, e))?;
    let summary = report
        .files
        .iter()
        .find(|p| {
            p.extension().is_some_and(|e| e == "csv") && p.to_string_lossy().contains("_summary")
        })
        .ok_or_else(|| PyValueError::new_err("the sweep wrote no summary"))?;
    let (header, cols) = read_summary(summary)?;
    let d = PyDict::new(py);
    d.set_item("names", header)?;
    let arrays = PyList::empty(py);
    for c in cols {
        arrays.append(PyArray1::from_vec(py, c))?;
    }
    d.set_item("columns", arrays)?;
    let agg = PyList::empty(py);
    for a in &report.aggregates {
        let x = PyDict::new(py);
        x.set_item("name", a.name)?;
        x.set_item("count", a.count)?;
        x.set_item("mean", a.mean)?;
        x.set_item("p5", a.p5)?;
        x.set_item("p50", a.p50)?;
        x.set_item("p95", a.p95)?;
        x.set_item("max", a.max)?;
        agg.append(x)?;
    }
    d.set_item("aggregates", agg)?;
    d.set_item(
        "files",
        report
            .files
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>(),
    )?;
    d.set_item("samples", report.samples)?;
    d.set_item("crashed", report.crashed)?;
    d.set_item("failed", report.failed)?;
    d.set_item("failures", report.failures.clone())?;
    Ok(d)
}

/// Motor thrusts, as a Python controller commands them for the 1D and 2D models.
const THRUSTS: [Column; 4] = [
    Column::new("F1", "Motor thrust F1", "N"),
    Column::new("F2", "Motor thrust F2", "N"),
    Column::new("F3", "Motor thrust F3", "N"),
    Column::new("F4", "Motor thrust F4", "N"),
];

/// A Python callable `controller(t, state, reference) -> command` as a [`Controller`]: it runs
/// at the flight's fixed rate, the command held between ticks. `reference` is a dict of the
/// target's `pos`, `vel`, `acc` (world frame, arrays of 3) and `yaw`, `yaw_rate`, and
/// `segment` (the reference's segment, from 0). The first error it raises is kept and the
/// command turned to NaN, which stops the flight; the flight's error is then replaced by it.
struct PyController<'py, I> {
    py: Python<'py>,
    fun: Bound<'py, PyAny>,
    recorded: &'static [Column],
    convert: fn(&[f64]) -> Option<I>,
    expects: &'static str,
    nan: I,
    input: fn(&I) -> [f64; 4],
    error: RefCell<Option<PyErr>>,
}

impl<I: Copy> PyController<'_, I> {
    fn try_command(&self, obs: &Observation<'_>) -> PyResult<I> {
        self.py.check_signals()?;
        let r = PyDict::new(self.py);
        let tg: &FlatOutput = &obs.target;
        r.set_item("pos", PyArray1::from_slice(self.py, &tg.pos))?;
        r.set_item("vel", PyArray1::from_slice(self.py, &tg.vel))?;
        r.set_item("acc", PyArray1::from_slice(self.py, &tg.acc))?;
        r.set_item("yaw", tg.yaw)?;
        r.set_item("yaw_rate", tg.yaw_rate)?;
        r.set_item("segment", obs.segment)?;
        let x = PyArray1::from_slice(self.py, obs.x);
        let out = self.fun.call1((obs.t, x, r))?;
        let v = floats(&out, "the controller's command", true)?;
        if v.iter().any(|c| !c.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "controller(t, state, reference) returned a non-finite command {v:?} at t = {}",
                obs.t
            )));
        }
        (self.convert)(&v).ok_or_else(|| {
            PyValueError::new_err(format!(
                "controller(t, state, reference) at t = {} returned {} values; it must return {}",
                obs.t,
                v.len(),
                self.expects
            ))
        })
    }
}

impl<I: Copy> Controller for PyController<'_, I> {
    type Input = I;
    fn recorded(&self) -> &[Column] {
        self.recorded
    }
    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> I {
        if self.error.borrow().is_some() {
            return self.nan;
        }
        match self.try_command(obs) {
            Ok(u) => u,
            Err(e) => {
                *self.error.borrow_mut() = Some(e);
                self.nan
            }
        }
    }
    fn record(&self, _obs: &Observation<'_>, input: &I, out: &mut Vec<f64>) {
        out.extend_from_slice(&(self.input)(input));
    }
    fn describe(&self, _segment: usize, _target: &FlatOutput) -> String {
        "closed loop (Python controller)".into()
    }
}

fn thrusts_of(v: &[f64]) -> Option<Thrusts> {
    match *v {
        [f] => Some(Thrusts::equal(f)),
        [a, b, c, d] => Some(Thrusts([a, b, c, d])),
        _ => None,
    }
}

fn speeds_of(v: &[f64]) -> Option<[f64; 4]> {
    <[f64; 4]>::try_from(v).ok()
}

/// Flies the scenario with the Python `controller` in place of its own, at `rate_hz` (default:
/// the scenario's `controller.rate_hz`), on the same flight loop, ground contact and outputs.
#[pyfunction]
#[pyo3(signature = (scenario, is_path, controller, rate_hz=None, out=None))]
pub fn fly_python(
    py: Python<'_>,
    scenario: &Bound<'_, PyAny>,
    is_path: bool,
    controller: Bound<'_, PyAny>,
    rate_hz: Option<f64>,
    out: Option<PathBuf>,
) -> PyResult<RunResult> {
    if !controller.is_callable() {
        return Err(PyTypeError::new_err(format!(
            "controller must be callable as controller(t, state, reference), got {}",
            controller.get_type().name()?
        )));
    }
    let mut s = load(py, scenario, is_path)?;
    let timing = match (rate_hz, s.timing) {
        (Some(r), _) if r.is_finite() && r > 0.0 => Timing::Periodic { rate_hz: r },
        (Some(r), _) => {
            return Err(PyValueError::new_err(format!(
                "rate_hz must be a positive number of Hz, got {r}"
            )))
        }
        (None, Timing::Periodic { rate_hz }) => Timing::Periodic { rate_hz },
        (None, Timing::Continuous) => {
            return Err(PyValueError::new_err(
                "a Python controller runs at a fixed rate: give rate_hz= or controller.rate_hz in the scenario",
            ))
        }
    };
    s.timing = timing;
    let reference = s.plan.reference();
    let (v, g) = (&s.vehicle, s.g);
    let (r, err) = match s.plan.model() {
        ModelChoice::Quad1d | ModelChoice::Quad2d => {
            let c = PyController {
                py,
                fun: controller,
                recorded: &THRUSTS,
                convert: thrusts_of,
                expects: "one total thrust or four motor thrusts [N]",
                nan: Thrusts([f64::NAN; 4]),
                input: |u: &Thrusts| u.0,
                error: RefCell::new(None),
            };
            if matches!(s.plan.model(), ModelChoice::Quad1d) {
                fly_with(&s, Quad1d::new(v, g), c, reference)
            } else {
                fly_with(&s, Quad2d::new(v, g), c, reference)
            }
        }
        ModelChoice::Quad3d(m3) => {
            let c = PyController {
                py,
                fun: controller,
                recorded: &quad3d::INPUTS,
                convert: speeds_of,
                expects: "four motor speeds [rad/s]",
                nan: [f64::NAN; 4],
                input: |u: &[f64; 4]| *u,
                error: RefCell::new(None),
            };
            fly_with(&s, m3.build(v, g), c, reference)
        }
    };
    if let Some(e) = err {
        return Err(e);
    }
    let traj = r.map_err(|e| sim_error(&e))?;
    let description = format!("quadsim run {} (Python controller)", s.name);
    let params = quadsim::scenario::run::info(&s, &traj, &description, python_controller(&s));
    let mut files = Vec::new();
    if let Some(dir) = out {
        // The files `quadsim run` writes, with the controller named "python".
        let run = RunInfo {
            stem: &s.name,
            description: &description,
            info: &params,
        };
        let figures = quadsim::scenario::run::figures(&s, &traj);
        let output = |e: quadsim::report::OutputError| PyOSError::new_err(e.to_string());
        let rendered = py
            .detach(|| quadsim::report::run_files(&run, &traj, &figures, &s.formats))
            .map_err(output)?;
        files = quadsim::report::write_all(&dir, &rendered).map_err(output)?;
    }
    run_result(py, &s, traj, files, params, description)
}

/// Flies `s` with `model` and the Python controller `c`; returns the flight's result and the
/// first error the controller raised.
fn fly_with<D, I>(
    s: &Scenario,
    model: D,
    c: PyController<'_, I>,
    reference: quadsim::reference::Reference,
) -> (Result<Trajectory, SimError>, Option<PyErr>)
where
    D: Dynamics<Input = I>,
    I: Copy,
{
    let flight = Flight {
        model,
        controller: c,
        timing: s.timing,
        reference,
        ground: s.ground,
        x0: s.x0.clone(),
    };
    let r = fly(&flight, &s.method);
    (r, flight.controller.error.take())
}

/// Registers the simulator's functions and classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(check, m)?)?;
    m.add_function(wrap_pyfunction!(vehicles, m)?)?;
    m.add_function(wrap_pyfunction!(lab, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add_function(wrap_pyfunction!(fly_python, m)?)?;
    m.add_function(wrap_pyfunction!(_toml_text, m)?)?;
    m.add_class::<RunResult>()?;
    Ok(())
}
