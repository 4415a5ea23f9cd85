//! [`Stepper`]: the interface shared by the integrators that advance one step at a time
//! ([`FixedStepper`](crate::FixedStepper) and [`Ode45Stepper`]), so a caller can drive any
//! method without matching on it.

use crate::ode45::Ode45Stepper;
use crate::solution::Stats;
use crate::{OdeError, OdeSystem};

/// An integrator advanced one step at a time.
///
/// The trait is object safe: a loop can take `&mut dyn Stepper`.
///
/// ```
/// use quadsim_ode::{FixedMethod, FixedStepper, Ode45Options, Ode45Stepper, Stepper};
/// fn drive(s: &mut dyn Stepper) -> f64 {
///     while s.step().unwrap() {}
///     s.y()[0]
/// }
/// let f = |_t: f64, y: &[f64], d: &mut [f64]| d[0] = -y[0];
/// let mut y = [1.0];
/// let mut work = [0.0; 5];
/// let mut rk4 =
///     FixedStepper::new(&f, FixedMethod::Rk4, 0.0, 1.0, 20, &mut y, &mut work, |_, _| {})
///         .unwrap();
/// let mut dp = Ode45Stepper::new(&f, 0.0, 1.0, &[1.0], &Ode45Options::default()).unwrap();
/// for s in [&mut rk4 as &mut dyn Stepper, &mut dp] {
///     assert!((drive(s) - (-1.0f64).exp()).abs() < 1e-4);
/// }
/// ```
pub trait Stepper {
    /// Takes one step; `Ok(false)`, doing nothing, once the final time has been reached.
    fn step(&mut self) -> Result<bool, OdeError>;
    /// Current time.
    fn t(&self) -> f64;
    /// Current state.
    fn y(&self) -> &[f64];
    /// Counts so far (successful steps, function evaluations).
    fn stats(&self) -> &Stats;
}

/// Delegates to the inherent methods of [`Ode45Stepper`]: one accepted step per call.
impl<S: OdeSystem + ?Sized> Stepper for Ode45Stepper<'_, S> {
    fn step(&mut self) -> Result<bool, OdeError> {
        Ode45Stepper::step(self)
    }

    fn t(&self) -> f64 {
        Ode45Stepper::t(self)
    }

    fn y(&self) -> &[f64] {
        Ode45Stepper::y(self)
    }

    fn stats(&self) -> &Stats {
        Ode45Stepper::stats(self)
    }
}
