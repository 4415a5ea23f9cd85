//! The Python extension module `quadsim._quadsim`: the bindings behind the `quadsim` Python
//! package (`python/quadsim`, which adds the pure-Python layer: argument forms, pandas, the
//! Gymnasium environments). Build it with `pip install .` at the repository's root (maturin).
//!
//! - [`ode`]: `ode45` (MATLAB's, step for step), `euler` and `rk4` with a Python right-hand side;
//! - [`sim`]: scenarios, the lab, sweeps, vehicle presets, flights with a Python controller;
//! - [`errors`]: the exceptions;
//! - `_cli(argv)`: the whole `quadsim` command line, for the package's console script.

mod errors;
mod ode;
mod sim;
mod vector;

use pyo3::prelude::*;

/// Runs the `quadsim` command line with `argv` (the program name first) and returns its exit
/// code. For the `quadsim` console script: it may end the process (`--help`, bad usage, a closed
/// output pipe), and it installs its own signal handlers for sweeps.
#[pyfunction]
fn _cli(py: Python<'_>, argv: Vec<String>) -> u8 {
    quadsim_cli::cli::default_sigpipe();
    py.detach(|| quadsim_cli::cli::main_with(argv))
}

#[pymodule]
fn _quadsim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", quadsim::VERSION)?;
    errors::register(m)?;
    ode::register(m)?;
    sim::register(m)?;
    vector::register(m)?;
    m.add_function(wrap_pyfunction!(_cli, m)?)?;
    Ok(())
}
