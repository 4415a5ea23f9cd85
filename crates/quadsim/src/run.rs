//! `quadsim run`: a validated [`Scenario`] is simulated, and its figures, `.mat` and CSV are
//! written into an output folder.
//!
//! Figures (each PNG and/or SVG): `NAME_position`, `NAME_velocity`, and per model
//! `NAME_inputs` (1D and 2D), `NAME_path` (2D and 3D: side and top views), `NAME_attitude` (roll,
//! pitch, yaw in degrees), `NAME_rates` and `NAME_motors` (commanded and, with motor dynamics,
//! actual speeds) for 3D. Data: `NAME.mat` with `t` (rows×1), `x` (rows×states), `u`
//! (rows×inputs, when the run records inputs) and `params` (the parameters used); `NAME.csv`.
//! As in the lab, everything is computed and rendered first, then written file by file
//! atomically.

use std::path::{Path, PathBuf};

use crate::control::{AltitudePid, Geometric, Planar};
use crate::mission::{Reference, Schedule};
use crate::model::{Column, Quad1d, Quad2d, Quad3d};
use crate::report::figure::{Figure, Panel, Path3d, Series, Style};
use crate::report::mat::{MatError, MatFile, MatValue};
use crate::report::{create_out_dir, csv, write_atomic, OutputError};
use crate::scenario::{ControllerChoice, MissionChoice, ModelKind, Scenario};
use crate::sim::closed_loop::{simulate_altitude, AltitudeFlight, Setpoint};
use crate::sim::flight3d::{simulate_3d, simulate_3d_open, Flight3d};
use crate::sim::planar::{simulate_planar, PlanarFlight, PlanarSetpoint};
use crate::sim::{simulate, Flight, Model, SimError};
use crate::trajectory::Trajectory;

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The scenario combines a controller and a mission this version cannot fly.
    #[error("{0}")]
    Unsupported(String),
    /// Writing the output failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

crate::report::output_error_from!(RunError);

/// Simulates a scenario.
pub fn simulate_scenario(s: &Scenario) -> Result<Trajectory, RunError> {
    let v = &s.vehicle;
    let waypoints = |r: &Reference| match r {
        Reference::Waypoints(w) => Ok(w.clone()),
        _ => Err(RunError::Unsupported(
            "circle and figure-eight references fly the 3D model".into(),
        )),
    };
    let traj = match (&s.kind, &s.controller, &s.mission) {
        (ModelKind::Quad1d | ModelKind::Quad2d, ControllerChoice::None, MissionChoice::Segments { segments, ratios }) => {
            let model = if s.kind == ModelKind::Quad1d {
                Model::Quad1d(Quad1d::new(v, s.g, s.ground))
            } else {
                Model::Quad2d(Quad2d::new(v, s.g, s.ground))
            };
            simulate(
                &Flight {
                    vehicle: v.clone(),
                    g: s.g,
                    model,
                    ratios: *ratios,
                    schedule: Schedule {
                        segments: segments.clone(),
                    },
                    x0: s.x0.clone(),
                },
                &s.method,
            )?
        }
        (ModelKind::Quad3d, ControllerChoice::None, MissionChoice::Segments { segments, ratios }) => {
            let model = model3d(s);
            simulate_3d_open(
                &model,
                v,
                &Schedule {
                    segments: segments.clone(),
                },
                ratios,
                &s.x0,
                &s.method,
            )?
        }
        (ModelKind::Quad1d, ControllerChoice::Altitude { gains, anti_windup }, MissionChoice::Reference(r)) => {
            let setpoints = waypoints(r)?
                .iter()
                .map(|w| Setpoint {
                    z: w.pos[2],
                    duration: w.hold,
                })
                .collect();
            simulate_altitude(
                &AltitudeFlight {
                    vehicle: v.clone(),
                    model: Quad1d::new(v, s.g, s.ground),
                    pid: AltitudePid {
                        gains: *gains,
                        mass: v.mass,
                        g: s.g,
                        thrust_max: 4.0 * v.motor_thrust(v.omega_max),
                        anti_windup: *anti_windup,
                    },
                    timing: s.timing,
                    setpoints,
                    x0: [s.x0[0], s.x0[1]],
                },
                &s.method,
            )?
        }
        (ModelKind::Quad2d, ControllerChoice::Planar(gains), MissionChoice::Reference(r)) => {
            let setpoints = waypoints(r)?
                .iter()
                .map(|w| PlanarSetpoint {
                    pos: [w.pos[1], w.pos[2]],
                    hold: w.hold,
                })
                .collect();
            let mut x0 = [0.0; 6];
            x0.copy_from_slice(&s.x0);
            simulate_planar(
                &PlanarFlight {
                    model: Quad2d::new(v, s.g, s.ground),
                    controller: Planar::new(v, s.g, *gains),
                    timing: s.timing,
                    setpoints,
                    x0,
                },
                &s.method,
            )?
        }
        (ModelKind::Quad3d, ControllerChoice::Geometric(_), MissionChoice::Reference(_)) => {
            let flight = flight_3d(s).expect("a 3D geometric scenario is a closed-loop 3D flight");
            simulate_3d(&flight, &s.method)?
        }
        _ => {
            return Err(RunError::Unsupported(
                "this combination of model, controller and mission is not supported (the validator should have said so)".into(),
            ))
        }
    };
    Ok(traj)
}

/// The closed-loop 3D flight of a scenario with the 3D model, the geometric controller and a
/// reference; `None` for any other scenario.
pub fn flight_3d(s: &Scenario) -> Option<Flight3d> {
    match (&s.kind, &s.controller, &s.mission) {
        (ModelKind::Quad3d, ControllerChoice::Geometric(gains), MissionChoice::Reference(r)) => {
            let model = model3d(s);
            Some(Flight3d {
                controller: Geometric::new(&s.vehicle, &model, *gains),
                model,
                timing: s.timing,
                reference: r.clone(),
                x0: s.x0.clone(),
            })
        }
        _ => None,
    }
}

fn model3d(s: &Scenario) -> Quad3d {
    let mut m = Quad3d::new(&s.vehicle, s.g, s.layout, s.motor_dynamics, s.ground);
    m.drag = s.drag;
    m
}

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
    let traj = simulate_scenario(s)?;
    let figures = figures(s, &traj);
    let mat = mat_bytes(s, &traj)?;
    let csv_text = csv::to_csv(&traj);
    // Render everything before writing anything.
    let mut rendered: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for (stem, fig) in &figures {
        for f in &s.formats {
            let bytes = match f {
                crate::report::figure::Format::Png => fig.to_png()?,
                crate::report::figure::Format::Svg => fig.to_svg()?.into_bytes(),
            };
            rendered.push((out_dir.join(format!("{stem}.{}", f.extension())), bytes));
        }
    }
    rendered.push((out_dir.join(format!("{}.mat", s.name)), mat));
    rendered.push((
        out_dir.join(format!("{}.csv", s.name)),
        csv_text.into_bytes(),
    ));
    create_out_dir(out_dir)?;
    let mut files = Vec::new();
    for (path, bytes) in rendered {
        write_atomic(&path, &bytes)?;
        files.push(path);
    }
    Ok(RunReport { traj, files })
}

/// One panel with a curve per listed component.
fn panel(traj: &Trajectory, title: &str, y_label: &str, comps: &[(String, Vec<f64>)]) -> Panel {
    Panel {
        title: title.into(),
        x_label: "Time t [s]".into(),
        y_label: y_label.into(),
        series: comps
            .iter()
            .map(|(label, y)| Series {
                label: label.clone(),
                x: traj.t.clone(),
                y: y.clone(),
                style: Style::Line,
            })
            .collect(),
        vlines: Vec::new(),
    }
}

fn cols(traj: &Trajectory, idx: &[usize]) -> Vec<(String, Vec<f64>)> {
    idx.iter()
        .map(|&j| (traj.columns[j].label.to_string(), traj.column(j)))
        .collect()
}

fn figure(s: &Scenario, traj: &Trajectory, what: &str, panels: Vec<Panel>) -> Figure {
    let n = panels.len() as u32;
    Figure {
        title: format!("{}: {what} ({}, {})", s.name, s.vehicle.name, traj.method),
        panels,
        note: None,
        width: 1000,
        path3d: None,
        height: 160 + 380 * n,
    }
}

fn figures(s: &Scenario, traj: &Trajectory) -> Vec<(String, Figure)> {
    let name = &s.name;
    let mut out = Vec::new();
    let unit_of = |c: &Column| format!("[{}]", c.unit);
    let inputs = |out: &mut Vec<(String, Figure)>| {
        if !traj.input_columns.is_empty() {
            let k = traj.input_columns.len();
            let panels = traj
                .input_columns
                .iter()
                .enumerate()
                .map(|(j, c)| {
                    let y: Vec<f64> = traj.u.chunks(k).map(|u| u[j]).collect();
                    panel(traj, c.label, &c.axis_label(), &[(c.label.to_string(), y)])
                })
                .collect();
            out.push((format!("{name}_inputs"), figure(s, traj, "inputs", panels)));
        }
    };
    match s.kind {
        ModelKind::Quad1d => {
            out.push((
                format!("{name}_position"),
                figure(
                    s,
                    traj,
                    "height",
                    vec![panel(
                        traj,
                        "Height",
                        &traj.columns[0].axis_label(),
                        &cols(traj, &[0]),
                    )],
                ),
            ));
            out.push((
                format!("{name}_velocity"),
                figure(
                    s,
                    traj,
                    "vertical velocity",
                    vec![panel(
                        traj,
                        "Vertical velocity",
                        &traj.columns[1].axis_label(),
                        &cols(traj, &[1]),
                    )],
                ),
            ));
            inputs(&mut out);
        }
        ModelKind::Quad2d => {
            let pos = vec![
                panel(
                    traj,
                    "Position",
                    &format!("Position {}", unit_of(&traj.columns[0])),
                    &cols(traj, &[0, 1]),
                ),
                panel(
                    traj,
                    "Roll angle",
                    &traj.columns[2].axis_label(),
                    &cols(traj, &[2]),
                ),
            ];
            out.push((
                format!("{name}_position"),
                figure(s, traj, "position and attitude", pos),
            ));
            let vel = vec![
                panel(
                    traj,
                    "Velocity",
                    &format!("Velocity {}", unit_of(&traj.columns[3])),
                    &cols(traj, &[3, 4]),
                ),
                panel(
                    traj,
                    "Roll rate",
                    &traj.columns[5].axis_label(),
                    &cols(traj, &[5]),
                ),
            ];
            out.push((
                format!("{name}_velocity"),
                figure(s, traj, "velocities", vel),
            ));
            out.push((
                format!("{name}_path"),
                path_figure(
                    s,
                    traj,
                    0,
                    1,
                    "Lateral position y [m]",
                    "Height z [m]",
                    None,
                ),
            ));
            inputs(&mut out);
        }
        ModelKind::Quad3d => {
            out.push((
                format!("{name}_position"),
                figure(
                    s,
                    traj,
                    "position",
                    vec![panel(
                        traj,
                        "Position",
                        "Position [m]",
                        &cols(traj, &[0, 1, 2]),
                    )],
                ),
            ));
            out.push((
                format!("{name}_velocity"),
                figure(
                    s,
                    traj,
                    "velocity",
                    vec![panel(
                        traj,
                        "Velocity (world frame)",
                        "Velocity [m/s]",
                        &cols(traj, &[3, 4, 5]),
                    )],
                ),
            ));
            let n = traj.dim();
            let angles: Vec<[f64; 3]> = traj
                .x
                .chunks(n)
                .map(|x| Quad3d::euler_angles(x).map(f64::to_degrees))
                .collect();
            let att: Vec<(String, Vec<f64>)> = ["Roll φ", "Pitch θ", "Yaw ψ"]
                .iter()
                .enumerate()
                .map(|(j, l)| (l.to_string(), angles.iter().map(|a| a[j]).collect()))
                .collect();
            out.push((
                format!("{name}_attitude"),
                figure(
                    s,
                    traj,
                    "attitude",
                    vec![panel(
                        traj,
                        "Attitude (Z-Y-X Euler angles)",
                        "Angle [deg]",
                        &att,
                    )],
                ),
            ));
            out.push((
                format!("{name}_rates"),
                figure(
                    s,
                    traj,
                    "body rates",
                    vec![panel(
                        traj,
                        "Body rates",
                        "Rate [rad/s]",
                        &cols(traj, &[10, 11, 12]),
                    )],
                ),
            ));
            let k = traj.input_columns.len();
            let mut motors: Vec<Panel> = Vec::new();
            let mut cmd: Vec<(String, Vec<f64>)> = (0..k)
                .map(|j| {
                    (
                        traj.input_columns[j].label.to_string(),
                        traj.u.chunks(k).map(|u| u[j]).collect(),
                    )
                })
                .collect();
            if n == 17 {
                motors.push(panel(
                    traj,
                    "Commanded motor speeds",
                    "Motor speed [rad/s]",
                    &cmd,
                ));
                motors.push(panel(
                    traj,
                    "Actual motor speeds (first-order lag)",
                    "Motor speed [rad/s]",
                    &cols(traj, &[13, 14, 15, 16]),
                ));
            } else {
                for c in &mut cmd {
                    c.0 = c.0.replace("Commanded", "");
                }
                motors.push(panel(
                    traj,
                    "Motor speeds (commanded = actual: no motor dynamics)",
                    "Motor speed [rad/s]",
                    &cmd,
                ));
            }
            out.push((
                format!("{name}_motors"),
                figure(s, traj, "motor speeds", motors),
            ));
            out.push((
                format!("{name}_path"),
                path_figure(
                    s,
                    traj,
                    0,
                    1,
                    "Position x [m]",
                    "Position y [m]",
                    Some((2, "Height z [m]")),
                ),
            ));
        }
    }
    out
}

/// The path: a top view (i against j) and, for 3D, a side view (height against i).
fn path_figure(
    s: &Scenario,
    traj: &Trajectory,
    i: usize,
    j: usize,
    xl: &str,
    yl: &str,
    side: Option<(usize, &str)>,
) -> Figure {
    let path = |a: usize, b: usize, title: &str, xl: &str, yl: &str| Panel {
        title: title.into(),
        x_label: xl.into(),
        y_label: yl.into(),
        series: vec![Series {
            label: "path".into(),
            x: traj.column(a),
            y: traj.column(b),
            style: Style::Line,
        }],
        vlines: Vec::new(),
    };
    let mut panels = vec![path(
        i,
        j,
        if side.is_some() {
            "Top view"
        } else {
            "Path in the y–z plane"
        },
        xl,
        yl,
    )];
    let mut path3d = None;
    if let Some((k, zl)) = side {
        panels.push(path(i, k, "Side view", xl, zl));
        let n = traj.dim();
        path3d = Some(Path3d {
            title: "3D view, z up [m]".into(),
            points: traj.x.chunks(n).map(|x| [x[i], x[j], x[k]]).collect(),
            label: "path".into(),
        });
    }
    let mut f = figure(s, traj, "flight path", panels);
    if path3d.is_some() {
        f.height += 560;
    }
    f.path3d = path3d;
    f
}

fn mat_bytes(s: &Scenario, traj: &Trajectory) -> Result<Vec<u8>, MatError> {
    let (n, d) = (traj.len(), traj.dim());
    let mut m = MatFile::new(&format!("quadsim run {}", s.name));
    m.push("t", MatValue::column(&traj.t));
    m.push(
        "x",
        MatValue::Double {
            rows: n,
            cols: d,
            data: traj.x_column_major(),
        },
    );
    if !traj.input_columns.is_empty() {
        let k = traj.input_columns.len();
        m.push(
            "u",
            MatValue::Double {
                rows: n,
                cols: k,
                data: (0..k)
                    .flat_map(|j| traj.u.iter().skip(j).step_by(k).copied())
                    .collect(),
            },
        );
    }
    let names = |c: &[Column]| c.iter().map(|c| c.header()).collect::<Vec<_>>().join(", ");
    let v = &s.vehicle;
    m.push(
        "params",
        MatValue::Struct(vec![
            ("name".into(), MatValue::text(&s.name)),
            (
                "model".into(),
                MatValue::text(match s.kind {
                    ModelKind::Quad1d => "1D",
                    ModelKind::Quad2d => "2D",
                    ModelKind::Quad3d => "3D",
                }),
            ),
            ("method".into(), MatValue::text(&traj.method)),
            (
                "controller".into(),
                MatValue::text(match &s.controller {
                    ControllerChoice::None => "none",
                    ControllerChoice::Altitude { .. } => "altitude",
                    ControllerChoice::Planar(_) => "planar",
                    ControllerChoice::Geometric(_) => "geometric",
                }),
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
        ]),
    );
    m.to_bytes()
}
