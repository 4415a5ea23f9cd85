//! The lab's models against closed-form solutions of their own equations ("ECE 8 Lab 3:
//! Introduction to Quadcopters (Part 1)", §2.1–2.2; `docs/spec/lab.md`).
//!
//! With constant thrust the 1D model has constant acceleration a = (ratio − 1)·g, so
//! z(t) = ½·a·t², vz = a·t (ode45 reproduces polynomials of degree ≤ 4 to rounding), and forward
//! Euler gives exactly z_N = a·δ²·N(N−1)/2, vz_N = a·N·δ. In the 2D model, equal thrusts give no
//! moment, so a constant tilt φ0 stays constant and the accelerations are constant too:
//! ay = −(T/m)·sin φ0, az = (T/m)·cos φ0 − g.

use quadsim::control::{OpenLoop, Timing};
use quadsim::model::{Ground, Quad1d, Quad2d, Thrusts, Vehicle, G};
use quadsim::ode::Ode45Options;
use quadsim::reference::{FlightMode, Schedule, ThrustRatios};
use quadsim::sim::{fly, Flight, Method, SimError};
use quadsim::trajectory::Trajectory;

/// The lab's two models.
#[derive(Clone)]
enum Model {
    Quad1d(Quad1d),
    Quad2d(Quad2d),
}

/// An open-loop flight of the Crazyflie: one mode for `duration` seconds from `x0`.
struct Open {
    model: Model,
    schedule: Schedule,
    x0: Vec<f64>,
}

fn flight(model: Model, mode: FlightMode, duration: f64, x0: Vec<f64>) -> Open {
    Open {
        model,
        schedule: Schedule::single(mode, duration),
        x0,
    }
}

fn simulate(f: &Open, m: &Method) -> Result<Trajectory, SimError> {
    let v = Vehicle::crazyflie();
    let controller = OpenLoop::thrusts(&f.schedule, &v, G, &ThrustRatios::default())?;
    match &f.model {
        Model::Quad1d(q) => fly(&open_flight(q.clone(), controller, f), m),
        Model::Quad2d(q) => fly(&open_flight(q.clone(), controller, f), m),
    }
}

fn open_flight<D>(
    model: D,
    controller: OpenLoop<Thrusts>,
    f: &Open,
) -> Flight<D, OpenLoop<Thrusts>> {
    Flight {
        model,
        controller,
        timing: Timing::Continuous,
        reference: f.schedule.reference(),
        ground: Ground::Off,
        x0: f.x0.clone(),
    }
}

fn quad1d() -> Model {
    Model::Quad1d(Quad1d::new(&Vehicle::crazyflie(), G))
}

fn quad2d() -> Model {
    Model::Quad2d(Quad2d::new(&Vehicle::crazyflie(), G))
}

fn ode45() -> Method {
    Method::Ode45(Ode45Options::default())
}

#[test]
fn ascend_and_descend_follow_constant_acceleration() {
    for (mode, ratio) in [(FlightMode::Ascend, 1.2), (FlightMode::Descend, 0.8)] {
        let a = (ratio - 1.0) * G;
        let f = flight(quad1d(), mode, 5.0, vec![0.0, 0.0]);
        // ode45: z = a t²/2, vz = a t at every output row, to 1e-9.
        let tr = simulate(&f, &ode45()).unwrap();
        for (i, &t) in tr.t.iter().enumerate() {
            let x = tr.row(i);
            assert!((x[0] - 0.5 * a * t * t).abs() < 1e-9, "{mode} t={t}");
            assert!((x[1] - a * t).abs() < 1e-9, "{mode} t={t}");
        }
        // Forward Euler: z_k = a δ² k(k−1)/2, vz_k = a k δ, to rounding.
        let tr = simulate(&f, &Method::Euler { dt: 0.05 }).unwrap();
        assert_eq!(tr.len(), 101);
        for (k, &t) in tr.t.iter().enumerate() {
            let kf = k as f64;
            let z = a * 0.05 * 0.05 * kf * (kf - 1.0) / 2.0;
            let x = tr.row(k);
            assert!((x[0] - z).abs() <= 1e-12 * z.abs().max(1.0), "{mode} k={k}");
            assert!((x[1] - a * kf * 0.05).abs() <= 1e-12, "{mode} k={k}");
            assert!((t - kf * 0.05).abs() < 1e-12);
        }
    }
}

#[test]
fn hover_stays_at_zero_in_1d_and_2d() {
    for (model, dim) in [(quad1d(), 2), (quad2d(), 6)] {
        let f = flight(model, FlightMode::Hover, 5.0, vec![0.0; dim]);
        for m in [Method::Euler { dt: 0.05 }, ode45()] {
            let tr = simulate(&f, &m).unwrap();
            assert!(tr.x.iter().all(|&v| v == 0.0), "{} dim {dim}", tr.method);
            assert_eq!(*tr.t.last().unwrap(), 5.0);
        }
    }
}

#[test]
fn constant_tilt_in_2d_matches_its_closed_form() {
    let v = Vehicle::crazyflie();
    let phi0: f64 = 0.05; // rad
    let thrust = 1.0 * v.mass * G; // equal motors: no moment
    let ay = -(thrust / v.mass) * phi0.sin();
    let az = (thrust / v.mass) * phi0.cos() - G;
    let f = flight(
        quad2d(),
        FlightMode::Thrust(thrust),
        3.0,
        vec![0.0, 0.0, phi0, 0.0, 0.0, 0.0],
    );
    let tr = simulate(&f, &ode45()).unwrap();
    for (i, &t) in tr.t.iter().enumerate() {
        let x = tr.row(i);
        let expect = [
            0.5 * ay * t * t,
            0.5 * az * t * t,
            phi0,
            ay * t,
            az * t,
            0.0,
        ];
        for (j, (got, want)) in x.iter().zip(expect).enumerate() {
            assert!(
                (got - want).abs() < 1e-9,
                "t={t} component {j}: {got} vs {want}"
            );
        }
    }
    // The vehicle drifts toward −y for a positive roll (the lab handout's sign convention).
    assert!(tr.last().unwrap().1[0] < 0.0);
    // Euler: the same closed form as 1D, per axis.
    let tr = simulate(&f, &Method::Euler { dt: 0.01 }).unwrap();
    let (n, d) = (300.0, 0.01);
    let last = tr.last().unwrap().1;
    assert!((last[0] - ay * d * d * n * (n - 1.0) / 2.0).abs() < 1e-12);
    assert!((last[3] - ay * n * d).abs() < 1e-12);
    assert_eq!(last[2], phi0);
}

#[test]
fn differential_thrust_rolls_with_the_expected_angular_acceleration() {
    // M = L·((F1 + F2) − (F3 + F4)); φ = ½·(M/Ixx)·t² while φ stays small (checked at 0.05 s).
    let v = Vehicle::crazyflie();
    let w = v.mass * G / 4.0;
    let dw = 0.01 * w;
    let u = Thrusts([w + dw, w + dw, w - dw, w - dw]);
    let f = flight(quad2d(), FlightMode::Motors(u), 0.05, vec![0.0; 6]);
    let opts = Ode45Options {
        rel_tol: 1e-10,
        abs_tol: quadsim::ode::AbsTol::Scalar(1e-12),
        ..Default::default()
    };
    let tr = simulate(&f, &Method::Ode45(opts)).unwrap();
    let alpha = v.arm * 4.0 * dw / v.ixx;
    let last = tr.last().unwrap().1;
    assert!((last[2] - 0.5 * alpha * 0.05 * 0.05).abs() < 1e-10);
    assert!((last[5] - alpha * 0.05).abs() < 1e-9);
}

#[test]
fn hover_motor_speed_of_the_crazyflie() {
    // ω = sqrt(m·g/(4·kF)) with m = 0.030 kg, kF = 2.3e-8 N/(rad/s)²: 1788.55 rad/s.
    let v = Vehicle::crazyflie();
    let expect = (0.030 * 9.81 / (4.0 * 2.3e-8f64)).sqrt();
    let u = FlightMode::Hover.thrusts(&v, G, &ThrustRatios::default());
    for w in u.speeds(&v) {
        assert!((w - expect).abs() < 1e-9);
    }
    assert!((expect - 1788.55).abs() < 0.01);
}
