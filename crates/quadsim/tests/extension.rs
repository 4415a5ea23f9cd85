//! The extension proof: a controller and a model written outside the crate
//! (`examples/custom_controller.rs`, `examples/custom_model.rs`) fly through `sim::fly`, the
//! figure layouts and the MAT/CSV writers, and do what their physics says.

#[allow(dead_code)]
#[path = "../examples/custom_controller.rs"]
mod custom_controller;
#[allow(dead_code)]
#[path = "../examples/custom_model.rs"]
mod custom_model;

use std::path::PathBuf;

use quadsim::control::Timing;
use quadsim::model::{Ground, Layout, Quad3d, Vehicle, G};
use quadsim::ode::{AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::{fly, Flight, Method};

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("quadsim-ext-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The files a run wrote: a PNG per figure, the MAT-file and the CSV, each whole.
fn check_files(dir: &PathBuf, stem: &str, figures: &[&str], rows: usize) {
    for f in figures {
        let png = std::fs::read(dir.join(format!("{stem}_{f}.png"))).unwrap();
        assert_eq!(&png[1..4], b"PNG", "{f}");
    }
    let mat = std::fs::read(dir.join(format!("{stem}.mat"))).unwrap();
    assert_eq!(&mat[126..128], b"IM", "a Level 5 MAT-file");
    let csv = std::fs::read_to_string(dir.join(format!("{stem}.csv"))).unwrap();
    assert_eq!(csv.lines().count(), rows + 1, "header and one line per row");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn a_custom_controller_is_the_linear_loop_it_was_designed_as() {
    // A pure vertical step keeps the body level, so the height loop is exactly
    // z̈ = kp·(z_ref − z) − kd·ż: ωn = 2 rad/s, ζ = 0.75 for kp = 4, kd = 3.
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, false);
    let c = custom_controller::CascadedPd::new(&v, Layout::X);
    let (kp, kd) = (c.kp[2], c.kd[2]);
    let flight = Flight {
        x0: model.rest_state([0.0, 0.0, 1.0], 0.0),
        model,
        controller: c,
        timing: Timing::Continuous,
        reference: Reference::Waypoints(vec![Waypoint {
            pos: [0.0, 0.0, 1.5],
            yaw: 0.0,
            hold: 5.0,
        }]),
        ground: Ground::Off,
    };
    let tight = Method::Ode45(Ode45Options {
        rel_tol: 1e-10,
        abs_tol: AbsTol::Scalar(1e-12),
        max_step: Some(0.01),
        ..Default::default()
    });
    let tr = fly(&flight, &tight).unwrap();
    let (wn, zeta) = (kp.sqrt(), kd / (2.0 * kp.sqrt()));
    let wd = wn * (1.0 - zeta * zeta).sqrt();
    for (i, &t) in tr.t.iter().enumerate() {
        let expect = 1.0
            + 0.5
                * (1.0
                    - (-zeta * wn * t).exp()
                        * ((wd * t).cos() + zeta / (1.0 - zeta * zeta).sqrt() * (wd * t).sin()));
        let x = tr.row(i);
        assert!(
            (x[2] - expect).abs() < 1e-7,
            "t = {t}: z {} vs {expect}",
            x[2]
        );
        assert!(
            x[0].abs() < 1e-12 && x[1].abs() < 1e-12,
            "no lateral motion"
        );
    }
    // The example itself: a 3D move at 500 Hz reaches its waypoint and writes every file.
    let dir = out_dir("controller");
    let tr = custom_controller::run(&dir).unwrap();
    let (_, x) = tr.last().unwrap();
    let miss = ((x[0] - 0.5).powi(2) + (x[1] + 0.3).powi(2) + (x[2] - 1.5).powi(2)).sqrt();
    assert!(
        miss < 0.01,
        "within 1 cm of the waypoint after 6 s: {miss} m"
    );
    check_files(
        &dir,
        "custom_controller",
        &[
            "position", "velocity", "attitude", "rates", "motors", "path",
        ],
        tr.len(),
    );
}

#[test]
fn a_custom_model_falls_as_its_closed_form_and_lands() {
    let dir = out_dir("model");
    let tr = custom_model::run(&dir, 10.0, 1e-9).unwrap();
    let (m, c, z0) = (0.5f64, 0.01f64, 100.0f64);
    let vt = (m * G / c).sqrt();
    let t_land = vt / G * (z0 * G / (vt * vt)).exp().acosh();
    let mut flying = 0;
    for (i, &t) in tr.t.iter().enumerate() {
        let x = tr.row(i);
        assert!(x[2] >= -1e-9, "never below the ground: z({t}) = {}", x[2]);
        if t < t_land - 1e-6 {
            flying += 1;
            let u = G * t / vt;
            let (z, vz) = (z0 - vt * vt / G * u.cosh().ln(), -vt * u.tanh());
            assert!((x[2] - z).abs() < 1e-5, "t = {t}: z {} vs {z}", x[2]);
            assert!((x[5] - vz).abs() < 1e-5, "t = {t}: vz {} vs {vz}", x[5]);
        } else if t > t_land + 1e-6 {
            assert_eq!((x[2], x[5]), (0.0, 0.0), "t = {t}: resting on the ground");
        }
    }
    assert!(flying > 10, "the fall is sampled: {flying} rows");
    // The touchdown row: where the located event put the vehicle on the ground.
    let first_down = tr.t[(0..tr.len()).position(|i| tr.row(i)[2] <= 1e-9).unwrap()];
    assert!(
        (first_down - t_land).abs() < 1e-6,
        "lands at {first_down} s, closed form {t_land} s"
    );
    check_files(&dir, "custom_model", &["states"], tr.len());
}
