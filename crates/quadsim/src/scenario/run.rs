//! A scenario run's files: a validated [`Scenario`] is simulated, and its figures, `.mat` and
//! CSV are rendered and written into an output folder (what `quadsim run` does).
//!
//! Figures (each PNG and/or SVG): [`layouts::scenario`]. Data: `NAME.mat` with `t` (rows×1),
//! `x` (rows×states), `u` (rows×inputs, when the run records inputs) and `params` (the
//! parameters used); `NAME.csv`. Everything is computed and rendered first, then written file
//! by file atomically.

use std::path::{Path, PathBuf};

use super::Scenario;
use crate::model::Column;
use crate::report::figure::Figure;
use crate::report::layouts::{self, Titles};
use crate::report::mat::MatValue;
use crate::report::{run_files, write_all, Artifact, OutputError, RunInfo};
use crate::sim::SimError;
use crate::trajectory::Trajectory;

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing the output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

crate::report::output_error_from!(RunError);

/// What a run wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// The trajectory.
    pub traj: Trajectory,
    /// Every file written.
    pub files: Vec<PathBuf>,
}

/// Simulates `s` and writes its figures and data into `out_dir`.
pub fn run_scenario(s: &Scenario, out_dir: &Path) -> Result<RunReport, RunError> {
    let traj = s.simulate()?;
    let files = artifacts(s, &traj)?;
    let files = write_all(out_dir, &files)?;
    Ok(RunReport { traj, files })
}

/// The figures of a run of `s`.
pub fn figures(s: &Scenario, traj: &Trajectory) -> Vec<(String, Figure)> {
    let titles = Titles {
        name: &s.name,
        vehicle: &s.vehicle.name,
    };
    layouts::scenario(titles, s.kind(), traj)
}

/// Every file of a run of `s` with trajectory `traj`, rendered: the figures in the scenario's
/// formats, then `NAME.mat` and `NAME.csv`.
pub fn artifacts(s: &Scenario, traj: &Trajectory) -> Result<Vec<Artifact>, OutputError> {
    let params = params(s, traj);
    let run = RunInfo {
        stem: &s.name,
        description: &format!("quadsim run {}", s.name),
        params: &params,
    };
    run_files(&run, traj, &figures(s, traj), &s.formats)
}

/// The `params` struct of a run's MAT-file: the scenario's name, model, method, controller,
/// column names, gravity and vehicle.
pub fn params(s: &Scenario, traj: &Trajectory) -> MatValue {
    let names = |c: &[Column]| c.iter().map(|c| c.header()).collect::<Vec<_>>().join(", ");
    let v = &s.vehicle;
    MatValue::Struct(vec![
        ("name".into(), MatValue::text(&s.name)),
        ("model".into(), MatValue::text(s.kind().label())),
        ("method".into(), MatValue::text(&traj.method)),
        (
            "controller".into(),
            MatValue::text(s.plan.controller_name()),
        ),
        ("states".into(), MatValue::text(&names(&traj.columns))),
        ("inputs".into(), MatValue::text(&names(&traj.input_columns))),
        ("g_m_per_s2".into(), MatValue::scalar(s.g)),
        (
            "vehicle".into(),
            MatValue::Struct(vec![
                ("name".into(), MatValue::text(&v.name)),
                ("mass_kg".into(), MatValue::scalar(v.mass)),
                ("Ixx_kg_m2".into(), MatValue::scalar(v.ixx)),
                ("Iyy_kg_m2".into(), MatValue::scalar(v.iyy)),
                ("Izz_kg_m2".into(), MatValue::scalar(v.izz)),
                ("arm_m".into(), MatValue::scalar(v.arm)),
                ("kF_N_per_rad2_s2".into(), MatValue::scalar(v.k_f)),
                ("kM_Nm_per_rad2_s2".into(), MatValue::scalar(v.k_m)),
                (
                    "motor_time_constant_s".into(),
                    MatValue::scalar(v.motor_time_constant),
                ),
                ("omega_min_rad_s".into(), MatValue::scalar(v.omega_min)),
                ("omega_max_rad_s".into(), MatValue::scalar(v.omega_max)),
                ("source".into(), MatValue::text(v.source)),
            ]),
        ),
    ])
}
