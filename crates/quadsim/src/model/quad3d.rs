//! The full 3D quadcopter: a rigid body driven by four motors.
//!
//! State `x` (world frame ENU-like: z up; body frame: z along the thrust):
//!
//! | index | component | unit |
//! |---|---|---|
//! | 0–2 | position x, y, z | m |
//! | 3–5 | velocity vx, vy, vz (world frame) | m/s |
//! | 6–9 | attitude quaternion qw, qx, qy, qz (scalar first, body → world) | – |
//! | 10–12 | body rates p, q, r | rad/s |
//! | 13–16 | motor speeds ω1..ω4, only with motor dynamics on | rad/s |
//!
//! Equations: ẋ = v; m·v̇ = R(q)·(0, 0, ΣF_i) − m·g·ẑ + R(q)·D_b; q̇ = ½·q ⊗ (0, ω) with a
//! penalty −(|q|² − 1)·q that pulls the norm back to 1 (R is computed from the normalised q, so
//! the dynamics never see a drifted norm); I·ω̇ = τ − ω × I·ω; motor lag ω̇_i = (ω_cmd,i − ω_i)/τm.
//! Rotor i at body position r_i (in the x–y plane) with spin direction s_i gives F_i = kF·ω_i²
//! along body z, a moment r_i × F_i and a reaction torque s_i·kM·ω_i² about body z. D_b is an
//! optional linear drag −c ⊙ v_b in the body frame. Commanded speeds are clamped to
//! [ω_min, ω_max]; with motor dynamics off the motors follow the clamped command at once.
//!
//! Motor dynamics make the system stiff when τm is short against the flight's time scales:
//! ode45 is explicit, so its step is then limited by stability to a few τm, whatever the
//! tolerance. Measured (2 s climbing roll from hover, Crazyflie, ode45 with MATLAB's defaults;
//! successful steps / function evaluations): no motor lag 17 / 109; τm = 72 ms (the preset)
//! 18 / 133; 20 ms 35 / 253; 5 ms 125 / 835; 1 ms 608 / 3925; 0.2 ms 3017 / 19273, i.e. about
//! one step per 0.66·τm once τm < 20 ms. Choose motor dynamics off when τm is far below the
//! time scales of interest (the motors then follow their command at once), or keep them on
//! with the preset's τm; a fixed-step method needs a step below about 2·τm to stay stable.

use nalgebra::{Matrix3, Matrix4, Quaternion, UnitQuaternion, Vector4};

use crate::lanes::Real;

use super::{Column, Ground, Thrusts, Vehicle};

macro_rules! col {
    ($n:expr, $l:expr, $u:expr) => {
        Column {
            name: $n,
            label: $l,
            unit: $u,
        }
    };
}

/// The 13 rigid-body state components, in order.
pub const STATE: [Column; 13] = [
    col!("x", "Position x", "m"),
    col!("y", "Position y", "m"),
    col!("z", "Height z", "m"),
    col!("vx", "Velocity vx", "m/s"),
    col!("vy", "Velocity vy", "m/s"),
    col!("vz", "Velocity vz", "m/s"),
    col!("qw", "Quaternion qw", "1"),
    col!("qx", "Quaternion qx", "1"),
    col!("qy", "Quaternion qy", "1"),
    col!("qz", "Quaternion qz", "1"),
    col!("p", "Roll rate p", "rad/s"),
    col!("q", "Pitch rate q", "rad/s"),
    col!("r", "Yaw rate r", "rad/s"),
];

/// The motor-speed components appended with motor dynamics on.
pub const MOTORS: [Column; 4] = [
    col!("w1", "Motor speed ω1", "rad/s"),
    col!("w2", "Motor speed ω2", "rad/s"),
    col!("w3", "Motor speed ω3", "rad/s"),
    col!("w4", "Motor speed ω4", "rad/s"),
];

/// Where the rotors sit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// Rotors on the diagonals (RotorPy's numbering): r1 = L·(1, 1)/√2, r2 = L·(1, −1)/√2,
    /// r3 = L·(−1, −1)/√2, r4 = L·(−1, 1)/√2.
    #[default]
    X,
    /// Rotors on the body axes: r1 = (L, 0), r2 = (0, −L), r3 = (−L, 0), r4 = (0, L).
    Plus,
}

/// Spin directions s_i: the sign of each rotor's reaction torque about body z (opposite rotors
/// spin alike, as in RotorPy).
pub const SPIN: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

impl Layout {
    /// Body-frame (x, y) of each rotor for arm length `arm`.
    pub fn rotor_positions(&self, arm: f64) -> [[f64; 2]; 4] {
        match self {
            Layout::X => {
                let a = arm * std::f64::consts::FRAC_1_SQRT_2;
                [[a, a], [a, -a], [-a, -a], [-a, a]]
            }
            Layout::Plus => [[arm, 0.0], [0.0, -arm], [-arm, 0.0], [0.0, arm]],
        }
    }
}

/// The mixer: per-motor thrusts ↔ collective thrust and body moments.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// [T, τx, τy, τz]ᵀ = `to_wrench` · [F1..F4]ᵀ.
    pub to_wrench: Matrix4<f64>,
    /// Its inverse.
    pub to_thrusts: Matrix4<f64>,
}

impl Mixer {
    /// The mixer of `vehicle` with `layout`.
    pub fn new(vehicle: &Vehicle, layout: Layout) -> Mixer {
        Mixer::from_rotors(vehicle, &layout.rotor_positions(vehicle.arm))
    }

    /// The mixer for rotors at body positions `r` (x, y) [m], spinning as [`SPIN`].
    pub fn from_rotors(vehicle: &Vehicle, r: &[[f64; 2]; 4]) -> Mixer {
        let k = vehicle.k_m / vehicle.k_f;
        let mut m = Matrix4::zeros();
        for i in 0..4 {
            m[(0, i)] = 1.0;
            m[(1, i)] = r[i][1]; // τx = y·F
            m[(2, i)] = -r[i][0]; // τy = −x·F
            m[(3, i)] = SPIN[i] * k;
        }
        let inv = m
            .try_inverse()
            .expect("the quadcopter mixer is invertible for a positive arm and kM");
        Mixer {
            to_wrench: m,
            to_thrusts: inv,
        }
    }

    /// Collective thrust [N] and body moments [N·m] of per-motor thrusts.
    pub fn wrench(&self, u: &Thrusts) -> [f64; 4] {
        let w = self.to_wrench * Vector4::from(u.0);
        [w[0], w[1], w[2], w[3]]
    }

    /// Per-motor thrusts for a wanted collective thrust and moments, each clamped at zero
    /// (a rotor cannot pull).
    pub fn thrusts(&self, thrust: f64, moments: [f64; 3]) -> Thrusts {
        let f = self.to_thrusts * Vector4::new(thrust, moments[0], moments[1], moments[2]);
        Thrusts([f[0].max(0.0), f[1].max(0.0), f[2].max(0.0), f[3].max(0.0)])
    }
}

/// The 3D quadcopter model.
#[derive(Debug, Clone, PartialEq)]
pub struct Quad3d {
    /// Mass [kg].
    pub mass: f64,
    /// Diagonal inertia (Ixx, Iyy, Izz) [kg·m²].
    pub inertia: [f64; 3],
    /// Gravity [m/s²].
    pub g: f64,
    /// kF [N/(rad/s)²].
    pub k_f: f64,
    /// kM [N·m/(rad/s)²].
    pub k_m: f64,
    /// Rotor positions (x, y) [m].
    pub rotors: [[f64; 2]; 4],
    /// Motor lag: `Some(τm)` [s] adds the four motor speeds to the state.
    pub motor_lag: Option<f64>,
    /// Motor speed limits [rad/s].
    pub omega_range: (f64, f64),
    /// Linear body-frame drag coefficients [N/(m/s)].
    pub drag: [f64; 3],
    /// Ground contact.
    pub ground: Ground,
}

impl Quad3d {
    /// The model of `vehicle`: `layout`, motor dynamics on or off, no drag.
    pub fn new(
        vehicle: &Vehicle,
        g: f64,
        layout: Layout,
        motor_dynamics: bool,
        ground: Ground,
    ) -> Quad3d {
        Quad3d {
            mass: vehicle.mass,
            inertia: [vehicle.ixx, vehicle.iyy, vehicle.izz],
            g,
            k_f: vehicle.k_f,
            k_m: vehicle.k_m,
            rotors: layout.rotor_positions(vehicle.arm),
            motor_lag: motor_dynamics.then_some(vehicle.motor_time_constant),
            omega_range: (vehicle.omega_min, vehicle.omega_max),
            drag: [0.0; 3],
            ground,
        }
    }

    /// State dimension: 13, or 17 with motor dynamics.
    pub fn dim(&self) -> usize {
        if self.motor_lag.is_some() {
            17
        } else {
            13
        }
    }

    /// The state's columns.
    pub fn columns(&self) -> Vec<Column> {
        let mut c = STATE.to_vec();
        if self.motor_lag.is_some() {
            c.extend_from_slice(&MOTORS);
        }
        c
    }

    /// A state at rest at `position` with identity attitude; motors (if modelled) at `omega`.
    pub fn rest_state(&self, position: [f64; 3], omega: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.dim()];
        x[..3].copy_from_slice(&position);
        x[6] = 1.0;
        if self.motor_lag.is_some() {
            x[13..17].fill(omega);
        }
        x
    }

    /// Rotation body → world of the (normalised) attitude in `x`.
    pub fn rotation(x: &[f64]) -> Matrix3<f64> {
        let r = rotation(&[x[6], x[7], x[8], x[9]]);
        Matrix3::from_fn(|i, j| r[i][j])
    }

    /// The parameters as [`Plant`] values.
    pub fn plant(&self) -> Plant<f64> {
        Plant {
            inv_mass: 1.0 / self.mass,
            inertia: self.inertia,
            inv_inertia: self.inertia.map(|i| 1.0 / i),
            g: self.g,
            k_f: self.k_f,
            k_m: self.k_m,
            rotors: self.rotors,
            inv_tau_m: 1.0 / self.motor_lag.unwrap_or(1.0),
            omega_min: self.omega_range.0,
            omega_max: self.omega_range.1,
            drag: self.drag,
            motor_lag: self.motor_lag.is_some(),
            drag_on: self.drag != [0.0; 3],
            ground: self.ground == Ground::On,
        }
    }

    /// Writes dx/dt for state `x` under commanded motor speeds `omega_cmd` [rad/s].
    #[inline]
    pub fn deriv(&self, x: &[f64], omega_cmd: &[f64; 4], dx: &mut [f64]) {
        deriv(&self.plant(), x, omega_cmd, dx);
    }

    /// Rescales the quaternion in `x` to unit norm (a projection for fixed-step methods).
    pub fn normalize(x: &mut [f64]) {
        Self::normalize_at(x, 6);
    }

    /// Rescales the four components of `x` from `qi` on to unit norm.
    pub fn normalize_at(x: &mut [f64], qi: usize) {
        normalize(&mut x[qi..qi + 4]);
    }

    /// Roll, pitch, yaw [rad] (Z-Y-X Euler angles) of the attitude in `x`.
    pub fn euler_angles(x: &[f64]) -> [f64; 3] {
        let (r, p, y) =
            UnitQuaternion::from_quaternion(Quaternion::new(x[6], x[7], x[8], x[9])).euler_angles();
        [r, p, y]
    }
}

/// The model's numbers in a [`Real`] type: `f64` for one vehicle, [`crate::lanes::Lanes`] for
/// many side by side (see [`Quad3d`] for their meaning and units). The flags are the model's
/// structure, shared by all lanes. Divisions are slow, so the model keeps reciprocals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plant<T> {
    /// 1/mass [1/kg].
    pub inv_mass: T,
    /// Diagonal inertia [kg·m²].
    pub inertia: [T; 3],
    /// Its reciprocals [1/(kg·m²)].
    pub inv_inertia: [T; 3],
    /// Gravity [m/s²].
    pub g: T,
    /// kF [N/(rad/s)²].
    pub k_f: T,
    /// kM [N·m/(rad/s)²].
    pub k_m: T,
    /// Rotor positions (x, y) [m].
    pub rotors: [[T; 2]; 4],
    /// 1/(motor time constant) [1/s] (used with `motor_lag`).
    pub inv_tau_m: T,
    /// Lowest motor speed [rad/s].
    pub omega_min: T,
    /// Highest motor speed [rad/s].
    pub omega_max: T,
    /// Linear body-frame drag coefficients [N/(m/s)] (used with `drag_on`).
    pub drag: [T; 3],
    /// Motor speeds are states (17 components) rather than following the command (13).
    pub motor_lag: bool,
    /// Drag is modelled.
    pub drag_on: bool,
    /// The ground's contact rule applies.
    pub ground: bool,
}

/// Rotation matrix body → world, `r[i][j]`, of the quaternion `q` (qw, qx, qy, qz) after
/// normalising it. The matrix is quadratic in q, so the normalisation is one division by |q|²
/// (no square root).
#[inline(always)]
pub fn rotation<T: Real>(q: &[T; 4]) -> [[T; 3]; 3] {
    let [w, x, y, z] = *q;
    let (ww, xx, yy, zz) = (w * w, x * x, y * y, z * z);
    let (xy, xz, yz) = (x * y, x * z, y * z);
    let (wx, wy, wz) = (w * x, w * y, w * z);
    let k = T::splat(1.0) / (ww + xx + yy + zz);
    let k2 = k * 2.0;
    [
        [(ww + xx - yy - zz) * k, (xy - wz) * k2, (xz + wy) * k2],
        [(xy + wz) * k2, (ww - xx + yy - zz) * k, (yz - wx) * k2],
        [(xz - wy) * k2, (yz + wx) * k2, (ww - xx - yy + zz) * k],
    ]
}

/// Rescales the quaternion `q` (four components) to unit norm; a zero quaternion stays zero.
#[inline(always)]
pub fn normalize<T: Real>(q: &mut [T]) {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    let ok = n.gt(T::splat(0.0));
    let inv = T::splat(1.0) / n;
    for v in &mut q[..4] {
        *v = T::select(ok, *v * inv, *v);
    }
}

/// Writes dx/dt of the 3D model `p` for state `x` (13 or 17 components, see the module docs)
/// under commanded motor speeds `omega_cmd` [rad/s].
#[inline(always)]
pub fn deriv<T: Real>(p: &Plant<T>, x: &[T], omega_cmd: &[T; 4], dx: &mut [T]) {
    let cmd = omega_cmd.map(|w| w.max(p.omega_min).min(p.omega_max));
    let omega: [T; 4] = if p.motor_lag {
        let w = [x[13], x[14], x[15], x[16]];
        for i in 0..4 {
            dx[13 + i] = (cmd[i] - w[i]) * p.inv_tau_m;
        }
        w
    } else {
        cmd
    };
    // Rotor forces and body moments.
    let zero = T::splat(0.0);
    let (mut thrust, mut tx, mut ty, mut tz) = (zero, zero, zero, zero);
    for i in 0..4 {
        let f = p.k_f * omega[i] * omega[i];
        thrust = thrust + f;
        tx = tx + p.rotors[i][1] * f;
        ty = ty - p.rotors[i][0] * f;
        tz = tz + p.k_m * SPIN[i] * omega[i] * omega[i];
    }
    let r = rotation(&[x[6], x[7], x[8], x[9]]);
    let mut fb = [zero, zero, thrust];
    if p.drag_on {
        for j in 0..3 {
            let vb = r[0][j] * x[3] + r[1][j] * x[4] + r[2][j] * x[5];
            fb[j] = fb[j] - p.drag[j] * vb;
        }
    }
    let acc: [T; 3] =
        std::array::from_fn(|i| (r[i][0] * fb[0] + r[i][1] * fb[1] + r[i][2] * fb[2]) * p.inv_mass);
    let acc = [acc[0], acc[1], acc[2] - p.g];
    dx[0] = x[3];
    dx[1] = x[4];
    dx[2] = x[5];
    dx[3] = acc[0];
    dx[4] = acc[1];
    dx[5] = acc[2];
    // Quaternion kinematics with norm stabilisation.
    let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
    let (wp, wq, wr) = (x[10], x[11], x[12]);
    let err = qw * qw + qx * qx + qy * qy + qz * qz - 1.0;
    dx[6] = (-qx * wp - qy * wq - qz * wr) * 0.5 - err * qw;
    dx[7] = (qw * wp + qy * wr - qz * wq) * 0.5 - err * qx;
    dx[8] = (qw * wq - qx * wr + qz * wp) * 0.5 - err * qy;
    dx[9] = (qw * wr + qx * wq - qy * wp) * 0.5 - err * qz;
    // Euler's equations, diagonal inertia.
    let [ixx, iyy, izz] = p.inertia;
    let [jx, jy, jz] = p.inv_inertia;
    dx[10] = (tx - (izz - iyy) * wq * wr) * jx;
    dx[11] = (ty - (ixx - izz) * wp * wr) * jy;
    dx[12] = (tz - (iyy - ixx) * wp * wq) * jz;
    if p.ground {
        // Resting on the ground: the contact holds position, velocity and attitude.
        let rest = T::and(T::and(x[2].le(zero), x[5].le(zero)), acc[2].le(zero));
        if T::any(rest) {
            for d in &mut dx[..13] {
                *d = T::select(rest, zero, *d);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixer_round_trips_and_matches_rotorpy_geometry() {
        let v = Vehicle::crazyflie();
        let m = Mixer::new(&v, Layout::X);
        let u = Thrusts([0.08, 0.07, 0.075, 0.072]);
        let w = m.wrench(&u);
        let back = m.thrusts(w[0], [w[1], w[2], w[3]]);
        for (a, b) in back.0.iter().zip(u.0) {
            assert!((a - b).abs() < 1e-15);
        }
        // Rotor 1 at (+, +): more thrust on it rolls positive (τx = y·F > 0) and pitches
        // negative (τy = −x·F < 0); its spin direction +1 gives +kM/kF·F of yaw torque.
        let w1 = m.wrench(&Thrusts([1.0, 0.0, 0.0, 0.0]));
        let a = 0.043 * std::f64::consts::FRAC_1_SQRT_2;
        assert!((w1[1] - a).abs() < 1e-15 && (w1[2] + a).abs() < 1e-15);
        assert!((w1[3] - 7.8e-10 / 2.3e-8).abs() < 1e-15);
        // Negative thrusts are clamped.
        let f = m.thrusts(0.0, [1.0, 0.0, 0.0]);
        assert!(f.0.iter().all(|&v| v >= 0.0));
        let p = Mixer::new(&v, Layout::Plus);
        assert_eq!(p.wrench(&Thrusts([1.0, 0.0, 0.0, 0.0]))[2], -0.043);
    }

    #[test]
    fn hover_speeds_give_zero_derivative() {
        let v = Vehicle::crazyflie();
        let w = v.hover_speed(9.81);
        for lag in [false, true] {
            let m = Quad3d::new(&v, 9.81, Layout::X, lag, Ground::Off);
            let x = m.rest_state([1.0, 2.0, 3.0], w);
            let mut dx = vec![1.0; m.dim()];
            m.deriv(&x, &[w; 4], &mut dx);
            assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        }
    }

    #[test]
    fn speed_limits_clamp_the_command() {
        let v = Vehicle::crazyflie();
        let m = Quad3d::new(&v, 9.81, Layout::X, false, Ground::Off);
        let x = m.rest_state([0.0; 3], 0.0);
        let mut a = vec![0.0; 13];
        let mut b = vec![0.0; 13];
        m.deriv(&x, &[5000.0; 4], &mut a);
        m.deriv(&x, &[2500.0; 4], &mut b);
        assert_eq!(a, b);
        assert!((a[5] - (4.0 * 2.3e-8 * 2500.0f64.powi(2) / 0.03 - 9.81)).abs() < 1e-12);
    }
}
