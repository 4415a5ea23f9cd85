//! The package's exceptions and the mapping of the library's errors onto Python's.
//!
//! - bad input (a time span, an option, a state, a vehicle): `ValueError`;
//! - a scenario that cannot be used: `quadsim.ScenarioError` (a `ValueError`) with the CLI's
//!   `file:line: key: message` text and those parts as attributes;
//! - a solver or a flight that breaks down numerically: `quadsim.SolverError` /
//!   `quadsim.SimulationError` (both `RuntimeError`s);
//! - output that does not fit in memory: `MemoryError`; files that cannot be written: `OSError`.

use pyo3::create_exception;
use pyo3::exceptions::{PyMemoryError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use quadsim::ode::OdeError;
use quadsim::scenario::ScenarioError as RustScenarioError;
use quadsim::sim::SimError;

create_exception!(
    quadsim,
    ScenarioError,
    PyValueError,
    "A scenario that cannot be used: `str(e)` is the CLI's `file:line: key: message`; the parts are `e.file`, `e.line` (or None), `e.key` (or None) and `e.message`."
);
create_exception!(
    quadsim,
    SolverError,
    PyRuntimeError,
    "An ODE solver stopped: a non-finite derivative, a step size below the smallest allowed, too many steps."
);
create_exception!(
    quadsim,
    SimulationError,
    PyRuntimeError,
    "A flight could not be simulated (a solver breakdown, a state that left the finite numbers, a controller that failed)."
);

/// The Python exception for a solver error.
pub fn ode_error(e: OdeError) -> PyErr {
    let msg = e.to_string();
    match e {
        OdeError::NonFiniteDerivative { .. }
        | OdeError::NonFiniteEvent { .. }
        | OdeError::StepSizeTooSmall { .. }
        | OdeError::TooManySteps { .. } => SolverError::new_err(msg),
        OdeError::OutputTooLarge { .. } => PyMemoryError::new_err(msg),
        _ => PyValueError::new_err(msg),
    }
}

/// The Python exception for a scenario error, with its parts as attributes.
pub fn scenario_error(py: Python<'_>, e: &RustScenarioError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let v = err.value(py);
    let _ = v.setattr("file", e.file.display().to_string());
    let _ = v.setattr("line", e.line);
    let _ = v.setattr("key", e.key.clone());
    let _ = v.setattr("message", e.message.clone());
    err
}

/// The Python exception for a flight's error.
pub fn sim_error(e: &SimError) -> PyErr {
    match e {
        SimError::TooManyRows { .. } => PyMemoryError::new_err(e.to_string()),
        SimError::Solver { .. } => SimulationError::new_err(e.to_string()),
        // A mission, a step, a rate or an initial state that cannot be flown: bad input.
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// The Python exception for an `anyhow` error of the command-line library (sweeps): a scenario
/// error where that is the cause, an interrupted sweep as `KeyboardInterrupt`, else `OSError`
/// for I/O and `RuntimeError` for the rest, with the whole chain of causes in the message.
pub fn anyhow_error(py: Python<'_>, e: anyhow::Error) -> PyErr {
    if let Some(s) = e.downcast_ref::<RustScenarioError>() {
        return scenario_error(py, s);
    }
    let msg = format!("{e:#}").replace('\n', " ");
    if e.downcast_ref::<quadsim_cli::sweep::Interrupted>()
        .is_some()
    {
        return pyo3::exceptions::PyKeyboardInterrupt::new_err(msg);
    }
    if e.downcast_ref::<std::io::Error>().is_some() {
        return PyOSError::new_err(msg);
    }
    PyRuntimeError::new_err(msg)
}

/// Registers the exceptions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}
