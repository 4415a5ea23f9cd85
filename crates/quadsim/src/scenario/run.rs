//! A scenario run's files: a validated [`Scenario`] is simulated, and its figures, `.mat` and
//! CSV are rendered and written into an output folder (what `quadsim run` does).
//!
//! Figures (each PNG and/or SVG): [`layouts::scenario`]. Data: `NAME.mat` with `t` (rows×1),
//! `x` (rows×states), `u` (rows×inputs, when the run records inputs) and `info` (what was
//! flown and how, the same struct as the lab's: docs/mat-files.md); `NAME.csv`. Everything is computed and rendered first, then written file
//! by file atomically.

use std::path::{Path, PathBuf};

use super::{Plan, Scenario};
use crate::control::Timing;
use crate::model::Layout;
use crate::report::animate::{self, Animation};
use crate::report::figure::Figure;
use crate::report::info::{ControllerInfo, ModeInfo, RunMeta};
use crate::report::layouts::{self, Titles};
use crate::report::mat::{self, MatValue};
use crate::report::replay::{self, Scene, SceneError};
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
    /// The flight cannot be animated.
    #[error(transparent)]
    Scene(#[from] SceneError),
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
    layouts::scenario_with(titles, s.kind(), traj, &desired(s, traj))
}

/// What a run of `s` was asked to fly, from where `traj` starts.
fn desired(s: &Scenario, traj: &Trajectory) -> layouts::Desired {
    let start = traj.x.get(..3).map_or([0.0; 3], |x| match s.kind() {
        // The planar model's first states are y and z.
        crate::model::ModelKind::Quad2d => [0.0, x[0], x[1]],
        _ => [x[0], x[1], x[2]],
    });
    layouts::Desired::of(&s.plan.reference(), start)
}

/// The replay scene of a run of `s` with trajectory `traj` (2D and 3D models; the 1D model
/// has no attitude to show and is refused).
pub fn scene(s: &Scenario, traj: &Trajectory) -> Result<Scene, SceneError> {
    let subtitle = format!(
        "{} · {} · {} · {}",
        s.vehicle.name,
        s.kind().label(),
        traj.method,
        s.plan.controller_label()
    );
    let layout = s.plan.model3d().map_or(Layout::X, |m| m.layout);
    Scene::new(
        (&s.name, &subtitle),
        s.kind(),
        traj,
        &desired(s, traj),
        &s.vehicle,
        (layout.rotor_positions(s.vehicle.arm), s.g),
    )
}

/// A run's animation files: `NAME.gif` ([`animate::gif`], `progress` told of each frame) and
/// the self-contained replay page `NAME.html` ([`replay::page`]).
pub fn animation(
    s: &Scenario,
    traj: &Trajectory,
    a: &Animation,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<Artifact>, RunError> {
    let scene = scene(s, traj)?;
    let gif = animate::gif(&scene, a, progress)?;
    Ok(vec![
        Artifact {
            name: format!("{}.gif", s.name),
            bytes: gif,
        },
        Artifact {
            name: format!("{}.html", s.name),
            bytes: replay::page(&scene).into_bytes(),
        },
    ])
}

/// Every file of a run of `s` with trajectory `traj`, rendered: the figures in the scenario's
/// formats, then `NAME.mat` and `NAME.csv`.
pub fn artifacts(s: &Scenario, traj: &Trajectory) -> Result<Vec<Artifact>, OutputError> {
    let description = description(s);
    let info = info(s, traj, &description, controller(s));
    let run = RunInfo {
        stem: &s.name,
        description: &description,
        info: &info,
    };
    run_files(&run, traj, &figures(s, traj), &s.formats)
}

/// A run's description: its MAT-file's header text and `info.description`.
pub fn description(s: &Scenario) -> String {
    format!("quadsim run {}", s.name)
}

/// The scenario's controller as `info.controller` describes it: open loop, or the closed-loop
/// controller with its key, rate and gains.
pub fn controller(s: &Scenario) -> ControllerInfo {
    match &s.plan {
        Plan::OpenLoop { .. } => ControllerInfo::open_loop(),
        Plan::ClosedLoop { controller, .. } => ControllerInfo {
            name: controller.label().into(),
            key: controller.key().into(),
            rate_hz: match s.timing {
                Timing::Periodic { rate_hz } => Some(rate_hz),
                Timing::Continuous => None,
            },
            gains: controller.gains(),
        },
    }
}

/// The `info` struct of a run's MAT-file ([`crate::report::info::info`], the same content as
/// the lab's, docs/mat-files.md): the scenario's name, `description`, model, vehicle, gravity,
/// method and its settings, `controller`, the segments (with their thrust open loop), the
/// column names and units, the layout (time down the rows).
pub fn info(
    s: &Scenario,
    traj: &Trajectory,
    description: &str,
    controller: ControllerInfo,
) -> MatValue {
    // The thrust of each segment where the schedule sets it; a controller's (a Python one flies
    // any plan's reference) is in `u`.
    let modes = match &s.plan {
        Plan::OpenLoop {
            schedule, ratios, ..
        } if controller.key == "none" => ModeInfo::of_schedule(schedule, &s.vehicle, s.g, ratios),
        plan => ModeInfo::of_reference(&plan.reference()),
    };
    let meta = RunMeta {
        name: &s.name,
        description,
        model: s.kind().label(),
        vehicle: &s.vehicle,
        g: s.g,
        method: &s.method,
        controller,
        modes,
        layout: mat::Layout::TimeDown,
        lab: None,
    };
    crate::report::info::info(&meta, traj)
}
