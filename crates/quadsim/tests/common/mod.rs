//! Helpers shared by the library's integration tests: step-response measures and the
//! linearised lateral cascade of the planar and 3D controllers.

#![allow(dead_code)] // each test binary uses a part

use nalgebra::{Matrix4, Vector4};

/// Standard gravity, as quadsim uses it.
const G: f64 = 9.81;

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
