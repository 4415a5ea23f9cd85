//! A flight as a scene to replay: the vehicle's pose and rotor thrusts at any time, resampled
//! on a uniform clock, with what it was asked to fly. The animated GIF (`report::animate`) and
//! the interactive replay page ([`page`]) are both drawn from a [`Scene`].
//!
//! The replay page is one self-contained HTML file: the template `report/replay.html`, the
//! vendored uPlot library (`assets/uplot/`, MIT, its licence beside it) and the scene's data
//! as JSON, all inline. It loads nothing from anywhere, so it works from a USB stick.

use serde::Serialize;

use super::layouts::Desired;
use crate::model::{ModelKind, Vehicle};
use crate::trajectory::Trajectory;

/// Why a flight cannot be replayed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The model has no attitude to show (the 1D model).
    #[error("the {0} model has no attitude to animate: animations are for the 2D and 3D models")]
    Model(&'static str),
    /// The trajectory lacks a column the scene needs.
    #[error("the trajectory has no column `{0}`")]
    Column(&'static str),
    /// The trajectory has fewer than two rows, or a non-finite value.
    #[error("the trajectory has {0}")]
    Rows(String),
}

/// One moment of a flight: where the vehicle is, how it is turned and what its rotors push.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Time [s].
    pub t: f64,
    /// Position of the centre of mass [m, world x, y, z; z up].
    pub pos: [f64; 3],
    /// Attitude, body → world, unit quaternion (w, x, y, z).
    pub q: [f64; 4],
    /// Thrust of each rotor [N], in the order of [`Scene::rotors`] (empty: unknown).
    pub thrust: Vec<f64>,
}

impl Pose {
    /// Body vector `v` turned into the world frame.
    pub fn to_world(&self, v: [f64; 3]) -> [f64; 3] {
        rotate(self.q, v)
    }
}

/// A time series drawn in the replay page's plots.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    /// Its name in the legend ("roll φ", "ω1").
    pub name: String,
    /// One value per row of [`Scene::t`].
    pub values: Vec<f64>,
}

/// A flight resampled for replay.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// The scenario's name.
    pub title: String,
    /// What flew and how ("Crazyflie 2.x · 3D · ode45 · geometric SE(3)").
    pub subtitle: String,
    /// 2D (motion in the y–z plane, x = 0) or 3D.
    pub kind: ModelKind,
    /// The vehicle's name.
    pub vehicle: String,
    /// Arm length [m].
    pub arm: f64,
    /// Rotor radius [m].
    pub rotor_radius: f64,
    /// Body-frame (x, y) of each rotor [m] (2D: the +y and the −y rotor pair).
    pub rotors: Vec<[f64; 2]>,
    /// The thrust of one rotor in hover [N] (m·g over the rotor count), to scale arrows.
    pub hover_thrust: f64,
    /// Uniform times [s], from the flight's first to its last.
    pub t: Vec<f64>,
    /// The pose at each time.
    pub poses: Vec<Pose>,
    /// What the flight was asked to fly.
    pub desired: Desired,
    /// Plotted: roll, pitch, yaw [deg] (2D: roll only).
    pub attitude: Vec<Series>,
    /// Plotted: the rotors' speeds (3D, [rad/s]) or thrusts (2D, [N]): label, unit, series.
    pub rotor_plot: (String, String, Vec<Series>),
}

/// The most rows a scene holds, whatever the flight's length (the page's data stays below a
/// megabyte).
pub const MAX_ROWS: usize = 3000;
/// The rate a scene is sampled at when the flight is short enough [Hz].
pub const RATE_HZ: f64 = 50.0;

impl Scene {
    /// The scene of `traj`, a flight of `vehicle` under gravity `g` [m/s²] by a model of
    /// `kind` with rotors at `rotors` (3D: body x, y of rotors 1–4 [m]; ignored in 2D),
    /// resampled at [`RATE_HZ`] (at most [`MAX_ROWS`] rows) by linear interpolation
    /// (normalised for the quaternion).
    pub fn new(
        (title, subtitle): (&str, &str),
        kind: ModelKind,
        traj: &Trajectory,
        desired: &Desired,
        vehicle: &Vehicle,
        (rotors, g): ([[f64; 2]; 4], f64),
    ) -> Result<Scene, SceneError> {
        let rows = Rows::of(kind, traj, vehicle)?;
        let (t0, t1) = (traj.t[0], traj.t[traj.len() - 1]);
        let n = (((t1 - t0) * RATE_HZ).ceil() as usize + 1).clamp(2, MAX_ROWS);
        let t: Vec<f64> = (0..n)
            .map(|i| t0 + (t1 - t0) * i as f64 / (n - 1) as f64)
            .collect();
        let poses: Vec<Pose> = t.iter().map(|&ti| rows.at(traj, ti)).collect();
        let rotors = match kind {
            ModelKind::Quad2d => vec![[0.0, vehicle.arm], [0.0, -vehicle.arm]],
            _ => rotors.to_vec(),
        };
        let deg = |v: f64| v.to_degrees();
        let euler: Vec<[f64; 3]> = poses.iter().map(|p| euler_zyx(p.q)).collect();
        let names = ["roll φ", "pitch θ", "yaw ψ"];
        let n_angles = if kind == ModelKind::Quad2d { 1 } else { 3 };
        let attitude = (0..n_angles)
            .map(|k| Series {
                name: names[k].into(),
                values: euler.iter().map(|e| deg(e[k])).collect(),
            })
            .collect();
        let rotor_plot = rows.plot(&poses);
        Ok(Scene {
            title: title.into(),
            subtitle: subtitle.into(),
            kind,
            vehicle: vehicle.name.clone(),
            arm: vehicle.arm,
            rotor_radius: vehicle.rotor_radius,
            rotors,
            // Four motors in both models (the planar one has two per side).
            hover_thrust: vehicle.mass * g / 4.0,
            t,
            poses,
            desired: desired.clone(),
            attitude,
            rotor_plot,
        })
    }

    /// The flight's duration [s].
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1] - self.t[0]
    }

    /// The pose at time `t` [s] (clamped to the flight), interpolated between the scene's rows.
    pub fn pose_at(&self, t: f64) -> Pose {
        let (t0, t1) = (self.t[0], self.t[self.t.len() - 1]);
        let t = t.clamp(t0, t1);
        let k = self
            .t
            .partition_point(|&ti| ti <= t)
            .clamp(1, self.t.len() - 1);
        let (a, b) = (&self.poses[k - 1], &self.poses[k]);
        let s = (t - a.t) / (b.t - a.t);
        mix(a, b, s, t)
    }

    /// The flown path up to time `t` [s]: the scene's rows before it, then the pose at `t`.
    pub fn trail(&self, t: f64) -> Vec<[f64; 3]> {
        let k = self.t.partition_point(|&ti| ti < t);
        let mut out: Vec<[f64; 3]> = self.poses[..k].iter().map(|p| p.pos).collect();
        out.push(self.pose_at(t).pos);
        out
    }
}

/// Where a trajectory keeps what a scene reads.
struct Rows {
    kind: ModelKind,
    /// Column of x (3D) or y (2D).
    pos: usize,
    /// Thrust source: state motor speeds, commanded speeds (inputs), or 2D per-motor thrusts
    /// (inputs).
    thrust: Thrust,
    k_f: f64,
}

enum Thrust {
    /// k_f·ω² of states from this column on.
    StateSpeeds(usize),
    /// k_f·ω² of inputs from this column on.
    InputSpeeds(usize),
    /// Inputs F_plus, F_minus [N per motor] at these columns.
    Planar(usize, usize),
    /// Not recorded.
    None,
}

impl Rows {
    fn of(kind: ModelKind, traj: &Trajectory, vehicle: &Vehicle) -> Result<Rows, SceneError> {
        if kind == ModelKind::Quad1d {
            return Err(SceneError::Model(kind.label()));
        }
        if traj.len() < 2 {
            return Err(SceneError::Rows(format!("{} row(s)", traj.len())));
        }
        if let Some(i) = traj.x.iter().chain(&traj.u).position(|v| !v.is_finite()) {
            return Err(SceneError::Rows(format!("a non-finite value (entry {i})")));
        }
        let col = |name: &'static str| traj.column_index(name).ok_or(SceneError::Column(name));
        let input = |name: &str| traj.input_columns.iter().position(|c| c.name == name);
        let (pos, thrust) = match kind {
            ModelKind::Quad2d => {
                let thrust = match (input("F_plus"), input("F_minus")) {
                    (Some(a), Some(b)) => Thrust::Planar(a, b),
                    _ => Thrust::None,
                };
                (col("y")?, thrust)
            }
            _ => {
                for name in ["qw", "qx", "qy", "qz"] {
                    col(name)?;
                }
                let thrust = match (traj.column_index("w1"), input("w1_cmd")) {
                    (Some(j), _) => Thrust::StateSpeeds(j),
                    (None, Some(j)) => Thrust::InputSpeeds(j),
                    _ => Thrust::None,
                };
                (col("x")?, thrust)
            }
        };
        Ok(Rows {
            kind,
            pos,
            thrust,
            k_f: vehicle.k_f,
        })
    }

    /// Row `i`'s pose.
    fn pose(&self, traj: &Trajectory, i: usize) -> Pose {
        let x = traj.row(i);
        let u = traj.input(i);
        let (pos, q) = match self.kind {
            ModelKind::Quad2d => {
                // State [y, z, φ, …]; roll φ about body x.
                let (y, z, phi) = (x[self.pos], x[self.pos + 1], x[self.pos + 2]);
                let h = 0.5 * phi;
                ([0.0, y, z], [h.cos(), h.sin(), 0.0, 0.0])
            }
            _ => {
                let p = &x[self.pos..self.pos + 3];
                let q = &x[self.pos + 6..self.pos + 10];
                ([p[0], p[1], p[2]], normalise([q[0], q[1], q[2], q[3]]))
            }
        };
        let thrust = match self.thrust {
            Thrust::StateSpeeds(j) => x[j..j + 4].iter().map(|w| self.k_f * w * w).collect(),
            Thrust::InputSpeeds(j) if !u.is_empty() => {
                u[j..j + 4].iter().map(|w| self.k_f * w * w).collect()
            }
            Thrust::Planar(a, b) if !u.is_empty() => vec![u[a], u[b]],
            _ => Vec::new(),
        };
        Pose {
            t: traj.t[i],
            pos,
            q,
            thrust,
        }
    }

    /// The pose at time `t`, interpolated between the trajectory's rows.
    fn at(&self, traj: &Trajectory, t: f64) -> Pose {
        let k = traj
            .t
            .partition_point(|&ti| ti <= t)
            .clamp(1, traj.len() - 1);
        let (a, b) = (self.pose(traj, k - 1), self.pose(traj, k));
        mix(&a, &b, (t - a.t) / (b.t - a.t), t)
    }

    /// The rotor plot: its label, unit and series (3D: speeds ω1..ω4 [rad/s] from √(F/k_f);
    /// 2D: the per-motor thrusts of each side [N]).
    fn plot(&self, poses: &[Pose]) -> (String, String, Vec<Series>) {
        let column = |k: usize, f: &dyn Fn(f64) -> f64| -> Vec<f64> {
            poses
                .iter()
                .map(|p| p.thrust.get(k).map_or(f64::NAN, |&v| f(v)))
                .collect()
        };
        match (self.kind, &self.thrust) {
            (_, Thrust::None) => ("Rotors (not recorded)".into(), "".into(), Vec::new()),
            (ModelKind::Quad2d, _) => (
                "Thrust per motor".into(),
                "N".into(),
                ["F+ (y > 0 side)", "F− (y < 0 side)"]
                    .iter()
                    .enumerate()
                    .map(|(k, name)| Series {
                        name: (*name).into(),
                        values: column(k, &|v| v),
                    })
                    .collect(),
            ),
            (_, source) => {
                let label = match source {
                    Thrust::InputSpeeds(_) => "Commanded motor speed",
                    _ => "Motor speed",
                };
                let k_f = self.k_f;
                (
                    label.into(),
                    "rad/s".into(),
                    (0..4)
                        .map(|k| Series {
                            name: format!("ω{}", k + 1),
                            values: column(k, &|v| (v / k_f).sqrt()),
                        })
                        .collect(),
                )
            }
        }
    }
}

/// The pose a fraction `s` of the way from `a` to `b`, at time `t`: positions and thrusts
/// linear, the attitude by normalised linear interpolation (the shorter way round).
fn mix(a: &Pose, b: &Pose, s: f64, t: f64) -> Pose {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let lerp = |x: f64, y: f64| x + (y - x) * s;
    let sign = if dot4(a.q, b.q) < 0.0 { -1.0 } else { 1.0 };
    let q = normalise(std::array::from_fn(|k| lerp(a.q[k], sign * b.q[k])));
    let thrust = if a.thrust.len() == b.thrust.len() {
        a.thrust
            .iter()
            .zip(&b.thrust)
            .map(|(&x, &y)| lerp(x, y))
            .collect()
    } else {
        a.thrust.clone()
    };
    Pose {
        t,
        pos: std::array::from_fn(|k| lerp(a.pos[k], b.pos[k])),
        q,
        thrust,
    }
}

fn dot4(a: [f64; 4], b: [f64; 4]) -> f64 {
    a.iter().zip(&b).map(|(x, y)| x * y).sum()
}

fn normalise(q: [f64; 4]) -> [f64; 4] {
    let n = dot4(q, q).sqrt();
    if n > 0.0 && n.is_finite() {
        q.map(|v| v / n)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// `v` rotated by the unit quaternion `q` (w, x, y, z), body → world: the 3D model's rotation
/// matrix ([`crate::model::quad3d::rotation`]) times `v`.
pub fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let r = crate::model::quad3d::rotation(&q);
    std::array::from_fn(|i| r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2])
}

/// Roll, pitch, yaw [rad] (Z-Y-X Tait–Bryan angles) of the unit quaternion `q`, body → world,
/// as the 3D model gives them ([`crate::model::Quad3d::euler_angles`]).
pub fn euler_zyx(q: [f64; 4]) -> [f64; 3] {
    let mut x = [0.0; crate::model::quad3d::RIGID_DIM];
    x[crate::model::quad3d::QUAT].copy_from_slice(&q);
    crate::model::Quad3d::euler_angles(&x)
}

/// The template of the replay page.
const TEMPLATE: &str = include_str!("replay.html");
/// uPlot 1.6.32 (MIT), vendored: `assets/uplot/README.md`.
const UPLOT_JS: &str = include_str!("../../assets/uplot/uPlot.iife.min.js");
/// uPlot's stylesheet.
const UPLOT_CSS: &str = include_str!("../../assets/uplot/uPlot.min.css");

/// The scene as the page's data (`QS` in `replay.html`), column-wise.
#[derive(Serialize)]
struct Data<'a> {
    title: &'a str,
    subtitle: &'a str,
    kind: &'static str,
    t: Vec<f64>,
    pos: Xyz,
    quat: Quat,
    attitude: Plot<'a>,
    rotors: Plot<'a>,
    thrust: ThrustData,
    vehicle: VehicleData<'a>,
    desired: Vec<[f64; 3]>,
    waypoints: Vec<[f64; 3]>,
}

#[derive(Serialize)]
struct Xyz {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

#[derive(Serialize)]
struct Quat {
    w: Vec<f64>,
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

#[derive(Serialize)]
struct Plot<'a> {
    label: &'a str,
    unit: &'a str,
    series: Vec<Series>,
}

#[derive(Serialize)]
struct ThrustData {
    unit: &'static str,
    hover: f64,
    values: Vec<Vec<f64>>,
}

#[derive(Serialize)]
struct VehicleData<'a> {
    name: &'a str,
    arm: f64,
    rotor_radius: f64,
    rotors: &'a [[f64; 2]],
}

/// `v` to six significant digits (the page draws and prints no finer; the data stays small).
fn r6(v: f64) -> f64 {
    if !v.is_finite() || v.abs() < 1e-12 {
        return if v.is_finite() { 0.0 } else { f64::NAN };
    }
    format!("{v:.5e}").parse().unwrap_or(v)
}

fn r6s(v: impl Iterator<Item = f64>) -> Vec<f64> {
    v.map(r6).collect()
}

/// The replay page of `scene`: one HTML file with its scripts, styles and data inline.
pub fn page(scene: &Scene) -> String {
    let p = &scene.poses;
    let col = |f: &dyn Fn(&Pose) -> f64| r6s(p.iter().map(f));
    let series = |s: &[Series]| -> Vec<Series> {
        s.iter()
            .map(|s| Series {
                name: s.name.clone(),
                values: r6s(s.values.iter().copied()),
            })
            .collect()
    };
    let (rotor_label, rotor_unit, rotor_series) = &scene.rotor_plot;
    let n_thrust = p.first().map_or(0, |p| p.thrust.len());
    let data = Data {
        title: &scene.title,
        subtitle: &scene.subtitle,
        kind: match scene.kind {
            ModelKind::Quad2d => "2d",
            _ => "3d",
        },
        t: r6s(scene.t.iter().copied()),
        pos: Xyz {
            x: col(&|p| p.pos[0]),
            y: col(&|p| p.pos[1]),
            z: col(&|p| p.pos[2]),
        },
        quat: Quat {
            w: col(&|p| p.q[0]),
            x: col(&|p| p.q[1]),
            y: col(&|p| p.q[2]),
            z: col(&|p| p.q[3]),
        },
        attitude: Plot {
            label: "Attitude",
            unit: "deg",
            series: series(&scene.attitude),
        },
        rotors: Plot {
            label: rotor_label,
            unit: rotor_unit,
            series: series(rotor_series),
        },
        thrust: ThrustData {
            unit: "N",
            hover: r6(scene.hover_thrust),
            values: (0..n_thrust)
                .map(|k| col(&|p| p.thrust.get(k).copied().unwrap_or(0.0)))
                .collect(),
        },
        vehicle: VehicleData {
            name: &scene.vehicle,
            arm: scene.arm,
            rotor_radius: scene.rotor_radius,
            rotors: &scene.rotors,
        },
        desired: scene.desired.path.iter().map(|v| v.map(r6)).collect(),
        waypoints: scene.desired.waypoints.clone(),
    };
    // NaN (a rotor not recorded) is `null` in JSON; every `<` is written `\u003c` (the same
    // string in JSON and in JavaScript), so that no string in the data can close the script
    // element it sits in or open a comment (`<!--`) that would swallow the rest of the page.
    let json = serde_json::to_string(&data)
        .unwrap_or_else(|_| "null".into())
        .replace('<', "\\u003c");
    let title = escape_html(&scene.title);
    TEMPLATE
        .replace("@TITLE@", &title)
        .replace("/*@UPLOT_CSS@*/", UPLOT_CSS)
        .replace(
            "/*@UPLOT_JS@*/",
            &UPLOT_JS.replace("</script", "<\\/script"),
        )
        .replace("/*@DATA@*/", &json)
}

/// `s` with the special characters of HTML and XML text escaped.
pub(super) fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{quad2d, quad3d};

    /// A 3D trajectory: moving along x at 1 m/s at 1 m height, yawing at `rate` rad/s, motors
    /// at 2000 rad/s, rows every 0.3 s for 3 s.
    fn yawing(rate: f64) -> Trajectory {
        let mut tr = Trajectory::new("rk4", quad3d::COLUMNS.to_vec(), Vec::new());
        for i in 0..=10 {
            let t = 0.3 * i as f64;
            let h = 0.5 * rate * t;
            tr.t.push(t);
            tr.x.extend([t, 0.0, 1.0, 1.0, 0.0, 0.0, h.cos(), 0.0, 0.0, h.sin()]);
            tr.x.extend([0.0, 0.0, rate, 2000.0, 2000.0, 2000.0, 2000.0]);
        }
        tr
    }

    fn scene_of(tr: &Trajectory, kind: ModelKind) -> Result<Scene, SceneError> {
        let v = Vehicle::crazyflie();
        let rotors = quad3d::Layout::X.rotor_positions(v.arm);
        Scene::new(
            ("t", "s"),
            kind,
            tr,
            &Desired::default(),
            &v,
            (rotors, 9.81),
        )
    }

    #[test]
    fn rotation_and_angles_match_their_definitions() {
        // 90° about z takes x to y; 90° about x takes y to z.
        let h = std::f64::consts::FRAC_PI_4;
        let v = rotate([h.cos(), 0.0, 0.0, h.sin()], [1.0, 0.0, 0.0]);
        assert!((v[0]).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15, "{v:?}");
        let v = rotate([h.cos(), h.sin(), 0.0, 0.0], [0.0, 1.0, 0.0]);
        assert!((v[2] - 1.0).abs() < 1e-15, "{v:?}");
        // q = q_z(ψ)·q_y(θ)·q_x(φ), multiplied out by hand: the Z-Y-X angles come back.
        let (r, p, y) = (0.3f64, -0.2f64, 1.1f64);
        let (cr, sr, cp, sp, cy, sy) = (
            (r / 2.0).cos(),
            (r / 2.0).sin(),
            (p / 2.0).cos(),
            (p / 2.0).sin(),
            (y / 2.0).cos(),
            (y / 2.0).sin(),
        );
        let q = [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ];
        let e = euler_zyx(q);
        for (a, b) in e.iter().zip([r, p, y]) {
            assert!((a - b).abs() < 1e-14, "{e:?}");
        }
    }

    #[test]
    fn a_scene_is_resampled_uniformly_and_interpolates_the_flight() {
        let rate = 0.5;
        let s = scene_of(&yawing(rate), ModelKind::Quad3d).unwrap();
        // 3 s at 50 Hz: 151 rows, from 0 to 3 s.
        assert_eq!(s.t.len(), 151);
        assert_eq!((s.t[0], s.t[150]), (0.0, 3.0));
        assert!((s.duration() - 3.0).abs() < 1e-15);
        for (k, p) in s.poses.iter().enumerate() {
            let t = 0.02 * k as f64;
            // Linear in position exactly; the attitude is the yaw by rate·t (nlerp between rows
            // 0.15 rad apart errs by well under a milliradian).
            assert!((p.pos[0] - t).abs() < 1e-12 && p.pos[2] == 1.0, "{p:?}");
            let yaw = euler_zyx(p.q)[2];
            assert!((yaw - rate * t).abs() < 1e-3, "t = {t}: yaw {yaw}");
            // Thrust k_f·ω² per rotor.
            let f = Vehicle::crazyflie().k_f * 2000.0 * 2000.0;
            assert_eq!(p.thrust.len(), 4);
            assert!(p.thrust.iter().all(|&v| (v - f).abs() < 1e-12 * f));
        }
        // Between rows, and clamped outside the flight.
        let mid = s.pose_at(1.234);
        assert!((mid.pos[0] - 1.234).abs() < 1e-12);
        assert_eq!(s.pose_at(-5.0).pos, s.poses[0].pos);
        assert_eq!(s.pose_at(99.0).pos, s.poses[150].pos);
        // The trail ends at the pose and holds every row before it.
        let trail = s.trail(1.0);
        assert_eq!(trail.len(), 51);
        assert_eq!(*trail.last().unwrap(), s.pose_at(1.0).pos);
        // Plotted: yaw in degrees, and the motor speeds back from the thrusts.
        assert_eq!(s.attitude.len(), 3);
        let yaw = &s.attitude[2].values;
        assert!((yaw[150] - (rate * 3.0).to_degrees()).abs() < 0.1);
        let (label, unit, w) = &s.rotor_plot;
        assert_eq!(
            (label.as_str(), unit.as_str(), w.len()),
            ("Motor speed", "rad/s", 4)
        );
        assert!(w[0].values.iter().all(|&v| (v - 2000.0).abs() < 1e-9));
    }

    #[test]
    fn a_planar_scene_rolls_about_x_and_lifts_the_plus_y_side_for_positive_roll() {
        let mut tr = Trajectory::new(
            "ode45",
            quad2d::STATE.to_vec(),
            crate::control::planar::RECORDED.to_vec(),
        );
        for (t, phi) in [(0.0, 0.0), (1.0, 0.2)] {
            tr.t.push(t);
            tr.x.extend([0.5, 1.0, phi, 0.0, 0.0, 0.0]);
            tr.u.extend([0.2, 0.1]);
        }
        let s = scene_of(&tr, ModelKind::Quad2d).unwrap();
        let p = s.pose_at(1.0);
        assert_eq!(p.pos, [0.0, 0.5, 1.0]);
        assert_eq!(s.rotors.len(), 2);
        // Rotor pair 1 at +y: its world height is L·sin φ above the centre (quad2d's sign: a
        // positive roll lifts the +y side and tilts the thrust toward −y).
        let v = Vehicle::crazyflie();
        let up = p.to_world([0.0, v.arm, 0.0]);
        assert!((up[2] - v.arm * 0.2f64.sin()).abs() < 1e-15, "{up:?}");
        let z = p.to_world([0.0, 0.0, 1.0]);
        assert!(z[1] < 0.0 && (z[1] + 0.2f64.sin()).abs() < 1e-15);
        assert_eq!(p.thrust, vec![0.2, 0.1]);
        assert_eq!(s.attitude.len(), 1);
        assert!((s.attitude[0].values[50] - 0.2f64.to_degrees()).abs() < 1e-9);
        assert_eq!(s.rotor_plot.1, "N");
        assert!((s.hover_thrust - v.mass * 9.81 / 4.0).abs() < 1e-15);
    }

    #[test]
    fn flights_that_cannot_be_replayed_are_refused() {
        let mut short = yawing(0.0);
        short.t.truncate(1);
        short.x.truncate(quad3d::FULL_DIM);
        assert!(matches!(
            scene_of(&short, ModelKind::Quad3d),
            Err(SceneError::Rows(_))
        ));
        let mut bad = yawing(0.0);
        bad.x[20] = f64::NAN;
        assert!(matches!(
            scene_of(&bad, ModelKind::Quad3d),
            Err(SceneError::Rows(_))
        ));
        let one = Trajectory::new("rk4", crate::model::quad1d::STATE.to_vec(), Vec::new());
        let e = scene_of(&one, ModelKind::Quad1d).unwrap_err();
        assert!(e.to_string().contains("1D model has no attitude"), "{e}");
        // A long flight stays at the row bound.
        let mut long = yawing(0.0);
        for t in long.t.iter_mut() {
            *t *= 100.0;
        }
        assert_eq!(
            scene_of(&long, ModelKind::Quad3d).unwrap().t.len(),
            MAX_ROWS
        );
    }

    #[test]
    fn the_page_holds_its_scripts_and_data_inline_and_loads_nothing() {
        let mut s = scene_of(&yawing(0.5), ModelKind::Quad3d).unwrap();
        s.title = "a</script><!--<script><b>".into();
        let html = page(&s);
        for bad in [
            "<script src",
            "<link rel=\"stylesheet\"",
            "@import",
            "url(http",
            "fetch(",
        ] {
            assert!(!html.contains(bad), "the page has {bad}");
        }
        assert!(html.contains("a&lt;/script&gt;&lt;!--&lt;script&gt;&lt;b&gt;"));
        assert!(html.contains("uPlot"));
        // The data: the JSON value after `const QS = `; the title's `</` escaped.
        let start = html.find("const QS = ").unwrap() + "const QS = ".len();
        let mut values =
            serde_json::Deserializer::from_str(&html[start..]).into_iter::<serde_json::Value>();
        let v = values.next().unwrap().unwrap();
        let json = &html[start..start + values.byte_offset()];
        assert!(!json.contains('<'));
        assert_eq!(v["title"], "a</script><!--<script><b>");
        assert_eq!(v["kind"], "3d");
        let t = v["t"].as_array().unwrap();
        let x = v["pos"]["x"].as_array().unwrap();
        assert_eq!((t.len(), x.len()), (151, 151));
        // Six significant digits: the position at row 77 is 1.54 m.
        assert!((x[77].as_f64().unwrap() - 1.54).abs() < 1e-9);
        assert_eq!(v["thrust"]["values"].as_array().unwrap().len(), 4);
        assert_eq!(v["vehicle"]["rotors"].as_array().unwrap().len(), 4);
    }
}
