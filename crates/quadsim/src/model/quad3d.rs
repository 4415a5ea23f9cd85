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
//! optional linear drag −c ⊙ v_b in the body frame, v_b = Rᵀ·(v − w) the body airspeed in a
//! wind w (world frame). Optional aerodynamics (RotorPy's: parasitic drag, rotor drag,
//! induced inflow, translational lift, blade flapping) and ground effect are described in
//! [`super::aero`]. Commanded speeds are clamped to [ω_min, ω_max]; with motor dynamics off
//! the motors follow the clamped command at once.
//!
//! Motor dynamics make the system stiff when τm is short against the flight's time scales:
//! ode45 is explicit, so its step is then limited by stability to a few τm, whatever the
//! tolerance. Measured (2 s climbing roll from hover, Crazyflie, ode45 with MATLAB's defaults;
//! successful steps / function evaluations): no motor lag 17 / 109; τm = 72 ms (the preset)
//! 18 / 133; 20 ms 35 / 253; 5 ms 125 / 835; 1 ms 608 / 3925; 0.2 ms 3017 / 19273, i.e. about
//! one step per 0.66·τm once τm < 20 ms. Choose motor dynamics off when τm is far below the
//! time scales of interest (the motors then follow their command at once), or keep them on
//! with the preset's τm; a fixed-step method needs a step below about 2·τm to stay stable.

use std::ops::Range;

use nalgebra::{Matrix3, Matrix4, Quaternion, UnitQuaternion, Vector4};

use crate::lanes::{array, Real};

use super::aero;
use super::{Column, Contact, Dynamics, Thrusts, Vehicle};

/// Position x, y, z [m] in the state.
pub const POS: Range<usize> = 0..3;
/// Velocity vx, vy, vz [m/s] (world frame) in the state.
pub const VEL: Range<usize> = 3..6;
/// Attitude quaternion qw, qx, qy, qz (scalar first, body → world) in the state.
pub const QUAT: Range<usize> = 6..10;
/// Body rates p, q, r [rad/s] in the state.
pub const RATES: Range<usize> = 10..13;
/// Motor speeds ω1..ω4 [rad/s] in the state, with motor dynamics on.
pub const MOTORS: Range<usize> = 13..17;
/// State dimension of the rigid body alone (motor dynamics off).
pub const RIGID_DIM: usize = 10 + 3;
/// State dimension with motor dynamics on.
pub const FULL_DIM: usize = RIGID_DIM + 4;

/// The state components, in order: the 13 of the rigid body, then the motor speeds (present
/// with motor dynamics on).
pub const COLUMNS: [Column; FULL_DIM] = [
    Column::new("x", "Position x", "m"),
    Column::new("y", "Position y", "m"),
    Column::new("z", "Height z", "m"),
    Column::new("vx", "Velocity vx", "m/s"),
    Column::new("vy", "Velocity vy", "m/s"),
    Column::new("vz", "Velocity vz", "m/s"),
    Column::new("qw", "Quaternion qw", "1"),
    Column::new("qx", "Quaternion qx", "1"),
    Column::new("qy", "Quaternion qy", "1"),
    Column::new("qz", "Quaternion qz", "1"),
    Column::new("p", "Roll rate p", "rad/s"),
    Column::new("q", "Pitch rate q", "rad/s"),
    Column::new("r", "Yaw rate r", "rad/s"),
    Column::new("w1", "Motor speed ω1", "rad/s"),
    Column::new("w2", "Motor speed ω2", "rad/s"),
    Column::new("w3", "Motor speed ω3", "rad/s"),
    Column::new("w4", "Motor speed ω4", "rad/s"),
];

/// The model's input: commanded motor speeds, as a flight records them.
pub const INPUTS: [Column; 4] = [
    Column::new("w1_cmd", "Commanded motor speed ω1", "rad/s"),
    Column::new("w2_cmd", "Commanded motor speed ω2", "rad/s"),
    Column::new("w3_cmd", "Commanded motor speed ω3", "rad/s"),
    Column::new("w4_cmd", "Commanded motor speed ω4", "rad/s"),
];

/// Where the ground acts on the 3D state: z, vz; a landing stops the velocities and body rates;
/// a resting vehicle holds the rigid-body state (the motors keep their dynamics).
pub const CONTACT: Contact = Contact {
    z: POS.start + 2,
    vz: VEL.start + 2,
    stop: &[
        VEL.start,
        VEL.start + 1,
        VEL.start + 2,
        RATES.start,
        RATES.start + 1,
        RATES.start + 2,
    ],
    held: RIGID_DIM,
};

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

/// The 3D quadcopter model. Its numbers ([`Plant`]) are derived once, when it is built.
#[derive(Debug, Clone, PartialEq)]
pub struct Quad3d {
    plant: Plant<f64>,
}

impl Quad3d {
    /// The model of `vehicle` under gravity `g` [m/s²]: rotors in `layout`, motor dynamics on
    /// (the four motor speeds are states, lagging their command by the vehicle's time constant)
    /// or off (the motors follow their command at once), no drag. The vehicle's aerodynamic
    /// coefficients and rotor radius are kept, off until [`Quad3d::with_aero`] and
    /// [`Quad3d::with_ground_effect`] turn them on.
    pub fn new(vehicle: &Vehicle, g: f64, layout: Layout, motor_dynamics: bool) -> Quad3d {
        let inertia = [vehicle.ixx, vehicle.iyy, vehicle.izz];
        Quad3d {
            plant: Plant {
                inv_mass: 1.0 / vehicle.mass,
                inertia,
                inv_inertia: inertia.map(|i| 1.0 / i),
                g,
                k_f: vehicle.k_f,
                k_m: vehicle.k_m,
                rotors: layout.rotor_positions(vehicle.arm),
                inv_tau_m: 1.0
                    / if motor_dynamics {
                        vehicle.motor_time_constant
                    } else {
                        1.0
                    },
                omega_min: vehicle.omega_min,
                omega_max: vehicle.omega_max,
                drag: [0.0; 3],
                c_d: vehicle.c_d,
                k_d: vehicle.k_d,
                k_z: vehicle.k_z,
                k_h: vehicle.k_h,
                k_flap: vehicle.k_flap,
                ge_k: {
                    let q = vehicle.rotor_radius / 4.0;
                    q * q
                },
                ge_z_min: vehicle.rotor_radius * aero::GROUND_EFFECT_MIN_HEIGHT,
                motor_lag: motor_dynamics,
                drag_on: false,
                aero_on: false,
                ground_effect: false,
                ground: false,
            },
        }
    }

    /// The same model with linear body-frame drag coefficients `drag` [N/(m/s)] (zero: none).
    pub fn with_drag(mut self, drag: [f64; 3]) -> Quad3d {
        self.plant.drag = drag;
        self.plant.drag_on = drag != [0.0; 3];
        self
    }

    /// The same model with RotorPy's aerodynamics on or off ([`super::aero`]: parasitic drag,
    /// rotor drag, induced inflow, translational lift, flapping), with the vehicle's
    /// coefficients.
    pub fn with_aero(mut self, on: bool) -> Quad3d {
        self.plant.aero_on = on;
        self
    }

    /// The same model with the ground effect on or off ([`super::aero::ground_effect`]: each
    /// rotor's thrust kF·ω² scaled by Cheeseman and Bennett's ratio at its hub's height above
    /// z = 0, capped below R/2).
    pub fn with_ground_effect(mut self, on: bool) -> Quad3d {
        self.plant.ground_effect = on;
        self
    }

    /// The model's numbers (the ground flag is off: the flight loop applies the contact rule).
    pub fn plant(&self) -> &Plant<f64> {
        &self.plant
    }

    /// Whether the motor speeds are states (17 components) rather than following the command.
    pub fn motor_dynamics(&self) -> bool {
        self.plant.motor_lag
    }

    /// Whether drag is modelled.
    pub fn drag(&self) -> bool {
        self.plant.drag_on
    }

    /// Whether the aerodynamics are modelled.
    pub fn aero(&self) -> bool {
        self.plant.aero_on
    }

    /// Whether the ground effect is modelled.
    pub fn ground_effect(&self) -> bool {
        self.plant.ground_effect
    }

    /// A state at rest at `position` [m] with identity attitude; motors (if modelled) at
    /// `omega` [rad/s].
    pub fn rest_state(&self, position: [f64; 3], omega: f64) -> Vec<f64> {
        let mut x = vec![0.0; self.dim()];
        x[POS].copy_from_slice(&position);
        x[QUAT.start] = 1.0;
        if self.plant.motor_lag {
            x[MOTORS].fill(omega);
        }
        x
    }

    /// Rotation body → world of the (normalised) attitude in `x`.
    pub fn rotation(x: &[f64]) -> Matrix3<f64> {
        let r = rotation(&quaternion(x));
        Matrix3::from_fn(|i, j| r[i][j])
    }

    /// Rescales the quaternion in `x` to unit norm (a projection for fixed-step methods).
    pub fn normalize(x: &mut [f64]) {
        normalize(&mut x[QUAT]);
    }

    /// Roll, pitch, yaw [rad] (Z-Y-X Euler angles) of the attitude in `x`.
    pub fn euler_angles(x: &[f64]) -> [f64; 3] {
        let [w, i, j, k] = quaternion(x);
        let (r, p, y) = UnitQuaternion::from_quaternion(Quaternion::new(w, i, j, k)).euler_angles();
        [r, p, y]
    }
}

impl Dynamics for Quad3d {
    /// Commanded motor speeds [rad/s], clamped to the motors' range.
    type Input = [f64; 4];

    fn states(&self) -> &[Column] {
        if self.plant.motor_lag {
            &COLUMNS
        } else {
            &COLUMNS[..RIGID_DIM]
        }
    }

    #[inline(always)]
    fn deriv(&self, _t: f64, x: &[f64], omega_cmd: &[f64; 4], dx: &mut [f64]) {
        deriv(&self.plant, x, omega_cmd, &[0.0; 3], dx);
    }

    /// The drag and the aerodynamics act on the airspeed v − `wind` [m/s, world frame].
    #[inline(always)]
    fn deriv_wind(
        &self,
        _t: f64,
        x: &[f64],
        omega_cmd: &[f64; 4],
        wind: &[f64; 3],
        dx: &mut [f64],
    ) {
        deriv(&self.plant, x, omega_cmd, wind, dx);
    }

    fn contact(&self) -> Option<Contact> {
        Some(CONTACT)
    }

    fn project(&self, x: &mut [f64]) {
        Quad3d::normalize(x);
    }
}

/// The attitude quaternion (qw, qx, qy, qz) in the state `x`.
#[inline(always)]
pub fn quaternion<T: Copy>(x: &[T]) -> [T; 4] {
    [
        x[QUAT.start],
        x[QUAT.start + 1],
        x[QUAT.start + 2],
        x[QUAT.start + 3],
    ]
}

/// The model's numbers in a [`Real`] type: `f64` for one vehicle, [`crate::lanes::Lanes`] for
/// many side by side (see [`Quad3d`] for their meaning and units). The flags are the model's
/// structure, shared by all lanes. Divisions are slow, so the model keeps reciprocals. With
/// `ground` set, [`deriv`] applies the ground's contact rule itself (the SIMD batch does; a
/// single flight leaves it to the flight loop, which computes the same).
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
    /// Parasitic drag coefficients c_Dx, c_Dy, c_Dz [N/(m/s)²] (used with `aero_on`).
    pub c_d: [T; 3],
    /// Rotor drag coefficient k_d [N/((rad/s)·(m/s))] (used with `aero_on`).
    pub k_d: T,
    /// Induced-inflow coefficient k_z [N/((rad/s)·(m/s))] (used with `aero_on`).
    pub k_z: T,
    /// Translational-lift coefficient k_h [N/(m/s)²] (used with `aero_on`).
    pub k_h: T,
    /// Flapping-moment coefficient k_flap [N·m/((rad/s)·(m/s))] (used with `aero_on`).
    pub k_flap: T,
    /// (R/4)² [m²] of the rotor radius R (used with `ground_effect`).
    pub ge_k: T,
    /// The height [m] below which the ground effect stops growing, R/2 (used with
    /// `ground_effect`).
    pub ge_z_min: T,
    /// Motor speeds are states (17 components) rather than following the command (13).
    pub motor_lag: bool,
    /// Drag is modelled.
    pub drag_on: bool,
    /// The aerodynamics are modelled.
    pub aero_on: bool,
    /// The ground effect is modelled.
    pub ground_effect: bool,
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
/// under commanded motor speeds `omega_cmd` [rad/s] in the wind `wind` [m/s, world frame]
/// (only the drag and the aerodynamics read it).
#[inline(always)]
pub fn deriv<T: Real>(p: &Plant<T>, x: &[T], omega_cmd: &[T; 4], wind: &[T; 3], dx: &mut [T]) {
    let cmd = omega_cmd.map(|w| w.max(p.omega_min).min(p.omega_max));
    let omega: [T; 4] = if p.motor_lag {
        let w: [T; 4] = array(|i| x[MOTORS.start + i]);
        for i in 0..4 {
            dx[MOTORS.start + i] = (cmd[i] - w[i]) * p.inv_tau_m;
        }
        w
    } else {
        cmd
    };
    // Rotor forces and body moments.
    let zero = T::splat(0.0);
    let r = rotation(&quaternion(x));
    let (mut thrust, mut tx, mut ty, mut tz) = (zero, zero, zero, zero);
    // Two loops, so that the flag is tested once (not per rotor) and the loop without ground
    // effect is the model's original one.
    if p.ground_effect {
        for i in 0..4 {
            // The hub's height: z + (R·r_i)_z, r_i = (x_i, y_i, 0).
            let z = x[POS.start + 2] + r[2][0] * p.rotors[i][0] + r[2][1] * p.rotors[i][1];
            let f = p.k_f * omega[i] * omega[i] * aero::ground_effect_ratio(p.ge_k, p.ge_z_min, z);
            thrust = thrust + f;
            tx = tx + p.rotors[i][1] * f;
            ty = ty - p.rotors[i][0] * f;
            tz = tz + p.k_m * SPIN[i] * omega[i] * omega[i];
        }
    } else {
        for i in 0..4 {
            let f = p.k_f * omega[i] * omega[i];
            thrust = thrust + f;
            tx = tx + p.rotors[i][1] * f;
            ty = ty - p.rotors[i][0] * f;
            tz = tz + p.k_m * SPIN[i] * omega[i] * omega[i];
        }
    }
    let mut fb = [zero, zero, thrust];
    let (q0, w0) = (QUAT.start, RATES.start);
    let (wp, wq, wr) = (x[w0], x[w0 + 1], x[w0 + 2]);
    if p.drag_on || p.aero_on {
        // The body airspeed Rᵀ·(v − wind).
        let v0 = VEL.start;
        let va = [x[v0] - wind[0], x[v0 + 1] - wind[1], x[v0 + 2] - wind[2]];
        let vb: [T; 3] = array(|j| r[0][j] * va[0] + r[1][j] * va[1] + r[2][j] * va[2]);
        if p.drag_on {
            for j in 0..3 {
                fb[j] = fb[j] - p.drag[j] * vb[j];
            }
        }
        if p.aero_on {
            let mut tb = [tx, ty, tz];
            aero::wrench(p, &vb, &[wp, wq, wr], &omega, &mut fb, &mut tb);
            [tx, ty, tz] = tb;
        }
    }
    let acc: [T; 3] = array(|i| (r[i][0] * fb[0] + r[i][1] * fb[1] + r[i][2] * fb[2]) * p.inv_mass);
    let acc = [acc[0], acc[1], acc[2] - p.g];
    for i in 0..3 {
        dx[POS.start + i] = x[VEL.start + i];
        dx[VEL.start + i] = acc[i];
    }
    // Quaternion kinematics with norm stabilisation.
    let [qw, qx, qy, qz] = quaternion(x);
    let err = qw * qw + qx * qx + qy * qy + qz * qz - 1.0;
    dx[q0] = (-qx * wp - qy * wq - qz * wr) * 0.5 - err * qw;
    dx[q0 + 1] = (qw * wp + qy * wr - qz * wq) * 0.5 - err * qx;
    dx[q0 + 2] = (qw * wq - qx * wr + qz * wp) * 0.5 - err * qy;
    dx[q0 + 3] = (qw * wr + qx * wq - qy * wp) * 0.5 - err * qz;
    // Euler's equations, diagonal inertia.
    let [ixx, iyy, izz] = p.inertia;
    let [jx, jy, jz] = p.inv_inertia;
    dx[w0] = (tx - (izz - iyy) * wq * wr) * jx;
    dx[w0 + 1] = (ty - (ixx - izz) * wp * wr) * jy;
    dx[w0 + 2] = (tz - (iyy - ixx) * wp * wq) * jz;
    if p.ground {
        // Resting on the ground: the contact holds position, velocity and attitude
        // (`Contact::apply` with `CONTACT`, lane by lane).
        let rest = T::and(
            T::and(x[CONTACT.z].le(zero), x[CONTACT.vz].le(zero)),
            acc[2].le(zero),
        );
        if T::any(rest) {
            for d in &mut dx[..CONTACT.held] {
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
            let m = Quad3d::new(&v, 9.81, Layout::X, lag);
            let x = m.rest_state([1.0, 2.0, 3.0], w);
            let mut dx = vec![1.0; m.dim()];
            m.deriv(0.0, &x, &[w; 4], &mut dx);
            assert!(dx.iter().all(|d| d.abs() < 1e-12), "{dx:?}");
        }
    }

    #[test]
    fn speed_limits_clamp_the_command() {
        let v = Vehicle::crazyflie();
        let m = Quad3d::new(&v, 9.81, Layout::X, false);
        let x = m.rest_state([0.0; 3], 0.0);
        let mut a = vec![0.0; 13];
        let mut b = vec![0.0; 13];
        m.deriv(0.0, &x, &[5000.0; 4], &mut a);
        m.deriv(0.0, &x, &[2500.0; 4], &mut b);
        assert_eq!(a, b);
        assert!((a[5] - (4.0 * 2.3e-8 * 2500.0f64.powi(2) / 0.03 - 9.81)).abs() < 1e-12);
    }
}
