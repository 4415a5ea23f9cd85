//! The SE(3) geometric tracking controller of Lee, Leok and McClamroch ("Geometric tracking
//! control of a quadrotor UAV on SE(3)", IEEE CDC 2010), in the form RotorPy implements
//! (`rotorpy/controllers/quadrotor_control.py`, `SE3Control`), with RotorPy's Crazyflie gains as
//! defaults.
//!
//! Position loop: F_des = m·(−Kp·e_x − Kd·e_v + a_ref + g·ẑ); thrust u1 = F_des·b3.
//! Attitude: b3_des = F_des/|F_des|, b2_des = b3_des × c1 / |…| with c1 = (cos ψ, sin ψ, 0),
//! b1_des = b2_des × b3_des; e_R = ½·vee(R_desᵀR − RᵀR_des), e_ω = ω − (0, 0, ψ̇_ref);
//! moments u2 = I·(−kR·e_R − kω·e_ω) + ω × I·ω. The mixer turns (u1, u2) into motor thrusts
//! (clamped at zero) and speeds ω_i = sqrt(F_i/kF), clamped to the motors' speed range.

use super::{Controller, FlatOutput, Observation};
use crate::lanes::{array, Real};
use crate::model::quad3d::{quaternion, rotation, INPUTS, POS, RATES, VEL};
use crate::model::{Column, Layout, Mixer, Vehicle};

/// Gains of the geometric controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricGains {
    /// Position gains per world axis [1/s²].
    pub kp_pos: [f64; 3],
    /// Velocity gains per world axis [1/s].
    pub kd_pos: [f64; 3],
    /// Attitude gain [1/s²].
    pub kp_att: f64,
    /// Body-rate gain [1/s].
    pub kd_att: f64,
}

impl GeometricGains {
    /// Each gain named with its unit (`kp_pos_1_per_s2`, per world axis x, y, z), as a
    /// MAT-file's `info.controller.gains` lists it.
    pub fn named(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![
            ("kp_pos_1_per_s2", self.kp_pos.to_vec()),
            ("kd_pos_1_per_s", self.kd_pos.to_vec()),
            ("kp_att_1_per_s2", vec![self.kp_att]),
            ("kd_att_1_per_s", vec![self.kd_att]),
        ]
    }
}

impl Default for GeometricGains {
    /// RotorPy 3.0.0's gains for the Crazyflie: kp_pos = (6.5, 6.5, 15), kd_pos = (4, 4, 9)
    /// (`SE3Control`), kp_att = 310, kd_att = 57 (`crazyflie_params.py`).
    fn default() -> Self {
        GeometricGains {
            kp_pos: [6.5, 6.5, 15.0],
            kd_pos: [4.0, 4.0, 9.0],
            kp_att: 310.0,
            kd_att: 57.0,
        }
    }
}

/// The controller's output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricCommand {
    /// Collective thrust u1 [N].
    pub thrust: f64,
    /// Body moments u2 [N·m].
    pub moments: [f64; 3],
    /// Commanded motor speeds [rad/s].
    pub omega: [f64; 4],
}

/// The SE(3) controller for one vehicle. Its numbers ([`Se3`]) are derived once, when it is
/// built.
#[derive(Debug, Clone, PartialEq)]
pub struct Geometric {
    se3: Se3<f64>,
}

impl Geometric {
    /// The controller for `vehicle` under gravity `g` [m/s²] with rotors in `layout` (its mass,
    /// inertia, kF, mixer and motor speed range: commands are clamped to that range, as a motor
    /// controller does).
    pub fn new(vehicle: &Vehicle, g: f64, layout: Layout, gains: GeometricGains) -> Geometric {
        let mixer = Mixer::new(vehicle, layout);
        Geometric {
            se3: Se3 {
                kp_pos: gains.kp_pos,
                kd_pos: gains.kd_pos,
                kp_att: gains.kp_att,
                kd_att: gains.kd_att,
                mass: vehicle.mass,
                inertia: [vehicle.ixx, vehicle.iyy, vehicle.izz],
                g,
                inv_k_f: 1.0 / vehicle.k_f,
                to_thrusts: std::array::from_fn(|i| {
                    std::array::from_fn(|j| mixer.to_thrusts[(i, j)])
                }),
                omega_min: vehicle.omega_min,
                omega_max: vehicle.omega_max,
            },
        }
    }

    /// The controller's numbers as [`Se3`] values.
    pub fn se3(&self) -> Se3<f64> {
        self.se3
    }

    /// The command for 3D state `x` (see `model::quad3d`) and reference `r`.
    #[inline]
    pub fn command(&self, x: &[f64], r: &FlatOutput) -> GeometricCommand {
        let c = command(&self.se3, x, &Target::from(r));
        GeometricCommand {
            thrust: c.thrust,
            moments: c.moments,
            omega: c.omega,
        }
    }
}

impl Controller for Geometric {
    /// Commanded motor speeds [rad/s].
    type Input = [f64; 4];

    fn recorded(&self) -> &[Column] {
        &INPUTS
    }

    #[inline(always)]
    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> [f64; 4] {
        command(&self.se3, obs.x, &Target::from(&obs.target)).omega
    }

    fn record(&self, _obs: &Observation<'_>, omega: &[f64; 4], out: &mut Vec<f64>) {
        out.extend_from_slice(omega);
    }

    fn describe(&self, _segment: usize, _target: &FlatOutput) -> String {
        "closed loop (geometric)".into()
    }
}

impl From<&FlatOutput> for Target<f64> {
    /// The point with its yaw as cosine and sine.
    #[inline(always)]
    fn from(r: &FlatOutput) -> Target<f64> {
        let (s, c) = r.yaw.sin_cos();
        Target {
            pos: r.pos,
            vel: r.vel,
            acc: r.acc,
            yaw_cos: c,
            yaw_sin: s,
            yaw_rate: r.yaw_rate,
        }
    }
}

/// The controller's numbers in a [`Real`] type (one vehicle, or many side by side); see
/// [`Geometric`] and [`GeometricGains`] for their meaning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Se3<T> {
    /// Position gains per world axis [1/s²].
    pub kp_pos: [T; 3],
    /// Velocity gains per world axis [1/s].
    pub kd_pos: [T; 3],
    /// Attitude gain [1/s²].
    pub kp_att: T,
    /// Body-rate gain [1/s].
    pub kd_att: T,
    /// Mass [kg].
    pub mass: T,
    /// Diagonal inertia [kg·m²].
    pub inertia: [T; 3],
    /// Gravity [m/s²].
    pub g: T,
    /// 1/kF [(rad/s)²/N].
    pub inv_k_f: T,
    /// The inverse mixer, row-major: [F1..F4] = M·[T, τx, τy, τz].
    pub to_thrusts: [[T; 4]; 4],
    /// Lowest motor speed [rad/s].
    pub omega_min: T,
    /// Highest motor speed [rad/s].
    pub omega_max: T,
}

/// A reference point in a [`Real`] type, with the yaw as its cosine and sine.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target<T> {
    /// Position [m].
    pub pos: [T; 3],
    /// Velocity [m/s].
    pub vel: [T; 3],
    /// Acceleration [m/s²].
    pub acc: [T; 3],
    /// cos(yaw).
    pub yaw_cos: T,
    /// sin(yaw).
    pub yaw_sin: T,
    /// Yaw rate [rad/s].
    pub yaw_rate: T,
}

/// The controller's output in a [`Real`] type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command<T> {
    /// Collective thrust u1 [N].
    pub thrust: T,
    /// Body moments u2 [N·m].
    pub moments: [T; 3],
    /// Commanded motor speeds [rad/s].
    pub omega: [T; 4],
}

/// The cross product a × b.
#[inline(always)]
pub(crate) fn cross<T: Real>(a: [T; 3], b: [T; 3]) -> [T; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn norm<T: Real>(a: [T; 3]) -> T {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

/// The geometric controller `c`'s command for 3D state `x` and target `r` (the module docs
/// give the law).
#[inline(always)]
pub fn command<T: Real>(c: &Se3<T>, x: &[T], r: &Target<T>) -> Command<T> {
    let m = c.mass;
    let mut f_des: [T; 3] = array(|i| {
        let ex = x[POS.start + i] - r.pos[i];
        let ev = x[VEL.start + i] - r.vel[i];
        m * (-(c.kp_pos[i] * ex) - c.kd_pos[i] * ev + r.acc[i])
    });
    f_des[2] = f_des[2] + m * c.g;
    let rot = rotation(&quaternion(x));
    let col = |j: usize| [rot[0][j], rot[1][j], rot[2][j]];
    let b3 = col(2);
    let thrust = f_des[0] * b3[0] + f_des[1] * b3[1] + f_des[2] * b3[2];
    // Desired attitude; a vanishing F_des (free fall wanted) keeps the current b3.
    let tiny = T::splat(1e-12);
    let n = norm(f_des);
    let big = n.gt(tiny);
    let inv_n = T::splat(1.0) / n;
    let b3_des: [T; 3] = array(|i| T::select(big, f_des[i] * inv_n, b3[i]));
    let zero = T::splat(0.0);
    let b2_raw = cross(b3_des, [r.yaw_cos, r.yaw_sin, zero]);
    let n2 = norm(b2_raw);
    let big2 = n2.gt(tiny);
    let b1_cur = col(1);
    let inv_n2 = T::splat(1.0) / n2;
    let b2_des: [T; 3] = array(|i| T::select(big2, b2_raw[i] * inv_n2, b1_cur[i]));
    let b1_des = cross(b2_des, b3_des);
    // Columns of R_des. S = R_desᵀ·R; e_R = ½·vee(S − Sᵀ) = ½·(S21 − S12, S02 − S20, S10 − S01).
    let rd = [b1_des, b2_des, b3_des];
    let s = |i: usize, j: usize| rd[i][0] * rot[0][j] + rd[i][1] * rot[1][j] + rd[i][2] * rot[2][j];
    let e_r = [
        (s(2, 1) - s(1, 2)) * 0.5,
        (s(0, 2) - s(2, 0)) * 0.5,
        (s(1, 0) - s(0, 1)) * 0.5,
    ];
    let w = [x[RATES.start], x[RATES.start + 1], x[RATES.start + 2]];
    let e_w = [w[0], w[1], w[2] - r.yaw_rate];
    let inertia = c.inertia;
    let iw = [inertia[0] * w[0], inertia[1] * w[1], inertia[2] * w[2]];
    let gyro = cross(w, iw);
    let moments: [T; 3] =
        array(|i| inertia[i] * (-(c.kp_att * e_r[i]) - c.kd_att * e_w[i]) + gyro[i]);
    let wrench = [thrust, moments[0], moments[1], moments[2]];
    let omega = motor_speeds(&c.to_thrusts, c.inv_k_f, c.omega_min, c.omega_max, &wrench);
    Command {
        thrust,
        moments,
        omega,
    }
}

/// Motor speeds [rad/s] for a wanted `wrench` [T, τx, τy, τz] (N, N·m): per-motor thrusts
/// `to_thrusts`·wrench (the inverse mixer, row-major), each clamped at zero (a rotor cannot
/// pull), then ω_i = sqrt(F_i·`inv_k_f`) clamped to [`omega_min`, `omega_max`] — the last step
/// of [`command`], shared with the inner loops of [`crate::control::inner`].
#[inline(always)]
pub fn motor_speeds<T: Real>(
    to_thrusts: &[[T; 4]; 4],
    inv_k_f: T,
    omega_min: T,
    omega_max: T,
    wrench: &[T; 4],
) -> [T; 4] {
    let zero = T::splat(0.0);
    array(|i| {
        let row = to_thrusts[i];
        let f = (row[0] * wrench[0] + row[1] * wrench[1] + row[2] * wrench[2] + row[3] * wrench[3])
            .max(zero);
        (f * inv_k_f).sqrt().max(omega_min).min(omega_max)
    })
}
