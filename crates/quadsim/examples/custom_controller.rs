//! A controller written outside quadsim flies the 3D model: a cascaded PD controller
//! (position → attitude → body rates), through the same flight loop, figures and MAT-file as
//! the built-in controllers.
//!
//! ```text
//! cargo run --release -p quadsim --example custom_controller [-- OUT_DIR]
//! ```
//!
//! Position loop: a = a_ref + kp·(p_ref − p) + kd·(v_ref − v). Attitude, small angles at yaw 0:
//! pitch θ_d = a_x/g, roll φ_d = −a_y/g; thrust T = m·(g + a_z)/(cos φ·cos θ). Moments
//! τ = I·(k_att·(angle_d − angle) − k_rate·ω); the mixer turns (T, τ) into motor speeds.

use std::path::Path;

use quadsim::control::{Controller, Observation, Timing};
use quadsim::model::quad3d::{self, Quad3d};
use quadsim::model::{Column, Ground, Layout, Mixer, ModelKind, Vehicle, G};
use quadsim::reference::{Reference, Waypoint};
use quadsim::report::figure::Format;
use quadsim::report::layouts::{self, Titles};
use quadsim::report::mat::MatValue;
use quadsim::report::{run_files, write_all, RunInfo};

use quadsim::sim::{fly, Flight, Method};
use quadsim::trajectory::Trajectory;

/// A cascaded PD controller for the 3D model.
pub struct CascadedPd {
    /// Position gain per axis [1/s²].
    pub kp: [f64; 3],
    /// Velocity gain per axis [1/s].
    pub kd: [f64; 3],
    /// Attitude gain [1/s²].
    pub k_att: f64,
    /// Body-rate gain [1/s].
    pub k_rate: f64,
    mass: f64,
    inertia: [f64; 3],
    k_f: f64,
    omega: (f64, f64),
    mixer: Mixer,
}

impl CascadedPd {
    /// The controller for `vehicle` with rotors in `layout`.
    pub fn new(vehicle: &Vehicle, layout: Layout) -> CascadedPd {
        CascadedPd {
            kp: [4.0, 4.0, 4.0],
            kd: [3.0, 3.0, 3.0],
            k_att: 200.0,
            k_rate: 25.0,
            mass: vehicle.mass,
            inertia: [vehicle.ixx, vehicle.iyy, vehicle.izz],
            k_f: vehicle.k_f,
            omega: (vehicle.omega_min, vehicle.omega_max),
            mixer: Mixer::new(vehicle, layout),
        }
    }
}

impl Controller for CascadedPd {
    /// Commanded motor speeds [rad/s], the 3D model's input.
    type Input = [f64; 4];

    fn recorded(&self) -> &[Column] {
        &quad3d::INPUTS
    }

    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> [f64; 4] {
        let (x, r) = (obs.x, &obs.target);
        let a: [f64; 3] = std::array::from_fn(|i| {
            r.acc[i] + self.kp[i] * (r.pos[i] - x[i]) + self.kd[i] * (r.vel[i] - x[3 + i])
        });
        let [roll, pitch, yaw] = Quad3d::euler_angles(x);
        let want = [-a[1] / G, a[0] / G, r.yaw];
        let thrust = self.mass * (G + a[2]) / (roll.cos() * pitch.cos());
        let rates = &x[quad3d::RATES];
        let angle = [roll, pitch, yaw];
        let moments: [f64; 3] = std::array::from_fn(|i| {
            self.inertia[i] * (self.k_att * (want[i] - angle[i]) - self.k_rate * rates[i])
        });
        let f = self.mixer.thrusts(thrust, moments);
        f.0.map(|f| (f / self.k_f).sqrt().clamp(self.omega.0, self.omega.1))
    }

    fn record(&self, _obs: &Observation<'_>, omega: &[f64; 4], out: &mut Vec<f64>) {
        out.extend_from_slice(omega);
    }
}

/// Flies the Crazyflie under [`CascadedPd`] from hover at (0, 0, 1) m to (0.5, −0.3, 1.5) m
/// (controller at 500 Hz, RK4 at 2 ms) and writes its figures, MAT-file and CSV into `out`.
pub fn run(out: &Path) -> Result<Trajectory, Box<dyn std::error::Error>> {
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, false);
    let flight = Flight {
        x0: model.rest_state([0.0, 0.0, 1.0], 0.0),
        model,
        controller: CascadedPd::new(&v, Layout::X),
        timing: Timing::Periodic { rate_hz: 500.0 },
        reference: Reference::Waypoints(vec![Waypoint {
            pos: [0.5, -0.3, 1.5],
            yaw: 0.0,
            hold: 6.0,
        }]),
        ground: Ground::On,
    };
    let traj = fly(&flight, &Method::Rk4 { dt: 0.002 })?;
    let titles = Titles {
        name: "custom_controller",
        vehicle: &v.name,
    };
    let params = MatValue::Struct(vec![("controller".into(), MatValue::text("cascaded PD"))]);
    let info = RunInfo {
        stem: "custom_controller",
        description: "quadsim example: a custom controller",
        info: &params,
    };
    let figures = layouts::scenario(titles, ModelKind::Quad3d, &traj);
    let files = run_files(&info, &traj, &figures, &[Format::Png])?;
    for f in write_all(out, &files)? {
        println!("wrote {}", f.display());
    }
    Ok(traj)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("quadsim-out/custom_controller".into());
    let traj = run(Path::new(&out))?;
    let (t, x) = traj.last().ok_or("no rows")?;
    println!(
        "at t = {t} s: x = {:.4} m, y = {:.4} m, z = {:.4} m",
        x[0], x[1], x[2]
    );
    Ok(())
}
