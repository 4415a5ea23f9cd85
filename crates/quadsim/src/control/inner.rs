//! Inner loops: what an action means, at the three levels of RotorPy's control abstractions
//! (`control_abstraction` in `rotorpy/vehicles/multirotor.py`: `cmd_motor_speeds`,
//! `cmd_ctbr`, `cmd_ctatt`), each ending in commanded motor speeds for the 3D model.
//!
//! - [`ActionLevel::MotorSpeeds`]: the action is the four commanded motor speeds [rad/s], as
//!   is (the plant clamps them to its speed range).
//! - [`ActionLevel::ThrustRates`]: the action is [T, p, q, r]: collective thrust T [N] and
//!   body rates [rad/s]. Moments τ = J·(k_rate ⊙ (ω_des − ω)) + ω × Jω (a proportional rate
//!   loop with the gyroscopic moment cancelled).
//! - [`ActionLevel::ThrustAttitude`]: the action is [T, φ, θ, ψ]: collective thrust T [N] and
//!   roll, pitch, yaw [rad] as Z-Y-X Euler angles ([`crate::model::Quad3d::euler_angles`]):
//!   R_des = Rz(ψ)·Ry(θ)·Rx(φ); e_R = ½·vee(R_desᵀR − RᵀR_des);
//!   τ = J·(−kp_att·e_R − kd_att·ω) + ω × Jω (the attitude law of the geometric controller with
//!   a zero yaw-rate reference).
//!
//! Both thrust levels end as the geometric controller does
//! ([`crate::control::geometric::motor_speeds`]): per-motor thrusts from the inverse mixer
//! applied to [T, τx, τy, τz], each clamped at zero, speeds ω_i = sqrt(F_i/kF) clamped to the
//! motors' range. The inner loop's numbers ([`Inner`]) are what the flight computer believes
//! (the nominal vehicle), which may differ from the plant's.
//!
//! Written once over [`Real`]: with `f64` for one vehicle ([`InnerLoop`], a [`Controller`]
//! that `sim::fly` flies), with [`Lanes`] for many side by side (`sim::vector`), bitwise the
//! same per lane. An action is turned into a [`Setpoint`] once (the sines and cosines of its
//! angles) and tracked at every inner-loop tick ([`track`]).

use super::geometric::{cross, motor_speeds};
use super::{Controller, FlatOutput, Observation};
use crate::lanes::{Lanes, Real};
use crate::model::quad3d::{quaternion, rotation, INPUTS, RATES};
use crate::model::{Column, Layout, Mixer, Vehicle};

/// What an action is (RotorPy's control abstractions); every level takes four numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ActionLevel {
    /// Four commanded motor speeds [rad/s] (the plant clamps them to its limits).
    MotorSpeeds,
    /// Collective thrust T [N], body rates p, q, r [rad/s].
    #[default]
    ThrustRates,
    /// Collective thrust T [N], roll, pitch, yaw [rad] (Z-Y-X Euler angles, as
    /// [`crate::model::Quad3d::euler_angles`]).
    ThrustAttitude,
}

impl ActionLevel {
    /// Every level, in the order of the enum.
    pub const ALL: [ActionLevel; 3] = [
        ActionLevel::MotorSpeeds,
        ActionLevel::ThrustRates,
        ActionLevel::ThrustAttitude,
    ];

    /// A short key: `motor_speeds`, `thrust_rates` or `thrust_attitude`.
    pub fn key(self) -> &'static str {
        match self {
            ActionLevel::MotorSpeeds => "motor_speeds",
            ActionLevel::ThrustRates => "thrust_rates",
            ActionLevel::ThrustAttitude => "thrust_attitude",
        }
    }

    /// The level called `key` (see [`ActionLevel::key`]).
    pub fn from_key(key: &str) -> Option<ActionLevel> {
        ActionLevel::ALL.into_iter().find(|l| l.key() == key)
    }

    /// Name, label and unit of each of the action's four numbers.
    pub fn columns(self) -> &'static [Column; 4] {
        const RATES_COLS: [Column; 4] = [
            Column::new("thrust", "Collective thrust T", "N"),
            Column::new("p_cmd", "Commanded roll rate p", "rad/s"),
            Column::new("q_cmd", "Commanded pitch rate q", "rad/s"),
            Column::new("r_cmd", "Commanded yaw rate r", "rad/s"),
        ];
        const ATT_COLS: [Column; 4] = [
            Column::new("thrust", "Collective thrust T", "N"),
            Column::new("roll_cmd", "Commanded roll φ", "rad"),
            Column::new("pitch_cmd", "Commanded pitch θ", "rad"),
            Column::new("yaw_cmd", "Commanded yaw ψ", "rad"),
        ];
        match self {
            ActionLevel::MotorSpeeds => &INPUTS,
            ActionLevel::ThrustRates => &RATES_COLS,
            ActionLevel::ThrustAttitude => &ATT_COLS,
        }
    }
}

/// Gains of the inner loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerGains {
    /// Body-rate gains k_rate per body axis [1/s] ([`ActionLevel::ThrustRates`]).
    pub rate: [f64; 3],
    /// Attitude gain [1/s²] ([`ActionLevel::ThrustAttitude`]).
    pub kp_att: f64,
    /// Body-rate damping of the attitude loop [1/s] ([`ActionLevel::ThrustAttitude`]).
    pub kd_att: f64,
}

impl Default for InnerGains {
    /// Gains that fly the Crazyflie preset stably with its motor lag (τm = 72 ms) at a 500 Hz
    /// inner loop: k_rate = 7 /s, kp_att = 14 /s², kd_att = 6.4 /s.
    ///
    /// Linearised about hover, one axis sees the commanded angular acceleration through the
    /// motors' first-order lag: ω̇ = a, τm·ȧ = a_cmd − a. The rate loop a_cmd = k·(ω_des − ω)
    /// then has the poles of τm·s² + s + k: k = 7 puts them at −6.94 ± 7.00i (damping 0.70;
    /// larger k only adds oscillation, since their real part is −1/(2τm) once complex). The
    /// attitude loop a_cmd = −kp·e − kd·ω has those of τm·s³ + s² + kd·s + kp (stable when
    /// kd > τm·kp): kp = 14, kd = 6.4 put them at −5 ± 5i and −3.89 (damping 0.71; the three
    /// poles sum to −1/τm, so the lag caps the speed of any stable design). The gains of the
    /// geometric controller (310, 57) are stable too but ring (−4.05 ± 27.0i, damping 0.15).
    /// At 500 Hz the zero-order hold changes these poles by well under 2 % (k·h = 0.014).
    /// Without motor lag the rate loop is first order with time constant 1/k_rate = 0.14 s
    /// and the attitude loop s² + kd·s + kp (damping 0.86). `tests/vector.rs` flies both.
    fn default() -> Self {
        InnerGains {
            rate: [7.0; 3],
            kp_att: 14.0,
            kd_att: 6.4,
        }
    }
}

impl InnerGains {
    /// The first gain that is not a finite number, by name (`rate[0]` … `kd_att`).
    pub fn non_finite(&self) -> Option<(&'static str, f64)> {
        let named = [
            ("rate[0]", self.rate[0]),
            ("rate[1]", self.rate[1]),
            ("rate[2]", self.rate[2]),
            ("kp_att", self.kp_att),
            ("kd_att", self.kd_att),
        ];
        named.into_iter().find(|(_, v)| !v.is_finite())
    }
}

/// The inner loop's numbers in a [`Real`] type (one vehicle, or many side by side): the
/// nominal vehicle's inertia, inverse mixer, 1/kF and speed range, and the gains. Built once
/// from a [`Vehicle`] and a [`Layout`], like the geometric controller's
/// [`crate::control::geometric::Se3`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inner<T> {
    /// Diagonal inertia [kg·m²].
    pub inertia: [T; 3],
    /// The inverse mixer, row-major: [F1..F4] = M·[T, τx, τy, τz].
    pub to_thrusts: [[T; 4]; 4],
    /// 1/kF [(rad/s)²/N].
    pub inv_k_f: T,
    /// Lowest motor speed [rad/s].
    pub omega_min: T,
    /// Highest motor speed [rad/s].
    pub omega_max: T,
    /// Body-rate gains [1/s].
    pub rate: [T; 3],
    /// Attitude gain [1/s²].
    pub kp_att: T,
    /// Body-rate damping of the attitude loop [1/s].
    pub kd_att: T,
}

impl Inner<f64> {
    /// The inner loop of `vehicle` with rotors in `layout` and `gains`. The vehicle should be
    /// valid ([`Vehicle::validate`]): its mixer is inverted here.
    pub fn new(vehicle: &Vehicle, layout: Layout, gains: InnerGains) -> Inner<f64> {
        let mixer = Mixer::new(vehicle, layout);
        Inner {
            inertia: [vehicle.ixx, vehicle.iyy, vehicle.izz],
            to_thrusts: std::array::from_fn(|i| std::array::from_fn(|j| mixer.to_thrusts[(i, j)])),
            inv_k_f: 1.0 / vehicle.k_f,
            omega_min: vehicle.omega_min,
            omega_max: vehicle.omega_max,
            rate: gains.rate,
            kp_att: gains.kp_att,
            kd_att: gains.kd_att,
        }
    }

    /// The same numbers in every one of N lanes.
    #[inline(always)]
    pub fn lanes<const N: usize>(&self) -> Inner<Lanes<N>> {
        let s = Lanes::<N>::splat;
        Inner {
            inertia: self.inertia.map(s),
            to_thrusts: self.to_thrusts.map(|r| r.map(s)),
            inv_k_f: s(self.inv_k_f),
            omega_min: s(self.omega_min),
            omega_max: s(self.omega_max),
            rate: self.rate.map(s),
            kp_att: s(self.kp_att),
            kd_att: s(self.kd_att),
        }
    }
}

/// A [`Real`] with sine and cosine (lane by lane for [`Lanes`], each lane as `f64::sin_cos`):
/// what turning Euler angles into a rotation needs.
pub trait Trig: Real {
    /// (sin, cos) of `self` [rad].
    fn sin_cos(self) -> (Self, Self);
}

impl Trig for f64 {
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
}

impl<const N: usize> Trig for Lanes<N> {
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let sc = self.0.map(f64::sin_cos);
        (Lanes::from_fn(|i| sc[i].0), Lanes::from_fn(|i| sc[i].1))
    }
}

/// The rotation body → world `r[i][j]` of roll `phi`, pitch `theta`, yaw `psi` [rad] as Z-Y-X
/// Euler angles: Rz(ψ)·Ry(θ)·Rx(φ) (the inverse of [`crate::model::Quad3d::euler_angles`]).
#[inline(always)]
pub fn euler_rotation<T: Trig>(phi: T, theta: T, psi: T) -> [[T; 3]; 3] {
    let (sf, cf) = phi.sin_cos();
    let (st, ct) = theta.sin_cos();
    let (sp, cp) = psi.sin_cos();
    [
        [cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf],
        [sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf],
        [-st, ct * sf, ct * cf],
    ]
}

/// An action made ready to track: the action and, for [`ActionLevel::ThrustAttitude`], the
/// desired attitude's rotation (computed once per action, not per inner-loop tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint<T> {
    level: ActionLevel,
    action: [T; 4],
    /// The columns of R_des (zero unless the level is an attitude).
    r_des_cols: [[T; 3]; 3],
}

impl<T: Trig> Setpoint<T> {
    /// `action` at `level` (see [`ActionLevel`] for its four numbers).
    #[inline(always)]
    pub fn new(level: ActionLevel, action: &[T; 4]) -> Setpoint<T> {
        let zero = T::splat(0.0);
        let r_des_cols = match level {
            ActionLevel::ThrustAttitude => {
                let r = euler_rotation(action[1], action[2], action[3]);
                std::array::from_fn(|j| [r[0][j], r[1][j], r[2][j]])
            }
            _ => [[zero; 3]; 3],
        };
        Setpoint {
            level,
            action: *action,
            r_des_cols,
        }
    }
}

impl<T: Copy> Setpoint<T> {
    /// The action's level.
    pub fn level(&self) -> ActionLevel {
        self.level
    }

    /// The action.
    pub fn action(&self) -> &[T; 4] {
        &self.action
    }
}

/// The commanded motor speeds [rad/s] of the inner loop `c` tracking `sp` from the 3D state
/// `x` (13 or 17 components, `model::quad3d`); the module docs give the laws.
#[inline(always)]
pub fn track<T: Real>(c: &Inner<T>, sp: &Setpoint<T>, x: &[T]) -> [T; 4] {
    let a = sp.action;
    if sp.level == ActionLevel::MotorSpeeds {
        return a;
    }
    let w = [x[RATES.start], x[RATES.start + 1], x[RATES.start + 2]];
    let j = c.inertia;
    let gyro = cross(w, [j[0] * w[0], j[1] * w[1], j[2] * w[2]]);
    let moments: [T; 3] = match sp.level {
        ActionLevel::MotorSpeeds | ActionLevel::ThrustRates => {
            std::array::from_fn(|i| j[i] * (c.rate[i] * (a[i + 1] - w[i])) + gyro[i])
        }
        ActionLevel::ThrustAttitude => {
            let rot = rotation(&quaternion(x));
            let rd = sp.r_des_cols;
            // S = R_desᵀ·R; e_R = ½·vee(S − Sᵀ) = ½·(S21 − S12, S02 − S20, S10 − S01), as the
            // geometric controller computes it.
            let s = |i: usize, k: usize| {
                rd[i][0] * rot[0][k] + rd[i][1] * rot[1][k] + rd[i][2] * rot[2][k]
            };
            let e_r = [
                (s(2, 1) - s(1, 2)) * 0.5,
                (s(0, 2) - s(2, 0)) * 0.5,
                (s(1, 0) - s(0, 1)) * 0.5,
            ];
            std::array::from_fn(|i| j[i] * (-(c.kp_att * e_r[i]) - c.kd_att * w[i]) + gyro[i])
        }
    };
    let wrench = [a[0], moments[0], moments[1], moments[2]];
    motor_speeds(&c.to_thrusts, c.inv_k_f, c.omega_min, c.omega_max, &wrench)
}

/// The commanded motor speeds [rad/s] of the inner loop `c` for `action` at `level` from the
/// 3D state `x`: [`track`] of [`Setpoint::new`] (which computes the attitude's sines and
/// cosines; a loop that holds an action over several ticks makes its setpoint once).
#[inline(always)]
pub fn inner_command<T: Trig>(
    c: &Inner<T>,
    level: ActionLevel,
    x: &[T],
    action: &[T; 4],
) -> [T; 4] {
    track(c, &Setpoint::new(level, action), x)
}

/// A [`Controller`] for the 3D model holding one action at one [`ActionLevel`]: its command
/// at every tick is [`track`] in `f64`, so `sim::fly` at a fixed rate flies exactly what the
/// vector environment (`sim::vector`) flies for one action period. Records the commanded
/// motor speeds.
#[derive(Debug, Clone, PartialEq)]
pub struct InnerLoop {
    inner: Inner<f64>,
    setpoint: Setpoint<f64>,
}

impl InnerLoop {
    /// The inner loop of `vehicle` (what the flight computer believes) with rotors in `layout`
    /// and `gains`, holding `action` at `level`.
    pub fn new(
        vehicle: &Vehicle,
        layout: Layout,
        level: ActionLevel,
        gains: InnerGains,
        action: [f64; 4],
    ) -> InnerLoop {
        InnerLoop {
            inner: Inner::new(vehicle, layout, gains),
            setpoint: Setpoint::new(level, &action),
        }
    }

    /// Holds `action` from now on (at the same level).
    pub fn set_action(&mut self, action: [f64; 4]) {
        self.setpoint = Setpoint::new(self.setpoint.level, &action);
    }

    /// The inner loop's numbers.
    pub fn inner(&self) -> &Inner<f64> {
        &self.inner
    }

    /// The held action's setpoint.
    pub fn setpoint(&self) -> &Setpoint<f64> {
        &self.setpoint
    }
}

impl Controller for InnerLoop {
    /// Commanded motor speeds [rad/s].
    type Input = [f64; 4];

    fn recorded(&self) -> &[Column] {
        &INPUTS
    }

    #[inline(always)]
    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> [f64; 4] {
        track(&self.inner, &self.setpoint, obs.x)
    }

    fn record(&self, _obs: &Observation<'_>, omega: &[f64; 4], out: &mut Vec<f64>) {
        out.extend_from_slice(omega);
    }

    fn describe(&self, _segment: usize, _target: &FlatOutput) -> String {
        format!(
            "inner loop ({})",
            self.setpoint.level.key().replace('_', " ")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::quad3d::QUAT;
    use crate::model::{Quad3d, G};
    use nalgebra::{Rotation3, UnitQuaternion};

    #[test]
    fn euler_rotation_is_zyx_and_inverts_euler_angles() {
        for (r, p, y) in [(0.2, -0.3, 1.1), (-1.0, 0.7, -2.5), (0.0, 0.0, 0.0)] {
            let m = euler_rotation(r, p, y);
            let n = Rotation3::from_euler_angles(r, p, y);
            for i in 0..3 {
                for j in 0..3 {
                    assert!((m[i][j] - n[(i, j)]).abs() < 1e-15, "{r} {p} {y}");
                }
            }
            let q = UnitQuaternion::from_rotation_matrix(&n);
            let mut x = [0.0; 13];
            x[QUAT].copy_from_slice(&[q.w, q.i, q.j, q.k]);
            let back = Quad3d::euler_angles(&x);
            for (a, b) in back.iter().zip([r, p, y]) {
                assert!((a - b).abs() < 1e-12, "{back:?}");
            }
        }
    }

    #[test]
    fn hover_actions_give_hover_speeds_and_lanes_match_f64() {
        let v = Vehicle::crazyflie();
        let c = Inner::new(&v, Layout::X, InnerGains::default());
        let x = Quad3d::new(&v, G, Layout::X, true).rest_state([0.0; 3], 0.0);
        let hover = v.hover_speed(G);
        let t = v.mass * G;
        for level in [ActionLevel::ThrustRates, ActionLevel::ThrustAttitude] {
            let w = inner_command(&c, level, &x, &[t, 0.0, 0.0, 0.0]);
            for wi in w {
                assert!(
                    (wi - hover).abs() < 1e-9 * hover,
                    "{level:?}: {wi} vs {hover}"
                );
            }
        }
        // Lanes: each lane as f64, for a state and action per lane.
        let cl = c.lanes::<4>();
        let xs: [[f64; 13]; 4] = std::array::from_fn(|l| {
            let mut s = [0.0; 13];
            s[..13].copy_from_slice(&x[..13]);
            let a = 0.1 * l as f64;
            s[QUAT.start] = (a / 2.0).cos();
            s[QUAT.start + 1] = (a / 2.0).sin();
            s[10] = 0.3 * l as f64;
            s[12] = -0.2;
            s
        });
        let acts: [[f64; 4]; 4] =
            std::array::from_fn(|l| [t * (0.8 + 0.1 * l as f64), 0.1, -0.2 * l as f64, 0.5]);
        let xl: [Lanes<4>; 13] = std::array::from_fn(|j| Lanes::from_fn(|l| xs[l][j]));
        let al: [Lanes<4>; 4] = std::array::from_fn(|j| Lanes::from_fn(|l| acts[l][j]));
        for level in ActionLevel::ALL {
            let wl = inner_command(&cl, level, &xl, &al);
            for l in 0..4 {
                let w = inner_command(&c, level, &xs[l], &acts[l]);
                for i in 0..4 {
                    assert_eq!(wl[i].0[l].to_bits(), w[i].to_bits(), "{level:?} lane {l}");
                }
            }
        }
    }

    #[test]
    fn moments_follow_the_laws() {
        let v = Vehicle::crazyflie();
        let g = InnerGains::default();
        let c = Inner::new(&v, Layout::X, g);
        let m = Mixer::new(&v, Layout::X);
        let mut x = Quad3d::new(&v, G, Layout::X, false).rest_state([0.0; 3], 0.0);
        let t = v.mass * G;
        // Rates: the wrench of the commanded speeds is [T, J·k·(ω_des − ω)] (ω = 0: no gyro).
        let w = inner_command(&c, ActionLevel::ThrustRates, &x, &[t, 1.0, -0.5, 0.2]);
        let f = crate::model::Thrusts(w.map(|w| v.k_f * w * w));
        let wr = m.wrench(&f);
        let want = [t, v.ixx * 7.0, -v.iyy * 3.5, v.izz * 1.4];
        for (a, b) in wr.iter().zip(want) {
            assert!((a - b).abs() < 1e-12 * t, "{wr:?} vs {want:?}");
        }
        // Attitude: level, commanded roll 0.2 → e_R = (−sin 0.2, 0, 0); rolling at p = 1 adds
        // −kd·J·p.
        x[10] = 1.0;
        let w = inner_command(&c, ActionLevel::ThrustAttitude, &x, &[t, 0.2, 0.0, 0.0]);
        let wr = m.wrench(&crate::model::Thrusts(w.map(|w| v.k_f * w * w)));
        let tx = v.ixx * (g.kp_att * 0.2f64.sin() - g.kd_att);
        assert!((wr[1] - tx).abs() < 1e-12, "{} vs {tx}", wr[1]);
        assert!(wr[2].abs() < 1e-12 && wr[3].abs() < 1e-12, "{wr:?}");
        // Motor speeds pass through.
        let a = [1.0, 2.0, 3000.0, -4.0];
        assert_eq!(inner_command(&c, ActionLevel::MotorSpeeds, &x, &a), a);
    }

    #[test]
    fn the_gyroscopic_moment_is_cancelled() {
        // Spinning at ω = (0.5, −1, 2): both laws add ω × Jω, written out here.
        let v = Vehicle::crazyflie();
        let g = InnerGains::default();
        let c = Inner::new(&v, Layout::X, g);
        let m = Mixer::new(&v, Layout::X);
        let mut x = Quad3d::new(&v, G, Layout::X, false).rest_state([0.0; 3], 0.0);
        let w = [0.5, -1.0, 2.0];
        x[RATES].copy_from_slice(&w);
        let (jx, jy, jz) = (v.ixx, v.iyy, v.izz);
        let gyro = [
            (jz - jy) * w[1] * w[2],
            (jx - jz) * w[2] * w[0],
            (jy - jx) * w[0] * w[1],
        ];
        let t = v.mass * G;
        let wd = [0.1, 0.2, 0.3];
        let cmd = inner_command(&c, ActionLevel::ThrustRates, &x, &[t, wd[0], wd[1], wd[2]]);
        let wr = m.wrench(&crate::model::Thrusts(cmd.map(|w| v.k_f * w * w)));
        let j = [jx, jy, jz];
        for i in 0..3 {
            let want = j[i] * g.rate[i] * (wd[i] - w[i]) + gyro[i];
            assert!(
                (wr[i + 1] - want).abs() < 1e-12,
                "axis {i}: {} vs {want}",
                wr[i + 1]
            );
        }
        // Level and commanded level: e_R = 0, τ = −kd·Jω + ω × Jω.
        let cmd = inner_command(&c, ActionLevel::ThrustAttitude, &x, &[t, 0.0, 0.0, 0.0]);
        let wr = m.wrench(&crate::model::Thrusts(cmd.map(|w| v.k_f * w * w)));
        for i in 0..3 {
            let want = -j[i] * g.kd_att * w[i] + gyro[i];
            assert!(
                (wr[i + 1] - want).abs() < 1e-12,
                "axis {i}: {} vs {want}",
                wr[i + 1]
            );
        }
    }

    #[test]
    fn keys_round_trip() {
        for l in ActionLevel::ALL {
            assert_eq!(ActionLevel::from_key(l.key()), Some(l));
        }
        assert_eq!(ActionLevel::from_key("rates"), None);
        assert_eq!(ActionLevel::default(), ActionLevel::ThrustRates);
    }
}
