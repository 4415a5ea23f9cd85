//! # quadsim
//!
//! The quadcopter simulator: models, flight modes, simulation and reports, built on the
//! [`quadsim_ode`] solvers. The `quadsim` binary is a thin command-line layer over this library.
//!
//! Data flows one way: a [`lab`] preset (or, later, a scenario) becomes a [`model`] and a
//! [`mission`]; [`sim`] integrates them into a [`trajectory`]; [`report`] turns trajectories
//! into figures, `.mat` and CSV files.

pub mod control;
pub mod lab;
pub mod lanes;
pub mod mission;
pub mod model;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod trajectory;

pub use quadsim_ode as ode;

/// The quadsim version, as in `Cargo.toml`.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
