//! `quadsim.ode45`, `quadsim.euler`, `quadsim.rk4`: the ODE core with a Python right-hand side.
//!
//! The solvers' right-hand side cannot fail, so a Python call that raises (or returns the wrong
//! number of values) is kept in a [`Callback`], the derivative is set to NaN, the solver stops at
//! once with its non-finite-derivative error, and that error is replaced by the kept Python
//! exception, traceback and all.

use std::cell::RefCell;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PySequence, PyTuple};
use quadsim::ode::{
    ode45_events, AbsTol, Direction, EventFunction, EventSpec, Ode45Options, OdeError, Solution,
};

use crate::errors::ode_error;

/// Reads a Python value as a vector of floats: a float64 NumPy array without copying its
/// buffer's layout, else any sequence of numbers (or, where `scalar_ok`, one number).
pub(crate) fn floats(v: &Bound<'_, PyAny>, what: &str, scalar_ok: bool) -> PyResult<Vec<f64>> {
    if let Ok(a) = v.cast::<PyArray1<f64>>() {
        let r: PyReadonlyArray1<f64> = a.readonly();
        return Ok(r.as_array().iter().copied().collect());
    }
    if scalar_ok {
        if let Ok(x) = v.extract::<f64>() {
            return Ok(vec![x]);
        }
    }
    if v.is_instance_of::<pyo3::types::PyString>() {
        return Err(PyTypeError::new_err(format!(
            "{what} must be a sequence of numbers, not a string"
        )));
    }
    let np = v.py().import("numpy")?;
    let py = v.py();
    let arr = np.call_method1("asarray", (v, "float64")).map_err(|e| {
        // Only a value NumPy cannot read is the caller's mistake; anything else (a
        // KeyboardInterrupt, a MemoryError) goes on as it is.
        if e.is_instance_of::<PyTypeError>(py) || e.is_instance_of::<PyValueError>(py) {
            PyTypeError::new_err(format!(
                "{what} must be a sequence of numbers ({})",
                e.value(py)
            ))
        } else {
            e
        }
    })?;
    let arr = arr.call_method1("reshape", (-1,))?;
    let a = arr.cast::<PyArray1<f64>>()?;
    let r = a.readonly();
    Ok(r.as_array().iter().copied().collect())
}

/// A Python right-hand side `fun(t, y) -> dy`, with the first error it raised.
struct Callback<'py> {
    py: Python<'py>,
    fun: Bound<'py, PyAny>,
    dim: usize,
    error: RefCell<Option<PyErr>>,
}

impl<'py> Callback<'py> {
    fn new(fun: Bound<'py, PyAny>, dim: usize) -> PyResult<Self> {
        if !fun.is_callable() {
            return Err(PyTypeError::new_err(format!(
                "fun must be callable as fun(t, y), got {}",
                fun.get_type().name()?
            )));
        }
        Ok(Callback {
            py: fun.py(),
            fun,
            dim,
            error: RefCell::new(None),
        })
    }

    /// Calls `fun(t, y)` and writes its value into `dy`; on an error keeps it and writes NaN.
    fn eval(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        if self.error.borrow().is_some() {
            dy.fill(f64::NAN);
            return;
        }
        if let Err(e) = self.try_eval(t, y, dy) {
            *self.error.borrow_mut() = Some(e);
            dy.fill(f64::NAN);
        }
    }

    fn try_eval(&self, t: f64, y: &[f64], dy: &mut [f64]) -> PyResult<()> {
        // Ctrl-C: Python raises KeyboardInterrupt here (the handler only sets a flag).
        self.py.check_signals()?;
        let ya = PyArray1::from_slice(self.py, y);
        let out = self.fun.call1((t, ya))?;
        let v = floats(&out, "fun's return value", self.dim == 1).map_err(|e| {
            if e.is_instance_of::<PyTypeError>(self.py) {
                PyTypeError::new_err(format!("fun(t, y) at t = {t}: {}", e.value(self.py)))
            } else {
                e
            }
        })?;
        if v.len() != self.dim {
            return Err(PyValueError::new_err(format!(
                "fun(t, y) returned {} values at t = {t}, but y0 has {} components",
                v.len(),
                self.dim
            )));
        }
        dy.copy_from_slice(&v);
        Ok(())
    }

    /// The solver's result, with the kept Python error in place of the NaN it caused.
    fn finish<T>(&self, r: Result<T, OdeError>) -> PyResult<T> {
        if let Some(e) = self.error.borrow_mut().take() {
            return Err(e);
        }
        r.map_err(ode_error)
    }
}

/// Event functions from Python: MATLAB's form, one callable returning
/// `(value, isterminal, direction)`, or SciPy's, a list of callables `g(t, y) -> float` with
/// optional attributes `terminal` and `direction`.
struct PyEvents<'py> {
    py: Python<'py>,
    form: EventForm<'py>,
    specs: Vec<EventSpec>,
    /// The first error an event function raised.
    error: RefCell<Option<PyErr>>,
}

enum EventForm<'py> {
    Matlab(Bound<'py, PyAny>),
    Scipy(Vec<Bound<'py, PyAny>>),
}

fn direction(d: f64, what: &str) -> PyResult<Direction> {
    match d {
        0.0 => Ok(Direction::Any),
        1.0 => Ok(Direction::Rising),
        -1.0 => Ok(Direction::Falling),
        d => Err(PyValueError::new_err(format!(
            "{what} must be -1, 0 or 1, got {d}"
        ))),
    }
}

impl<'py> PyEvents<'py> {
    fn new(events: Bound<'py, PyAny>, t0: f64, y0: &[f64]) -> PyResult<Self> {
        let py = events.py();
        if events.is_callable() {
            let y = PyArray1::from_slice(py, y0);
            let out = events.call1((t0, y))?;
            let tup = out.cast::<PyTuple>().map_err(|_| {
                PyTypeError::new_err(
                    "events(t, y) must return (value, isterminal, direction) as MATLAB's event \
                     functions do (or pass a list of functions g(t, y) -> float, SciPy's form)",
                )
            })?;
            if tup.len() != 3 {
                return Err(PyValueError::new_err(format!(
                    "events(t, y) must return 3 items (value, isterminal, direction), got {}",
                    tup.len()
                )));
            }
            let value = floats(&tup.get_item(0)?, "the event value", true)?;
            let term = floats(&tup.get_item(1)?, "isterminal", true)?;
            let dir = floats(&tup.get_item(2)?, "direction", true)?;
            if term.len() != value.len() || dir.len() != value.len() {
                return Err(PyValueError::new_err(format!(
                    "events(t, y): value, isterminal and direction must have the same length, got {}, {} and {}",
                    value.len(),
                    term.len(),
                    dir.len()
                )));
            }
            let specs = term
                .iter()
                .zip(&dir)
                .map(|(&t, &d)| {
                    Ok(EventSpec {
                        terminal: t != 0.0,
                        direction: direction(d, "direction")?,
                    })
                })
                .collect::<PyResult<Vec<_>>>()?;
            return Ok(PyEvents {
                py,
                form: EventForm::Matlab(events),
                specs,
                error: RefCell::new(None),
            });
        }
        let list = events.cast::<PySequence>().map_err(|_| {
            PyTypeError::new_err("events must be a callable or a list of callables")
        })?;
        let mut funs = Vec::new();
        let mut specs = Vec::new();
        for (i, g) in list.try_iter()?.enumerate() {
            let g = g?;
            if !g.is_callable() {
                return Err(PyTypeError::new_err(format!("events[{i}] is not callable")));
            }
            let terminal = match g.getattr_opt("terminal")? {
                Some(v) => v.is_truthy()?,
                None => false,
            };
            let dir = match g.getattr_opt("direction")? {
                Some(v) => v.extract::<f64>()?,
                None => 0.0,
            };
            specs.push(EventSpec {
                terminal,
                direction: direction(dir, &format!("events[{i}].direction"))?,
            });
            funs.push(g);
        }
        Ok(PyEvents {
            py,
            form: EventForm::Scipy(funs),
            specs,
            error: RefCell::new(None),
        })
    }

    fn try_values(&self, t: f64, y: &[f64], g: &mut [f64]) -> PyResult<()> {
        let py = self.py;
        let ya = PyArray1::from_slice(py, y);
        match &self.form {
            EventForm::Matlab(f) => {
                let out = f.call1((t, ya))?;
                let tup = out.cast::<PyTuple>().map_err(|_| {
                    PyTypeError::new_err("events(t, y) must return (value, isterminal, direction)")
                })?;
                let v = floats(&tup.get_item(0)?, "the event value", true)?;
                if v.len() != g.len() {
                    return Err(PyValueError::new_err(format!(
                        "events(t, y) returned {} values at t = {t}, but {} at the start",
                        v.len(),
                        g.len()
                    )));
                }
                g.copy_from_slice(&v);
            }
            EventForm::Scipy(funs) => {
                for (gi, f) in g.iter_mut().zip(funs) {
                    *gi = f.call1((t, ya.clone()))?.extract::<f64>()?;
                }
            }
        }
        Ok(())
    }
}

impl EventFunction for PyEvents<'_> {
    fn specs(&self) -> &[EventSpec] {
        &self.specs
    }
    fn values(&self, t: f64, y: &[f64], g: &mut [f64]) {
        if self.error.borrow().is_some() {
            g.fill(f64::NAN);
            return;
        }
        if let Err(e) = self.try_values(t, y, g) {
            *self.error.borrow_mut() = Some(e);
            g.fill(f64::NAN);
        }
    }
}

/// Solver statistics, as MATLAB's `odeset('Stats', 'on')` prints them.
#[pyclass(module = "quadsim", frozen, get_all)]
#[derive(Clone)]
pub struct Stats {
    /// Accepted steps.
    successful_steps: usize,
    /// Rejected step attempts.
    failed_attempts: usize,
    /// Right-hand-side calls.
    function_evaluations: usize,
}

#[pymethods]
impl Stats {
    fn __repr__(&self) -> String {
        format!(
            "Stats(successful_steps={}, failed_attempts={}, function_evaluations={})",
            self.successful_steps, self.failed_attempts, self.function_evaluations
        )
    }

    fn __str__(&self) -> String {
        format!(
            "{} successful steps\n{} failed attempts\n{} function evaluations",
            self.successful_steps, self.failed_attempts, self.function_evaluations
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<Stats>().is_ok_and(|o| {
            let o = o.get();
            (
                o.successful_steps,
                o.failed_attempts,
                o.function_evaluations,
            ) == (
                self.successful_steps,
                self.failed_attempts,
                self.function_evaluations,
            )
        })
    }
}

/// What a solver returns: `t` (rows), `y` (rows × states, MATLAB's layout), `stats`, the
/// located events (`te`, `ye`, `ie`), warnings, and `sol(t)` (dense output, like `deval`).
#[pyclass(module = "quadsim", frozen)]
pub struct OdeResult {
    t: Py<PyArray1<f64>>,
    y: Py<PyArray2<f64>>,
    stats: Py<Stats>,
    te: Py<PyArray1<f64>>,
    ye: Py<PyArray2<f64>>,
    ie: Py<PyArray1<i64>>,
    warnings: Vec<String>,
    method: &'static str,
    sol: Solution,
}

#[pymethods]
impl OdeResult {
    /// Output times, one per row.
    #[getter]
    fn t(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.t.clone_ref(py)
    }
    /// States, rows × states (row i is the state at t[i]).
    #[getter]
    fn y(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.y.clone_ref(py)
    }
    /// Solver statistics.
    #[getter]
    fn stats(&self, py: Python<'_>) -> Py<Stats> {
        self.stats.clone_ref(py)
    }
    /// Event times.
    #[getter]
    fn te(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.te.clone_ref(py)
    }
    /// States at the events, one row per event.
    #[getter]
    fn ye(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.ye.clone_ref(py)
    }
    /// Which event function fired (0-based: MATLAB's ie − 1).
    #[getter]
    fn ie(&self, py: Python<'_>) -> Py<PyArray1<i64>> {
        self.ie.clone_ref(py)
    }
    /// Warnings the solver gave (MATLAB prints them).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }
    /// "ode45", "euler" or "rk4".
    #[getter]
    fn method(&self) -> &'static str {
        self.method
    }

    /// The solution at time(s) `t` from the dense output (MATLAB's `deval`): a state vector
    /// for a number, a (len(t) × states) array for a sequence. ode45 only.
    fn sol<'py>(&self, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let py = t.py();
        let dim = self.sol.dim();
        let mut out = vec![0.0; dim];
        if let Ok(x) = t.extract::<f64>() {
            self.sol.eval_into(x, &mut out).map_err(ode_error)?;
            return Ok(PyArray1::from_vec(py, out).into_any());
        }
        let ts = floats(t, "t", false)?;
        let mut all = Vec::with_capacity(ts.len() * dim);
        for &x in &ts {
            self.sol.eval_into(x, &mut out).map_err(ode_error)?;
            all.extend_from_slice(&out);
        }
        let a = Array2::from_shape_vec((ts.len(), dim), all).expect("rows × dim values");
        Ok(a.into_pyarray(py).into_any())
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let s = self.stats.get();
        Ok(format!(
            "OdeResult(method={:?}, rows={}, states={}, successful_steps={}, failed_attempts={}, function_evaluations={}, events={})",
            self.method,
            self.t.bind(py).len()?,
            self.sol.dim(),
            s.successful_steps,
            s.failed_attempts,
            s.function_evaluations,
            self.sol.events().len()
        ))
    }
}

fn result(py: Python<'_>, mut sol: Solution, method: &'static str) -> PyResult<OdeResult> {
    let dim = sol.dim();
    let (t, y) = sol.take_rows();
    let rows = t.len();
    let s = *sol.stats();
    let events = sol.events();
    let te: Vec<f64> = events.iter().map(|e| e.t).collect();
    let ie: Vec<i64> = events.iter().map(|e| e.index as i64).collect();
    let ye: Vec<f64> = events.iter().flat_map(|e| e.y.iter().copied()).collect();
    let ye = Array2::from_shape_vec((events.len(), dim), ye).expect("events × dim values");
    let y = Array2::from_shape_vec((rows, dim), y).expect("rows × dim values");
    let warnings = sol.warnings().iter().map(|w| w.to_string()).collect();
    Ok(OdeResult {
        t: PyArray1::from_vec(py, t).unbind(),
        y: y.into_pyarray(py).unbind(),
        stats: Py::new(
            py,
            Stats {
                successful_steps: s.successful_steps,
                failed_attempts: s.failed_attempts,
                function_evaluations: s.function_evaluations,
            },
        )?,
        te: PyArray1::from_vec(py, te).unbind(),
        ye: ye.into_pyarray(py).unbind(),
        ie: PyArray1::from_vec(py, ie).unbind(),
        warnings,
        method,
        sol,
    })
}

fn check_y0(y0: &[f64]) -> PyResult<()> {
    if y0.is_empty() {
        return Err(PyValueError::new_err("y0 is empty"));
    }
    Ok(())
}

/// MATLAB's `ode45` (docs/spec/ode45.md): `[t, y] = ode45(fun, tspan, y0, odeset(...))`.
#[pyfunction]
#[pyo3(signature = (fun, tspan, y0, *, rtol=1e-3, atol=None, max_step=None, initial_step=None, refine=4, events=None, max_steps=None))]
#[allow(clippy::too_many_arguments)]
pub fn ode45<'py>(
    fun: Bound<'py, PyAny>,
    tspan: Bound<'py, PyAny>,
    y0: Bound<'py, PyAny>,
    rtol: f64,
    atol: Option<Bound<'py, PyAny>>,
    max_step: Option<f64>,
    initial_step: Option<f64>,
    refine: usize,
    events: Option<Bound<'py, PyAny>>,
    max_steps: Option<usize>,
) -> PyResult<OdeResult> {
    let py = fun.py();
    let tspan = floats(&tspan, "tspan", false)?;
    let y0 = floats(&y0, "y0", true)?;
    check_y0(&y0)?;
    let abs_tol = match atol {
        None => AbsTol::Scalar(1e-6),
        Some(a) => match a.extract::<f64>() {
            Ok(v) => AbsTol::Scalar(v),
            Err(_) => AbsTol::PerComponent(floats(&a, "atol", false)?),
        },
    };
    if refine == 0 {
        return Err(PyValueError::new_err("refine must be at least 1"));
    }
    let opts = Ode45Options {
        rel_tol: rtol,
        abs_tol,
        max_step,
        initial_step,
        refine,
        dense: true,
        max_steps,
    };
    let cb = Callback::new(fun, y0.len())?;
    let rhs = |t: f64, y: &[f64], dy: &mut [f64]| cb.eval(t, y, dy);
    let sol = match events {
        None => cb.finish(quadsim::ode::ode45(&rhs, &tspan, &y0, &opts))?,
        Some(ev) => {
            let t0 = tspan.first().copied().unwrap_or(0.0);
            let ev = PyEvents::new(ev, t0, &y0)?;
            let r = ode45_events(&rhs, &tspan, &y0, &opts, &ev);
            if let Some(e) = ev.error.borrow_mut().take() {
                return Err(e);
            }
            cb.finish(r)?
        }
    };
    result(py, sol, "ode45")
}

/// The steps of a fixed-step run: `steps`, or `(tf − t0)/dt` rounded as the lab does.
fn fixed_steps(t0: f64, tf: f64, steps: Option<usize>, dt: Option<f64>) -> PyResult<usize> {
    match (steps, dt) {
        (Some(n), None) => Ok(n),
        (None, Some(dt)) if dt.is_finite() && dt > 0.0 && (tf - t0).is_finite() => {
            Ok(quadsim::sim::euler_steps((tf - t0).abs(), dt))
        }
        (None, Some(dt)) => Err(PyValueError::new_err(format!(
            "dt must be a positive number of seconds, got {dt}"
        ))),
        (Some(_), Some(_)) => Err(PyValueError::new_err("give steps or dt, not both")),
        (None, None) => Err(PyValueError::new_err("give steps (or dt)")),
    }
}

fn fixed<'py>(
    fun: Bound<'py, PyAny>,
    tspan: Bound<'py, PyAny>,
    y0: Bound<'py, PyAny>,
    steps: Option<usize>,
    dt: Option<f64>,
    method: &'static str,
) -> PyResult<OdeResult> {
    let py = fun.py();
    let tspan = floats(&tspan, "tspan", false)?;
    if tspan.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "tspan must be (t0, tf), got {} values",
            tspan.len()
        )));
    }
    let (t0, tf) = (tspan[0], tspan[1]);
    let y0 = floats(&y0, "y0", true)?;
    check_y0(&y0)?;
    let n = fixed_steps(t0, tf, steps, dt)?;
    let cb = Callback::new(fun, y0.len())?;
    let rhs = |t: f64, y: &[f64], dy: &mut [f64]| cb.eval(t, y, dy);
    let r = if method == "euler" {
        quadsim::ode::euler(&rhs, t0, tf, &y0, n)
    } else {
        quadsim::ode::rk4(&rhs, t0, tf, &y0, n)
    };
    let sol = cb.finish(r)?;
    result(py, sol, method)
}

/// Forward Euler with the lab's semantics: delta = (tf − t0)/steps,
/// x(k+1) = x(k) + delta·f(t(k), x(k)), steps + 1 rows.
#[pyfunction]
#[pyo3(signature = (fun, tspan, y0, *, steps=None, dt=None))]
pub fn euler<'py>(
    fun: Bound<'py, PyAny>,
    tspan: Bound<'py, PyAny>,
    y0: Bound<'py, PyAny>,
    steps: Option<usize>,
    dt: Option<f64>,
) -> PyResult<OdeResult> {
    fixed(fun, tspan, y0, steps, dt, "euler")
}

/// Classical fourth-order Runge–Kutta on the grid of [`euler`].
#[pyfunction]
#[pyo3(signature = (fun, tspan, y0, *, steps=None, dt=None))]
pub fn rk4<'py>(
    fun: Bound<'py, PyAny>,
    tspan: Bound<'py, PyAny>,
    y0: Bound<'py, PyAny>,
    steps: Option<usize>,
    dt: Option<f64>,
) -> PyResult<OdeResult> {
    fixed(fun, tspan, y0, steps, dt, "rk4")
}

/// Registers the ODE functions and classes.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(ode45, m)?)?;
    m.add_function(wrap_pyfunction!(euler, m)?)?;
    m.add_function(wrap_pyfunction!(rk4, m)?)?;
    m.add_class::<OdeResult>()?;
    m.add_class::<Stats>()?;
    Ok(())
}
