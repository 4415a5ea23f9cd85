//! # quadsim-ode
//!
//! Ordinary differential equation solvers for quadsim, with no dependency beyond `std`:
//!
//! - [`euler`]: forward Euler with a fixed number of steps, exactly as MATLAB course labs write it;
//! - [`rk4`]: the classical fourth-order Runge–Kutta method with a fixed number of steps;
//! - [`ode45`]: Dormand–Prince 5(4) with MATLAB's step-size control, reproducing MATLAB's `ode45`
//!   step for step (accepted and rejected steps, function evaluations, output rows), with dense
//!   output ([`Solution::eval`], MATLAB's `deval`) and events ([`ode45_events`]);
//! - [`Ode45Stepper`]: the same integrator one accepted step at a time, allocation free, for
//!   callers that drive the loop themselves;
//! - [`FixedStepper`]: forward Euler or RK4 ([`FixedMethod`]) one step at a time on the grid of
//!   [`euler`]/[`rk4`], in place on borrowed buffers (no allocation), with an optional projection;
//! - [`Stepper`]: the trait both steppers implement (`step`, `t`, `y`, `stats`), so a loop can
//!   drive any method, for example through `&mut dyn Stepper`.
//!
//! The crate knows nothing of quadcopters. A system is anything implementing [`OdeSystem`],
//! which every `Fn(f64, &[f64], &mut [f64])` closure does:
//!
//! ```
//! use quadsim_ode::{ode45, Ode45Options};
//! // y' = -y, y(0) = 1
//! let sol = ode45(&|_t: f64, y: &[f64], dy: &mut [f64]| dy[0] = -y[0],
//!                 &[0.0, 1.0], &[1.0], &Ode45Options::default()).unwrap();
//! let last = sol.y(sol.len() - 1)[0];
//! assert!((last - (-1.0f64).exp()).abs() < 1e-4);
//! assert_eq!(sol.stats().function_evaluations,
//!            1 + 6 * (sol.stats().successful_steps + sol.stats().failed_attempts));
//! ```

mod dense;
mod error;
mod events;
mod fixed;
mod ode45;
mod solution;
mod stepper;

pub use dense::DenseOutput;
pub use error::OdeError;
pub use events::{Direction, Event, EventFunction, EventSpec, Events};
pub use fixed::{
    euler, euler_projected, euler_step, rk4, rk4_projected, rk4_step, FixedMethod, FixedStepper,
};
pub use ode45::{ode45, ode45_events, AbsTol, Ode45Options, Ode45Stepper};
pub use solution::{Solution, Stats, Warning};
pub use stepper::Stepper;

/// A system of first-order ODEs `dy/dt = f(t, y)`.
///
/// `rhs` writes `f(t, y)` into `dydt`, which has the same length as `y`. It is called in the
/// solvers' inner loops, so it should not allocate.
pub trait OdeSystem {
    /// Writes the derivative `f(t, y)` into `dydt` (`dydt.len() == y.len()`).
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]);
}

impl<F> OdeSystem for F
where
    F: Fn(f64, &[f64], &mut [f64]) + ?Sized,
{
    #[inline]
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]) {
        self(t, y, dydt)
    }
}

/// The spacing of doubles at `t`: the gap from `|t|` to the next representable number above it
/// (MATLAB's `eps(t)`). For `t = 0` this is the smallest subnormal, as in MATLAB.
#[inline]
pub fn eps_at(t: f64) -> f64 {
    let a = t.abs();
    if !a.is_finite() {
        return f64::NAN;
    }
    f64::from_bits(a.to_bits() + 1) - a
}

/// Returns the index of the first non-finite value in `v`, if any.
#[inline]
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    // The all-finite check is a simple loop the compiler vectorises; only on failure do we
    // look for the position.
    if v.iter().all(|x| x.is_finite()) {
        None
    } else {
        v.iter().position(|x| !x.is_finite())
    }
}

/// The README's examples, compiled and run as doctests so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eps_matches_matlab_values() {
        // MATLAB: eps(1) = 2^-52, eps(0) = 2^-1074, eps(1000) = 2^-43.
        assert_eq!(eps_at(1.0), f64::EPSILON);
        assert_eq!(eps_at(0.0), f64::from_bits(1));
        assert_eq!(eps_at(1000.0), 2f64.powi(-43));
        assert_eq!(eps_at(-1.0), f64::EPSILON);
        assert!(eps_at(f64::NAN).is_nan());
    }

    #[test]
    fn first_non_finite_finds_position() {
        assert_eq!(first_non_finite(&[1.0, 2.0]), None);
        assert_eq!(first_non_finite(&[1.0, f64::NAN, f64::INFINITY]), Some(1));
        assert_eq!(first_non_finite(&[f64::NEG_INFINITY]), Some(0));
    }
}
