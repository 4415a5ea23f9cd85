//! A model written outside quadsim flies through the same flight loop, figures and MAT-file as
//! the built-in ones: a point mass with quadratic air drag, driven by a force, with a ground.
//!
//! ```text
//! cargo run --release -p quadsim --example custom_model [-- OUT_DIR]
//! ```
//!
//! State [x, y, z, vx, vy, vz] (m, m/s); m·v̇ = F − m·g·ẑ − c·|v|·v. Dropped from rest it falls
//! towards the terminal speed v_t = √(m·g/c): vz(t) = −v_t·tanh(g·t/v_t),
//! z(t) = z0 − (v_t²/g)·ln cosh(g·t/v_t), until it lands.

use std::path::Path;

use quadsim::control::{OpenLoop, Timing};
use quadsim::model::{Column, Contact, Dynamics, Ground, G};
use quadsim::reference::Reference;
use quadsim::report::figure::Format;
use quadsim::report::layouts::{self, Titles};
use quadsim::report::mat::MatValue;
use quadsim::report::{run_files, write_all, RunInfo};
use quadsim::sim::{fly, Flight, Method};
use quadsim::trajectory::Trajectory;

const STATE: [Column; 6] = [
    Column::new("x", "Position x", "m"),
    Column::new("y", "Position y", "m"),
    Column::new("z", "Height z", "m"),
    Column::new("vx", "Velocity vx", "m/s"),
    Column::new("vy", "Velocity vy", "m/s"),
    Column::new("vz", "Velocity vz", "m/s"),
];

/// A point mass with quadratic drag.
pub struct PointMass {
    /// Mass [kg].
    pub mass: f64,
    /// Drag coefficient c [N/(m/s)²].
    pub drag: f64,
}

impl Dynamics for PointMass {
    /// The applied force [N] (world frame).
    type Input = [f64; 3];

    fn states(&self) -> &[Column] {
        &STATE
    }

    fn deriv(&self, _t: f64, x: &[f64], f: &[f64; 3], dx: &mut [f64]) {
        let v = &x[3..6];
        let speed = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        for i in 0..3 {
            dx[i] = v[i];
            dx[3 + i] = (f[i] - self.drag * speed * v[i]) / self.mass;
        }
        dx[5] -= G;
    }

    fn contact(&self) -> Option<Contact> {
        Some(Contact {
            z: 2,
            vz: 5,
            stop: &[3, 4, 5],
            held: 6,
        })
    }
}

/// Drops a 0.5 kg mass with c = 0.01 N/(m/s)² from 100 m (no force) for `duration` seconds,
/// ode45 at `rel_tol`, and writes its figures, MAT-file and CSV into `out`.
pub fn run(
    out: &Path,
    duration: f64,
    rel_tol: f64,
) -> Result<Trajectory, Box<dyn std::error::Error>> {
    let model = PointMass {
        mass: 0.5,
        drag: 0.01,
    };
    let recorded: &[Column] = &[];
    let flight = Flight {
        model,
        controller: OpenLoop::new(vec![[0.0; 3]], vec!["falling".into()], recorded, |_, _| {}),
        timing: Timing::Continuous,
        reference: Reference::Open {
            durations: vec![duration],
        },
        ground: Ground::On,
        x0: vec![0.0, 0.0, 100.0, 0.0, 0.0, 0.0],
    };
    let method = Method::Ode45(quadsim::ode::Ode45Options {
        rel_tol,
        abs_tol: quadsim::ode::AbsTol::Scalar(rel_tol * 1e-2),
        ..Default::default()
    });
    let traj = fly(&flight, &method)?;
    let titles = Titles {
        name: "custom_model",
        vehicle: "point mass",
    };
    let params = MatValue::Struct(vec![
        ("mass_kg".into(), MatValue::scalar(0.5)),
        ("drag_N_per_m2_s2".into(), MatValue::scalar(0.01)),
    ]);
    let info = RunInfo {
        stem: "custom_model",
        description: "quadsim example: a custom model",
        info: &params,
    };
    let figures = layouts::generic(titles, &traj);
    let files = run_files(&info, &traj, &figures, &[Format::Png])?;
    for f in write_all(out, &files)? {
        println!("wrote {}", f.display());
    }
    Ok(traj)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("quadsim-out/custom_model".into());
    let traj = run(Path::new(&out), 10.0, 1e-6)?;
    let (t, x) = traj.last().ok_or("no rows")?;
    println!("at t = {t} s: z = {:.4} m, vz = {:.4} m/s", x[2], x[5]);
    Ok(())
}
