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
                style: method_style(r),
            })
            .collect(),
        ..Panel::default()
    }
}

/// ode45 as markers (its rows are few and uneven), everything else as lines.
fn method_style(r: &LabRun) -> Style {
    if r.traj.method_key == "ode45" {
        Style::Markers
    } else {
        Style::Line
    }
}

/// Height of a difference subplot relative to its main one.
const DIFF_WEIGHT: f64 = 0.7;

/// Differences at most this share of the plotted quantity's size are rounding: the
/// difference subplot then keeps a fixed ±1 % axis instead of stretching them over its height.
const ROUNDING: f64 = 1e-9;

/// The method's name without its step count ("Forward Euler (N = 100)" → "Forward Euler").
fn method_name(r: &LabRun) -> &str {
    r.traj.method.split(" (").next().unwrap_or(&r.traj.method)
}

/// The symbol of a state column, the last word of its label ("Height z" → "z").
fn symbol(r: &LabRun, j: usize) -> &'static str {
    let label = r.traj.columns[j].label;
    label.rsplit(' ').next().unwrap_or(label)
}

/// A magnitude for a legend: three significant digits, scientific when small or large.
fn magnitude(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&v) {
        let decimals = (2.0 - v.log10().floor()).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.1e}")
    }
}

/// The largest |value| (0 for none).
fn max_abs(v: impl IntoIterator<Item = f64>) -> f64 {
    v.into_iter().map(f64::abs).fold(0.0, f64::max)
}

/// A difference subplot under `main`: one curve per `(label, style, t, difference)`, the y axis
/// labelled "`sym` error [unit]" (or "difference"), each legend giving its curve's largest
/// |difference|. When every difference is rounding next to the main subplot's values
/// ([`ROUNDING`]), the axis is ±1 % of their size and the title says so.
fn diff_panel(
    title: String,
    main: &Panel,
    what: &str,
    sym: &str,
    unit: &str,
    curves: Vec<(String, Style, Vec<f64>, Vec<f64>)>,
) -> Panel {
    let scale = max_abs(main.series.iter().flat_map(|s| s.y.iter().copied()));
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let largest = max_abs(curves.iter().flat_map(|c| c.3.iter().copied()));
    let rounding = largest <= ROUNDING * scale;
    let series = curves
        .into_iter()
        .map(|(label, style, x, y)| Series {
            label: format!(
                "{label} (max |Δ{sym}| = {} {unit})",
                magnitude(max_abs(y.iter().copied()))
            ),
            x,
            y,
            style,
        })
        .collect();
    let (title, y_range) = if rounding {
        let half = nice(0.01 * scale);
        (
            format!("{title}: both within rounding"),
            Some((-half, half)),
        )
    } else {
        (title, None)
    };
    Panel {
        title,
        x_label: "Time t [s]".into(),
        y_label: format!("{sym} {what} [{unit}]"),
        series,
        weight: DIFF_WEIGHT,
        y_range,
        ..Panel::default()
    }
}

/// The 1-2-5 number nearest above `v` > 0 (0.0173 → 0.02).
fn nice(v: f64) -> f64 {
    let p = 10f64.powf(v.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&n| n >= v * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// `main` for state column `j` of `runs`, followed by its error subplot: each run minus
/// `exact` (the closed-form state at a time) at that run's own rows, so nothing is
/// interpolated.
fn with_exact_error(
    main: Panel,
    runs: &[&LabRun],
    j: usize,
    title: String,
    exact: &dyn Fn(f64) -> Vec<f64>,
) -> [Panel; 2] {
    let curves = runs
        .iter()
        .map(|r| {
            let y = r
                .traj
                .t
                .iter()
                .zip(r.traj.column(j))
                .map(|(&t, v)| v - exact(t)[j])
                .collect();
            (
                method_name(r).to_string(),
                method_style(r),
                r.traj.t.clone(),
                y,
            )
        })
        .collect();
    let unit = runs[0].traj.columns[j].unit;
    let diff = diff_panel(title, &main, "error", symbol(runs[0], j), unit, curves);
    [main, diff]
}

/// The value at time `t` of forward Euler's solution `(ts, xs)` as the method defines it
/// between its steps: the polygon through its rows (x_k + (t − t_k)·f_k is linear in t and
/// reaches x_{k+1} at t_{k+1}). `ts` is increasing; outside it, the end value.
fn euler_polygon(ts: &[f64], xs: &[f64], t: f64) -> f64 {
    let k = ts.partition_point(|&tk| tk <= t);
    if k == 0 {
        return xs[0];
    }
    if k == ts.len() {
        return xs[k - 1];
    }
    let (t0, t1) = (ts[k - 1], ts[k]);
    let f = (t - t0) / (t1 - t0);
    xs[k - 1] + f * (xs[k] - xs[k - 1])
}

/// `main` for state column `j`, followed by "Forward Euler − ode45" at the ode45 rows, forward
/// Euler taken on its polygon ([`euler_polygon`]): for runs with no closed-form solution.
fn with_euler_ode45_difference(
    main: Panel,
    runs: &[&LabRun],
    j: usize,
    title: String,
) -> Vec<Panel> {
    let euler = runs.iter().find(|r| r.traj.method_key == "euler");
    let ode45 = runs.iter().find(|r| r.traj.method_key == "ode45");
    let (Some(e), Some(o)) = (euler, ode45) else {
        return vec![main];
    };
    let ez = e.traj.column(j);
    let y = o
        .traj
        .t
        .iter()
        .zip(o.traj.column(j))
        .map(|(&t, v)| euler_polygon(&e.traj.t, &ez, t) - v)
        .collect();
    let curves = vec![(
        "Forward Euler − ode45".to_string(),
        Style::Line,
        o.traj.t.clone(),
        y,
    )];
    let unit = e.traj.columns[j].unit;
    let diff = diff_panel(title, &main, "difference", symbol(e, j), unit, curves);
    vec![main, diff]
}

/// Total thrust of a lab mode [N] (four equal motors).
fn mode_thrust(cfg: &LabConfig, mode: FlightMode) -> f64 {
    mode.thrusts(&cfg.vehicle, cfg.g, &cfg.ratios).total()
}

/// The exact solution of the 1D model from rest under constant accelerations, one per
/// segment `(duration [s], a [m/s²])` flown one after the other: in a segment starting at t_i
/// with z_i, v_i, z = z_i + v_i·τ + a·τ²/2 and v_z = v_i + a·τ, τ = t − t_i. `[z, v_z]` at `t`.
fn exact_1d(segments: &[(f64, f64)], t: f64) -> Vec<f64> {
    let (mut t0, mut z0, mut v0) = (0.0, 0.0, 0.0);
    for (i, &(d, a)) in segments.iter().enumerate() {
        if t <= t0 + d || i + 1 == segments.len() {
            let tau = t - t0;
            return vec![z0 + v0 * tau + 0.5 * a * tau * tau, v0 + a * tau];
        }
        z0 += v0 * d + 0.5 * a * d * d;
        v0 += a * d;
        t0 += d;
    }
    vec![z0, v0]
}

/// The exact solution of the 2D model from `[0, 0, φ0, 0, 0, 0]` with four equal motor thrusts
/// (total F): no roll moment, so φ stays φ0 and the acceleration is constant,
/// a_y = −(F/m)·sin φ0, a_z = (F/m)·cos φ0 − g. `[y, z, φ, v_y, v_z, ω_φ]` at `t`.
fn exact_2d(f_over_m: f64, phi0: f64, g: f64, t: f64) -> Vec<f64> {
    let (ay, az) = (-f_over_m * phi0.sin(), f_over_m * phi0.cos() - g);
    vec![
        0.5 * ay * t * t,
        0.5 * az * t * t,
        phi0,
        ay * t,
        az * t,
        0.0,
    ]
}

/// An acceleration for a title: four significant digits at most ("1.962 m/s²", "−0.149 m/s²").
fn accel(a: f64) -> String {
    let a = if a.abs() < 1e-12 { 0.0 } else { a };
    let decimals = if a == 0.0 {
        0
    } else {
        (3.0 - a.abs().log10().floor()).max(0.0) as usize
    };
    let s = format!("{a:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    format!("{} m/s²", s.replace('-', "−"))
}

/// Why the velocity errors are nil, for the open-loop velocity figures' notes.
const VELOCITY_NOTE: &str = "Under a constant acceleration a, forward Euler's velocity is exact (v_k = v_0 + a·k·δ); its position lags by a·δ·t/2.";

/// What the error subplots are, for the figures' notes.
const ERROR_NOTE: &str = "Error subplots: each method minus the exact solution, at that method's own rows (nothing interpolated); each legend gives its curve's largest |Δ|.";

/// The lab's figures, `(file stem, figure)` in the order they are written: two per exercise
/// (position, velocity), then the closed-loop exercise 3's two. Every subplot of a state has
/// a shorter subplot under it with the difference the methods make: each method's error
/// against the exact solution where the model has one (the open-loop runs), forward Euler
/// minus ode45 otherwise (the closed loop).
pub fn figures(cfg: &LabConfig, runs: &[LabRun]) -> Vec<(String, Figure)> {
    // An open-loop figure's note: `first`, what the error subplots are, and for velocities
    // why they are nil.
    let note = |kind: &str, first: &str| {
        let mut s = format!("{first}\n{ERROR_NOTE}");
        if kind == "velocity" {
            s.push('\n');
            s.push_str(VELOCITY_NOTE);
        }
        s
    };
    let of = |ex: u8, mode: &str| -> Vec<&LabRun> {
        runs.iter()
            .filter(|r| r.exercise == ex && r.mode == mode)
            .collect()
    };
    let vehicle = &cfg.vehicle.name;
    let m = cfg.vehicle.mass;
    let mut out = Vec::new();
    // Exercise 1: a subplot per mode, each with its error subplot.
    for (kind, j, what, form) in [
        ("position", 0, "height z(t)", "z = a·t²/2"),
        ("velocity", 1, "vertical velocity vz(t)", "vz = a·t"),
    ] {
        let mut panels = Vec::new();
        for mode in FlightMode::LAB {
            let rs = of(1, mode.name());
            if rs.is_empty() {
                continue;
            }
            let a = mode_thrust(cfg, mode) / m - cfg.g;
            let exact = move |t: f64| exact_1d(&[(5.0, a)], t);
            let main = panel(ratio_text(cfg, mode.name()), &rs, j);
            panels.extend(with_exact_error(
                main,
                &rs,
                j,
                format!("Error against the exact {form}, a = F/m − g = {}", accel(a)),
                &exact,
            ));
        }
        out.push((
            format!("exercise1_{kind}"),
            lab_figure(
                format!("Exercise 1: 1D quadcopter ({vehicle}), {what}"),
                panels,
                note(kind, NO_GROUND),
                1800,
            ),
        ));
    }
    // Exercise 2: 2D hover, a subplot per component, each with its error subplot.
    let hover2 = of(2, "hover");
    if !hover2.is_empty() {
        let f_over_m = mode_thrust(cfg, FlightMode::Hover) / m;
        let phi0 = cfg.initial_roll_deg.to_radians();
        let (ay, az) = (-f_over_m * phi0.sin(), f_over_m * phi0.cos() - cfg.g);
        let exact = move |t: f64| exact_2d(f_over_m, phi0, cfg.g, t);
        let ay_text = format!("a_y = −(F/m)·sin φ0 = {}", accel(ay));
        let az_text = format!("a_z = (F/m)·cos φ0 − g = {}", accel(az));
        // The start, when it is not the handout's level one.
        let start = if cfg.initial_roll_deg == 0.0 {
            String::new()
        } else {
            format!(
                ", from a roll of {}°",
                crate::display::num(&cfg.initial_roll_deg)
            )
        };
        // The level start moves nothing: say how to see the 2D dynamics.
        let level = if cfg.initial_roll_deg == 0.0 {
            " Level start: nothing moves (--roll DEG tilts it)."
        } else {
            ""
        };
        for (kind, cols, what) in [
            ("position", [0usize, 1, 2], "position and attitude"),
            ("velocity", [3, 4, 5], "velocities"),
        ] {
            let mut panels = Vec::new();
            for j in cols {
                let c = hover2[0].traj.columns[j];
                let form = match j {
                    0 => format!("y = a_y·t²/2, {ay_text}"),
                    1 => format!("z = a_z·t²/2, {az_text}"),
                    2 => "φ = φ0 (equal thrusts: no roll moment)".into(),
                    3 => format!("vy = a_y·t, {ay_text}"),
                    4 => format!("vz = a_z·t, {az_text}"),
                    _ => "ωφ = 0 (equal thrusts: no roll moment)".into(),
                };
                let main = panel(
                    format!("{} ({}{start})", c.label, ratio_text(cfg, "hover")),
                    &hover2,
                    j,
                );
                panels.extend(with_exact_error(
                    main,
                    &hover2,
                    j,
                    format!("Error against the exact {form}"),
                    &exact,
                ));
            }
            out.push((
                format!("exercise2_{kind}"),
                lab_figure(
                    format!("Exercise 2: 2D quadcopter ({vehicle}) in hover, {what}"),
                    panels,
                    note(kind, &format!("{NO_GROUND}{level}")),
                    1800,
                ),
            ));
        }
    }
    // Exercise 3: one panel, mode changes marked, and its error subplot.
    let sched = of(3, "schedule");
    if !sched.is_empty() {
        let segments: Vec<(f64, f64)> = FlightMode::LAB
            .iter()
            .map(|&mode| (5.0, mode_thrust(cfg, mode) / m - cfg.g))
            .collect();
        let exact = |t: f64| exact_1d(&segments, t);
        let marks = vec![
            VLine {
                x: 5.0,
                label: "hover".into(),
            },
            VLine {
                x: 10.0,
                label: "descend".into(),
            },
        ];
        for (kind, j, what, form) in [
            ("position", 0, "height z(t)", "z = z_i + v_i·τ + a_i·τ²/2"),
            ("velocity", 1, "vertical velocity vz(t)", "vz = v_i + a_i·τ"),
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
            p.vlines = marks.clone();
            let mut panels = with_exact_error(
                p,
                &sched,
                j,
                format!(
                    "Error against the exact {form} (mode i from t_i, τ = t − t_i, a_i = F_i/m − g)"
                ),
                &exact,
            );
            panels[1].vlines = marks.clone();
            out.push((
                format!("exercise3_{kind}"),
                lab_figure(
                    format!("Exercise 3: 1D quadcopter ({vehicle}), {what}"),
                    panels.into(),
                    note(
                        kind,
                        "Open loop: hover keeps the velocity reached in the ascent, so the vehicle keeps climbing. No ground.",
                    ),
                    800,
                ),
            ));
        }
    }
    // Exercise 3 closed loop: height with its setpoint and the thrust, velocity; no closed
    // form, so the difference subplots are forward Euler − ode45.
    let closed = of(3, CLOSED_LOOP);
    if !closed.is_empty() {
        let h = cfg.hold_height;
        let setpoint = Series {
            label: "setpoint".into(),
            x: vec![0.0, 10.0, 10.0, 15.0],
            y: vec![h, h, 0.0, 0.0],
            style: Style::Line,
        };
        let diff_title = "Forward Euler − ode45 at the ode45 rows (Euler between its steps: the straight line of its step)";
        let mut pos = panel(
            format!("Altitude PID: climb to {h} m and hold, land at 10 s"),
            &closed,
            0,
        );
        pos.series.push(setpoint);
        let mut pos_panels = with_euler_ode45_difference(pos, &closed, 0, diff_title.into());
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
                    style: method_style(r),
                })
                .collect(),
            ..Panel::default()
        };
        pos_panels.push(thrust);
        let g = &cfg.altitude_gains;
        let note = format!(
            "Closed loop (controller inside the ODE): kp = {} 1/s², ki = {} 1/s³, kd = {} 1/s; thrust limited to 4·kF·ω_max²; ground at z = 0.\nNo exact solution: the difference is forward Euler minus ode45, at the ode45 rows; it spikes where the two touch down at different times.",
            g.kp, g.ki, g.kd
        );
        out.push((
            "exercise3_closed_loop_position".into(),
            lab_figure(
                format!("Exercise 3, closed loop: 1D quadcopter ({vehicle}), height z(t)"),
                pos_panels,
                note.clone(),
                1050,
            ),
        ));
        let vel = panel("Altitude PID: climb, hold, land".into(), &closed, 1);
        out.push((
            "exercise3_closed_loop_velocity".into(),
            lab_figure(
                format!(
                    "Exercise 3, closed loop: 1D quadcopter ({vehicle}), vertical velocity vz(t)"
                ),
                with_euler_ode45_difference(vel, &closed, 1, diff_title.into()),
                note,
                800,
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

#[cfg(test)]
mod tests {
    use super::*;

    fn lab(roll: f64) -> (LabConfig, Vec<(String, Figure)>, Vec<LabRun>) {
        let cfg = LabConfig {
            initial_roll_deg: roll,
            ..LabConfig::default()
        };
        let runs = simulate_lab(&cfg).unwrap();
        let figs = figures(&cfg, &runs);
        (cfg, figs, runs)
    }

    fn fig<'a>(figs: &'a [(String, Figure)], stem: &str) -> &'a Figure {
        &figs.iter().find(|(s, _)| s == stem).unwrap().1
    }

    #[test]
    fn every_state_subplot_has_a_difference_subplot_under_it() {
        let (_, figs, _) = lab(0.0);
        let stems: Vec<&str> = figs.iter().map(|(s, _)| s.as_str()).collect();
        assert_eq!(
            stems,
            [
                "exercise1_position",
                "exercise1_velocity",
                "exercise2_position",
                "exercise2_velocity",
                "exercise3_position",
                "exercise3_velocity",
                "exercise3_closed_loop_position",
                "exercise3_closed_loop_velocity",
            ]
        );
        for (stem, f) in &figs {
            // (subplots, of which difference subplots)
            let expect = match stem.as_str() {
                "exercise3_closed_loop_position" => (3, 1), // z, z difference, thrust
                s if s.starts_with("exercise3") => (2, 1),
                _ => (6, 3),
            };
            let diffs = f.panels.iter().filter(|p| p.weight < 1.0).count();
            assert_eq!((f.panels.len(), diffs), expect, "{stem}");
            for (i, p) in f.panels.iter().enumerate() {
                assert_eq!(p.x_label, "Time t [s]", "{stem}");
                assert!(p.y_label.ends_with(']'), "{stem}: units in {}", p.y_label);
                assert!(!p.title.is_empty());
                if p.weight < 1.0 {
                    // Under the main subplot of the same state.
                    let main = &f.panels[i - 1];
                    assert_eq!(main.weight, 1.0);
                    let sym = main.y_label.rsplit(' ').nth(1).unwrap();
                    assert!(p.y_label.starts_with(&format!("{sym} ")), "{}", p.y_label);
                    if stem.contains("closed_loop") {
                        assert_eq!(p.series.len(), 1);
                        assert!(p.series[0]
                            .label
                            .starts_with("Forward Euler − ode45 (max |Δ"));
                        assert!(p.y_label.contains(" difference ["));
                    } else {
                        // Both methods, each with its largest error.
                        assert_eq!(p.series.len(), 2, "{stem}");
                        assert!(p.series[0].label.starts_with("Forward Euler (max |Δ"));
                        assert!(p.series[1].label.starts_with("ode45 (max |Δ"));
                        assert!(p.title.starts_with("Error against the exact"));
                        assert!(p.y_label.contains(" error ["));
                    }
                }
            }
        }
        let ex1 = fig(&figs, "exercise1_position");
        assert_eq!(ex1.panels[1].y_label, "z error [m]");
        assert_eq!(
            fig(&figs, "exercise2_position").panels[5].y_label,
            "φ error [rad]"
        );
    }

    /// Forward Euler under a constant acceleration a from rest: v_k = a·k·δ, so
    /// z_k = δ·Σ_{i<k} v_i = a·δ²·k(k−1)/2, and the exact z(t_k) = a·(kδ)²/2: the error is
    /// −a·δ²·k/2 = −a·δ·t_k/2, linear in time. ode45 (fifth order) is exact for a quadratic.
    fn check_linear_error(series: &[Series], a: f64, dt: f64) {
        let euler = &series[0];
        assert_eq!(euler.x.len(), 101);
        for k in [0usize, 1, 2, 37, 50, 100] {
            let expect = -a * dt * dt * k as f64 / 2.0;
            assert!(
                (euler.y[k] - expect).abs() < 1e-12,
                "k = {k}: {} against {expect}",
                euler.y[k]
            );
            assert!((euler.x[k] - k as f64 * dt).abs() < 1e-12);
        }
        let ode45 = &series[1];
        assert!(ode45.x.len() > 20);
        assert!(ode45.y.iter().all(|e| e.abs() < 1e-12), "{:?}", ode45.y);
    }

    #[test]
    fn exercise1_errors_are_the_closed_form_ones() {
        let (_, figs, _) = lab(0.0);
        let f = fig(&figs, "exercise1_position");
        // Ascend 1.2·m·g, hover, descend 0.8·m·g: a = ±0.2·g.
        let a = 0.2 * 9.81;
        check_linear_error(&f.panels[1].series, a, 0.05);
        check_linear_error(&f.panels[5].series, -a, 0.05);
        assert!(f.panels[1].series[0].label.contains("max |Δz| = 0.245 m"));
        assert!(f.panels[1].title.contains("a = F/m − g = 1.962 m/s²"));
        assert_eq!(f.panels[1].y_range, None);
        // Hover: nothing moves; the difference axis is fixed and the title says why.
        let hover = &f.panels[3];
        assert!(hover.series.iter().all(|s| s.y.iter().all(|&e| e == 0.0)));
        assert_eq!(hover.y_range, Some((-0.01, 0.01)));
        assert!(hover.title.ends_with("both within rounding"));
        // Velocity: forward Euler's is exact under constant acceleration.
        let v = fig(&figs, "exercise1_velocity");
        for p in [&v.panels[1], &v.panels[5]] {
            assert!(p.series.iter().all(|s| s.y.iter().all(|e| e.abs() < 1e-12)));
            assert_eq!(p.y_range, Some((-0.1, 0.1)), "±1 % of 9.81 m/s, rounded up");
        }
    }

    #[test]
    fn exercise2_errors_are_the_tilted_thrust_closed_form_ones() {
        let (_, figs, _) = lab(10.0);
        let f = fig(&figs, "exercise2_position");
        // Hover thrust F = m·g at a roll of 10°: a_y = −g·sin φ0, a_z = g·(cos φ0 − 1).
        let phi0 = 10f64.to_radians();
        let (ay, az) = (-9.81 * phi0.sin(), 9.81 * (phi0.cos() - 1.0));
        check_linear_error(&f.panels[1].series, ay, 0.05);
        check_linear_error(&f.panels[3].series, az, 0.05);
        // φ stays φ0 exactly for both methods.
        assert!(f.panels[5]
            .series
            .iter()
            .all(|s| s.y.iter().all(|&e| e == 0.0)));
        assert!(f.panels[1]
            .title
            .contains("a_y = −(F/m)·sin φ0 = −1.703 m/s²"));
        let v = fig(&figs, "exercise2_velocity");
        for i in [1, 3, 5] {
            let p = &v.panels[i];
            assert!(p.series.iter().all(|s| s.y.iter().all(|e| e.abs() < 1e-12)));
        }
    }

    #[test]
    fn exercise3_error_follows_the_modes() {
        let (_, figs, _) = lab(0.0);
        let p = &fig(&figs, "exercise3_position").panels[1];
        let euler = &p.series[0];
        assert_eq!(euler.x.len(), 301);
        // −a·δ·t/2 while ascending, held while hovering, back to 0 while descending at −a.
        let a = 0.2 * 9.81;
        for (k, expect) in [
            (100, -a * 0.05 * 5.0 / 2.0),
            (150, -a * 0.05 * 5.0 / 2.0),
            (200, -a * 0.05 * 5.0 / 2.0),
            (250, -a * 0.05 * 2.5 / 2.0),
            (300, 0.0),
        ] {
            assert!(
                (euler.y[k] - expect).abs() < 1e-9,
                "k = {k}: {}",
                euler.y[k]
            );
        }
        assert!(p.series[1].y.iter().all(|e| e.abs() < 1e-10));
        assert_eq!(p.vlines.len(), 2);
    }

    #[test]
    fn closed_forms_and_helpers() {
        // Exercise 3 from rest: 24.525 m and 9.81 m/s at 5 s, +49.05 m by 10 s, 98.1 m and at
        // rest at 15 s; continuous at the switches.
        let a = 0.2 * 9.81;
        let seg = [(5.0, a), (5.0, 0.0), (5.0, -a)];
        let close =
            |x: &[f64], y: [f64; 2]| (x[0] - y[0]).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9;
        assert!(close(&exact_1d(&seg, 5.0), [24.525, 9.81]));
        assert!(close(&exact_1d(&seg, 10.0), [73.575, 9.81]));
        assert!(close(&exact_1d(&seg, 15.0), [98.1, 0.0]));
        assert!(close(&exact_1d(&seg, 5.0 + 1e-12), [24.525, 9.81]));
        let x = exact_2d(9.81, 0.0, 9.81, 3.0);
        assert_eq!(x, vec![-0.0, 0.0, 0.0, -0.0, 0.0, 0.0]);
        // Euler's polygon: its rows, and straight lines between them.
        let (ts, xs) = ([0.0, 0.5, 1.0], [1.0, 2.0, 0.0]);
        assert_eq!(euler_polygon(&ts, &xs, 0.5), 2.0);
        assert_eq!(euler_polygon(&ts, &xs, 0.25), 1.5);
        assert_eq!(euler_polygon(&ts, &xs, 0.75), 1.0);
        assert_eq!(euler_polygon(&ts, &xs, 1.0), 0.0);
        assert_eq!(euler_polygon(&ts, &xs, 2.0), 0.0);
        assert_eq!(magnitude(0.0), "0");
        assert_eq!(magnitude(0.24525), "0.245");
        assert_eq!(magnitude(0.018_63), "0.0186");
        assert_eq!(magnitude(3.54e-15), "3.5e-15");
        assert_eq!(magnitude(12.3456), "12.3");
        assert_eq!(nice(0.0981), 0.1);
        assert_eq!(nice(0.01), 0.01);
        assert_eq!(nice(0.001_745), 0.002);
        assert_eq!(nice(0.3), 0.5);
        assert_eq!(accel(1.962), "1.962 m/s²");
        assert_eq!(accel(-0.149_06), "−0.1491 m/s²");
        assert_eq!(accel(1e-17), "0 m/s²");
    }

    #[test]
    fn closed_loop_difference_is_euler_on_its_polygon_minus_ode45() {
        let (_, figs, runs) = lab(0.0);
        let p = &fig(&figs, "exercise3_closed_loop_position").panels[1];
        let e = runs
            .iter()
            .find(|r| r.stem() == "exercise3_closed_loop_euler")
            .unwrap();
        let o = runs
            .iter()
            .find(|r| r.stem() == "exercise3_closed_loop_ode45")
            .unwrap();
        let d = &p.series[0];
        assert_eq!(d.x, o.traj.t);
        // At t = 0 both start at rest on the ground; at a row Euler has, its own value.
        assert_eq!(d.y[0], 0.0);
        let ez = e.traj.column(0);
        let oz = o.traj.column(0);
        for (i, &t) in o.traj.t.iter().enumerate() {
            if let Some(k) = e.traj.t.iter().position(|&te| te == t) {
                assert_eq!(d.y[i], ez[k] - oz[i]);
            }
        }
        // A real difference, some centimetres, not rounding.
        let m = max_abs(d.y.iter().copied());
        assert!((0.01..0.2).contains(&m), "{m}");
        assert_eq!(p.y_range, None);
    }
}
