//! Every row a flight promises: a fixed-rate flight records the state at every controller tick
//! k/rate (waypoint switches included) and at the end; a continuous one every output row of
//! each segment, each boundary once.

use quadsim::control::{AltitudeGains, AltitudePid, Geometric, GeometricGains, Timing};
use quadsim::model::{Ground, Layout, Quad1d, Quad3d, Vehicle, G};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::batch::simulate_3d_batch;
use quadsim::sim::{fly, Flight, Method};

fn hold(z: f64, hold: f64) -> Waypoint {
    Waypoint {
        pos: [0.0, 0.0, z],
        yaw: 0.0,
        hold,
    }
}

/// The times k/rate for k = 0..=duration·rate.
fn ticks(duration: f64, rate: f64) -> Vec<f64> {
    let n = (duration * rate).round() as usize;
    (0..=n).map(|k| k as f64 / rate).collect()
}

fn assert_every_tick(t: &[f64], duration: f64, rate: f64) {
    let want = ticks(duration, rate);
    assert_eq!(t.len(), want.len(), "one row per tick and the end");
    for (a, b) in t.iter().zip(&want) {
        assert!((a - b).abs() < 1e-9, "row at {a} s, tick at {b} s");
    }
}

#[test]
fn a_fixed_rate_flight_records_every_tick_including_waypoint_switches() {
    let v = Vehicle::crazyflie();
    let flight = Flight {
        model: Quad1d::new(&v, G),
        controller: AltitudePid::new(&v, G, AltitudeGains::default(), true),
        timing: Timing::Periodic { rate_hz: 200.0 },
        reference: Reference::Waypoints(vec![hold(2.0, 6.0), hold(1.0, 4.0), hold(0.0, 4.0)]),
        ground: Ground::On,
        x0: vec![0.0, 0.0],
    };
    for m in [
        Method::Rk4 { dt: 0.005 },
        Method::Euler { dt: 0.001 },
        Method::Ode45(Default::default()),
    ] {
        let tr = fly(&flight, &m).unwrap();
        assert_every_tick(&tr.t, 14.0, 200.0);
        assert_eq!(tr.u.len(), 2 * tr.len(), "a recorded input per row");
    }
}

#[test]
fn one_tick_waypoints_keep_a_row_each() {
    let v = Vehicle::crazyflie();
    let n = 1000;
    let flight = Flight {
        model: Quad1d::new(&v, G),
        controller: AltitudePid::new(&v, G, AltitudeGains::default(), true),
        timing: Timing::Periodic { rate_hz: 100.0 },
        reference: Reference::Waypoints((0..n).map(|i| hold(i as f64 * 1e-3, 0.01)).collect()),
        ground: Ground::Off,
        x0: vec![0.0, 0.0],
    };
    let tr = fly(&flight, &Method::Rk4 { dt: 0.01 }).unwrap();
    assert_eq!(tr.len(), n + 1);
    assert_every_tick(&tr.t, n as f64 * 0.01, 100.0);
}

#[test]
fn batched_3d_flights_record_every_tick_as_fly_does() {
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, true);
    let flight = Flight {
        x0: model.rest_state([0.0; 3], v.hover_speed(G)),
        model,
        controller: Geometric::new(&v, G, Layout::X, GeometricGains::default()),
        timing: Timing::Periodic { rate_hz: 500.0 },
        reference: Reference::Waypoints(vec![hold(1.0, 1.0), hold(1.5, 1.0), hold(0.5, 1.0)]),
        ground: Ground::On,
    };
    let m = Method::Rk4 { dt: 0.002 };
    let tr = fly(&flight, &m).unwrap();
    assert_every_tick(&tr.t, 3.0, 500.0);
    let mut t = Vec::new();
    simulate_3d_batch(std::slice::from_ref(&flight), &m, |_, ti, _, _| t.push(ti)).unwrap();
    assert_eq!(t, tr.t, "the batch records the same rows");
}
