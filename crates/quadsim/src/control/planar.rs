//! The planar cascade for the 2D model: position → roll → moment.
//!
//! Outer loop (world y, z): a_y = a_ref,y − kp_y·e_y − kd_y·ė_y and
//! a_z = a_ref,z − kp_z·e_z − kd_z·ė_z. The thrust must give g + a_z vertically and a_y
//! sideways; with dvy/dt = −(T/m)·sin φ the wanted roll is φ_d = atan2(−a_y, g + a_z)
//! (clamped to ±`max_roll`) and the thrust T = m·(g + a_z)/cos φ (using the actual roll, so the
//! vertical component is right while the roll settles). Inner loop: the moment
//! M = Ixx·(kR·(φ_d − φ) − kω·ωφ). The two sides' thrusts follow from T and M = L·(F₊ − F₋),
//! each clamped to [0, kF·ω_max²] per motor. Near hover the lateral loop is the same linear
//! cascade as the 3D controller's (with the roll sign of the lab handout's convention).

use super::{Controller, FlatOutput, Observation};
use crate::model::{Column, Thrusts, Vehicle};

/// What a planar flight records per row: the thrust of each side's motors.
pub const RECORDED: [Column; 2] = [
    Column {
        name: "F_plus",
        label: "Thrust per +y motor",
        unit: "N",
    },
    Column {
        name: "F_minus",
        label: "Thrust per −y motor",
        unit: "N",
    },
];

/// Gains of the planar cascade.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarGains {
    /// Lateral position gain [1/s²].
    pub kp_y: f64,
    /// Lateral velocity gain [1/s].
    pub kd_y: f64,
    /// Height gain [1/s²].
    pub kp_z: f64,
    /// Vertical velocity gain [1/s].
    pub kd_z: f64,
    /// Roll gain [1/s²].
    pub kp_roll: f64,
    /// Roll-rate gain [1/s].
    pub kd_roll: f64,
    /// Largest commanded roll [rad].
    pub max_roll: f64,
}

impl PlanarGains {
    /// Each gain named with its unit (`kp_y_1_per_s2`), as a MAT-file's
    /// `info.controller.gains` lists it.
    pub fn named(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![
            ("kp_y_1_per_s2", vec![self.kp_y]),
            ("kd_y_1_per_s", vec![self.kd_y]),
            ("kp_z_1_per_s2", vec![self.kp_z]),
            ("kd_z_1_per_s", vec![self.kd_z]),
            ("kp_roll_1_per_s2", vec![self.kp_roll]),
            ("kd_roll_1_per_s", vec![self.kd_roll]),
            ("max_roll_rad", vec![self.max_roll]),
        ]
    }
}

impl Default for PlanarGains {
    /// The 3D controller's Crazyflie gains (RotorPy): position 6.5 / 4 (lateral), 15 / 9
    /// (vertical), attitude 310 / 57; roll limited to 30°.
    fn default() -> Self {
        PlanarGains {
            kp_y: 6.5,
            kd_y: 4.0,
            kp_z: 15.0,
            kd_z: 9.0,
            kp_roll: 310.0,
            kd_roll: 57.0,
            max_roll: 30f64.to_radians(),
        }
    }
}

/// What the planar loop tracks: position, velocity and acceleration in (y, z).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlanarRef {
    /// Position (y, z) [m].
    pub pos: [f64; 2],
    /// Velocity [m/s].
    pub vel: [f64; 2],
    /// Acceleration [m/s²].
    pub acc: [f64; 2],
}

/// The planar controller for one vehicle.
#[derive(Debug, Clone, PartialEq)]
pub struct Planar {
    /// Gains.
    pub gains: PlanarGains,
    /// Mass [kg].
    pub mass: f64,
    /// Roll inertia [kg·m²].
    pub ixx: f64,
    /// Arm [m] (as the 2D model uses it).
    pub arm: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// Largest thrust of one motor [N].
    pub motor_thrust_max: f64,
}

impl Planar {
    /// The controller for `vehicle` under gravity `g`.
    pub fn new(vehicle: &Vehicle, g: f64, gains: PlanarGains) -> Planar {
        Planar {
            gains,
            mass: vehicle.mass,
            ixx: vehicle.ixx,
            arm: vehicle.arm,
            g,
            motor_thrust_max: vehicle.motor_thrust(vehicle.omega_max),
        }
    }

    /// Motor thrusts for 2D state `x = [y, z, φ, vy, vz, ωφ]` and reference `r`.
    pub fn command(&self, x: &[f64], r: &PlanarRef) -> Thrusts {
        let k = &self.gains;
        let ay = r.acc[0] - k.kp_y * (x[0] - r.pos[0]) - k.kd_y * (x[3] - r.vel[0]);
        let az = r.acc[1] - k.kp_z * (x[1] - r.pos[1]) - k.kd_z * (x[4] - r.vel[1]);
        let up = (self.g + az).max(0.0);
        let roll_d = (-ay).atan2(up).clamp(-k.max_roll, k.max_roll);
        let thrust = self.mass * up / x[2].cos().max(0.2);
        let moment = self.ixx * (k.kp_roll * (roll_d - x[2]) - k.kd_roll * x[5]);
        // T = 2F₊ + 2F₋, M = L·(2F₊ − 2F₋)
        let fmax = self.motor_thrust_max;
        let plus = (thrust / 4.0 + moment / (4.0 * self.arm)).clamp(0.0, fmax);
        let minus = (thrust / 4.0 - moment / (4.0 * self.arm)).clamp(0.0, fmax);
        Thrusts([plus, plus, minus, minus])
    }
}

impl Controller for Planar {
    /// Per-motor thrusts [N].
    type Input = Thrusts;

    fn recorded(&self) -> &[Column] {
        &RECORDED
    }

    #[inline]
    fn command(&self, obs: &Observation<'_>, _rate: &mut [f64]) -> Thrusts {
        let t = &obs.target;
        self.command(
            obs.x,
            &PlanarRef {
                pos: [t.pos[1], t.pos[2]],
                vel: [t.vel[1], t.vel[2]],
                acc: [t.acc[1], t.acc[2]],
            },
        )
    }

    fn record(&self, _obs: &Observation<'_>, u: &Thrusts, out: &mut Vec<f64>) {
        out.extend_from_slice(&[u.0[0], u.0[2]]);
    }

    fn describe(&self, _segment: usize, _target: &FlatOutput) -> String {
        "closed loop (planar cascade)".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_at_the_reference_is_the_weight_on_all_motors() {
        let v = Vehicle::crazyflie();
        let p = Planar::new(&v, 9.81, PlanarGains::default());
        let u = p.command(
            &[1.0, 2.0, 0.0, 0.0, 0.0, 0.0],
            &PlanarRef {
                pos: [1.0, 2.0],
                ..Default::default()
            },
        );
        for f in u.0 {
            assert!((f - v.mass * 9.81 / 4.0).abs() < 1e-15);
        }
    }

    #[test]
    fn a_target_in_plus_y_rolls_negative() {
        // dvy/dt = −(T/m)·sin φ: to accelerate toward +y the body rolls negative, so the −y
        // side pushes harder.
        let v = Vehicle::crazyflie();
        let p = Planar::new(&v, 9.81, PlanarGains::default());
        let u = p.command(
            &[0.0; 6],
            &PlanarRef {
                pos: [1.0, 0.0],
                ..Default::default()
            },
        );
        assert!(u.0[2] > u.0[0], "{:?}", u.0);
    }
}
