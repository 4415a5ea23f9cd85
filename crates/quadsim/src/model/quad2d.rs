//! The 2D (planar) quadcopter of the lab ("ECE 8 Lab 3: Introduction to Quadcopters (Part 1)",
//! its 2D model; `docs/spec/lab.md`), moving in the y–z plane and rolling by φ about the body x
//! axis.
//!
//! State `x = [y, z, φ, vy, vz, ωφ]` (the handout's order): positions y, z [m], roll φ [rad],
//! velocities vy, vz [m/s], roll rate ωφ [rad/s]. Equations:
//!
//! - dvy/dt = −(1/m)·ΣF_i·sin φ
//! - dvz/dt = −g + (1/m)·ΣF_i·cos φ
//! - dωφ/dt = M_φ / Ixx
//!
//! The planar vehicle has two rotor pairs: motors 1 and 2 on the +y side, motors 3 and 4 on the
//! −y side, each pair at the arm length L from the centre of mass. A thrust F at +y pushes the
//! +y side up and rolls the body positively about x (which tilts the thrust toward −y, hence the
//! sign of dvy/dt), so M_φ = L·((F1 + F2) − (F3 + F4)).

use super::{Column, Contact, Dynamics, Thrusts, Vehicle};

/// The state components of [`Quad2d`], in order.
pub const STATE: [Column; 6] = [
    Column {
        name: "y",
        label: "Lateral position y",
        unit: "m",
    },
    Column {
        name: "z",
        label: "Height z",
        unit: "m",
    },
    Column {
        name: "phi",
        label: "Roll angle φ",
        unit: "rad",
    },
    Column {
        name: "vy",
        label: "Lateral velocity vy",
        unit: "m/s",
    },
    Column {
        name: "vz",
        label: "Vertical velocity vz",
        unit: "m/s",
    },
    Column {
        name: "omega_phi",
        label: "Roll rate ωφ",
        unit: "rad/s",
    },
];

/// Where the ground acts on [`Quad2d`]'s state.
pub const CONTACT: Contact = Contact {
    z: 1,
    vz: 4,
    stop: &[3, 4, 5],
    held: 6,
};

/// The planar quadcopter.
#[derive(Debug, Clone, PartialEq)]
pub struct Quad2d {
    mass: f64,
    ixx: f64,
    arm: f64,
    g: f64,
}

impl Quad2d {
    /// The model of `vehicle` under gravity `g` [m/s²].
    pub fn new(vehicle: &Vehicle, g: f64) -> Quad2d {
        Quad2d {
            mass: vehicle.mass,
            ixx: vehicle.ixx,
            arm: vehicle.arm,
            g,
        }
    }

    /// Roll moment M_φ = L·((F1 + F2) − (F3 + F4)) [N·m].
    pub fn moment(&self, u: &Thrusts) -> f64 {
        let f = u.0;
        self.arm * ((f[0] + f[1]) - (f[2] + f[3]))
    }
}

impl Dynamics for Quad2d {
    /// Per-motor thrusts [N] (motors 1, 2 on the +y side, 3, 4 on the −y side).
    type Input = Thrusts;

    fn states(&self) -> &[Column] {
        &STATE
    }

    #[inline]
    fn deriv(&self, _t: f64, x: &[f64], u: &Thrusts, dx: &mut [f64]) {
        let total = u.total();
        let (s, c) = x[2].sin_cos();
        dx[0] = x[3];
        dx[1] = x[4];
        dx[2] = x[5];
        dx[3] = -total * s / self.mass;
        dx[4] = -self.g + total * c / self.mass;
        dx[5] = self.moment(u) / self.ixx;
    }

    fn contact(&self) -> Option<Contact> {
        Some(CONTACT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_hover_is_an_equilibrium() {
        let v = Vehicle::crazyflie();
        let m = Quad2d::new(&v, 9.81);
        let mut dx = [1.0; 6];
        m.deriv(0.0, &[0.0; 6], &Thrusts::equal(v.mass * 9.81), &mut dx);
        assert_eq!(dx, [0.0; 6]);
    }

    #[test]
    fn more_thrust_on_plus_y_side_rolls_positive_and_drifts_minus_y() {
        let v = Vehicle::crazyflie();
        let m = Quad2d::new(&v, 9.81);
        let w = v.mass * 9.81 / 4.0;
        let u = Thrusts([1.1 * w, 1.1 * w, 0.9 * w, 0.9 * w]);
        let mut dx = [0.0; 6];
        m.deriv(0.0, &[0.0, 0.0, 0.1, 0.0, 0.0, 0.0], &u, &mut dx);
        assert!((dx[5] - v.arm * 0.4 * w / v.ixx).abs() < 1e-9);
        assert!(dx[3] < 0.0, "tilted by +φ, the thrust pushes toward −y");
    }
}
