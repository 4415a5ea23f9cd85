//! The 1D (vertical) quadcopter of the lab ("ECE 8 Lab 3: Introduction to Quadcopters
//! (Part 1)", its 1D model; `docs/spec/lab.md`).
//!
//! State `x = [z, vz]`: height z [m] (world z up) and vertical velocity vz [m/s].
//! Equations: dz/dt = vz, dvz/dt = (1/m)·ΣF_i − g.

use super::{Column, Contact, Dynamics, Thrusts, Vehicle};

/// The state components of [`Quad1d`], in order.
pub const STATE: [Column; 2] = [
    Column {
        name: "z",
        label: "Height z",
        unit: "m",
    },
    Column {
        name: "vz",
        label: "Vertical velocity vz",
        unit: "m/s",
    },
];

/// Where the ground acts on [`Quad1d`]'s state.
pub const CONTACT: Contact = Contact {
    z: 0,
    vz: 1,
    stop: &[1],
    held: 2,
};

/// The vertical quadcopter: a point mass lifted by four motors against gravity.
#[derive(Debug, Clone, PartialEq)]
pub struct Quad1d {
    mass: f64,
    g: f64,
}

impl Quad1d {
    /// The model of `vehicle` under gravity `g` [m/s²].
    pub fn new(vehicle: &Vehicle, g: f64) -> Quad1d {
        Quad1d {
            mass: vehicle.mass,
            g,
        }
    }

    /// Vertical acceleration (1/m)·ΣF − g [m/s²] under total thrust `total` [N].
    pub fn acceleration(&self, total: f64) -> f64 {
        total / self.mass - self.g
    }
}

impl Dynamics for Quad1d {
    /// Per-motor thrusts [N].
    type Input = Thrusts;

    fn states(&self) -> &[Column] {
        &STATE
    }

    #[inline]
    fn deriv(&self, _t: f64, x: &[f64], u: &Thrusts, dx: &mut [f64]) {
        dx[0] = x[1];
        dx[1] = self.acceleration(u.total());
    }

    fn contact(&self) -> Option<Contact> {
        Some(CONTACT)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_thrust_balances_weight() {
        let v = Vehicle::crazyflie();
        let m = Quad1d::new(&v, 9.81);
        let mut dx = [1.0; 2];
        m.deriv(0.0, &[3.0, 0.0], &Thrusts::equal(v.mass * 9.81), &mut dx);
        assert_eq!(dx, [0.0, 0.0]);
        m.deriv(
            0.0,
            &[3.0, 0.5],
            &Thrusts::equal(1.2 * v.mass * 9.81),
            &mut dx,
        );
        assert_eq!(dx[0], 0.5);
        assert!((dx[1] - 0.2 * 9.81).abs() < 1e-12);
    }

    #[test]
    fn ground_holds_a_vehicle_that_cannot_lift() {
        let v = Vehicle::crazyflie();
        let m = Quad1d::new(&v, 9.81);
        let c = m.contact().unwrap();
        let mut dx = [1.0; 2];
        let x = [0.0, 0.0];
        m.deriv(0.0, &x, &Thrusts::equal(0.5 * v.mass * 9.81), &mut dx);
        c.apply(&x, &mut dx);
        assert_eq!(dx, [0.0, 0.0]);
        // Enough thrust lifts it off.
        m.deriv(0.0, &x, &Thrusts::equal(1.5 * v.mass * 9.81), &mut dx);
        c.apply(&x, &mut dx);
        assert!(dx[1] > 0.0);
    }
}
