//! The lab "ECE 8 Lab 3: Introduction to Quadcopters (Part 1)", reproduced: its three exercises
//! assembled from the models, modes, flight loop and reports, delivering the files that
//! `docs/spec/lab.md` lists.
//!
//! 1. 1D, t ∈ [0, 5] s, ascend / hover / descend, forward Euler and ode45.
//! 2. 2D hover, t ∈ [0, 5] s, forward Euler and ode45.
//! 3. 1D, ascend 5 s, hover 5 s, descend 5 s, forward Euler and ode45.
//!
//! Everything is computed and rendered in memory first; files are written only when all of it
//! succeeded, each one atomically.

use std::path::PathBuf;

use quadsim_ode::Ode45Options;

use crate::control::{AltitudeGains, AltitudePid, Controller, OpenLoop, Timing};
use crate::model::{Dynamics, Ground, InvalidVehicle, Quad1d, Quad2d, Thrusts, Vehicle, G};
use crate::reference::{FlightMode, MissionError, Reference, Schedule, ThrustRatios, Waypoint};
use crate::report::csv::Csv;
use crate::report::figure::{render_all, Figure, Format, Panel, Series, Style, VLine};
use crate::report::info::{ControllerInfo, ModeInfo, RunMeta};
use crate::report::mat::{Layout, MatValue, TrajectoryMat};
use crate::report::{render_data, write_all, Artifact, OutputError, RunInfo};
use crate::sim::{fly, Flight, Method, SimError};
use crate::trajectory::Trajectory;

/// What the lab runs with. `Default` is the defaults of docs/spec/lab.md.
#[derive(Debug, Clone, PartialEq)]
pub struct LabConfig {
    /// Output folder (created if missing).
    pub out_dir: PathBuf,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Gravity [m/s²].
    pub g: f64,
    /// Forward-Euler step [s] (0.05 s: N = 100 over 5 s).
    pub euler_dt: f64,
    /// Mode thrust ratios.
    pub ratios: ThrustRatios,
    /// Figure formats.
    pub formats: Vec<Format>,
    /// ode45 options (MATLAB's defaults).
    pub ode45: Ode45Options,
    /// Height the closed-loop exercise 3 climbs to and holds before landing [m].
    pub hold_height: f64,
    /// Gains of its altitude PID.
    pub altitude_gains: AltitudeGains,
    /// Exercise 2's initial roll φ0 [deg] (0: level, the handout's start). With equal motor
    /// thrusts the roll stays, and the tilted thrust moves the vehicle sideways.
    pub initial_roll_deg: f64,
}

impl Default for LabConfig {
    fn default() -> Self {
        LabConfig {
            out_dir: PathBuf::from("quadsim-out/lab"),
            vehicle: Vehicle::crazyflie(),
            g: G,
            euler_dt: 0.05,
            ratios: ThrustRatios::default(),
            formats: vec![Format::Png, Format::Svg],
            ode45: Ode45Options::default(),
            hold_height: 2.0,
            altitude_gains: AltitudeGains::default(),
            initial_roll_deg: 0.0,
        }
    }
}

/// Why the lab could not deliver.
#[derive(Debug, thiserror::Error)]
pub enum LabError {
    /// Invalid vehicle parameters.
    #[error(transparent)]
    Vehicle(#[from] InvalidVehicle),
    /// Invalid thrust ratios.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// A simulation failed.
    #[error("exercise {exercise}, {run}: {cause}")]
    Sim {
        /// Exercise number.
        exercise: u8,
        /// Which run.
        run: String,
        /// Cause.
        cause: SimError,
    },
    /// Exercise 2's initial roll is not a finite angle below 90° in magnitude.
    #[error("exercise 2's initial roll must be a number of degrees between -90 and 90, got {}", crate::display::num(.0))]
    InitialRoll(f64),
    /// The closed-loop hold height is not a positive number.
    #[error("closed-loop hold height must be a positive number of metres, got {}", crate::display::num(.0))]
    HoldHeight(f64),
    /// No figure format selected.
    #[error("no figure format selected (use png, svg or both)")]
    NoFormat,
    /// Writing the output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

crate::report::output_error_from!(LabError);

/// One simulated run of the lab.
#[derive(Debug, Clone, PartialEq)]
pub struct LabRun {
    /// Exercise number (1–3).
    pub exercise: u8,
    /// The mode ("ascend", "hover", "descend") or "schedule" for exercise 3.
    pub mode: &'static str,
    /// The model flown ("1D" or "2D").
    pub model: &'static str,
    /// The trajectory.
    pub traj: Trajectory,
}

impl LabRun {
    /// The data-file stem docs/spec/lab.md names: `exercise1_ascend_euler`, `exercise3_ode45`, ...
    pub fn stem(&self) -> String {
        if self.mode == CLOSED_LOOP {
            format!("exercise3_closed_loop_{}", self.traj.method_key)
        } else if self.exercise == 3 {
            format!("exercise3_{}", self.traj.method_key)
        } else {
            format!(
                "exercise{}_{}_{}",
                self.exercise, self.mode, self.traj.method_key
            )
        }
    }
}

/// What the lab produced.
#[derive(Debug, Clone, PartialEq)]
pub struct LabReport {
    /// Every file written, in order.
    pub files: Vec<PathBuf>,
    /// Every run, in order.
    pub runs: Vec<LabRun>,
    /// Per-motor speed for each lab mode [rad/s]: (mode, ω).
    pub motor_speeds: Vec<(&'static str, f64)>,
}

/// A lab figure: 1000 px wide, panels stacked, a note under the title.
fn lab_figure(title: String, panels: Vec<Panel>, note: impl Into<String>, height: u32) -> Figure {
    Figure {
        title,
        panels,
        note: Some(note.into()),
        width: 1000,
        path3d: None,
        height,
    }
}

/// Runs the three exercises and writes every deliverable into `cfg.out_dir`.
pub fn run_lab(cfg: &LabConfig) -> Result<LabReport, LabError> {
    let (runs, files) = prepare(cfg)?;
    let written = write_all(&cfg.out_dir, &files)?;
    Ok(LabReport {
        files: written,
        runs,
        motor_speeds: motor_speeds(cfg),
    })
}

/// Per-motor speed for each lab mode [rad/s] (F = kF·ω², four equal motors): (mode, ω).
pub fn motor_speeds(cfg: &LabConfig) -> Vec<(&'static str, f64)> {
    FlightMode::LAB
        .iter()
        .map(|m| {
            let u = m.thrusts(&cfg.vehicle, cfg.g, &cfg.ratios);
            (m.name(), u.speeds(&cfg.vehicle)[0])
        })
        .collect()
}

/// The runs and the files of the lab, in memory.
pub type Prepared = (Vec<LabRun>, Vec<Artifact>);

/// Simulates everything and renders every figure and data file in memory: the figures, then
/// a `.mat` and a `.csv` per run. [`run_lab`] writes them; a caller that adds files of its own
/// (the CLI's report) writes them all together with [`crate::report::write_all`].
pub fn prepare(cfg: &LabConfig) -> Result<Prepared, LabError> {
    // The checks in the order they have always been made (the simulation makes the first two
    // again).
    cfg.vehicle.validate()?;
    cfg.ratios.validate()?;
    if cfg.formats.is_empty() {
        return Err(LabError::NoFormat);
    }
    let runs = simulate_lab(cfg)?;
    let mut files = render_all(&figures(cfg, &runs), &cfg.formats)?;
    for run in &runs {
        let stem = run.stem();
        let info = info(cfg, run);
        let info = RunInfo {
            stem: &stem,
            description: &description(run),
            info: &info,
        };
        let mat = TrajectoryMat {
            layout: layout(run),
        };
        render_data(&info, &run.traj, &[&mat, &Csv], &mut files)?;
    }
    Ok((runs, files))
}

/// The MAT-file layout of a lab run, the shapes the lab's MATLAB scripts produce: a
/// forward-Euler loop fills `x(:, k)` (time across the columns), ode45 returns time down the
/// rows (docs/mat-files.md).
pub fn layout(run: &LabRun) -> Layout {
    if run.traj.method_key == "euler" {
        Layout::TimeAcross
    } else {
        Layout::TimeDown
    }
}

/// A lab run's description: its MAT-file's header text and `info.description`.
pub fn description(run: &LabRun) -> String {
    format!("{} of the quadsim lab", run.stem())
}

/// The lab's two methods: forward Euler with the lab's step, ode45 with its options.
fn methods(cfg: &LabConfig) -> [Method; 2] {
    [
        Method::Euler { dt: cfg.euler_dt },
        Method::Ode45(cfg.ode45.clone()),
    ]
}

/// The open-loop schedule of exercise `exercise`'s `mode` (exercise 3: "schedule").
fn schedule(exercise: u8, mode: &str) -> Schedule {
    match (exercise, mode) {
        (3, _) => Schedule::ascend_hover_descend(5.0),
        (_, "ascend") => Schedule::single(FlightMode::Ascend, 5.0),
        (_, "descend") => Schedule::single(FlightMode::Descend, 5.0),
        _ => Schedule::single(FlightMode::Hover, 5.0),
    }
}

/// What the closed-loop exercise 3 tracks: `hold_height` until 10 s, then 0 m until 15 s.
fn closed_loop_reference(cfg: &LabConfig) -> Reference {
    let hold = |z: f64, hold: f64| Waypoint {
        pos: [0.0, 0.0, z],
        yaw: 0.0,
        hold,
    };
    Reference::Waypoints(vec![hold(cfg.hold_height, 10.0), hold(0.0, 5.0)])
}

/// Flies every run of the lab (`cfg.out_dir` and `cfg.formats` are not used): the runs of
/// [`run_lab`], in its order, without rendering or writing anything.
pub fn simulate_lab(cfg: &LabConfig) -> Result<Vec<LabRun>, LabError> {
    cfg.vehicle.validate()?;
    cfg.ratios.validate()?;
    let roll = cfg.initial_roll_deg;
    if !(roll.is_finite() && roll.abs() < 90.0) {
        return Err(LabError::InitialRoll(roll));
    }
    let v = &cfg.vehicle;
    let methods = methods(cfg);
    let model1 = Quad1d::new(v, cfg.g);
    let model2 = Quad2d::new(v, cfg.g);
    let mut runs = Vec::new();
    for mode in FlightMode::LAB {
        let s = schedule(1, mode.name());
        runs.extend(open_loop(
            cfg,
            &methods,
            1,
            mode.name(),
            &model1,
            "1D",
            s,
            vec![0.0; 2],
        )?);
    }
    let s = schedule(2, "hover");
    // [y, z, φ, vy, vz, ωφ]: level unless an initial roll is asked for.
    let x0 = vec![0.0, 0.0, roll.to_radians(), 0.0, 0.0, 0.0];
    runs.extend(open_loop(cfg, &methods, 2, "hover", &model2, "2D", s, x0)?);
    let s = schedule(3, "schedule");
    runs.extend(open_loop(
        cfg,
        &methods,
        3,
        "schedule",
        &model1,
        "1D",
        s,
        vec![0.0; 2],
    )?);
    runs.extend(closed_loop_exercise3(cfg, &methods)?);
    Ok(runs)
}

/// Flies `model` open loop through `schedule` from `x0` with each method, each row recording
/// the total thrust F [N] (the `u` of the MAT-file, the CSV's `F [N]` column).
#[allow(clippy::too_many_arguments)]
fn open_loop<D>(
    cfg: &LabConfig,
    methods: &[Method],
    exercise: u8,
    mode: &'static str,
    model: &D,
    model_name: &'static str,
    schedule: Schedule,
    x0: Vec<f64>,
) -> Result<Vec<LabRun>, LabError>
where
    D: Dynamics<Input = Thrusts> + Clone,
{
    let flight = Flight {
        model: model.clone(),
        controller: OpenLoop::thrusts(&schedule, &cfg.vehicle, cfg.g, &cfg.ratios)?
            .recording_total_thrust(),
        timing: Timing::Continuous,
        reference: schedule.reference(),
        ground: Ground::Off,
        x0,
    };
    fly_each(&flight, methods, exercise, mode, model_name, mode)
}

/// Flies `flight` with each method, as runs of `exercise`; errors name `what` and the method.
fn fly_each<D, C>(
    flight: &Flight<D, C>,
    methods: &[Method],
    exercise: u8,
    mode: &'static str,
    model: &'static str,
    what: &str,
) -> Result<Vec<LabRun>, LabError>
where
    D: Dynamics,
    C: Controller<Input = D::Input>,
{
    methods
        .iter()
        .map(|m| {
            fly(flight, m)
                .map(|traj| LabRun {
                    exercise,
                    mode,
                    model,
                    traj,
                })
                .map_err(|cause| LabError::Sim {
                    exercise,
                    run: format!("{what}, {}", m.key()),
                    cause,
                })
        })
        .collect()
}

/// The mode name of the closed-loop exercise 3 runs.
const CLOSED_LOOP: &str = "closed_loop";

/// Exercise 3 closed loop: the altitude PID climbs to `hold_height`, holds it until 10 s, then
/// lands (setpoint 0 m with the ground on) by 15 s; controller inside the right-hand side, as
/// course labs write it.
fn closed_loop_exercise3(cfg: &LabConfig, methods: &[Method]) -> Result<Vec<LabRun>, LabError> {
    let v = &cfg.vehicle;
    if !(cfg.hold_height.is_finite() && cfg.hold_height > 0.0) {
        return Err(LabError::HoldHeight(cfg.hold_height));
    }
    let flight = Flight {
        model: Quad1d::new(v, cfg.g),
        controller: AltitudePid::new(v, cfg.g, cfg.altitude_gains, true),
        timing: Timing::Continuous,
        reference: closed_loop_reference(cfg),
        ground: Ground::On,
        x0: vec![0.0, 0.0],
    };
    fly_each(&flight, methods, 3, CLOSED_LOOP, "1D", "closed loop")
}

const NO_GROUND: &str =
    "No ground in this lab: z is height relative to the start, so z < 0 is below the starting point.";

fn ratio_text(cfg: &LabConfig, mode: &str) -> String {
    let r = match mode {
        "ascend" => cfg.ratios.ascend,
        "hover" => cfg.ratios.hover,
        _ => cfg.ratios.descend,
    };
    let mut name = mode.to_string();
    name[..1].make_ascii_uppercase();
    format!("{name}: total thrust {}·m·g", ratio(r))
}

/// A thrust ratio as text, with at least one decimal ("1.0", "1.25").
fn ratio(r: f64) -> String {
    if r.fract() == 0.0 {
        format!("{r:.1}")
    } else {
        format!("{r}")
    }
}

/// Panels with one curve per run of `runs`, for state column `j`.
fn panel(title: String, runs: &[&LabRun], j: usize) -> Panel {
    let col = runs[0].traj.columns[j];
    Panel {
        title,
        x_label: "Time t [s]".into(),
        y_label: col.axis_label(),
        series: runs
            .iter()
            .map(|r| Series {
                label: r.traj.method.clone(),
                x: r.traj.t.clone(),
                y: r.traj.column(j),
                style: if r.traj.method_key == "ode45" {
                    Style::Markers
                } else {
                    Style::Line
                },
            })
            .collect(),
        vlines: Vec::new(),
    }
}

/// The lab's figures, `(file stem, figure)` in the order they are written: two per exercise
/// (position, velocity), then the closed-loop exercise 3's two.
pub fn figures(cfg: &LabConfig, runs: &[LabRun]) -> Vec<(String, Figure)> {
    let of = |ex: u8, mode: &str| -> Vec<&LabRun> {
        runs.iter()
            .filter(|r| r.exercise == ex && r.mode == mode)
            .collect()
    };
    let vehicle = &cfg.vehicle.name;
    let mut out = Vec::new();
    // Exercise 1: a subplot per mode.
    for (kind, j, what) in [
        ("position", 0, "height z(t)"),
        ("velocity", 1, "vertical velocity vz(t)"),
    ] {
        let panels = FlightMode::LAB
            .iter()
            .map(|m| panel(ratio_text(cfg, m.name()), &of(1, m.name()), j))
            .collect();
        out.push((
            format!("exercise1_{kind}"),
            lab_figure(
                format!("Exercise 1: 1D quadcopter ({vehicle}), {what}"),
                panels,
                NO_GROUND,
                1150,
            ),
        ));
    }
    // Exercise 2: 2D hover, a subplot per component.
    let hover2 = of(2, "hover");
    for (kind, cols, what) in [
        ("position", [0usize, 1, 2], "position and attitude"),
        ("velocity", [3, 4, 5], "velocities"),
    ] {
        let panels = cols
            .iter()
            .map(|&j| {
                let c = hover2[0].traj.columns[j];
                // The start, when it is not the handout's level one.
                let start = if cfg.initial_roll_deg == 0.0 {
                    String::new()
                } else {
                    format!(
                        ", from a roll of {}°",
                        crate::display::num(&cfg.initial_roll_deg)
                    )
                };
                panel(
                    format!("{} ({}{start})", c.label, ratio_text(cfg, "hover")),
                    &hover2,
                    j,
                )
            })
            .collect();
        out.push((
            format!("exercise2_{kind}"),
            lab_figure(
                format!("Exercise 2: 2D quadcopter ({vehicle}) in hover, {what}"),
                panels,
                NO_GROUND,
                1150,
            ),
        ));
    }
    // Exercise 3: one panel, mode changes marked.
    let sched = of(3, "schedule");
    for (kind, j, what) in [
        ("position", 0, "height z(t)"),
        ("velocity", 1, "vertical velocity vz(t)"),
    ] {
        let mut p = panel(
            format!(
                "Ascend ({}·m·g) 0–5 s, hover ({}·m·g) 5–10 s, descend ({}·m·g) 10–15 s",
                ratio(cfg.ratios.ascend),
                ratio(cfg.ratios.hover),
                ratio(cfg.ratios.descend)
            ),
            &sched,
            j,
        );
        p.vlines = vec![
            VLine {
                x: 5.0,
                label: " hover".into(),
            },
            VLine {
                x: 10.0,
                label: " descend".into(),
            },
        ];
        out.push((
            format!("exercise3_{kind}"),
            lab_figure(format!("Exercise 3: 1D quadcopter ({vehicle}), {what}"), vec![p], "Open loop: hover keeps the velocity reached in the ascent, so the vehicle keeps climbing. No ground.", 560),
        ));
    }
    // Exercise 3 closed loop: height with its setpoint, and the thrust; velocity.
    let closed = of(3, CLOSED_LOOP);
    if !closed.is_empty() {
        let h = cfg.hold_height;
        let setpoint = Series {
            label: "setpoint".into(),
            x: vec![0.0, 10.0, 10.0, 15.0],
            y: vec![h, h, 0.0, 0.0],
            style: Style::Line,
        };
        let mut pos = panel(
            format!("Altitude PID: climb to {h} m and hold, land at 10 s"),
            &closed,
            0,
        );
        pos.series.push(setpoint);
        let thrust = Panel {
            title: "Commanded total thrust".into(),
            x_label: "Time t [s]".into(),
            y_label: closed[0].traj.input_columns[0].axis_label(),
            series: closed
                .iter()
                .map(|r| Series {
                    label: r.traj.method.clone(),
                    x: r.traj.t.clone(),
                    y: r.traj
                        .u
                        .chunks(r.traj.input_columns.len())
                        .map(|u| u[0])
                        .collect(),
                    style: if r.traj.method_key == "ode45" {
                        Style::Markers
                    } else {
                        Style::Line
                    },
                })
                .collect(),
            vlines: Vec::new(),
        };
        let g = &cfg.altitude_gains;
        let note = format!(
            "Closed loop (controller inside the ODE): kp = {} 1/s², ki = {} 1/s³, kd = {} 1/s; thrust limited to 4·kF·ω_max²; ground at z = 0.",
            g.kp, g.ki, g.kd
        );
        out.push((
            "exercise3_closed_loop_position".into(),
            lab_figure(
                format!("Exercise 3, closed loop: 1D quadcopter ({vehicle}), height z(t)"),
                vec![pos, thrust],
                note.clone(),
                820,
            ),
        ));
        out.push((
            "exercise3_closed_loop_velocity".into(),
            lab_figure(
                format!(
                    "Exercise 3, closed loop: 1D quadcopter ({vehicle}), vertical velocity vz(t)"
                ),
                vec![panel("Altitude PID: climb, hold, land".into(), &closed, 1)],
                note,
                560,
            ),
        ));
    }
    out
}

/// The `info` struct of a lab run's MAT-file ([`crate::report::info::info`], the same content
/// as `quadsim run`'s, docs/mat-files.md): the run, its model, vehicle, method and its settings,
/// controller, the thrust of each mode, the column names and units, the layout; then the
/// exercise and mode.
pub fn info(cfg: &LabConfig, run: &LabRun) -> MatValue {
    let stem = run.stem();
    let description = description(run);
    let method = methods(cfg)
        .into_iter()
        .find(|m| m.key() == run.traj.method_key)
        .expect("a lab run flies one of the lab's methods");
    let (controller, modes) = if run.mode == CLOSED_LOOP {
        (
            ControllerInfo {
                name: "altitude PID".into(),
                key: "altitude".into(),
                rate_hz: None,
                gains: cfg.altitude_gains.named(),
            },
            ModeInfo::of_reference(&closed_loop_reference(cfg)),
        )
    } else {
        (
            ControllerInfo::open_loop(),
            ModeInfo::of_schedule(
                &schedule(run.exercise, run.mode),
                &cfg.vehicle,
                cfg.g,
                &cfg.ratios,
            ),
        )
    };
    let meta = RunMeta {
        name: &stem,
        description: &description,
        model: run.model,
        vehicle: &cfg.vehicle,
        g: cfg.g,
        method: &method,
        controller,
        modes,
        layout: layout(run),
        lab: Some((run.exercise, run.mode)),
    };
    crate::report::info::info(&meta, &run.traj)
}

/// The final-state table the CLI prints: one line per run.
pub fn final_states_table(report: &LabReport) -> String {
    let mut s = String::new();
    s.push_str("exercise  mode         method                      t_f [s]  final state\n");
    for r in &report.runs {
        let (tf, x) = r.traj.last().expect("runs have rows");
        let state = r
            .traj
            .columns
            .iter()
            .zip(x)
            .map(|(c, v)| format!("{} = {:.6} {}", c.name, v, c.unit))
            .collect::<Vec<_>>()
            .join(", ");
        s.push_str(&format!(
            "{:<9} {:<12} {:<27} {:>7.2}  {}\n",
            r.exercise, r.mode, r.traj.method, tf, state
        ));
    }
    s
}
