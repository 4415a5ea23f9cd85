//! The SE(3) geometric controller on the 3D model, against linear control theory and
//! tracking bounds.
//!
//! Near hover, with RotorPy's Crazyflie gains: the vertical loop is exactly
//! z̈ = −kp_z·e − kd_z·ż (thrust projected on a level b3), an overdamped second-order system
//! for kp_z = 15, kd_z = 9; a small lateral step follows the linearised cascade
//! ẍ = g·θ, θ̈ = −kR·(θ − θ_d) − kω·θ̇, θ_d = (−kp_x·e − kd_x·ẋ)/g, whose step response we take
//! from a matrix exponential (nalgebra), independent of the solvers.

mod common;

use common::{lateral_linear, overshoot_and_settling};
use quadsim::control::{Geometric, GeometricGains, Timing};
use quadsim::model::{Ground, Layout, Quad3d, Vehicle, G};
use quadsim::ode::{AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::batch::Flight3d;
use quadsim::sim::{fly as simulate_3d, Method};
use quadsim::trajectory::Trajectory;

fn flight(reference: Reference, motor_lag: bool, timing: Timing) -> Flight3d {
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, motor_lag);
    let w = v.hover_speed(G);
    Flight3d {
        controller: Geometric::new(&v, G, Layout::X, GeometricGains::default()),
        x0: model.rest_state([0.0; 3], w),
        model,
        timing,
        reference,
        ground: Ground::Off,
    }
}

fn hold(pos: [f64; 3], t: f64) -> Reference {
    Reference::Waypoints(vec![Waypoint {
        pos,
        yaw: 0.0,
        hold: t,
    }])
}

fn tight() -> Method {
    Method::Ode45(Ode45Options {
        rel_tol: 1e-10,
        abs_tol: AbsTol::Scalar(1e-12),
        max_step: Some(0.005),
        ..Default::default()
    })
}

#[test]
fn vertical_step_is_the_overdamped_second_order_response() {
    let tr = simulate_3d(
        &flight(hold([0.0, 0.0, 0.5], 4.0), false, Timing::Continuous),
        &tight(),
    )
    .unwrap();
    let (kp, kd) = (15.0f64, 9.0f64);
    let d = (kd * kd - 4.0 * kp).sqrt();
    let (s1, s2) = ((-kd + d) / 2.0, (-kd - d) / 2.0);
    for (i, &t) in tr.t.iter().enumerate() {
        let x = tr.row(i);
        let expect = 0.5 * (1.0 + (s2 * (s1 * t).exp() - s1 * (s2 * t).exp()) / (s1 - s2));
        assert!(
            (x[2] - expect).abs() < 1e-6,
            "t = {t}: z {} vs {expect}",
            x[2]
        );
        assert!(
            x[0].abs() < 1e-9 && x[1].abs() < 1e-9,
            "no lateral motion at t = {t}"
        );
    }
    let (os, ts) = overshoot_and_settling(&tr.t, &tr.column(2), 0.5);
    assert!(os <= 1e-9, "an overdamped loop does not overshoot: {os}");
    println!(
        "geometric, vertical 0.5 m step: overshoot {:.2} %, 2 % settling {ts:.3} s",
        100.0 * os
    );
}

#[test]
fn small_lateral_step_matches_the_linearised_cascade() {
    let step = 0.05;
    let tr = simulate_3d(
        &flight(hold([step, 0.0, 0.0], 5.0), false, Timing::Continuous),
        &tight(),
    )
    .unwrap();
    let gains = GeometricGains::default();
    let x = tr.column(0);
    let lin: Vec<f64> =
        tr.t.iter()
            .map(|&t| {
                lateral_linear(
                    [gains.kp_pos[0], gains.kd_pos[0], gains.kp_att, gains.kd_att],
                    step,
                    t,
                )
            })
            .collect();
    let worst = x
        .iter()
        .zip(&lin)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(
        worst < 2e-3 * step,
        "worst deviation {worst} m from the linear model"
    );
    let (os, ts) = overshoot_and_settling(&tr.t, &x, step);
    let (os_lin, ts_lin) = overshoot_and_settling(&tr.t, &lin, step);
    assert!(
        (os - os_lin).abs() < 2e-3,
        "overshoot {os} vs linear {os_lin}"
    );
    assert!(
        (ts - ts_lin).abs() < 0.02 * ts_lin,
        "settling {ts} vs linear {ts_lin}"
    );
    println!(
        "geometric, lateral {step} m step: overshoot {:.2} % (linear {:.2} %), 2 % settling {ts:.3} s (linear {ts_lin:.3} s)",
        100.0 * os,
        100.0 * os_lin
    );
}

fn max_tracking_error(tr: &Trajectory, r: &Reference, after: f64) -> f64 {
    tr.t.iter()
        .enumerate()
        .filter(|(_, &t)| t >= after)
        .map(|(i, &t)| {
            let x = tr.row(i);
            let p = r.at(t).pos;
            ((x[0] - p[0]).powi(2) + (x[1] - p[1]).powi(2) + (x[2] - p[2]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

/// |T(jω) − 1| of the linearised lateral loop with acceleration feed-forward:
/// T(s) = kR·(s² + kd·s + kp) / (s⁴ + kω·s³ + kR·s² + kR·kd·s + kR·kp), the steady tracking
/// error per metre of a sinusoid of angular frequency ω.
fn tracking_gain(g: &GeometricGains, w: f64) -> f64 {
    let (kp, kd, kr, kw) = (g.kp_pos[0], g.kd_pos[0], g.kp_att, g.kd_att);
    // Complex numbers as (re, im), s = jω.
    let (s2, s3, s4) = (-w * w, -w * w * w, w.powi(4)); // s² real, s³ imaginary (coefficient), s⁴ real
    let num = (kr * (s2 + kp), kr * kd * w);
    let den = (s4 + kr * s2 + kr * kp, kw * s3 + kr * kd * w);
    // T − 1 = (num − den)/den
    let diff = (num.0 - den.0, num.1 - den.1);
    (diff.0.hypot(diff.1)) / den.0.hypot(den.1)
}

#[test]
fn circle_and_figure_eight_are_tracked_within_the_linear_prediction() {
    let gains = GeometricGains::default();
    let circle = Reference::Circle {
        center: [0.0, 0.0, 1.0],
        radius: 1.0,
        period: 4.0,
        duration: 12.0,
    };
    let eight = Reference::FigureEight {
        center: [0.0, 0.0, 1.0],
        a: 1.0,
        b: 1.0,
        period: 6.0,
        duration: 18.0,
    };
    let w_c = std::f64::consts::TAU / 4.0;
    let w_8 = std::f64::consts::TAU / 6.0;
    // Steady error: the circle's is a constant-magnitude vector of |T(jω)−1|·radius; the
    // figure-eight's components have amplitudes a·|T(jω)−1| (x) and (b/2)·|T(2jω)−1| (y), so
    // its largest error lies between the larger amplitude and their sum.
    let (e8x, e8y) = (
        1.0 * tracking_gain(&gains, w_8),
        0.5 * tracking_gain(&gains, 2.0 * w_8),
    );
    let c = tracking_gain(&gains, w_c);
    let predicted = [
        ("circle", circle, c, c),
        ("figure-eight", eight, e8x.max(e8y), e8x + e8y),
    ];
    for (name, r, low, bound) in predicted {
        for lag in [false, true] {
            let mut f = flight(r.clone(), lag, Timing::Continuous);
            let p0 = r.at(0.0).pos;
            f.x0[..3].copy_from_slice(&p0);
            let tr = simulate_3d(&f, &Method::Ode45(Ode45Options::default())).unwrap();
            // The last two thirds: the start-up transient has died out.
            let err = max_tracking_error(&tr, &r, r.duration() / 3.0);
            println!("{name}, motor lag {lag}: max tracking error {err:.4} m (linear theory without lag: {bound:.4} m)");
            if lag {
                // The 72 ms motor lag adds phase the linear model does not have.
                assert!(err < 3.0 * bound, "{name} with motor lag: {err} m");
            } else {
                assert!(
                    err < 1.1 * bound && err > 0.95 * low,
                    "{name}: {err} m, linear theory {low}..{bound} m"
                );
            }
        }
    }
}

#[test]
fn fixed_rate_control_with_rk4_approaches_the_continuous_loop() {
    let r = hold([0.3, -0.2, 0.5], 3.0);
    let c = simulate_3d(&flight(r.clone(), true, Timing::Continuous), &tight()).unwrap();
    let p = simulate_3d(
        &flight(r, true, Timing::Periodic { rate_hz: 500.0 }),
        &Method::Rk4 { dt: 0.002 },
    )
    .unwrap();
    assert_eq!(p.len(), 1501);
    assert_eq!(p.method, "RK4 (N = 1500)");
    let (_, a) = c.last().unwrap();
    let (_, b) = p.last().unwrap();
    for j in 0..3 {
        assert!((a[j] - b[j]).abs() < 5e-3, "axis {j}: {} vs {}", a[j], b[j]);
        assert!(
            (b[j] - [0.3, -0.2, 0.5][j]).abs() < 0.02,
            "settled near the setpoint"
        );
    }
    // Unit quaternion kept by the projection.
    for i in 0..p.len() {
        let q = &p.row(i)[6..10];
        assert!((q.iter().map(|v| v * v).sum::<f64>().sqrt() - 1.0).abs() < 1e-12);
    }
}

#[test]
fn take_off_hover_and_land_on_the_ground() {
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, true);
    let reference = Reference::Waypoints(vec![
        Waypoint {
            pos: [0.0, 0.0, 1.0],
            yaw: 0.0,
            hold: 4.0,
        },
        Waypoint {
            pos: [0.5, 0.5, 1.0],
            yaw: 0.3,
            hold: 4.0,
        },
        Waypoint {
            pos: [0.5, 0.5, 0.0],
            yaw: 0.3,
            hold: 4.0,
        },
    ]);
    let f = Flight3d {
        controller: Geometric::new(&v, G, Layout::X, GeometricGains::default()),
        x0: model.rest_state([0.0; 3], 0.0),
        model,
        timing: Timing::Continuous,
        reference,
        ground: Ground::On,
    };
    let tr = simulate_3d(&f, &Method::Ode45(Ode45Options::default())).unwrap();
    let z = tr.column(2);
    assert!(z.iter().all(|&z| z >= -1e-9), "never below the ground");
    let i4 = tr.t.iter().position(|&t| t >= 4.0).unwrap();
    assert!(
        (z[i4] - 1.0).abs() < 0.05,
        "hovering at 1 m after take-off: {}",
        z[i4]
    );
    let (_, last) = tr.last().unwrap();
    assert!(
        last[2].abs() < 1e-3 && (last[0] - 0.5).abs() < 0.02 && (last[1] - 0.5).abs() < 0.02,
        "landed at the waypoint: {last:?}"
    );
    let yaw = Quad3d::euler_angles(last)[2];
    assert!((yaw - 0.3).abs() < 0.02, "yaw {yaw}");
}
