//! Scenario files (TOML) → a validated [`Scenario`] → a typed flight, with errors that name the
//! key and its line.
//!
//! The file's keys, units and defaults are documented in `docs/scenarios.md`. Parsing rejects
//! unknown keys and wrong types (the TOML reader's message has the line and column); validation
//! then checks values and their combination (a negative mass, a hover beyond the motors' limit,
//! a controller that does not fit the model) and reports `key` and its line in the file. A
//! validated scenario's [`Plan`] can only express the combinations that fly: open loop with any
//! model, the altitude PID with the 1D model, the planar cascade with the 2D model, the
//! geometric controller with the 3D model.

mod file;
mod validate;

use std::fmt;
use std::path::{Path, PathBuf};

use crate::control::{
    AltitudeGains, AltitudePid, Geometric, GeometricGains, OpenLoop, Planar, PlanarGains, Timing,
};
use crate::model::{Ground, Layout, Quad1d, Quad2d, Quad3d, Vehicle};
use crate::reference::{Reference, Schedule, ThrustRatios, Waypoint};
use crate::report::figure::Format;
use crate::sim::batch::Flight3d;
use crate::sim::{fly, Flight, Method, SimError};
use crate::trajectory::Trajectory;
use file::File;
use validate::Validator;

/// The most steps (or controller ticks) one run may take.
pub const MAX_STEPS: f64 = 5e7;

/// A scenario that cannot be used: where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// The key at fault (`vehicle.mass`), when known.
    pub key: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        if let Some(k) = &self.key {
            write!(f, ": {k}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ScenarioError {}

/// Which model a scenario flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The 1D vertical model.
    Quad1d,
    /// The 2D planar model.
    Quad2d,
    /// The 3D rigid body.
    Quad3d,
}

impl ModelKind {
    /// "1D", "2D" or "3D".
    pub fn label(&self) -> &'static str {
        match self {
            ModelKind::Quad1d => "1D",
            ModelKind::Quad2d => "2D",
            ModelKind::Quad3d => "3D",
        }
    }
}

/// The 3D model's options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model3d {
    /// Rotor layout.
    pub layout: Layout,
    /// Motor speeds as states (first-order lag) rather than following the command.
    pub motor_dynamics: bool,
    /// Linear body-frame drag coefficients [N/(m/s)].
    pub drag: [f64; 3],
}

impl Model3d {
    /// The 3D model of `vehicle` under gravity `g` [m/s²] with these options.
    pub fn build(&self, vehicle: &Vehicle, g: f64) -> Quad3d {
        Quad3d::new(vehicle, g, self.layout, self.motor_dynamics).with_drag(self.drag)
    }
}

/// The model of an open-loop scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ModelChoice {
    /// The 1D vertical model.
    Quad1d,
    /// The 2D planar model.
    Quad2d,
    /// The 3D rigid body with its options.
    Quad3d(Model3d),
}

/// What a scenario flies: a model with a controller and what it follows, in the combinations
/// that exist.
#[derive(Debug, Clone, PartialEq)]
pub enum Plan {
    /// Open loop: timed segments set the motors (any model).
    OpenLoop {
        /// The model.
        model: ModelChoice,
        /// The segments.
        schedule: Schedule,
        /// Mode thrust ratios.
        ratios: ThrustRatios,
    },
    /// The 1D model under the altitude PID, holding the waypoints' heights in turn.
    Altitude {
        /// Gains.
        gains: AltitudeGains,
        /// Conditional integration on saturation.
        anti_windup: bool,
        /// Setpoints (their z) and hold times.
        waypoints: Vec<Waypoint>,
    },
    /// The 2D model under the planar cascade, holding the waypoints' (y, z) in turn.
    Planar {
        /// Gains.
        gains: PlanarGains,
        /// Setpoints (their y and z) and hold times.
        waypoints: Vec<Waypoint>,
    },
    /// The 3D model under the geometric controller, tracking a reference.
    Geometric {
        /// The 3D model's options.
        model: Model3d,
        /// Gains.
        gains: GeometricGains,
        /// What it tracks.
        reference: Reference,
    },
}

impl Plan {
    /// Which model.
    pub fn kind(&self) -> ModelKind {
        match self {
            Plan::OpenLoop {
                model: ModelChoice::Quad1d,
                ..
            }
            | Plan::Altitude { .. } => ModelKind::Quad1d,
            Plan::OpenLoop {
                model: ModelChoice::Quad2d,
                ..
            }
            | Plan::Planar { .. } => ModelKind::Quad2d,
            Plan::OpenLoop {
                model: ModelChoice::Quad3d(_),
                ..
            }
            | Plan::Geometric { .. } => ModelKind::Quad3d,
        }
    }

    /// The 3D model's options (3D scenarios only).
    pub fn model3d(&self) -> Option<&Model3d> {
        match self {
            Plan::OpenLoop {
                model: ModelChoice::Quad3d(m),
                ..
            }
            | Plan::Geometric { model: m, .. } => Some(m),
            _ => None,
        }
    }

    /// The controller's key in scenario files: "none", "altitude", "planar" or "geometric".
    pub fn controller_name(&self) -> &'static str {
        match self {
            Plan::OpenLoop { .. } => "none",
            Plan::Altitude { .. } => "altitude",
            Plan::Planar { .. } => "planar",
            Plan::Geometric { .. } => "geometric",
        }
    }

    /// What the flight follows: its reference, with the segment times.
    pub fn reference(&self) -> Reference {
        match self {
            Plan::OpenLoop { schedule, .. } => schedule.reference(),
            Plan::Altitude { waypoints, .. } | Plan::Planar { waypoints, .. } => {
                Reference::Waypoints(waypoints.clone())
            }
            Plan::Geometric { reference, .. } => reference.clone(),
        }
    }

    /// Whether a controller closes the loop.
    pub fn closed_loop(&self) -> bool {
        !matches!(self, Plan::OpenLoop { .. })
    }

    /// Total duration [s].
    pub fn duration(&self) -> f64 {
        match self {
            Plan::OpenLoop { schedule, .. } => schedule.duration(),
            Plan::Altitude { waypoints, .. } | Plan::Planar { waypoints, .. } => {
                waypoints.iter().map(|w| w.hold).sum()
            }
            Plan::Geometric { reference, .. } => reference.duration(),
        }
    }
}

/// A validated scenario, ready to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// Name (from the file, or its stem).
    pub name: String,
    /// The vehicle, preset plus overrides.
    pub vehicle: Vehicle,
    /// Gravity [m/s²].
    pub g: f64,
    /// Ground contact.
    pub ground: Ground,
    /// Initial state in the model's order.
    pub x0: Vec<f64>,
    /// Integration method.
    pub method: Method,
    /// When the controller runs.
    pub timing: Timing,
    /// The model, controller and mission.
    pub plan: Plan,
    /// Figure formats.
    pub formats: Vec<Format>,
}

impl Scenario {
    /// Which model.
    pub fn kind(&self) -> ModelKind {
        self.plan.kind()
    }

    /// A flight of this scenario's with `model` and `controller`.
    fn flight<D, C>(&self, model: D, controller: C, reference: Reference) -> Flight<D, C> {
        Flight {
            model,
            controller,
            timing: self.timing,
            reference,
            ground: self.ground,
            x0: self.x0.clone(),
        }
    }

    /// Flies the scenario.
    pub fn simulate(&self) -> Result<Trajectory, SimError> {
        let (v, g, m) = (&self.vehicle, self.g, &self.method);
        match &self.plan {
            Plan::OpenLoop {
                model,
                schedule,
                ratios,
            } => {
                let r = schedule.reference();
                match model {
                    ModelChoice::Quad1d => {
                        let c = OpenLoop::thrusts(schedule, v, g, ratios)?;
                        fly(&self.flight(Quad1d::new(v, g), c, r), m)
                    }
                    ModelChoice::Quad2d => {
                        let c = OpenLoop::thrusts(schedule, v, g, ratios)?;
                        fly(&self.flight(Quad2d::new(v, g), c, r), m)
                    }
                    ModelChoice::Quad3d(m3) => {
                        let c = OpenLoop::motor_speeds(schedule, v, g, ratios)?;
                        fly(&self.flight(m3.build(v, g), c, r), m)
                    }
                }
            }
            Plan::Altitude {
                gains,
                anti_windup,
                waypoints,
            } => {
                let pid = AltitudePid::new(v, g, *gains, *anti_windup);
                let r = Reference::Waypoints(waypoints.clone());
                fly(&self.flight(Quad1d::new(v, g), pid, r), m)
            }
            Plan::Planar { gains, waypoints } => {
                let c = Planar::new(v, g, *gains);
                let r = Reference::Waypoints(waypoints.clone());
                fly(&self.flight(Quad2d::new(v, g), c, r), m)
            }
            Plan::Geometric {
                model,
                gains,
                reference,
            } => fly(&self.geometric(model, gains, reference), m),
        }
    }

    /// The closed-loop 3D flight of a scenario with the geometric controller (what the SIMD
    /// batch flies); `None` for any other scenario.
    pub fn flight_3d(&self) -> Option<Flight3d> {
        match &self.plan {
            Plan::Geometric {
                model,
                gains,
                reference,
            } => Some(self.geometric(model, gains, reference)),
            _ => None,
        }
    }

    fn geometric(
        &self,
        model: &Model3d,
        gains: &GeometricGains,
        reference: &Reference,
    ) -> Flight3d {
        let (v, g) = (&self.vehicle, self.g);
        self.flight(
            model.build(v, g),
            Geometric::new(v, g, model.layout, *gains),
            reference.clone(),
        )
    }
}

/// Reads and validates the scenario at `path`.
pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
    let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
        file: path.to_path_buf(),
        line: None,
        key: None,
        message: format!("cannot read: {e}"),
    })?;
    parse(&text, path)
}

/// Parses and validates scenario `text` (named `path` in errors).
pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    let file: File = toml::from_str(text).map_err(|e| ScenarioError {
        file: path.to_path_buf(),
        line: e.span().map(|s| line_of(text, s.start)),
        key: None,
        message: e.message().trim().replace('\n', " "),
    })?;
    Validator { text, path }.scenario(file)
}

/// Validates a scenario given as a TOML table (a sweep's varied copy of a file); `text` is the
/// original file, for line numbers.
pub fn from_table(table: toml::Table, text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
    let file: File = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| ScenarioError {
            file: path.to_path_buf(),
            line: None,
            key: None,
            message: e.message().trim().replace('\n', " "),
        })?;
    Validator { text, path }.scenario(file)
}

/// 1-based line of byte offset `at`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}
