//! Altitude PID for the 1D (vertical) model, with thrust saturation and anti-windup.
//!
//! Thrust T = m·(g + a_ref + kp·e + ki·∫e + kd·(vz_ref − vz)) with e = z_ref − z, clamped to
//! [0, T_max]. With the feed-forward m·g and no saturation the closed loop is exactly linear,
//! z̈ = a_ref + kp·e + ki·∫e + kd·ė: with ki = 0 a second-order system with ωn = √kp and
//! ζ = kd/(2√kp); with ki > 0 the third-order system s³ + kd·s² + kp·s + ki.
//!
//! Anti-windup by conditional integration: while the thrust is saturated and the error would
//! push it further into saturation, the integral stops.
//!
//! As a [`Controller`] it tracks the target's height, vertical velocity and acceleration, keeps
//! ∫e as its one state, and records the commanded total thrust and the per-motor speed it needs.

use super::{Controller, FlatOutput, Observation};
use crate::model::{Column, Thrusts, Vehicle};

/// What an altitude flight records per row: the total thrust and the per-motor speed it needs.
pub const RECORDED: [Column; 2] = [
    Column {
        name: "thrust",
        label: "Total thrust T",
        unit: "N",
    },
    Column {
        name: "omega",
        label: "Motor speed ω (each)",
        unit: "rad/s",
    },
];

/// PID gains, as accelerations per unit error: kp [1/s²], ki [1/s³], kd [1/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeGains {
    /// Proportional gain [1/s²].
    pub kp: f64,
    /// Integral gain [1/s³].
    pub ki: f64,
    /// Derivative gain [1/s].
    pub kd: f64,
}

impl AltitudeGains {
    /// Each gain named with its unit (`kp_1_per_s2`), as a MAT-file's `info.controller.gains`
    /// lists it.
    pub fn named(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![
            ("kp_1_per_s2", vec![self.kp]),
            ("ki_1_per_s3", vec![self.ki]),
            ("kd_1_per_s", vec![self.kd]),
        ]
    }
}

impl Default for AltitudeGains {
    /// kp = 4, kd = 3 (PD part: ωn = 2 rad/s, ζ = 0.75) and a slow integral ki = 0.1, which
    /// removes steady errors (a wrong mass, say) without the long tail a larger ki gives. For a
    /// step, the linear loop's response (matrix exponential) overshoots by 4.7 % and settles to
    /// 2 % in 3.9 s; `tests/control_altitude.rs` checks the simulation against it.
    fn default() -> Self {
        AltitudeGains {
            kp: 4.0,
            ki: 0.1,
            kd: 3.0,
        }
    }
}

/// What the altitude loop tracks at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AltitudeRef {
    /// Height [m].
    pub z: f64,
    /// Vertical velocity [m/s].
    pub vz: f64,
    /// Vertical acceleration feed-forward [m/s²].
    pub az: f64,
}

/// The altitude controller.
#[derive(Debug, Clone, PartialEq)]
pub struct AltitudePid {
    /// Gains.
    pub gains: AltitudeGains,
    /// Vehicle mass [kg] (feed-forward and scaling).
    pub mass: f64,
    /// Gravity [m/s²].
    pub g: f64,
    /// Largest total thrust the motors give [N].
    pub thrust_max: f64,
    /// Conditional integration on saturation.
    pub anti_windup: bool,
    /// kF [N/(rad/s)²], to turn the thrust into the motor speed it needs.
    pub k_f: f64,
}

/// One evaluation of the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AltitudeCommand {
    /// Total thrust [N], within [0, thrust_max].
    pub thrust: f64,
    /// Rate of change of the integral state [m] (the error, or 0 while winding up is stopped).
    pub integral_rate: f64,
    /// −1, 0 or +1: saturated at zero thrust, not saturated, saturated at full thrust.
    pub saturated: i8,
}

impl AltitudePid {
    /// The PID for `vehicle` under gravity `g` [m/s²]: its mass, and a thrust limit of
    /// 4·kF·ω_max².
    pub fn new(vehicle: &Vehicle, g: f64, gains: AltitudeGains, anti_windup: bool) -> AltitudePid {
        AltitudePid {
            gains,
            mass: vehicle.mass,
            g,
            thrust_max: 4.0 * vehicle.motor_thrust(vehicle.omega_max),
            anti_windup,
            k_f: vehicle.k_f,
        }
    }

    /// The command at height `z` [m] and vertical velocity `vz` [m/s], for reference `r` and
    /// integral state `integral` (∫e dt) [m·s].
    #[inline]
    pub fn command(&self, z: f64, vz: f64, r: &AltitudeRef, integral: f64) -> AltitudeCommand {
        let e = r.z - z;
        let k = &self.gains;
        let a = r.az + k.kp * e + k.ki * integral + k.kd * (r.vz - vz);
        let raw = self.mass * (self.g + a);
        let (thrust, saturated) = if raw > self.thrust_max {
            (self.thrust_max, 1)
        } else if raw < 0.0 {
            (0.0, -1)
        } else {
            (raw, 0)
        };
        // Stop integrating an error that would deepen the saturation.
        let winding = (saturated == 1 && e > 0.0) || (saturated == -1 && e < 0.0);
        let integral_rate = if self.anti_windup && winding { 0.0 } else { e };
        AltitudeCommand {
            thrust,
            integral_rate,
            saturated,
        }
    }
}

/// The height reference in `obs`'s target.
#[inline]
fn reference(t: &FlatOutput) -> AltitudeRef {
    AltitudeRef {
        z: t.pos[2],
        vz: t.vel[2],
        az: t.acc[2],
    }
}

impl Controller for AltitudePid {
    /// Equal thrusts on the four motors [N].
    type Input = Thrusts;

    fn recorded(&self) -> &[Column] {
        &RECORDED
    }

    fn states(&self) -> usize {
        1
    }

    #[inline]
    fn command(&self, obs: &Observation<'_>, rate: &mut [f64]) -> Thrusts {
        let c = self.command(obs.x[0], obs.x[1], &reference(&obs.target), obs.state[0]);
        rate[0] = c.integral_rate;
        Thrusts::equal(c.thrust)
    }

    fn record(&self, obs: &Observation<'_>, _input: &Thrusts, out: &mut Vec<f64>) {
        let c = self.command(obs.x[0], obs.x[1], &reference(&obs.target), obs.state[0]);
        out.push(c.thrust);
        // ω = sqrt(F/kF) per motor, as `Vehicle::motor_speed`.
        out.push(((c.thrust / 4.0).max(0.0) / self.k_f).sqrt());
    }

    fn describe(&self, _segment: usize, target: &FlatOutput) -> String {
        format!("hold z = {} m", target.pos[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pid() -> AltitudePid {
        AltitudePid {
            gains: AltitudeGains::default(),
            mass: 0.03,
            g: 9.81,
            thrust_max: 0.03 * 9.81 * 2.0,
            anti_windup: true,
            k_f: 2.3e-8,
        }
    }

    #[test]
    fn at_the_reference_the_thrust_is_the_weight() {
        let c = pid().command(
            1.0,
            0.0,
            &AltitudeRef {
                z: 1.0,
                ..Default::default()
            },
            0.0,
        );
        assert!((c.thrust - 0.03 * 9.81).abs() < 1e-15);
        assert_eq!((c.saturated, c.integral_rate), (0, 0.0));
    }

    #[test]
    fn saturation_clamps_and_stops_winding_up() {
        let p = pid();
        let up = p.command(
            0.0,
            0.0,
            &AltitudeRef {
                z: 100.0,
                ..Default::default()
            },
            0.0,
        );
        assert_eq!(
            (up.thrust, up.saturated, up.integral_rate),
            (p.thrust_max, 1, 0.0)
        );
        let down = p.command(100.0, 0.0, &AltitudeRef::default(), 0.0);
        assert_eq!(
            (down.thrust, down.saturated, down.integral_rate),
            (0.0, -1, 0.0)
        );
        let mut free = p.clone();
        free.anti_windup = false;
        assert_eq!(
            free.command(
                0.0,
                0.0,
                &AltitudeRef {
                    z: 100.0,
                    ..Default::default()
                },
                0.0
            )
            .integral_rate,
            100.0
        );
    }
}
