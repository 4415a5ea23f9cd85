//! `ode45`: the Dormand–Prince 5(4) pair with MATLAB's step-size control, exactly as
//! `docs/spec/ode45.md` states it, so that a run here takes the same accepted and rejected
//! steps, the same number of derivative evaluations and gives the same output rows as MATLAB.
//!
//! Two layers:
//! - [`Ode45Stepper`] owns the integrator state and takes one accepted step per call, allocating
//!   nothing after construction;
//! - [`ode45`] / [`ode45_events`] drive a stepper over a time span and collect output rows
//!   (Refine points or requested times), events and the dense output into a [`Solution`].
//!
//! Choices where MATLAB's documentation is silent (all documented here, so users can rely on
//! them):
//! - A derivative that is NaN or infinite is an error ([`OdeError::NonFiniteDerivative`]) at the
//!   first evaluation that returns it, even in an attempt that would have been rejected.
//! - In the error norm, a component whose error and scale are both zero (possible only with
//!   `AbsTol = 0`) contributes zero rather than NaN; a NaN error estimate always fails the attempt.
//! - In the initial-step estimate, `0/0` contributes zero in the same way.
//! - If a step is so small that `t + h == t` in floating point, the run stops with
//!   [`OdeError::StepSizeTooSmall`] instead of looping.
//! - `NormControl` is not offered (MATLAB's default, off, is what is implemented).

use crate::dense::{interpolate, DenseOutput};
use crate::events::{crosses, locate, Event, EventFunction, NoEvents};
use crate::solution::{Solution, Stats, Warning};
use crate::{eps_at, first_non_finite, OdeError, OdeSystem};

// Dormand–Prince 5(4) coefficients (spec tables).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;

const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
// b (= the k7 row of the stage matrix); b2 = b7 = 0.
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
// Error weights; E2 = 0.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

const POW: f64 = 1.0 / 5.0;

/// Absolute tolerance: one value for every component, or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum AbsTol {
    /// The same tolerance for every component.
    Scalar(f64),
    /// One tolerance per state component.
    PerComponent(Vec<f64>),
}

impl From<f64> for AbsTol {
    fn from(v: f64) -> Self {
        AbsTol::Scalar(v)
    }
}

impl From<Vec<f64>> for AbsTol {
    fn from(v: Vec<f64>) -> Self {
        AbsTol::PerComponent(v)
    }
}

/// Options of [`ode45`], named after MATLAB's `odeset` fields. `Default` is MATLAB's defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct Ode45Options {
    /// `RelTol`, default `1e-3`. Must be positive; values below `100·eps` are raised to it
    /// (with a [`Warning`]).
    pub rel_tol: f64,
    /// `AbsTol`, default `1e-6`. Must be non-negative.
    pub abs_tol: AbsTol,
    /// `MaxStep`; `None` means MATLAB's default `0.1·|tf − t0|`.
    pub max_step: Option<f64>,
    /// `InitialStep`; `None` lets the solver choose (the spec's estimate).
    pub initial_step: Option<f64>,
    /// `Refine`, default 4: output rows per step for a two-value time span.
    pub refine: usize,
    /// Keep the dense output so that [`Solution::eval`] works (MATLAB's `sol = ode45(...)`
    /// form). Default `true`. Turn it off for batch runs that never call `eval`: the record
    /// (8·dim doubles per step) costs memory and, for many short runs, allocator page faults
    /// (bench/RESULTS.md: 130 µs instead of 357 µs on a 676-step run).
    pub dense: bool,
    /// Stop with [`OdeError::TooManySteps`] after this many accepted steps (not in MATLAB;
    /// default `None`: no limit). Useful to bound batch runs.
    pub max_steps: Option<usize>,
}

impl Default for Ode45Options {
    fn default() -> Self {
        Ode45Options {
            rel_tol: 1e-3,
            abs_tol: AbsTol::Scalar(1e-6),
            max_step: None,
            initial_step: None,
            refine: 4,
            dense: true,
            max_steps: None,
        }
    }
}

/// The Dormand–Prince 5(4) integrator with MATLAB's step control, one accepted step per
/// [`Ode45Stepper::step`] call. Allocation free after construction.
///
/// After a step, the last accepted step spans `[t_prev(), t()]`; [`Ode45Stepper::interpolate`]
/// evaluates the solution inside it.
///
/// ```
/// use quadsim_ode::{Ode45Options, Ode45Stepper};
/// let f = |_t: f64, y: &[f64], d: &mut [f64]| d[0] = -y[0];
/// let mut s = Ode45Stepper::new(&f, 0.0, 1.0, &[1.0], &Ode45Options::default()).unwrap();
/// while s.step().unwrap() {}
/// assert_eq!(s.t(), 1.0);
/// assert!((s.y()[0] - (-1.0f64).exp()).abs() < 1e-4);
/// ```
pub struct Ode45Stepper<'a, S: ?Sized> {
    sys: &'a S,
    dim: usize,
    /// Start of the last accepted step.
    t_start: f64,
    /// End of the last accepted step: the current time.
    t_end: f64,
    tf: f64,
    tdir: f64,
    /// State at `t_start`.
    y_start: Vec<f64>,
    /// State at `t_end`.
    y_end: Vec<f64>,
    /// Stage state.
    ytmp: Vec<f64>,
    /// The seven stage derivatives k1..k7 (separate buffers, so that FSAL's k1 = k7 is a
    /// pointer swap).
    k: [Vec<f64>; 7],
    threshold: Vec<f64>,
    rtol: f64,
    hmax: f64,
    /// Size of the next attempt.
    absh: f64,
    /// Whether `[t, tnew]` holds an accepted step that has not yet become the start point.
    has_step: bool,
    /// Whether `tnew` is the final time.
    done: bool,
    max_steps: Option<usize>,
    stats: Stats,
    warnings: Vec<Warning>,
}

impl<'a, S: OdeSystem + ?Sized> Ode45Stepper<'a, S> {
    /// A stepper from `t0` to `tf` (either direction) starting at `y0`. Validates every option
    /// and evaluates `f(t0, y0)` once for the initial step size.
    pub fn new(
        sys: &'a S,
        t0: f64,
        tf: f64,
        y0: &[f64],
        opts: &Ode45Options,
    ) -> Result<Self, OdeError> {
        check_tspan(&[t0, tf])?;
        Self::with_htspan(sys, t0, tf, (tf - t0).abs(), y0, opts)
    }

    /// As `new`, with MATLAB's `htspan = |tspan(2) − tspan(1)|` for the initial step given
    /// separately (it differs from `|tf − t0|` when more output times are requested).
    fn with_htspan(
        sys: &'a S,
        t0: f64,
        tf: f64,
        htspan: f64,
        y0: &[f64],
        opts: &Ode45Options,
    ) -> Result<Self, OdeError> {
        let dim = y0.len();
        if dim == 0 {
            return Err(OdeError::EmptyState);
        }
        if let Some(component) = first_non_finite(y0) {
            return Err(OdeError::NonFiniteInitialState {
                component,
                value: y0[component],
            });
        }
        let mut warnings = Vec::new();
        let rtol_in = opts.rel_tol;
        if !(rtol_in.is_finite() && rtol_in > 0.0) {
            return Err(OdeError::InvalidOption {
                name: "RelTol",
                reason: format!("must be a positive finite number, got {rtol_in}"),
            });
        }
        let rtol_min = 100.0 * f64::EPSILON;
        let rtol = if rtol_in < rtol_min {
            warnings.push(Warning::RelTolRaised {
                requested: rtol_in,
                used: rtol_min,
            });
            rtol_min
        } else {
            rtol_in
        };
        let check_atol = |v: f64| {
            if v >= 0.0 && v.is_finite() {
                Ok(v)
            } else {
                Err(OdeError::InvalidOption {
                    name: "AbsTol",
                    reason: format!("must be a non-negative finite number, got {v}"),
                })
            }
        };
        let threshold: Vec<f64> = match &opts.abs_tol {
            AbsTol::Scalar(a) => vec![check_atol(*a)? / rtol; dim],
            AbsTol::PerComponent(v) => {
                if v.len() != dim {
                    return Err(OdeError::DimensionMismatch {
                        what: "AbsTol",
                        expected: dim,
                        found: v.len(),
                    });
                }
                v.iter()
                    .map(|&a| check_atol(a).map(|a| a / rtol))
                    .collect::<Result<_, _>>()?
            }
        };
        if opts.refine < 1 {
            return Err(OdeError::InvalidOption {
                name: "Refine",
                reason: "must be at least 1".into(),
            });
        }
        let span = (tf - t0).abs();
        let hmax = match opts.max_step {
            None => 0.1 * span,
            Some(m) if m > 0.0 && m.is_finite() => m,
            Some(m) => {
                return Err(OdeError::InvalidOption {
                    name: "MaxStep",
                    reason: format!("must be a positive finite number, got {m}"),
                })
            }
        };
        if let Some(h0) = opts.initial_step {
            if !(h0 > 0.0 && h0.is_finite()) {
                return Err(OdeError::InvalidOption {
                    name: "InitialStep",
                    reason: format!("must be a positive finite number, got {h0}"),
                });
            }
        }

        let mut k: [Vec<f64>; 7] = std::array::from_fn(|_| vec![0.0; dim]);
        // f0 = f(t0, y0): one counted evaluation; it is k1 of the first step.
        sys.rhs(t0, y0, &mut k[0]);
        check_derivative(t0, &k[0])?;
        let hmin = 16.0 * eps_at(t0);
        let absh = match opts.initial_step {
            Some(h0) => h0.max(hmin).min(hmax),
            None => {
                let mut absh = hmax.min(htspan);
                let mut rh = 0.0f64;
                for i in 0..dim {
                    let num = k[0][i].abs();
                    if num != 0.0 {
                        rh = rh.max(num / y0[i].abs().max(threshold[i]));
                    }
                }
                rh /= 0.8 * rtol.powf(POW);
                if absh * rh > 1.0 {
                    absh = 1.0 / rh;
                }
                absh.max(hmin)
            }
        };
        Ok(Ode45Stepper {
            sys,
            dim,
            t_start: t0,
            t_end: t0,
            tf,
            tdir: if tf >= t0 { 1.0 } else { -1.0 },
            y_start: y0.to_vec(),
            y_end: y0.to_vec(),
            ytmp: vec![0.0; dim],
            k,
            threshold,
            rtol,
            hmax,
            absh,
            has_step: false,
            done: false,
            max_steps: opts.max_steps,
            stats: Stats {
                successful_steps: 0,
                failed_attempts: 0,
                function_evaluations: 1,
            },
            warnings,
        })
    }

    /// Takes one accepted step (with as many rejected attempts as the error control needs).
    /// Returns `Ok(false)`, doing nothing, once the final time has been reached.
    pub fn step(&mut self) -> Result<bool, OdeError> {
        if self.done {
            return Ok(false);
        }
        if self.has_step {
            // Advance: the end of the last step becomes the start; k1 = k7 (FSAL). Done lazily
            // here so the last step's data stay available for interpolation until now.
            self.t_start = self.t_end;
            std::mem::swap(&mut self.y_start, &mut self.y_end);
            self.k.swap(0, 6);
        }
        if let Some(limit) = self.max_steps {
            if self.stats.successful_steps >= limit {
                return Err(OdeError::TooManySteps {
                    limit,
                    t: self.t_start,
                });
            }
        }
        let t = self.t_start;
        let tf = self.tf;
        let tdir = self.tdir;
        let rtol = self.rtol;

        // 1. hmin and the step to try.
        let hmin = 16.0 * eps_at(t);
        let mut absh = self.absh.max(hmin).min(self.hmax);
        let mut h = tdir * absh;
        // 2. Stretch to the end.
        let mut done = false;
        if 1.1 * absh >= (tf - t).abs() {
            h = tf - t;
            absh = h.abs();
            done = true;
        }
        // 3. Attempts.
        let mut nofailed = true;
        let (tnew, err) = loop {
            let (tn, err) = self.attempt(t, h, absh, done)?;
            if err <= rtol {
                break (tn, err);
            }
            // Failed attempt (NaN errors land here too: `err <= rtol` is false).
            self.stats.failed_attempts += 1;
            if absh <= hmin {
                return Err(OdeError::StepSizeTooSmall { t, h: absh });
            }
            if nofailed {
                nofailed = false;
                absh = hmin.max(absh * 0.1f64.max(0.8 * (rtol / err).powf(POW)));
            } else {
                absh = hmin.max(0.5 * absh);
            }
            h = tdir * absh;
            done = false;
        };
        self.t_end = tnew;
        self.stats.successful_steps += 1;
        self.has_step = true;
        // 5. Step growth, only after a step without failures.
        if done {
            self.done = true;
        } else if nofailed {
            let temp = 1.25 * (err / rtol).powf(POW);
            if temp > 0.2 {
                absh /= temp;
            } else {
                absh *= 5.0;
            }
        }
        self.absh = absh;
        Ok(true)
    }

    /// One attempt from `(t, y)` with step `h`: computes k2..k7 and `ynew`, returns the end time
    /// (`tf` exactly when `done`) and the error estimate.
    #[inline]
    fn attempt(&mut self, t: f64, h: f64, absh: f64, done: bool) -> Result<(f64, f64), OdeError> {
        let n = self.dim;
        let sys = self.sys;
        // Re-slicing everything to length n lets the compiler drop the bounds checks in the
        // stage loops below.
        let y = &self.y_start[..n];
        let ytmp = &mut self.ytmp[..n];
        let ynew = &mut self.y_end[..n];
        let thr = &self.threshold[..n];
        let [k1, k2, k3, k4, k5, k6, k7] = &mut self.k;
        let (k1, k2, k3, k4, k5, k6, k7) = (
            &k1[..n],
            &mut k2[..n],
            &mut k3[..n],
            &mut k4[..n],
            &mut k5[..n],
            &mut k6[..n],
            &mut k7[..n],
        );

        let a21 = h * A21;
        for i in 0..n {
            ytmp[i] = y[i] + a21 * k1[i];
        }
        let t2 = t + h * C2;
        sys.rhs(t2, ytmp, k2);

        let (a31, a32) = (h * A31, h * A32);
        for i in 0..n {
            ytmp[i] = y[i] + (a31 * k1[i] + a32 * k2[i]);
        }
        let t3 = t + h * C3;
        sys.rhs(t3, ytmp, k3);

        let (a41, a42, a43) = (h * A41, h * A42, h * A43);
        for i in 0..n {
            ytmp[i] = y[i] + (a41 * k1[i] + a42 * k2[i] + a43 * k3[i]);
        }
        let t4 = t + h * C4;
        sys.rhs(t4, ytmp, k4);

        let (a51, a52, a53, a54) = (h * A51, h * A52, h * A53, h * A54);
        for i in 0..n {
            ytmp[i] = y[i] + (a51 * k1[i] + a52 * k2[i] + a53 * k3[i] + a54 * k4[i]);
        }
        let t5 = t + h * C5;
        sys.rhs(t5, ytmp, k5);

        let (a61, a62, a63, a64, a65) = (h * A61, h * A62, h * A63, h * A64, h * A65);
        for i in 0..n {
            ytmp[i] = y[i] + (a61 * k1[i] + a62 * k2[i] + a63 * k3[i] + a64 * k4[i] + a65 * k5[i]);
        }
        let t6 = t + h;
        sys.rhs(t6, ytmp, k6);

        // MATLAB: tnew = t + h, or tf exactly at the end; ynew uses the unpurified h.
        let tnew = if done { self.tf } else { t + h };
        let (b1, b3, b4, b5, b6) = (h * B1, h * B3, h * B4, h * B5, h * B6);
        for i in 0..n {
            ynew[i] = y[i] + (b1 * k1[i] + b3 * k3[i] + b4 * k4[i] + b5 * k5[i] + b6 * k6[i]);
        }
        sys.rhs(tnew, ynew, k7);
        self.stats.function_evaluations += 6;

        // err = absh · max_i |Σ E_j k_j| / max(|y|, |ynew|, threshold). The same pass checks
        // the stages for NaN and infinity: Σ E_j k_j is finite exactly when k1, k3..k7 are (or
        // when it overflows, which the scan below tells apart), so the sum of the error terms
        // is finite exactly when all of them are; k2, which has no error weight, is summed
        // on its own. The maxima are written as comparisons (one instruction each, where
        // `f64::max` needs several): a NaN ratio, from 0/0 where AbsTol = 0 and y = 0, loses
        // every comparison, so that component contributes no error, as it should.
        let mut m = 0.0f64;
        let mut sum = k2.iter().sum::<f64>();
        for i in 0..n {
            let e = E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i];
            sum += e;
            let (a, b) = (y[i].abs(), ynew[i].abs());
            let scale = if a > b { a } else { b };
            let scale = if thr[i] > scale { thr[i] } else { scale };
            let r = e.abs() / scale;
            if r > m {
                m = r;
            }
        }
        let finite = sum.is_finite();
        if !finite {
            // Report the first evaluation of this attempt that returned a non-finite value.
            for (tk, k) in [
                (t2, &*k2),
                (t3, &*k3),
                (t4, &*k4),
                (t5, &*k5),
                (t6, &*k6),
                (tnew, &*k7),
            ] {
                check_derivative(tk, k)?;
            }
            // Only an overflow in the error sum: a failed attempt.
            m = f64::INFINITY;
        }
        if tnew == t {
            // h vanished in rounding: no progress is possible.
            return Err(OdeError::StepSizeTooSmall { t, h: absh });
        }
        let err = absh * m;
        Ok((tnew, if err.is_nan() { f64::INFINITY } else { err }))
    }

    /// The current time: the end of the last accepted step (`t0` before the first step).
    pub fn t(&self) -> f64 {
        self.t_end
    }

    /// The state at [`Ode45Stepper::t`].
    pub fn y(&self) -> &[f64] {
        &self.y_end
    }

    /// Start of the last accepted step (`t0` before the first step).
    pub fn t_prev(&self) -> f64 {
        self.t_start
    }

    /// The state at [`Ode45Stepper::t_prev`].
    pub fn y_prev(&self) -> &[f64] {
        &self.y_start
    }

    /// Whether the final time has been reached.
    pub fn is_done(&self) -> bool {
        self.done
    }

    /// The size of the next attempt (before clipping to the end of the interval).
    pub fn next_step_size(&self) -> f64 {
        self.absh
    }

    /// The state dimension.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Work counters so far.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Warnings raised at construction (a raised `RelTol`).
    pub fn warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// Stage derivative `k_(j+1)` (j = 0..7) of the last accepted step.
    pub fn stage(&self, j: usize) -> &[f64] {
        &self.k[j]
    }

    /// Evaluates the interpolant of the last accepted step at `tq` (within
    /// `[t_prev(), t()]`) into `out`. At the step's ends the stored states are returned exactly.
    pub fn interpolate(&self, tq: f64, out: &mut [f64]) -> Result<(), OdeError> {
        let (lo, hi) = if self.tdir > 0.0 {
            (self.t_start, self.t_end)
        } else {
            (self.t_end, self.t_start)
        };
        if !(self.has_step && tq >= lo && tq <= hi) {
            return Err(OdeError::OutOfRange {
                t: tq,
                t0: self.t_start,
                tf: self.t_end,
            });
        }
        if out.len() != self.dim {
            return Err(OdeError::DimensionMismatch {
                what: "output buffer",
                expected: self.dim,
                found: out.len(),
            });
        }
        self.interp_unchecked(tq, out);
        Ok(())
    }

    #[inline]
    fn interp_unchecked(&self, tq: f64, out: &mut [f64]) {
        if tq == self.t_end {
            out.copy_from_slice(&self.y_end);
        } else if tq == self.t_start {
            out.copy_from_slice(&self.y_start);
        } else {
            interpolate(
                self.t_start,
                self.t_end - self.t_start,
                &self.y_start,
                std::array::from_fn(|j| &self.k[j][..]),
                tq,
                out,
            );
        }
    }
}

#[inline]
fn check_derivative(t: f64, d: &[f64]) -> Result<(), OdeError> {
    match first_non_finite(d) {
        None => Ok(()),
        Some(component) => Err(OdeError::NonFiniteDerivative {
            t,
            component,
            value: d[component],
        }),
    }
}

/// Checks a time span: at least two finite values, strictly monotone.
fn check_tspan(tspan: &[f64]) -> Result<(), OdeError> {
    if tspan.len() < 2 {
        return Err(OdeError::TspanTooShort { len: tspan.len() });
    }
    if let Some(index) = first_non_finite(tspan) {
        return Err(OdeError::TspanNotFinite {
            index,
            value: tspan[index],
        });
    }
    let up = tspan[1] > tspan[0];
    for (i, w) in tspan.windows(2).enumerate() {
        let ok = if up { w[1] > w[0] } else { w[1] < w[0] };
        if !ok {
            return Err(OdeError::TspanNotMonotone { index: i + 1 });
        }
    }
    Ok(())
}

/// Solves `dy/dt = f(t, y)`, `y(tspan[0]) = y0` with MATLAB's `ode45` algorithm.
///
/// - `tspan = [t0, tf]`: output at `t0`, then `Refine − 1` interpolated points and the end of
///   each accepted step (`Refine·steps + 1` rows with the default `Refine = 4`);
/// - a longer `tspan`: output exactly at those times (the last is `tf`);
/// - `tf < t0` integrates backwards.
///
/// With `opts.dense` (the default) the solution can be evaluated anywhere in the interval with
/// [`Solution::eval`].
pub fn ode45<S: OdeSystem + ?Sized>(
    sys: &S,
    tspan: &[f64],
    y0: &[f64],
    opts: &Ode45Options,
) -> Result<Solution, OdeError> {
    ode45_events(sys, tspan, y0, opts, &NoEvents)
}

/// [`ode45`] with event location (MATLAB's `Events` option): after each accepted step, sign
/// changes of the event functions are located on the interpolant and reported in
/// [`Solution::events`]; a terminal event ends the integration, and the output's last row is
/// the event point.
pub fn ode45_events<S, E>(
    sys: &S,
    tspan: &[f64],
    y0: &[f64],
    opts: &Ode45Options,
    events: &E,
) -> Result<Solution, OdeError>
where
    S: OdeSystem + ?Sized,
    E: EventFunction + ?Sized,
{
    check_tspan(tspan)?;
    let t0 = tspan[0];
    let tf = tspan[tspan.len() - 1];
    let htspan = (tspan[1] - tspan[0]).abs();
    let mut st = Ode45Stepper::with_htspan(sys, t0, tf, htspan, y0, opts)?;
    let dim = st.dim;
    let tdir = st.tdir;
    let refine = opts.refine;
    let two_point = tspan.len() == 2;

    let mut sol = Solution::with_capacity(dim, if two_point { 4 * 64 + 1 } else { tspan.len() });
    sol.push(t0, y0);
    let mut dense = opts.dense.then(|| DenseOutput::new(dim, t0, y0));

    // Event buffers, allocated once.
    let specs = events.specs();
    let nev = specs.len();
    let mut gl = vec![0.0; nev];
    let mut gr = vec![0.0; nev];
    let mut gtmp = vec![0.0; nev];
    let mut ybuf = vec![0.0; dim];
    let mut found: Vec<(f64, usize)> = Vec::with_capacity(nev);
    if nev > 0 {
        events.values(t0, y0, &mut gl);
        check_events(t0, &gl)?;
    }
    let mut next = 1usize; // next requested output time (long tspan)

    while st.step()? {
        let t = st.t_start;
        let tnew = st.t_end;
        if let Some(d) = dense.as_mut() {
            d.push_step(tnew, &st.y_end, &st.k);
        }

        // Events of this step: locate every crossing, then report in time order.
        let mut terminal: Option<f64> = None;
        if nev > 0 {
            events.values(tnew, &st.y_end, &mut gr);
            check_events(tnew, &gr)?;
            found.clear();
            let tol = (128.0 * eps_at(t).max(eps_at(tnew))).min((tnew - t).abs());
            for i in 0..nev {
                if !crosses(gl[i], gr[i], specs[i].direction) {
                    continue;
                }
                let (te, _) = locate(t, gl[i], tnew, gr[i], tol, |tq| {
                    st.interp_unchecked(tq, &mut ybuf);
                    events.values(tq, &ybuf, &mut gtmp);
                    check_events(tq, &gtmp)?;
                    Ok::<f64, OdeError>(gtmp[i])
                })?;
                found.push((te, i));
            }
            found.sort_by(|a, b| (tdir * a.0).total_cmp(&(tdir * b.0)).then(a.1.cmp(&b.1)));
            for &(te, index) in &found {
                st.interp_unchecked(te, &mut ybuf);
                sol.events.push(Event {
                    t: te,
                    y: ybuf.clone(),
                    index,
                });
                if specs[index].terminal {
                    terminal = Some(te);
                    break;
                }
            }
            std::mem::swap(&mut gl, &mut gr);
        }

        // Output rows of this step, cut at a terminal event.
        let before_end = |tq: f64| match terminal {
            Some(te) => tdir * (te - tq) > 0.0,
            None => true,
        };
        if two_point {
            let h = tnew - t;
            for j in 1..refine {
                let tq = t + h * (j as f64 / refine as f64);
                if !before_end(tq) {
                    break;
                }
                st.interp_unchecked(tq, &mut ybuf);
                sol.push(tq, &ybuf);
            }
            if terminal.is_none() {
                sol.push(tnew, &st.y_end);
            }
        } else {
            while next < tspan.len() && tdir * (tnew - tspan[next]) >= 0.0 {
                let tq = tspan[next];
                if !before_end(tq) {
                    break;
                }
                st.interp_unchecked(tq, &mut ybuf);
                sol.push(tq, &ybuf);
                next += 1;
            }
        }
        if let Some(te) = terminal {
            st.interp_unchecked(te, &mut ybuf);
            sol.push(te, &ybuf);
            if let Some(d) = dense.as_mut() {
                d.truncate_at(te);
            }
            break;
        }
    }

    sol.stats = st.stats;
    sol.warnings = std::mem::take(&mut st.warnings);
    sol.dense = dense;
    Ok(sol)
}

fn check_events(t: f64, g: &[f64]) -> Result<(), OdeError> {
    match first_non_finite(g) {
        None => Ok(()),
        Some(index) => Err(OdeError::NonFiniteEvent { t, index }),
    }
}
