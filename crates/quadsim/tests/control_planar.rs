//! The planar cascade on the 2D model, against linear control theory: the vertical loop is
//! exactly the overdamped second-order system of its gains, and a small lateral step follows the
//! linearised position → roll cascade (the same as the 3D controller's, see `common`).

mod common;

use common::{lateral_linear, overshoot_and_settling};
use quadsim::control::{Planar, PlanarGains, Timing};
use quadsim::model::{Ground, Quad2d, Vehicle, G};
use quadsim::ode::{AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::{fly as simulate_planar, Flight, Method};

/// A waypoint at (y, z) = `pos` held for `hold` seconds.
fn setpoint(pos: [f64; 2], hold: f64) -> Waypoint {
    Waypoint {
        pos: [0.0, pos[0], pos[1]],
        yaw: 0.0,
        hold,
    }
}

fn flight(pos: [f64; 2], hold: f64, ground: Ground, timing: Timing) -> Flight<Quad2d, Planar> {
    let v = Vehicle::crazyflie();
    Flight {
        model: Quad2d::new(&v, G),
        controller: Planar::new(&v, G, PlanarGains::default()),
        timing,
        reference: Reference::Waypoints(vec![setpoint(pos, hold)]),
        ground,
        x0: vec![0.0; 6],
    }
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
    let tr = simulate_planar(
        &flight([0.0, 0.5], 4.0, Ground::Off, Timing::Continuous),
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
            (x[1] - expect).abs() < 1e-6,
            "t = {t}: z {} vs {expect}",
            x[1]
        );
        assert!(
            x[0].abs() < 1e-12 && x[2].abs() < 1e-12,
            "no lateral motion or roll"
        );
    }
}

#[test]
fn small_lateral_step_matches_the_linearised_cascade() {
    let step = 0.05;
    let tr = simulate_planar(
        &flight([step, 0.0], 5.0, Ground::Off, Timing::Continuous),
        &tight(),
    )
    .unwrap();
    let g = PlanarGains::default();
    let y = tr.column(0);
    let lin: Vec<f64> =
        tr.t.iter()
            .map(|&t| lateral_linear([g.kp_y, g.kd_y, g.kp_roll, g.kd_roll], step, t))
            .collect();
    let worst = y
        .iter()
        .zip(&lin)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst < 2e-3 * step, "worst deviation {worst} m");
    let (os, ts) = overshoot_and_settling(&tr.t, &y, step);
    let (os_lin, ts_lin) = overshoot_and_settling(&tr.t, &lin, step);
    assert!(
        (os - os_lin).abs() < 2e-3 && (ts - ts_lin).abs() < 0.02 * ts_lin,
        "{os} {ts} vs {os_lin} {ts_lin}"
    );
    println!("planar, lateral {step} m step: overshoot {:.2} % (linear {:.2} %), settling {ts:.3} s (linear {ts_lin:.3} s)", 100.0 * os, 100.0 * os_lin);
    // Moving toward +y means rolling negative (the lab handout's sign convention).
    assert!(tr.column(2).iter().copied().fold(f64::MAX, f64::min) < -1e-3);
}

#[test]
fn large_moves_respect_the_roll_limit_and_settle() {
    let mut f = flight(
        [3.0, 1.0],
        6.0,
        Ground::On,
        Timing::Periodic { rate_hz: 500.0 },
    );
    let Reference::Waypoints(w) = &mut f.reference else {
        panic!("the flight holds waypoints")
    };
    w.push(setpoint([3.0, 0.0], 4.0));
    let tr = simulate_planar(&f, &Method::Rk4 { dt: 0.002 }).unwrap();
    let max_roll = tr.column(2).iter().map(|r| r.abs()).fold(0.0, f64::max);
    // The commanded roll is clamped at 30°; the inner loop tracks it with a little overshoot.
    assert!(
        max_roll < 35f64.to_radians(),
        "max roll {} deg",
        max_roll.to_degrees()
    );
    let i6 = tr.t.iter().position(|&t| t >= 6.0).unwrap();
    let x6 = tr.row(i6);
    assert!(
        (x6[0] - 3.0).abs() < 0.05 && (x6[1] - 1.0).abs() < 0.05,
        "at the setpoint by 6 s: {x6:?}"
    );
    let (_, last) = tr.last().unwrap();
    assert!(
        last[1].abs() < 1e-3 && (last[0] - 3.0).abs() < 0.02,
        "landed: {last:?}"
    );
    assert!(
        tr.column(1).iter().all(|&z| z >= 0.0),
        "never below the ground"
    );
}
