//! Helpers shared by the integration tests: the lab's file names (from docs/spec/lab.md) and a
//! self-removing temporary folder.

#![allow(dead_code)] // each test binary uses a part

use std::fs;
use std::path::PathBuf;
use std::time::{SystemTime, UNIX_EPOCH};

use nalgebra::{Matrix4, Vector4};

/// Standard gravity, as quadsim uses it.
const G: f64 = 9.81;

/// The figure stems docs/spec/lab.md names (`.png` and `.svg` each).
pub const FIGURES: [&str; 8] = [
    "exercise1_position",
    "exercise1_velocity",
    "exercise2_position",
    "exercise2_velocity",
    "exercise3_position",
    "exercise3_velocity",
    "exercise3_closed_loop_position",
    "exercise3_closed_loop_velocity",
];

/// Every run docs/spec/lab.md names (file stems; `.mat` and `.csv` each).
pub const RUNS: [&str; 12] = [
    "exercise1_ascend_euler",
    "exercise1_ascend_ode45",
    "exercise1_hover_euler",
    "exercise1_hover_ode45",
    "exercise1_descend_euler",
    "exercise1_descend_ode45",
    "exercise2_hover_euler",
    "exercise2_hover_ode45",
    "exercise3_euler",
    "exercise3_ode45",
    "exercise3_closed_loop_euler",
    "exercise3_closed_loop_ode45",
];

/// A fresh folder under the system temp dir, removed when dropped (also when a test fails).
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(tag: &str) -> TempDir {
        let nanos = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map(|d| d.as_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!(
            "quadsim-interop-{tag}-{}-{nanos}",
            std::process::id()
        ));
        fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("create {}: {e}", dir.display()));
        TempDir(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Peak overshoot (fraction of the step) and 2 % settling time of a step response.
pub fn overshoot_and_settling(t: &[f64], z: &[f64], step: f64) -> (f64, f64) {
    let peak = z.iter().copied().fold(f64::MIN, f64::max);
    let last_out = t
        .iter()
        .zip(z)
        .filter(|(_, &v)| (v - step).abs() > 0.02 * step.abs())
        .map(|(&t, _)| t)
        .fold(0.0, f64::max);
    ((peak - step) / step, last_out)
}

/// Step response (size `r`) at time `t` of the linearised lateral cascade near hover,
/// ẍ = g·θ, θ̈ = −kR·(θ − θ_d) − kω·θ̇, θ_d = (−kp·(x − r) − kd·ẋ)/g, gains `[kp, kd, kR, kω]`,
/// from the matrix exponential of its state matrix (state [x, ẋ, θ, θ̇]).
pub fn lateral_linear(gains: [f64; 4], r: f64, t: f64) -> f64 {
    let [kp, kd, kr, kw] = gains;
    let a = Matrix4::new(
        0.0,
        1.0,
        0.0,
        0.0, //
        0.0,
        0.0,
        G,
        0.0, //
        0.0,
        0.0,
        0.0,
        1.0, //
        -kr * kp / G,
        -kr * kd / G,
        -kr,
        -kw,
    );
    let b = Vector4::new(0.0, 0.0, 0.0, kr * kp / G * r);
    let e = (a * t).exp();
    (a.try_inverse()
        .expect("a stable loop's state matrix is invertible")
        * (e - Matrix4::identity())
        * b)[0]
}
