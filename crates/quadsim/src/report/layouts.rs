//! Figure layouts built from a [`Trajectory`]: the scenario runs' figures per model, and a
//! generic layout for any model (one panel per unit).

use super::figure::{Figure, Marker, Panel, Path3d, Series, Style};
use crate::model::quad3d::{self, Quad3d};
use crate::model::{Column, ModelKind};
use crate::trajectory::Trajectory;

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
        ..Panel::default()
    }
}

fn cols(traj: &Trajectory, idx: &[usize]) -> Vec<(String, Vec<f64>)> {
    idx.iter()
        .map(|&j| (traj.columns[j].label.to_string(), traj.column(j)))
        .collect()
}

/// What a figure's title names: the run, the vehicle.
#[derive(Debug, Clone, Copy)]
pub struct Titles<'a> {
    /// The run's name.
    pub name: &'a str,
    /// The vehicle's name.
    pub vehicle: &'a str,
}

fn figure(s: Titles<'_>, traj: &Trajectory, what: &str, panels: Vec<Panel>) -> Figure {
    let n = panels.len() as u32;
    Figure {
        title: format!("{}: {what} ({}, {})", s.name, s.vehicle, traj.method),
        panels,
        note: None,
        width: 1000,
        path3d: None,
        height: 160 + 380 * n,
    }
}

/// The figures of a scenario run of a `kind` model, named `NAME_position`, `NAME_velocity` and
/// per model `NAME_inputs` (1D and 2D), `NAME_path` (2D and 3D), `NAME_attitude`,
/// `NAME_rates` and `NAME_motors` (3D).
pub fn scenario(s: Titles<'_>, kind: ModelKind, traj: &Trajectory) -> Vec<(String, Figure)> {
    scenario_with(s, kind, traj, &Desired::default())
}

/// [`scenario`]'s figures with the desired path drawn in the path figures.
pub fn scenario_with(
    s: Titles<'_>,
    kind: ModelKind,
    traj: &Trajectory,
    desired: &Desired,
) -> Vec<(String, Figure)> {
    let name = s.name;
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
    match kind {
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
                    (0, 1),
                    ("Lateral position y [m]", "Height z [m]"),
                    None,
                    [1, 2, 2],
                    desired,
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
                        &cols(traj, &quad3d::VEL.collect::<Vec<_>>()),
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
                        &cols(traj, &quad3d::RATES.collect::<Vec<_>>()),
                    )],
                ),
            ));
            let k = traj.input_columns.len();
            let mut motors: Vec<Panel> = Vec::new();
            // A 3D controller records the commanded motor speeds first; what follows (the
            // Crazyflie PID's PWM and setpoints) is in the CSV and MAT-file, not this figure.
            let mut cmd: Vec<(String, Vec<f64>)> = (0..k.min(quad3d::INPUTS.len()))
                .map(|j| {
                    (
                        traj.input_columns[j].label.to_string(),
                        traj.u.chunks(k).map(|u| u[j]).collect(),
                    )
                })
                .collect();
            if n == quad3d::FULL_DIM {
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
                    &cols(traj, &quad3d::MOTORS.collect::<Vec<_>>()),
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
                    (0, 1),
                    ("Position x [m]", "Position y [m]"),
                    Some((2, "Height z [m]")),
                    [0, 1, 2],
                    desired,
                ),
            ));
        }
    }
    out
}

/// What a flight was asked to fly, drawn beside its flown path in the path figures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Desired {
    /// The desired path [m, world x, y, z]: the reference curve, or the start and the
    /// waypoints in turn (empty: none).
    pub path: Vec<[f64; 3]>,
    /// The waypoints [m, world] (empty: none).
    pub waypoints: Vec<[f64; 3]>,
}

impl Desired {
    /// The desired path of `reference` flown from `start` [m, world]: the waypoints joined in
    /// turn from the start, or the circle or figure-eight sampled along one lap (or its whole
    /// duration, if shorter); nothing for an open-loop flight.
    pub fn of(reference: &crate::reference::Reference, start: [f64; 3]) -> Desired {
        use crate::reference::Reference;
        match reference {
            Reference::Waypoints(w) => {
                let waypoints: Vec<[f64; 3]> = w.iter().map(|w| w.pos).collect();
                let mut path = vec![start];
                path.extend(&waypoints);
                Desired { path, waypoints }
            }
            Reference::Open { .. } => Desired::default(),
            r => {
                // One lap is the whole curve (more would draw it over itself).
                let lap = match r {
                    Reference::Circle { period, .. } | Reference::FigureEight { period, .. } => {
                        *period
                    }
                    _ => f64::INFINITY,
                };
                let (n, tf) = (720, r.duration().min(lap));
                Desired {
                    path: (0..=n)
                        .map(|k| r.at(tf * k as f64 / n as f64).pos)
                        .collect(),
                    waypoints: Vec::new(),
                }
            }
        }
    }
}

/// The least span of a path figure's vertical axis [m]: half a metre, or a quarter of the
/// horizontal extent if that is more, so that a hover's millimetre wobble is drawn as one.
fn min_vertical_span(horizontal: f64) -> f64 {
    0.5f64.max(0.25 * horizontal)
}

/// The finite range of `v`: (lo, hi), or `None`.
fn extent(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    v.filter(|v| v.is_finite()).fold(None, |r, v| match r {
        None => Some((v, v)),
        Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
    })
}

/// The path figure: a top view of column `i` against column `j` at one scale (the y–z plane
/// for 2D) and, for 3D (`side`: column k), a side view (height against column `i`) whose
/// height axis spans at least [`min_vertical_span`] with the true range in its title, and a
/// 3D view; each with the desired path, the waypoints, the start and the end. `world` maps
/// columns i, j (and k) to world axes (x 0, y 1, z 2) for `desired`.
#[allow(clippy::too_many_arguments)]
fn path_figure(
    s: Titles<'_>,
    traj: &Trajectory,
    (i, j): (usize, usize),
    (xl, yl): (&str, &str),
    side: Option<(usize, &str)>,
    world: [usize; 3],
    desired: &Desired,
) -> Figure {
    // Each drawn column read once (the others stay empty).
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); traj.dim()];
    for a in [i, j].into_iter().chain(side.map(|(k, _)| k)) {
        cols[a] = traj.column(a);
    }
    let ends = |c: &[f64]| {
        (
            c.first().copied().unwrap_or(f64::NAN),
            c.last().copied().unwrap_or(f64::NAN),
        )
    };
    let point = |label: &str, x: f64, y: f64, marker: Marker| Series {
        label: label.into(),
        x: vec![x],
        y: vec![y],
        style: Style::Points(marker),
    };
    // The flown path, the desired path, the waypoints, the start and the end, of columns a
    // (abscissa) and b (ordinate); wa, wb their world axes.
    let series = |(a, wa): (usize, usize), (b, wb): (usize, usize)| {
        let mut v = vec![Series {
            label: "flown path".into(),
            x: cols[a].clone(),
            y: cols[b].clone(),
            style: Style::Line,
        }];
        if !desired.path.is_empty() {
            v.push(Series {
                label: "desired path".into(),
                x: desired.path.iter().map(|p| p[wa]).collect(),
                y: desired.path.iter().map(|p| p[wb]).collect(),
                style: Style::Dashed,
            });
        }
        if !desired.waypoints.is_empty() {
            v.push(Series {
                label: "waypoints".into(),
                x: desired.waypoints.iter().map(|p| p[wa]).collect(),
                y: desired.waypoints.iter().map(|p| p[wb]).collect(),
                style: Style::Points(Marker::Triangle),
            });
        }
        let ((a0, a1), (b0, b1)) = (ends(&cols[a]), ends(&cols[b]));
        v.push(point("start", a0, b0, Marker::Circle));
        v.push(point("end", a1, b1, Marker::Square));
        v
    };
    let mut panels = vec![Panel {
        title: if side.is_some() {
            "Top view (x and y at one scale)".into()
        } else {
            "Path in the y–z plane (y and z at one scale)".into()
        },
        x_label: xl.into(),
        y_label: yl.into(),
        series: series((i, world[0]), (j, world[1])),
        equal_aspect: true,
        weight: 1.5,
        ..Panel::default()
    }];
    let mut path3d = None;
    if let Some((k, zl)) = side {
        let horizontal = [i, j]
            .iter()
            .filter_map(|&a| extent(cols[a].iter().copied()).map(|(lo, hi)| hi - lo))
            .fold(0.0, f64::max);
        let min_span = min_vertical_span(horizontal);
        let title = match extent(cols[k].iter().copied()) {
            Some((lo, hi)) => format!("Side view (height z from {lo:.3} to {hi:.3} m)"),
            None => "Side view".into(),
        };
        panels.push(Panel {
            title,
            x_label: xl.into(),
            y_label: zl.into(),
            series: series((i, world[0]), (k, world[2])),
            min_y_span: min_span,
            weight: 0.9,
            ..Panel::default()
        });
        let n = traj.dim();
        path3d = Some(Path3d {
            title: "3D view, z up".into(),
            points: traj.x.chunks(n).map(|x| [x[i], x[j], x[k]]).collect(),
            label: "flown path".into(),
            desired: desired.path.clone(),
            waypoints: desired.waypoints.clone(),
            min_z_span: min_span,
            weight: 1.6,
        });
    }
    let mut f = figure(s, traj, "flight path", panels);
    f.height = if path3d.is_some() { 2200 } else { 160 + 640 };
    f.path3d = path3d;
    f
}

/// A layout for any trajectory: its states in one figure with a panel per unit (components of
/// the same unit share a panel, in state order), and its recorded inputs likewise in a second
/// figure; named `NAME_states` and `NAME_inputs`.
pub fn generic(s: Titles<'_>, traj: &Trajectory) -> Vec<(String, Figure)> {
    let by_unit = |columns: &[Column], values: &dyn Fn(usize) -> Vec<f64>| {
        let mut units: Vec<&str> = Vec::new();
        for c in columns {
            if !units.contains(&c.unit) {
                units.push(c.unit);
            }
        }
        units
            .iter()
            .map(|u| {
                let group: Vec<(usize, &Column)> = columns
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| c.unit == *u)
                    .collect();
                let comps: Vec<(String, Vec<f64>)> = group
                    .iter()
                    .map(|(j, c)| (c.label.to_string(), values(*j)))
                    .collect();
                let join = |f: fn(&Column) -> &str| {
                    group
                        .iter()
                        .map(|(_, c)| f(c))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                let (title, y_label) = match group.as_slice() {
                    [(_, c)] => (c.label.to_string(), c.axis_label()),
                    _ => (join(|c| c.label), format!("{} [{u}]", join(|c| c.name))),
                };
                panel(traj, &title, &y_label, &comps)
            })
            .collect::<Vec<_>>()
    };
    let mut out = vec![(
        format!("{}_states", s.name),
        figure(
            s,
            traj,
            "states",
            by_unit(&traj.columns, &|j| traj.column(j)),
        ),
    )];
    if !traj.input_columns.is_empty() {
        let k = traj.input_columns.len();
        let input = |j: usize| traj.u.chunks(k).map(|u| u[j]).collect();
        out.push((
            format!("{}_inputs", s.name),
            figure(s, traj, "inputs", by_unit(&traj.input_columns, &input)),
        ));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Reference, Waypoint};

    #[test]
    fn the_desired_path_of_each_mission() {
        // Waypoints: from the start through each in turn, and each marked.
        let w = |pos: [f64; 3]| Waypoint {
            pos,
            yaw: 0.0,
            hold: 2.0,
        };
        let r = Reference::Waypoints(vec![w([0.0, 0.0, 1.0]), w([1.0, 0.0, 1.0])]);
        let d = Desired::of(&r, [0.0, 0.0, 0.0]);
        assert_eq!(d.path, vec![[0.0; 3], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]);
        assert_eq!(d.waypoints, vec![[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]);
        // A circle of radius 2 about (1, 1, 3) flown 2.5 times: every point 2 m from the
        // centre at height 3, one lap (closed, and not drawn over itself), no waypoints.
        let c = Reference::Circle {
            center: [1.0, 1.0, 3.0],
            radius: 2.0,
            period: 4.0,
            duration: 10.0,
        };
        let d = Desired::of(&c, [0.0; 3]);
        assert!(d.waypoints.is_empty() && d.path.len() > 100);
        for p in &d.path {
            let r = ((p[0] - 1.0).powi(2) + (p[1] - 1.0).powi(2)).sqrt();
            assert!((r - 2.0).abs() < 1e-12 && p[2] == 3.0, "{p:?}");
        }
        let (a, b) = (d.path[0], d.path[d.path.len() - 1]);
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        let near_start = d.path.iter().filter(|p| (p[0] - a[0]).abs() < 1e-9).count();
        assert_eq!(near_start, 2, "one lap: the start and the closing point");
        // Open loop: nothing.
        let o = Reference::Open {
            durations: vec![1.0],
        };
        assert_eq!(Desired::of(&o, [0.0; 3]), Desired::default());
    }

    #[test]
    fn path_figures_draw_the_desired_path_beside_the_flown_one() {
        // A hover trajectory of the 3D model: x, y, z wobbling by a millimetre about (0, 0, 1).
        use crate::model::Dynamics;
        let v = crate::model::Vehicle::crazyflie();
        let m = Quad3d::new(&v, crate::model::G, crate::model::Layout::X, true);
        let n = m.dim();
        let t: Vec<f64> = (0..=100)
            .map(|k| std::f64::consts::TAU * 0.01 * f64::from(k))
            .collect();
        let mut x = Vec::new();
        for &t in &t {
            let mut s = m.rest_state([1e-3 * t.sin(), 0.0, 1.0 + 1e-3 * t.cos()], 0.0);
            s.truncate(n);
            x.extend(s);
        }
        let traj = Trajectory {
            method: "RK4".into(),
            method_key: "rk4",
            t,
            x,
            columns: m.states().to_vec(),
            u: Vec::new(),
            input_columns: Vec::new(),
            function_evaluations: 0,
            streams: Vec::new(),
        };
        let r = Reference::Waypoints(vec![Waypoint {
            pos: [0.0, 0.0, 1.0],
            yaw: 0.0,
            hold: 1.0,
        }]);
        let d = Desired::of(&r, [0.0, 0.0, 1.0]);
        let titles = Titles {
            name: "hover",
            vehicle: "crazyflie",
        };
        let figs = scenario_with(titles, ModelKind::Quad3d, &traj, &d);
        let (_, f) = figs.iter().find(|(n, _)| n == "hover_path").unwrap();
        let top = &f.panels[0];
        assert!(top.equal_aspect);
        let labels: Vec<&str> = top.series.iter().map(|s| s.label.as_str()).collect();
        assert_eq!(
            labels,
            ["flown path", "desired path", "waypoints", "start", "end"]
        );
        let side = &f.panels[1];
        // The side view's height axis spans at least half a metre, and its title gives the
        // true range (0.999 to 1.001 m).
        assert!(side.min_y_span >= 0.5);
        assert!(side.title.contains("0.999 to 1.001 m"), "{}", side.title);
        let p3 = f.path3d.as_ref().unwrap();
        assert_eq!(p3.desired, d.path);
        assert_eq!(p3.waypoints, d.waypoints);
        // Drawn: the SVG names every entry, its tick labels carry no axis-name prefix.
        let svg = f.to_svg().unwrap();
        for l in [
            "desired path",
            "waypoints",
            "start",
            "end",
            "x [m]",
            "z [m]",
        ] {
            assert!(svg.contains(l), "{l}");
        }
        assert!(!svg.contains(">z 1.0") && !svg.contains(">x 0"));
    }
}
