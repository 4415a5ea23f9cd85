//! The [`Stepper`] trait and [`FixedStepper`]: stepping reproduces `euler`/`rk4` row by row,
//! bitwise; one loop over `&mut dyn Stepper` drives every method; RK4 keeps its order through
//! the stepper; bad arguments are errors.
//!
//! Expectations come from outside the code under test: the lab's Euler loop written out
//! here, the classical RK4 formulas in textbook form, the closed forms of y' = −y
//! (Euler: (1 − h)^N, RK4: (1 − h + h²/2 − h³/6 + h⁴/24)^N) and y' = −2ty² (y = 1/(1 + t²)),
//! and the grid definition (t(k+1) = t(k) + delta, the last time tf).

use quadsim_ode::{
    euler, euler_projected, ode45, rk4, rk4_projected, FixedMethod, FixedStepper, Ode45Options,
    Ode45Stepper, OdeError, Solution, Stats, Stepper,
};

/// A damped, forced Duffing oscillator: nonlinear, time dependent (so the stage times matter),
/// and plain arithmetic only, so its bits are the same on every platform.
fn duffing(t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = y[1];
    d[1] = -0.2 * y[1] - y[0] - y[0] * y[0] * y[0] + 0.5 * t;
}

const Y0: [f64; 2] = [1.5, -0.2];

/// Time spans with inexact `delta`s, an offset start and a backwards run.
const SPANS: [(f64, f64); 3] = [(0.0, 5.0), (0.3, 0.7), (2.0, -1.0)];
const STEPS: [usize; 3] = [1, 7, 100];

/// Every row a stepper visits: the initial one, then one per step.
fn rows(s: &mut dyn Stepper) -> Vec<(f64, Vec<f64>)> {
    let mut out = vec![(s.t(), s.y().to_vec())];
    while s.step().unwrap() {
        out.push((s.t(), s.y().to_vec()));
    }
    out
}

/// Asserts the rows equal the solution's, bit for bit (times and states).
fn assert_rows_bitwise(got: &[(f64, Vec<f64>)], sol: &Solution, what: &str) {
    assert_eq!(got.len(), sol.len(), "{what}: row count");
    for (i, ((t, y), (ts, ys))) in got.iter().zip(sol.t().iter().zip(sol.rows())).enumerate() {
        assert_eq!(
            t.to_bits(),
            ts.to_bits(),
            "{what}: t of row {i}: {t} vs {ts}"
        );
        for (j, (a, b)) in y.iter().zip(ys).enumerate() {
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{what}: y[{j}] of row {i}: {a} vs {b}"
            );
        }
    }
}

/// The grid by its definition: t(0) = t0, t(k+1) = t(k) + delta, the last time tf.
fn grid(t0: f64, tf: f64, n: usize) -> Vec<f64> {
    let delta = (tf - t0) / n as f64;
    let mut t = t0;
    let mut out = vec![t0];
    for _ in 0..n {
        t += delta;
        out.push(t);
    }
    out[n] = tf;
    out
}

/// The lab's forward Euler loop, `x(k+1) = x(k) + delta·f(t(k), x(k))`, written out here.
fn lab_euler(t0: f64, tf: f64, y0: &[f64], n: usize) -> Vec<Vec<f64>> {
    let delta = (tf - t0) / n as f64;
    let mut t = t0;
    let mut x = y0.to_vec();
    let mut dx = vec![0.0; x.len()];
    let mut out = vec![x.clone()];
    for _ in 0..n {
        duffing(t, &x, &mut dx);
        for i in 0..x.len() {
            x[i] += delta * dx[i];
        }
        t += delta;
        out.push(x.clone());
    }
    out
}

/// Classical RK4 in textbook form, y + h/6·(k1 + 2k2 + 2k3 + k4), on the same grid.
fn textbook_rk4(t0: f64, tf: f64, y0: &[f64], n: usize) -> Vec<Vec<f64>> {
    let h = (tf - t0) / n as f64;
    let add = |y: &[f64], c: f64, k: &[f64]| -> Vec<f64> {
        y.iter().zip(k).map(|(a, b)| a + c * b).collect()
    };
    let f = |t: f64, y: &[f64]| {
        let mut d = vec![0.0; y.len()];
        duffing(t, y, &mut d);
        d
    };
    let mut t = t0;
    let mut y = y0.to_vec();
    let mut out = vec![y.clone()];
    for _ in 0..n {
        let k1 = f(t, &y);
        let k2 = f(t + h / 2.0, &add(&y, h / 2.0, &k1));
        let k3 = f(t + h / 2.0, &add(&y, h / 2.0, &k2));
        let k4 = f(t + h, &add(&y, h, &k3));
        for i in 0..y.len() {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        t += h;
        out.push(y.clone());
    }
    out
}

fn expected_stats(method: FixedMethod, steps: usize) -> Stats {
    Stats {
        successful_steps: steps,
        failed_attempts: 0,
        function_evaluations: match method {
            FixedMethod::Euler => steps,
            FixedMethod::Rk4 => 4 * steps,
        },
    }
}

#[test]
fn work_len_and_evals_per_step() {
    assert_eq!(FixedMethod::Euler.work_len(13), 13);
    assert_eq!(FixedMethod::Rk4.work_len(13), 65);
    assert_eq!(FixedMethod::Euler.evals_per_step(), 1);
    assert_eq!(FixedMethod::Rk4.evals_per_step(), 4);
}

#[test]
fn stepping_reproduces_euler_and_rk4_bitwise() {
    for method in [FixedMethod::Euler, FixedMethod::Rk4] {
        for &(t0, tf) in &SPANS {
            for &n in &STEPS {
                let what = format!("{method:?} {t0}→{tf}, {n} steps");
                let mut y = Y0;
                let mut work = [0.0; 10];
                let mut s =
                    FixedStepper::new(&duffing, method, t0, tf, n, &mut y, &mut work, |_, _| {})
                        .unwrap();
                let got = rows(&mut s);
                assert_eq!(*s.stats(), expected_stats(method, n), "{what}");
                // Done: further calls do nothing.
                assert!(!s.step().unwrap());
                assert_eq!(*s.stats(), expected_stats(method, n), "{what}");

                let sol = match method {
                    FixedMethod::Euler => euler(&duffing, t0, tf, &Y0, n),
                    FixedMethod::Rk4 => rk4(&duffing, t0, tf, &Y0, n),
                }
                .unwrap();
                assert_rows_bitwise(&got, &sol, &what);
                assert_eq!(sol.stats(), &expected_stats(method, n), "{what}");
                // The caller's buffer holds the final state.
                assert_eq!(&y[..], got[n].1.as_slice(), "{what}");

                // The grid, by its definition; the last time is tf exactly.
                let times: Vec<f64> = got.iter().map(|r| r.0).collect();
                assert_eq!(times, grid(t0, tf, n), "{what}");
                assert_eq!(got[n].0.to_bits(), tf.to_bits(), "{what}");

                // The states, against the formulas written out independently.
                let reference = match method {
                    FixedMethod::Euler => lab_euler(t0, tf, &Y0, n),
                    FixedMethod::Rk4 => textbook_rk4(t0, tf, &Y0, n),
                };
                for (k, (row, r)) in got.iter().zip(&reference).enumerate() {
                    for (a, b) in row.1.iter().zip(r) {
                        if method == FixedMethod::Euler {
                            // The same operations in the same order: bitwise.
                            assert_eq!(a.to_bits(), b.to_bits(), "{what}: row {k}: {a} vs {b}");
                        } else {
                            // The same method, summed in a different order: rounding only.
                            assert!(
                                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                                "{what}: row {k}: {a} vs {b}"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn stepping_with_a_projection_reproduces_the_projected_solvers_bitwise() {
    // A time-dependent bound on the speed: the projection's time argument matters.
    let cap = |t: f64| 0.8 + 0.05 * t;
    for method in [FixedMethod::Euler, FixedMethod::Rk4] {
        for &(t0, tf) in &SPANS {
            let n = 100;
            let what = format!("{method:?} {t0}→{tf}");
            let mut seen_stepper = Vec::new();
            let mut y = Y0;
            let mut work = [0.0; 10];
            let mut s = FixedStepper::new(
                &duffing,
                method,
                t0,
                tf,
                n,
                &mut y,
                &mut work,
                |t: f64, y: &mut [f64]| {
                    seen_stepper.push(t);
                    y[1] = y[1].clamp(-cap(t), cap(t));
                },
            )
            .unwrap();
            let got = rows(&mut s);
            assert_eq!(*s.stats(), expected_stats(method, n), "{what}");

            let mut seen_solver = Vec::new();
            let project = |t: f64, y: &mut [f64]| {
                seen_solver.push(t);
                y[1] = y[1].clamp(-cap(t), cap(t));
            };
            let sol = match method {
                FixedMethod::Euler => euler_projected(&duffing, t0, tf, &Y0, n, project),
                FixedMethod::Rk4 => rk4_projected(&duffing, t0, tf, &Y0, n, project),
            }
            .unwrap();
            assert_rows_bitwise(&got, &sol, &what);

            // Projected once per step, at t(k+1), the last at tf exactly.
            assert_eq!(seen_stepper, grid(t0, tf, n)[1..], "{what}");
            assert_eq!(seen_stepper, seen_solver, "{what}");
            // Every stored state obeys the constraint, and the constraint was active (the
            // projected run differs from the free one).
            for (t, y) in &got[1..] {
                assert!(y[1].abs() <= cap(*t), "{what}: t = {t}, v = {}", y[1]);
            }
            let free = match method {
                FixedMethod::Euler => euler(&duffing, t0, tf, &Y0, n),
                FixedMethod::Rk4 => rk4(&duffing, t0, tf, &Y0, n),
            }
            .unwrap();
            assert_ne!(free.last().unwrap().1, got[n].1.as_slice(), "{what}");
        }
    }
}

fn decay(_t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = -y[0];
}

/// One loop for every method: steps to the end and returns the final time and state. Checks on
/// the way that the counters follow the steps and that a finished stepper stays put.
fn drive(s: &mut dyn Stepper) -> (f64, Vec<f64>) {
    let mut calls = 0;
    while s.step().unwrap() {
        calls += 1;
        assert_eq!(s.stats().successful_steps, calls);
    }
    let (t, y, stats) = (s.t(), s.y().to_vec(), *s.stats());
    assert!(!s.step().unwrap());
    assert_eq!((s.t(), s.y(), s.stats()), (t, y.as_slice(), &stats));
    (t, y)
}

/// The same loop, generic instead of dynamic.
fn drive_generic<T: Stepper>(mut s: T) -> (f64, Vec<f64>, Stats) {
    let (t, y) = drive(&mut s);
    (t, y, *s.stats())
}

#[test]
fn one_loop_drives_every_method() {
    let e = (-1.0f64).exp();

    // Euler, 1000 steps: y_N = (1 − h)^N exactly in real arithmetic; global error ≈ e⁻¹·h/2.
    let n = 1000;
    let h = 1.0 / n as f64;
    let mut y = [1.0];
    let mut work = [0.0; 1];
    let mut s = FixedStepper::new(
        &decay,
        FixedMethod::Euler,
        0.0,
        1.0,
        n,
        &mut y,
        &mut work,
        |_, _| {},
    )
    .unwrap();
    let (t, yf) = drive(&mut s);
    assert_eq!(t, 1.0);
    let closed = (1.0 - h).powi(n as i32);
    assert!(
        (yf[0] - closed).abs() <= 1e-12 * closed,
        "{} vs {closed}",
        yf[0]
    );
    assert!((yf[0] - e).abs() < 0.6 * e * h, "{} vs {e}", yf[0]);
    assert!(
        (yf[0] - e).abs() > 0.4 * e * h,
        "Euler too accurate: {}",
        yf[0]
    );
    assert_eq!(s.stats().function_evaluations, n);

    // RK4, 100 steps: y_N = (1 − h + h²/2 − h³/6 + h⁴/24)^N; global error ≈ e⁻¹·h⁴/120.
    let n = 100;
    let h = 1.0 / n as f64;
    let mut y = [1.0];
    let mut work = [0.0; 5];
    let (t, yf, stats) = drive_generic(
        FixedStepper::new(
            &decay,
            FixedMethod::Rk4,
            0.0,
            1.0,
            n,
            &mut y,
            &mut work,
            |_, _| {},
        )
        .unwrap(),
    );
    assert_eq!(t, 1.0);
    let closed = (1.0 - h + h * h / 2.0 - h.powi(3) / 6.0 + h.powi(4) / 24.0).powi(n as i32);
    assert!(
        (yf[0] - closed).abs() <= 1e-12 * closed,
        "{} vs {closed}",
        yf[0]
    );
    assert!(
        (yf[0] - e).abs() < 2.0 * e * h.powi(4) / 120.0,
        "{} vs {e}",
        yf[0]
    );
    assert_eq!(stats.function_evaluations, 4 * n);

    // ode45 through the same loop: the stepper's counters are the solver's, its end the
    // solver's last row.
    let opts = Ode45Options::default();
    let mut s = Ode45Stepper::new(&decay, 0.0, 1.0, &[1.0], &opts).unwrap();
    let (t, yf) = drive(&mut s);
    let sol = ode45(&decay, &[0.0, 1.0], &[1.0], &opts).unwrap();
    assert_eq!(t, 1.0);
    assert!((yf[0] - e).abs() < 1e-4, "{} vs {e}", yf[0]);
    assert_eq!(Stepper::stats(&s), sol.stats());
    assert!(sol.stats().successful_steps > 1);
    let (tl, yl) = sol.last().unwrap();
    assert_eq!((tl, yl), (t, yf.as_slice()));
    let (t2, y2, stats2) =
        drive_generic(Ode45Stepper::new(&decay, 0.0, 1.0, &[1.0], &opts).unwrap());
    assert_eq!((t2, y2, &stats2), (t, yf, sol.stats()));
}

#[test]
fn stepping_backwards_ends_at_tf() {
    // y' = −y from t = 1 back to t = 0 with y(1) = e⁻¹: y(0) = 1. Each RK4 step of
    // h = −1/30 multiplies y by 1 + x + x²/2 + x³/6 + x⁴/24 with x = −h = 1/30, and the
    // global error is about h⁴/120 ≈ 1e-8.
    let y1 = (-1.0f64).exp();
    let mut y = [y1];
    let mut work = [0.0; 5];
    let mut s = FixedStepper::new(
        &decay,
        FixedMethod::Rk4,
        1.0,
        0.0,
        30,
        &mut y,
        &mut work,
        |_, _| {},
    )
    .unwrap();
    let got = rows(&mut s);
    assert!(got.windows(2).all(|w| w[1].0 < w[0].0));
    assert_eq!(got[30].0, 0.0);
    let x = 1.0f64 / 30.0;
    let closed = y1 * (1.0 + x + x * x / 2.0 + x.powi(3) / 6.0 + x.powi(4) / 24.0).powi(30);
    assert!(
        (got[30].1[0] - closed).abs() <= 1e-12,
        "{} vs {closed}",
        got[30].1[0]
    );
    assert!((got[30].1[0] - 1.0).abs() < 2e-8, "{}", got[30].1[0]);
}

/// y' = −2ty², y(0) = 1: y = 1/(1 + t²).
fn rational(t: f64, y: &[f64], d: &mut [f64]) {
    d[0] = -2.0 * t * y[0] * y[0];
}

fn stepper_error(method: FixedMethod, n: usize) -> f64 {
    let tf = 2.0;
    let mut y = [1.0];
    let mut work = [0.0; 5];
    let mut s =
        FixedStepper::new(&rational, method, 0.0, tf, n, &mut y, &mut work, |_, _| {}).unwrap();
    let (t, yf) = drive(&mut s);
    assert_eq!(t, tf);
    (yf[0] - 1.0 / (1.0 + tf * tf)).abs()
}

#[test]
fn rk4_through_the_stepper_is_fourth_order() {
    // Halving the step divides the error by 2⁴ = 16.
    let errs: Vec<f64> = [20usize, 40, 80, 160]
        .iter()
        .map(|&n| stepper_error(FixedMethod::Rk4, n))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (14.0..=18.0).contains(&ratio),
            "error ratio {ratio} (errors {errs:?})"
        );
    }
}

#[test]
fn euler_through_the_stepper_is_first_order() {
    let errs: Vec<f64> = [200usize, 400, 800]
        .iter()
        .map(|&n| stepper_error(FixedMethod::Euler, n))
        .collect();
    for w in errs.windows(2) {
        let ratio = w[0] / w[1];
        assert!(
            (1.9..=2.1).contains(&ratio),
            "error ratio {ratio} (errors {errs:?})"
        );
    }
}

/// Builds a stepper on y' = −y and returns only its construction error.
fn new_err(
    method: FixedMethod,
    t0: f64,
    tf: f64,
    steps: usize,
    y: &mut [f64],
    work: &mut [f64],
) -> OdeError {
    match FixedStepper::new(&decay, method, t0, tf, steps, y, work, |_, _| {}) {
        Ok(_) => panic!("accepted t0 = {t0}, tf = {tf}, steps = {steps}"),
        Err(e) => e,
    }
}

#[test]
fn bad_arguments_are_errors() {
    let (mut y, mut w) = ([1.0, 2.0], [0.0; 10]);
    for m in [FixedMethod::Euler, FixedMethod::Rk4] {
        assert_eq!(new_err(m, 0.0, 1.0, 0, &mut y, &mut w), OdeError::ZeroSteps);
        assert_eq!(
            new_err(m, 1.0, 1.0, 5, &mut y, &mut w),
            OdeError::TspanNotMonotone { index: 1 }
        );
        assert!(matches!(
            new_err(m, f64::NAN, 1.0, 5, &mut y, &mut w),
            OdeError::TspanNotFinite { index: 0, value } if value.is_nan()
        ));
        assert_eq!(
            new_err(m, 0.0, f64::INFINITY, 5, &mut y, &mut w),
            OdeError::TspanNotFinite {
                index: 1,
                value: f64::INFINITY
            }
        );
        assert_eq!(
            new_err(m, 0.0, 1.0, 5, &mut [], &mut w),
            OdeError::EmptyState
        );
    }
    // Work buffers one value short; the exact length and longer are fine.
    assert_eq!(
        new_err(FixedMethod::Euler, 0.0, 1.0, 5, &mut y, &mut w[..1]),
        OdeError::DimensionMismatch {
            what: "Euler work buffer",
            expected: 2,
            found: 1
        }
    );
    assert_eq!(
        new_err(FixedMethod::Rk4, 0.0, 1.0, 5, &mut y, &mut w[..9]),
        OdeError::DimensionMismatch {
            what: "RK4 work buffer (5 per state component)",
            expected: 10,
            found: 9
        }
    );
    let none = |_: f64, _: &mut [f64]| {};
    for (m, len) in [
        (FixedMethod::Euler, 2),
        (FixedMethod::Euler, 10),
        (FixedMethod::Rk4, 10),
    ] {
        assert!(FixedStepper::new(&decay, m, 0.0, 1.0, 5, &mut y, &mut w[..len], none).is_ok());
    }
}

#[test]
fn a_non_finite_initial_state_is_accepted_and_fails_at_the_first_step() {
    let decay2 = |_t: f64, y: &[f64], d: &mut [f64]| {
        d[0] = -y[0];
        d[1] = -y[1];
    };
    for m in [FixedMethod::Euler, FixedMethod::Rk4] {
        let mut y = [1.0, f64::NAN];
        let mut w = [0.0; 10];
        let mut s = FixedStepper::new(&decay2, m, 0.0, 1.0, 5, &mut y, &mut w, |_, _| {}).unwrap();
        match s.step().unwrap_err() {
            OdeError::NonFiniteDerivative {
                t,
                component,
                value,
            } => {
                assert_eq!((t, component), (0.0, 1));
                assert!(value.is_nan());
            }
            e => panic!("unexpected {e:?}"),
        }
    }
}

#[test]
fn a_non_finite_derivative_is_an_error_from_step_that_changes_nothing() {
    // Component 1 of the derivative is NaN for t > 0.57. With ten steps of 0.1 on [0, 1], Euler
    // evaluates only at the grid times, so steps from t(0..=5) succeed and the step from
    // t(6) ≈ 0.6 fails; RK4 also evaluates at t(k) + 0.1 inside the step from t(k), so the step
    // from t(5) = 0.5 already fails (at its last stage, t ≈ 0.6).
    let nan = |t: f64, y: &[f64], d: &mut [f64]| {
        d[0] = -y[0];
        d[1] = if t > 0.57 { f64::NAN } else { 1.0 };
    };
    for (m, good) in [(FixedMethod::Euler, 6), (FixedMethod::Rk4, 5)] {
        let mut y = [1.0, 0.0];
        let mut w = [0.0; 10];
        let mut s = FixedStepper::new(&nan, m, 0.0, 1.0, 10, &mut y, &mut w, |_, _| {}).unwrap();
        for _ in 0..good {
            assert!(s.step().unwrap());
        }
        let before = (s.t(), s.y().to_vec(), *s.stats());
        assert_eq!(before.2, expected_stats(m, good));
        for _ in 0..2 {
            match s.step().unwrap_err() {
                OdeError::NonFiniteDerivative {
                    t,
                    component,
                    value,
                } => {
                    assert!(t > 0.57 && t < 0.65, "{m:?}: t = {t}");
                    assert_eq!(component, 1);
                    assert!(value.is_nan());
                }
                e => panic!("unexpected {e:?}"),
            }
            assert_eq!((s.t(), s.y().to_vec(), *s.stats()), before, "{m:?}");
        }
    }
}
