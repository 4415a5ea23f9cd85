//! Fixed-step solvers: forward Euler and classical RK4, with a fixed number of steps.
//!
//! The grid is the lab's: `delta = (tf − t0)/steps`, `t(k+1) = t(k) + delta`, giving
//! `steps + 1` output rows. One deliberate difference from a MATLAB loop: the last output time is
//! set to `tf` exactly instead of the accumulated sum (which can miss `tf` by a few ulps). No
//! state depends on that last time, so every state value is the one MATLAB computes.
//!
//! [`FixedStepper`] is that loop one step at a time, in place on borrowed buffers; the
//! whole-interval solvers ([`euler`], [`rk4`] and their projected forms) drive one and record
//! every row.

use crate::solution::{Solution, Stats};
use crate::{first_non_finite, OdeError, OdeSystem, Stepper};

/// Checks the grid arguments shared by the fixed-step solvers and returns `delta`: `t0` and
/// `tf` finite and different, `steps >= 1`, a state of `n >= 1` components.
fn validate_grid(t0: f64, tf: f64, steps: usize, n: usize) -> Result<f64, OdeError> {
    for (index, value) in [t0, tf].into_iter().enumerate() {
        if !value.is_finite() {
            return Err(OdeError::TspanNotFinite { index, value });
        }
    }
    if t0 == tf {
        return Err(OdeError::TspanNotMonotone { index: 1 });
    }
    if steps == 0 {
        return Err(OdeError::ZeroSteps);
    }
    if n == 0 {
        return Err(OdeError::EmptyState);
    }
    Ok((tf - t0) / steps as f64)
}

/// Checks the arguments of the whole-interval solvers: the grid, then a finite `y0`.
fn validate(t0: f64, tf: f64, y0: &[f64], steps: usize) -> Result<(), OdeError> {
    validate_grid(t0, tf, steps, y0.len())?;
    if let Some(component) = first_non_finite(y0) {
        return Err(OdeError::NonFiniteInitialState {
            component,
            value: y0[component],
        });
    }
    Ok(())
}

#[inline]
fn check(t: f64, d: &[f64]) -> Result<(), OdeError> {
    match first_non_finite(d) {
        None => Ok(()),
        Some(component) => Err(OdeError::NonFiniteDerivative {
            t,
            component,
            value: d[component],
        }),
    }
}

/// Forward Euler with `steps` equal steps from `t0` to `tf` (either direction):
/// `x(k+1) = x(k) + delta·f(t(k), x(k))`, exactly as the lab handout writes it.
///
/// Returns `steps + 1` rows; `stats().function_evaluations == steps`. The solution keeps no
/// dense output.
pub fn euler<S: OdeSystem + ?Sized>(
    sys: &S,
    t0: f64,
    tf: f64,
    y0: &[f64],
    steps: usize,
) -> Result<Solution, OdeError> {
    euler_projected(sys, t0, tf, y0, steps, |_, _| {})
}

/// [`euler`] with a projection applied to the state after every step, `project(t(k+1), x)`:
/// for constraints the ODE alone does not keep (a ground the vehicle cannot pass, a unit
/// quaternion). The projected state is the one stored and stepped from.
pub fn euler_projected<S, P>(
    sys: &S,
    t0: f64,
    tf: f64,
    y0: &[f64],
    steps: usize,
    project: P,
) -> Result<Solution, OdeError>
where
    S: OdeSystem + ?Sized,
    P: FnMut(f64, &mut [f64]),
{
    run(sys, FixedMethod::Euler, t0, tf, y0, steps, project)
}

/// Classical fourth-order Runge–Kutta with `steps` equal steps from `t0` to `tf` on the same
/// grid as [`euler`].
///
/// Returns `steps + 1` rows; `stats().function_evaluations == 4·steps`. The solution keeps no
/// dense output.
pub fn rk4<S: OdeSystem + ?Sized>(
    sys: &S,
    t0: f64,
    tf: f64,
    y0: &[f64],
    steps: usize,
) -> Result<Solution, OdeError> {
    rk4_projected(sys, t0, tf, y0, steps, |_, _| {})
}

/// [`rk4`] with a projection applied to the state after every step, as in
/// [`euler_projected`].
pub fn rk4_projected<S, P>(
    sys: &S,
    t0: f64,
    tf: f64,
    y0: &[f64],
    steps: usize,
    project: P,
) -> Result<Solution, OdeError>
where
    S: OdeSystem + ?Sized,
    P: FnMut(f64, &mut [f64]),
{
    run(sys, FixedMethod::Rk4, t0, tf, y0, steps, project)
}

/// One classical RK4 step of size `h` from `(t, y)`, in place, without allocating: `work` holds
/// the stages and must have at least `5·y.len()` values. For callers that drive their own loop
/// (a controller held between ticks); [`rk4`] is this step on the lab's grid.
pub fn rk4_step<S: OdeSystem + ?Sized>(
    sys: &S,
    t: f64,
    h: f64,
    y: &mut [f64],
    work: &mut [f64],
) -> Result<(), OdeError> {
    let n = y.len();
    if work.len() < 5 * n {
        return Err(OdeError::DimensionMismatch {
            what: "RK4 work buffer (5 per state component)",
            expected: 5 * n,
            found: work.len(),
        });
    }
    let (k1, rest) = work.split_at_mut(n);
    let (k2, rest) = rest.split_at_mut(n);
    let (k3, rest) = rest.split_at_mut(n);
    let (k4, ys) = rest.split_at_mut(n);
    let ys = &mut ys[..n];
    let half = 0.5 * h;
    sys.rhs(t, y, k1);
    check(t, k1)?;
    for i in 0..n {
        ys[i] = y[i] + half * k1[i];
    }
    sys.rhs(t + half, ys, k2);
    check(t + half, k2)?;
    for i in 0..n {
        ys[i] = y[i] + half * k2[i];
    }
    sys.rhs(t + half, ys, k3);
    check(t + half, k3)?;
    for i in 0..n {
        ys[i] = y[i] + h * k3[i];
    }
    sys.rhs(t + h, ys, k4);
    check(t + h, k4)?;
    let sixth = h / 6.0;
    for i in 0..n {
        y[i] += sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    Ok(())
}

/// One forward-Euler step of size `h` from `(t, y)`, in place: `work` holds f(t, y) and must
/// have at least `y.len()` values.
pub fn euler_step<S: OdeSystem + ?Sized>(
    sys: &S,
    t: f64,
    h: f64,
    y: &mut [f64],
    work: &mut [f64],
) -> Result<(), OdeError> {
    let n = y.len();
    if work.len() < n {
        return Err(OdeError::DimensionMismatch {
            what: "Euler work buffer",
            expected: n,
            found: work.len(),
        });
    }
    let f = &mut work[..n];
    sys.rhs(t, y, f);
    check(t, f)?;
    for (yi, fi) in y.iter_mut().zip(f.iter()) {
        *yi += h * fi;
    }
    Ok(())
}

/// The whole-interval solvers: validates, then drives a [`FixedStepper`] from `(t0, y0)` over
/// the lab's grid and records every row (`steps + 1` of them).
fn run<S, P>(
    sys: &S,
    method: FixedMethod,
    t0: f64,
    tf: f64,
    y0: &[f64],
    steps: usize,
    project: P,
) -> Result<Solution, OdeError>
where
    S: OdeSystem + ?Sized,
    P: FnMut(f64, &mut [f64]),
{
    validate(t0, tf, y0, steps)?;
    let mut sol = Solution::try_with_capacity(y0.len(), steps.saturating_add(1))?;
    let mut y = y0.to_vec();
    // The state and the method's work buffer, allocated once.
    let mut work = vec![0.0; method.work_len(y0.len())];
    let mut stepper = FixedStepper::new(sys, method, t0, tf, steps, &mut y, &mut work, project)?;
    sol.push(stepper.t(), stepper.y());
    while stepper.step()? {
        sol.push(stepper.t(), stepper.y());
    }
    sol.stats = *stepper.stats();
    Ok(sol)
}

/// Which fixed-step method a [`FixedStepper`] takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FixedMethod {
    /// Forward Euler, [`euler_step`]: one derivative evaluation per step.
    Euler,
    /// Classical fourth-order Runge–Kutta, [`rk4_step`]: four derivative evaluations per step.
    Rk4,
}

impl FixedMethod {
    /// The length of the work buffer the method needs for a state of `n` components: `n` for
    /// Euler, `5·n` for RK4 (saturating at `usize::MAX`, a length no buffer has).
    pub fn work_len(self, n: usize) -> usize {
        match self {
            FixedMethod::Euler => n,
            FixedMethod::Rk4 => n.saturating_mul(5),
        }
    }

    /// Derivative evaluations per step: 1 for Euler, 4 for RK4.
    pub fn evals_per_step(self) -> usize {
        match self {
            FixedMethod::Euler => 1,
            FixedMethod::Rk4 => 4,
        }
    }
}

/// Forward Euler or RK4 with `steps` equal steps from `t0` to `tf`, one step per
/// [`Stepper::step`] call, on the grid of [`euler`] and [`rk4`]: `delta = (tf − t0)/steps`,
/// `t(k+1) = t(k) + delta`, the last time set to `tf` exactly.
///
/// The stepper works in place on a borrowed state and work buffer and allocates nothing. After
/// every step it applies the projection `project(t(k+1), y)` (pass `|_, _| {}` for none), as
/// [`euler_projected`] and [`rk4_projected`] do; driven to the end it produces exactly their
/// rows. Counters ([`Stepper::stats`]) are updated as steps are taken: after `k` steps,
/// `successful_steps == k` and `function_evaluations == evals_per_step()·k`. A step that fails
/// (a non-finite derivative) leaves the time, the state and the counters as they were.
///
/// ```
/// use quadsim_ode::{FixedMethod, FixedStepper, Stepper};
/// // y' = -y, y(0) = 1, ten RK4 steps to t = 1.
/// let f = |_t: f64, y: &[f64], d: &mut [f64]| d[0] = -y[0];
/// let mut y = [1.0];
/// let mut work = [0.0; 5];
/// let mut s = FixedStepper::new(&f, FixedMethod::Rk4, 0.0, 1.0, 10, &mut y, &mut work, |_, _| {})
///     .unwrap();
/// while s.step().unwrap() {}
/// assert_eq!(s.t(), 1.0);
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-6);
/// assert_eq!(s.stats().function_evaluations, 40);
/// ```
pub struct FixedStepper<'a, S: ?Sized, P> {
    sys: &'a S,
    method: FixedMethod,
    /// The state at `t`, advanced in place.
    y: &'a mut [f64],
    /// The method's work buffer (at least `method.work_len(y.len())` values).
    work: &'a mut [f64],
    project: P,
    tf: f64,
    delta: f64,
    steps: usize,
    /// Steps taken so far.
    taken: usize,
    /// The accumulated grid time `t0 + delta + … + delta`, the time the next step starts from.
    t_grid: f64,
    /// The reported current time: `t_grid`, except `tf` after the last step.
    t: f64,
    stats: Stats,
}

impl<'a, S: OdeSystem + ?Sized, P: FnMut(f64, &mut [f64])> FixedStepper<'a, S, P> {
    /// A stepper from `t0` to `tf` (either direction) in `steps` equal steps of `method`.
    ///
    /// `y` holds the initial state and is advanced in place; `work` needs
    /// [`FixedMethod::work_len`]`(y.len())` values (`y.len()` for Euler, `5·y.len()` for RK4).
    /// Validates `t0` and `tf` (finite, different), `steps >= 1`, a non-empty `y` and the work
    /// length. It does not check that `y` is finite (callers that restart a stepper every
    /// controller tick check their states themselves); a non-finite derivative is still an
    /// error from [`Stepper::step`].
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        sys: &'a S,
        method: FixedMethod,
        t0: f64,
        tf: f64,
        steps: usize,
        y: &'a mut [f64],
        work: &'a mut [f64],
        project: P,
    ) -> Result<Self, OdeError> {
        let delta = validate_grid(t0, tf, steps, y.len())?;
        let needed = method.work_len(y.len());
        if work.len() < needed {
            return Err(OdeError::DimensionMismatch {
                what: match method {
                    FixedMethod::Euler => "Euler work buffer",
                    FixedMethod::Rk4 => "RK4 work buffer (5 per state component)",
                },
                expected: needed,
                found: work.len(),
            });
        }
        Ok(FixedStepper {
            sys,
            method,
            y,
            work,
            project,
            tf,
            delta,
            steps,
            taken: 0,
            t_grid: t0,
            t: t0,
            stats: Stats::default(),
        })
    }
}

impl<S: OdeSystem + ?Sized, P: FnMut(f64, &mut [f64])> Stepper for FixedStepper<'_, S, P> {
    fn step(&mut self) -> Result<bool, OdeError> {
        if self.taken == self.steps {
            return Ok(false);
        }
        // The lab loop's body: step from t(k), t(k+1) = t(k) + delta, the last time tf
        // exactly, then the projection at t(k+1).
        match self.method {
            FixedMethod::Euler => euler_step(self.sys, self.t_grid, self.delta, self.y, self.work)?,
            FixedMethod::Rk4 => rk4_step(self.sys, self.t_grid, self.delta, self.y, self.work)?,
        }
        self.t_grid += self.delta;
        self.taken += 1;
        self.t = if self.taken == self.steps {
            self.tf
        } else {
            self.t_grid
        };
        (self.project)(self.t, self.y);
        self.stats.successful_steps += 1;
        self.stats.function_evaluations += self.method.evals_per_step();
        Ok(true)
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &[f64] {
        self.y
    }

    fn stats(&self) -> &Stats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn accel(a: f64) -> impl Fn(f64, &[f64], &mut [f64]) {
        move |_t, y, d| {
            d[0] = y[1];
            d[1] = a;
        }
    }

    #[test]
    fn euler_constant_acceleration_matches_closed_form() {
        // x(k+1) = x(k) + δ v(k), v(k) = a k δ  =>  x_N = a δ² N(N−1)/2, v_N = a N δ.
        let a = 1.962;
        for &n in &[1usize, 7, 100, 1000] {
            let sol = euler(&accel(a), 0.0, 5.0, &[0.0, 0.0], n).unwrap();
            let d = 5.0 / n as f64;
            let nf = n as f64;
            let (tl, yl) = sol.last().unwrap();
            assert_eq!(tl, 5.0);
            assert_eq!(sol.len(), n + 1);
            let z = a * d * d * nf * (nf - 1.0) / 2.0;
            let v = a * nf * d;
            assert!(
                (yl[0] - z).abs() <= 1e-12 * z.abs().max(1.0),
                "{} vs {z}",
                yl[0]
            );
            assert!((yl[1] - v).abs() <= 1e-12 * v.abs().max(1.0));
        }
    }

    #[test]
    fn euler_grid_is_the_seed_recurrence() {
        let sol = euler(&accel(1.0), 0.0, 5.0, &[0.0, 0.0], 100).unwrap();
        let mut t = 0.0;
        for (k, &tk) in sol.t().iter().enumerate().take(100) {
            assert_eq!(tk, t, "row {k}");
            t += 0.05;
        }
        assert_eq!(sol.t()[100], 5.0);
        assert_eq!(sol.stats().function_evaluations, 100);
    }

    #[test]
    fn rk4_integrates_cubic_exactly_and_runs_backwards() {
        // y' = 3t² has y = t³; RK4 (Simpson in t) is exact for it.
        let f = |t: f64, _y: &[f64], d: &mut [f64]| d[0] = 3.0 * t * t;
        let sol = rk4(&f, 2.0, -1.0, &[8.0], 3).unwrap();
        for (t, y) in sol.t().iter().zip(sol.rows()) {
            assert!((y[0] - t * t * t).abs() < 1e-13, "t={t}, y={}", y[0]);
        }
        assert_eq!(sol.stats().function_evaluations, 12);
    }

    #[test]
    fn projection_is_applied_after_every_step() {
        // Falling from 1 m onto a floor at z = 0: the projection keeps z ≥ 0 and stops the
        // vehicle, and the unprojected run goes through the floor.
        let floor = |_t: f64, y: &mut [f64]| {
            if y[0] < 0.0 {
                y[0] = 0.0;
                y[1] = 0.0;
            }
        };
        let g = accel(-9.81);
        for sol in [
            euler_projected(&g, 0.0, 2.0, &[1.0, 0.0], 200, floor).unwrap(),
            rk4_projected(&g, 0.0, 2.0, &[1.0, 0.0], 200, floor).unwrap(),
        ] {
            assert!(sol.rows().all(|r| r[0] >= 0.0));
            assert_eq!(sol.last().unwrap().1, &[0.0, 0.0]);
        }
        let free = euler(&g, 0.0, 2.0, &[1.0, 0.0], 200).unwrap();
        assert!(free.last().unwrap().1[0] < -10.0);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let f = accel(1.0);
        assert_eq!(
            euler(&f, 0.0, 1.0, &[0.0, 0.0], 0).unwrap_err(),
            OdeError::ZeroSteps
        );
        assert!(matches!(
            rk4(&f, 0.0, f64::NAN, &[0.0, 0.0], 3),
            Err(OdeError::TspanNotFinite { index: 1, .. })
        ));
        assert!(matches!(
            euler(&f, 1.0, 1.0, &[0.0, 0.0], 3),
            Err(OdeError::TspanNotMonotone { .. })
        ));
        assert!(matches!(
            euler(&f, 0.0, 1.0, &[0.0, f64::INFINITY], 3),
            Err(OdeError::NonFiniteInitialState { component: 1, .. })
        ));
        assert_eq!(
            euler(&f, 0.0, 1.0, &[], 3).unwrap_err(),
            OdeError::EmptyState
        );
        let nan = |t: f64, _y: &[f64], d: &mut [f64]| {
            d[0] = 0.0;
            d[1] = if t > 0.5 { f64::NAN } else { 1.0 };
        };
        match euler(&nan, 0.0, 1.0, &[0.0, 0.0], 10).unwrap_err() {
            OdeError::NonFiniteDerivative { t, component, .. } => {
                assert!(t > 0.5 && t < 0.7);
                assert_eq!(component, 1);
            }
            e => panic!("unexpected {e:?}"),
        }
        assert!(matches!(
            rk4(&nan, 0.0, 1.0, &[0.0, 0.0], 10),
            Err(OdeError::NonFiniteDerivative { component: 1, .. })
        ));
    }
}
