//! The altitude PID in closed loop with the 1D model, against linear control theory.
//!
//! With the weight fed forward and no saturation the loop is exactly linear
//! (z̈ = kp·e + ki·∫e − kd·ż), so the simulated step response must equal the linear system's:
//! for ki = 0 the second-order closed form (overshoot e^(−ζπ/√(1−ζ²))), for ki > 0 the response
//! of ẋ = A·x + b computed by a matrix exponential (nalgebra), independent of our solvers.

use nalgebra::{Matrix3, Vector3};
use quadsim::control::{AltitudeGains, AltitudePid, Timing};
use quadsim::model::{Ground, Quad1d, Vehicle, G};
use quadsim::ode::{AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::{fly, Flight, Method, SimError};
use quadsim::trajectory::Trajectory;

type AltitudeFlight = Flight<Quad1d, AltitudePid>;

fn flight(
    gains: AltitudeGains,
    thrust_max_ratio: f64,
    timing: Timing,
    step: f64,
) -> AltitudeFlight {
    let v = Vehicle::crazyflie();
    Flight {
        model: Quad1d::new(&v, G),
        controller: AltitudePid {
            thrust_max: thrust_max_ratio * v.mass * G,
            ..AltitudePid::new(&v, G, gains, true)
        },
        timing,
        reference: Reference::Waypoints(vec![Waypoint {
            pos: [0.0, 0.0, step],
            yaw: 0.0,
            hold: 10.0,
        }]),
        ground: Ground::Off,
        x0: vec![0.0, 0.0],
    }
}

fn simulate_altitude(f: &AltitudeFlight, m: &Method) -> Result<Trajectory, SimError> {
    fly(f, m)
}

/// The flight's (only) waypoint.
fn setpoint(f: &mut AltitudeFlight) -> &mut Waypoint {
    match &mut f.reference {
        Reference::Waypoints(w) => &mut w[0],
        _ => unreachable!("the flights here hold waypoints"),
    }
}

fn tight() -> Method {
    Method::Ode45(Ode45Options {
        rel_tol: 1e-10,
        abs_tol: AbsTol::Scalar(1e-12),
        max_step: Some(0.01),
        ..Default::default()
    })
}

fn z_of(tr: &Trajectory) -> Vec<f64> {
    tr.column(0)
}

/// Peak overshoot (fraction of the step) and 2 % settling time of a unit-step response.
fn overshoot_and_settling(t: &[f64], z: &[f64], step: f64) -> (f64, f64) {
    let peak = z.iter().copied().fold(f64::MIN, f64::max);
    let last_out = t
        .iter()
        .zip(z)
        .filter(|(_, &v)| (v - step).abs() > 0.02 * step)
        .map(|(&t, _)| t)
        .fold(0.0, f64::max);
    ((peak - step) / step, last_out)
}

#[test]
fn pd_step_response_is_the_second_order_closed_form() {
    let (wn, zeta) = (2.0f64, 0.6f64);
    let gains = AltitudeGains {
        kp: wn * wn,
        ki: 0.0,
        kd: 2.0 * zeta * wn,
    };
    let tr = simulate_altitude(&flight(gains, 10.0, Timing::Continuous, 1.0), &tight()).unwrap();
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    for (t, z) in tr.t.iter().zip(z_of(&tr)) {
        let expect = 1.0
            - (-zeta * wn * t).exp()
                * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin());
        assert!((z - expect).abs() < 1e-7, "t = {t}: {z} vs {expect}");
    }
    let (os, _) = overshoot_and_settling(&tr.t, &z_of(&tr), 1.0);
    let predicted = (-zeta * std::f64::consts::PI / (1.0 - zeta * zeta).sqrt()).exp();
    assert!(
        (os - predicted).abs() < 1e-3,
        "overshoot {os} vs {predicted}"
    );
    // The recorded inputs: the weight at rest, the per-motor speed from F = kF·ω².
    let (tf, _) = tr.last().unwrap();
    assert_eq!(tf, 10.0);
    let u = tr.input(tr.len() - 1);
    assert!((u[0] - 0.03 * G).abs() < 1e-6);
    assert!((u[1] - Vehicle::crazyflie().hover_speed(G)).abs() < 1e-2);
}

/// The linear closed loop ẋ = A·x + b·r, x = [z, vz, ∫e], solved by the matrix exponential.
fn linear_response(g: &AltitudeGains, r: f64, t: f64) -> f64 {
    let a = Matrix3::new(0.0, 1.0, 0.0, -g.kp, -g.kd, g.ki, -1.0, 0.0, 0.0);
    let b = Vector3::new(0.0, g.kp * r, r);
    let e = (a * t).exp();
    let x = a.try_inverse().unwrap() * (e - Matrix3::identity()) * b;
    x[0]
}

#[test]
fn pid_step_response_matches_the_linear_system() {
    let gains = AltitudeGains::default();
    let tr = simulate_altitude(&flight(gains, 10.0, Timing::Continuous, 1.0), &tight()).unwrap();
    let z = z_of(&tr);
    let lin: Vec<f64> =
        tr.t.iter()
            .map(|&t| linear_response(&gains, 1.0, t))
            .collect();
    for ((t, a), b) in tr.t.iter().zip(&z).zip(&lin) {
        assert!((a - b).abs() < 1e-6, "t = {t}: {a} vs {b}");
    }
    let (os, ts) = overshoot_and_settling(&tr.t, &z, 1.0);
    let (os_lin, ts_lin) = overshoot_and_settling(&tr.t, &lin, 1.0);
    assert!(
        (os - os_lin).abs() < 1e-5 && (ts - ts_lin).abs() < 0.02,
        "{os} {ts} vs {os_lin} {ts_lin}"
    );
    // The documented behaviour of the default gains (linear theory: 4.7 %, 3.9 s).
    assert!((os - 0.047).abs() < 0.001, "overshoot {os}");
    assert!((ts - 3.9).abs() < 0.05, "settling {ts} s");
    println!(
        "default altitude gains: overshoot {:.1} %, 2 % settling {ts:.2} s",
        100.0 * os
    );
}

#[test]
fn a_fast_periodic_controller_approaches_the_continuous_one() {
    let gains = AltitudeGains::default();
    let c = simulate_altitude(&flight(gains, 10.0, Timing::Continuous, 1.0), &tight()).unwrap();
    for (rate, tol) in [(1000.0, 2e-3), (100.0, 2e-2)] {
        let p = simulate_altitude(
            &flight(gains, 10.0, Timing::Periodic { rate_hz: rate }, 1.0),
            &tight(),
        )
        .unwrap();
        assert_eq!(p.len(), (10.0 * rate) as usize + 1);
        assert_eq!(p.u.len(), 2 * p.len());
        let worst =
            p.t.iter()
                .zip(z_of(&p))
                .map(|(&t, z)| (z - linear_response(&gains, 1.0, t)).abs())
                .fold(0.0, f64::max);
        assert!(worst < tol, "{rate} Hz: {worst}");
        // Held commands: forward Euler at the tick rate integrates the same held inputs.
        let e = simulate_altitude(
            &flight(gains, 10.0, Timing::Periodic { rate_hz: rate }, 1.0),
            &Method::Euler { dt: 1.0 / rate },
        )
        .unwrap();
        let ze = e.last().unwrap().1[0];
        let zl = linear_response(&gains, 1.0, 10.0);
        assert!(
            (ze - zl).abs() < tol,
            "{rate} Hz Euler: z(10) = {ze}, linear loop {zl}"
        );
    }
    assert!(c.len() > 100);
}

#[test]
fn anti_windup_reduces_the_overshoot_of_a_saturated_climb() {
    // A 5 m step with at most 1.3·m·g of thrust saturates for seconds; a strong integral
    // (ki = 1) makes the wind-up visible.
    let gains = AltitudeGains {
        kp: 4.0,
        ki: 1.0,
        kd: 3.6,
    };
    let mut f = flight(gains, 1.3, Timing::Continuous, 5.0);
    setpoint(&mut f).hold = 20.0;
    let with = simulate_altitude(&f, &tight()).unwrap();
    f.controller.anti_windup = false;
    let without = simulate_altitude(&f, &tight()).unwrap();
    let (os_with, _) = overshoot_and_settling(&with.t, &z_of(&with), 5.0);
    let (os_without, _) = overshoot_and_settling(&without.t, &z_of(&without), 5.0);
    assert!(os_with < 0.5 * os_without, "{os_with} vs {os_without}");
    // The thrust never leaves [0, T_max].
    let tmax = 1.3 * 0.03 * G;
    assert!(with
        .u
        .chunks(2)
        .all(|u| u[0] >= 0.0 && u[0] <= tmax + 1e-15));
    assert!(
        with.u.chunks(2).any(|u| u[0] == tmax),
        "the climb saturates"
    );
}

#[test]
fn bad_setpoints_and_rates_are_errors() {
    let gains = AltitudeGains::default();
    let mut f = flight(gains, 2.0, Timing::Periodic { rate_hz: 0.0 }, 1.0);
    assert!(simulate_altitude(&f, &tight())
        .unwrap_err()
        .to_string()
        .contains("rate"));
    f.timing = Timing::Continuous;
    setpoint(&mut f).pos[2] = f64::NAN;
    assert!(simulate_altitude(&f, &tight())
        .unwrap_err()
        .to_string()
        .contains("setpoint 1"));
    f.reference = Reference::Waypoints(Vec::new());
    assert!(simulate_altitude(&f, &tight()).is_err());
}
