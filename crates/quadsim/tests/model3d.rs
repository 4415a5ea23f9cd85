//! The 3D model against independent expectations: hover equilibrium, the 1D and 2D models as
//! special cases, conservation of angular momentum and energy in free rotation, the unit
//! quaternion, and ground contact.

use quadsim::model::{Dynamics, Layout, Quad1d, Quad2d, Quad3d, Thrusts, Vehicle, G};
use quadsim::ode::{ode45, rk4_projected, AbsTol, Ode45Options};

fn tight() -> Ode45Options {
    Ode45Options {
        rel_tol: 1e-11,
        abs_tol: AbsTol::Scalar(1e-13),
        ..Default::default()
    }
}

#[test]
fn hover_speed_holds_the_vehicle_in_place() {
    let v = Vehicle::crazyflie();
    let w = v.hover_speed(G);
    for lag in [false, true] {
        let m = Quad3d::new(&v, G, Layout::X, lag);
        let x0 = m.rest_state([0.5, -1.0, 2.0], w);
        let f = |_t: f64, x: &[f64], dx: &mut [f64]| m.deriv(0.0, x, &[w; 4], dx);
        let sol = ode45(&f, &[0.0, 10.0], &x0, &Ode45Options::default()).unwrap();
        for row in sol.rows() {
            for (a, b) in row.iter().zip(&x0) {
                assert!((a - b).abs() < 1e-12, "lag {lag}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn vertical_motion_equals_the_1d_model() {
    let v = Vehicle::crazyflie();
    let total = 1.2 * v.mass * G;
    let w = v.motor_speed(total / 4.0);
    let m3 = Quad3d::new(&v, G, Layout::X, false);
    let m1 = Quad1d::new(&v, G);
    let f3 = |_t: f64, x: &[f64], dx: &mut [f64]| m3.deriv(0.0, x, &[w; 4], dx);
    let u = Thrusts::equal(total);
    let f1 = |_t: f64, x: &[f64], dx: &mut [f64]| m1.deriv(0.0, x, &u, dx);
    let tspan: Vec<f64> = (0..=50).map(|i| i as f64 * 0.1).collect();
    let s3 = ode45(&f3, &tspan, &m3.rest_state([0.0; 3], 0.0), &tight()).unwrap();
    let s1 = ode45(&f1, &tspan, &[0.0, 0.0], &tight()).unwrap();
    let a = 0.2 * G;
    for ((t, r3), r1) in s3.t().iter().zip(s3.rows()).zip(s1.rows()) {
        assert!(
            (r3[2] - r1[0]).abs() < 1e-9 && (r3[5] - r1[1]).abs() < 1e-9,
            "t = {t}"
        );
        assert!((r3[2] - 0.5 * a * t * t).abs() < 1e-9);
        // Nothing else moves.
        for j in [0, 1, 3, 4, 7, 8, 9, 10, 11, 12] {
            assert!(r3[j].abs() < 1e-12, "component {j} at t = {t}: {}", r3[j]);
        }
    }
}

#[test]
fn planar_motion_equals_the_2d_model() {
    // More thrust on the +y rotors (1 and 4 in the X layout) rolls the body about x; the 2D
    // model's +y pair is its motors 1 and 2, and its arm is the rotors' y offset L/√2.
    let v = Vehicle::crazyflie();
    let hover = v.mass * G / 4.0;
    let (fa, fb) = (1.001 * hover, 0.999 * hover);
    let (wa, wb) = (v.motor_speed(fa), v.motor_speed(fb));
    let m3 = Quad3d::new(&v, G, Layout::X, false);
    let mut v2 = v.clone();
    v2.arm = v.arm * std::f64::consts::FRAC_1_SQRT_2;
    let m2 = Quad2d::new(&v2, G);
    // Thrusts from the same speeds, so both models see identical forces.
    let u2 = Thrusts([
        v.motor_thrust(wa),
        v.motor_thrust(wa),
        v.motor_thrust(wb),
        v.motor_thrust(wb),
    ]);
    let f3 = |_t: f64, x: &[f64], dx: &mut [f64]| m3.deriv(0.0, x, &[wa, wb, wb, wa], dx);
    let f2 = |_t: f64, x: &[f64], dx: &mut [f64]| m2.deriv(0.0, x, &u2, dx);
    let tspan: Vec<f64> = (0..=64).map(|i| i as f64 * 0.025).collect();
    let s3 = ode45(&f3, &tspan, &m3.rest_state([0.0; 3], 0.0), &tight()).unwrap();
    let s2 = ode45(&f2, &tspan, &[0.0; 6], &tight()).unwrap();
    let mut max_roll = 0.0f64;
    for ((t, r3), r2) in s3.t().iter().zip(s3.rows()).zip(s2.rows()) {
        let roll = 2.0 * r3[7].atan2(r3[6]); // rotation about x only
        max_roll = max_roll.max(roll.abs());
        let pairs = [
            (r3[1], r2[0]),
            (r3[2], r2[1]),
            (roll, r2[2]),
            (r3[4], r2[3]),
            (r3[5], r2[4]),
            (r3[10], r2[5]),
        ];
        for (k, (a, b)) in pairs.iter().enumerate() {
            assert!(
                (a - b).abs() < 1e-8 * b.abs().max(1.0),
                "t = {t}, pair {k}: {a} vs {b}"
            );
        }
        for j in [0, 3, 8, 9, 11, 12] {
            assert!(r3[j].abs() < 1e-10, "component {j} at t = {t}: {}", r3[j]);
        }
    }
    assert!(
        max_roll > 0.5,
        "the test must exercise large angles, got {max_roll}"
    );
}

fn asymmetric() -> Quad3d {
    let mut v = Vehicle::crazyflie();
    v.iyy = 2.1e-5; // three distinct moments: a tumbling, non-trivial free rotation
    Quad3d::new(&v, G, Layout::X, false)
}

fn momentum_and_energy(m: &Quad3d, x: &[f64]) -> ([f64; 3], f64) {
    let r = Quad3d::rotation(x);
    let [ixx, iyy, izz] = m.plant().inertia;
    let (p, q, rr) = (x[10], x[11], x[12]);
    let lb = nalgebra::Vector3::new(ixx * p, iyy * q, izz * rr);
    let lw = r * lb;
    (
        [lw.x, lw.y, lw.z],
        0.5 * (ixx * p * p + iyy * q * q + izz * rr * rr),
    )
}

#[test]
fn free_rotation_conserves_angular_momentum_and_energy() {
    let m = asymmetric();
    let mut x0 = m.rest_state([0.0; 3], 0.0);
    x0[10..13].copy_from_slice(&[3.0, -2.0, 1.5]);
    // No thrust, no torque: the motors are off.
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| m.deriv(0.0, x, &[0.0; 4], dx);
    let sol = ode45(&f, &[0.0, 20.0], &x0, &tight()).unwrap();
    let (l0, e0) = momentum_and_energy(&m, &x0);
    let l0n = (l0[0] * l0[0] + l0[1] * l0[1] + l0[2] * l0[2]).sqrt();
    let mut moved = 0.0f64;
    for row in sol.rows() {
        let (l, e) = momentum_and_energy(&m, row);
        let dl = ((l[0] - l0[0]).powi(2) + (l[1] - l0[1]).powi(2) + (l[2] - l0[2]).powi(2)).sqrt();
        assert!(dl < 1e-8 * l0n, "angular momentum drift {dl}");
        assert!((e - e0).abs() < 1e-8 * e0, "energy drift {}", e - e0);
        let qn = row[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((qn - 1.0).abs() < 1e-9, "quaternion norm {qn}");
        moved = moved.max((row[10] - x0[10]).abs());
    }
    assert!(
        moved > 0.5,
        "the body rates must change in a tumbling rotation"
    );
}

#[test]
fn quaternion_norm_is_kept_by_the_penalty_and_by_projection() {
    let m = asymmetric();
    let mut x0 = m.rest_state([0.0; 3], 0.0);
    x0[10..13].copy_from_slice(&[3.0, -2.0, 1.5]);
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| m.deriv(0.0, x, &[0.0; 4], dx);
    // Loose ode45 (MATLAB's RelTol = 1e-3): each step may leave the norm off by about RelTol;
    // the penalty pulls it back, so the error stays at that level instead of accumulating.
    let sol = ode45(&f, &[0.0, 100.0], &x0, &Ode45Options::default()).unwrap();
    let norm_err = |r: &[f64]| (r[6..10].iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs();
    let (mut first, mut second) = (0.0f64, 0.0f64);
    for (t, r) in sol.t().iter().zip(sol.rows()) {
        if *t < 50.0 {
            first = first.max(norm_err(r));
        } else {
            second = second.max(norm_err(r));
        }
    }
    assert!(
        first.max(second) < 5e-3,
        "norm error {first}, {second} with RelTol 1e-3"
    );
    assert!(
        second < 2.0 * first,
        "no growing drift: {first} then {second}"
    );
    // RK4 with the projection: exactly unit to rounding.
    let sol = rk4_projected(&f, 0.0, 100.0, &x0, 10_000, |_t, x| Quad3d::normalize(x)).unwrap();
    for r in sol.rows() {
        let n = r[6..10].iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 1e-15);
    }
}

#[test]
fn on_the_ground_below_hover_thrust_nothing_moves() {
    let v = Vehicle::crazyflie();
    let w = 0.9 * v.hover_speed(G);
    for lag in [false, true] {
        let m = Quad3d::new(&v, G, Layout::X, lag);
        let c = m.contact().expect("the 3D model has a height");
        let x0 = m.rest_state([1.0, 1.0, 0.0], w);
        let f = |_t: f64, x: &[f64], dx: &mut [f64]| {
            m.deriv(0.0, x, &[w; 4], dx);
            c.apply(x, dx);
        };
        let sol = ode45(&f, &[0.0, 5.0], &x0, &Ode45Options::default()).unwrap();
        for row in sol.rows() {
            assert_eq!(&row[..13], &x0[..13]);
        }
        // Above hover thrust it takes off.
        let w_up = 1.1 * v.hover_speed(G);
        let x0 = m.rest_state([0.0; 3], w_up);
        let f = |_t: f64, x: &[f64], dx: &mut [f64]| {
            m.deriv(0.0, x, &[w_up; 4], dx);
            c.apply(x, dx);
        };
        let sol = ode45(&f, &[0.0, 1.0], &x0, &Ode45Options::default()).unwrap();
        assert!(sol.last().unwrap().1[2] > 0.05);
    }
}

#[test]
fn motor_lag_is_first_order_with_the_preset_time_constant() {
    // ω(t) = ω_cmd + (ω0 − ω_cmd)·e^(−t/τm), τm = 0.072 s for the Crazyflie.
    let v = Vehicle::crazyflie();
    let m = Quad3d::new(&v, G, Layout::X, true);
    let (w0, wc) = (1000.0, 2000.0);
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| m.deriv(0.0, x, &[wc; 4], dx);
    let sol = ode45(
        &f,
        &[0.0, 0.072, 0.3],
        &m.rest_state([0.0; 3], w0),
        &tight(),
    )
    .unwrap();
    for (t, r) in sol.t().iter().zip(sol.rows()) {
        let expect = wc + (w0 - wc) * (-t / 0.072).exp();
        assert!(
            (r[13] - expect).abs() < 1e-7,
            "t = {t}: {} vs {expect}",
            r[13]
        );
    }
}
