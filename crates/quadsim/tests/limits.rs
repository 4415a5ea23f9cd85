//! The memory budget of a flight (`sim::Limits`): a flight whose rows are known beforehand is
//! refused before it starts; an ode45 flight stops as soon as it would pass the limit, without
//! allocating beyond it.

use quadsim::control::{AltitudeGains, AltitudePid, Geometric, GeometricGains, Timing};
use quadsim::model::{Ground, Layout, Quad1d, Quad3d, Vehicle, G};
use quadsim::ode::{AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::{fly_within, rows_needed, Flight, Limits, Method, SimError, BYTES_PER_VALUE};

fn altitude(hold: f64, timing: Timing) -> Flight<Quad1d, AltitudePid> {
    let v = Vehicle::crazyflie();
    Flight {
        model: Quad1d::new(&v, G),
        controller: AltitudePid::new(&v, G, AltitudeGains::default(), true),
        timing,
        reference: Reference::Waypoints(vec![Waypoint {
            pos: [0.0, 0.0, 1.0],
            yaw: 0.0,
            hold,
        }]),
        ground: Ground::Off,
        x0: vec![0.0, 0.0],
    }
}

#[test]
fn the_rows_of_fixed_rate_and_fixed_step_flights_are_counted_beforehand() {
    let b = [0.0, 6.0, 10.0];
    let rate = Timing::Periodic { rate_hz: 200.0 };
    assert_eq!(
        rows_needed(&b, &rate, &Method::Rk4 { dt: 0.001 }),
        Some(2001)
    );
    let ode45 = Method::Ode45(Default::default());
    assert_eq!(rows_needed(&b, &rate, &ode45), Some(2001));
    let cont = Timing::Continuous;
    assert_eq!(
        rows_needed(&b, &cont, &Method::Euler { dt: 0.05 }),
        Some(201)
    );
    assert_eq!(rows_needed(&b, &cont, &ode45), None);
    // A count that does not fit is None, not a wrapped number.
    assert_eq!(rows_needed(&[0.0, 1e300], &rate, &ode45), None);
}

#[test]
fn a_flight_over_the_budget_is_refused_before_it_flies() {
    // 1D under the altitude PID: 5 values a row (t, z, vz, thrust, ω): 64 · 5 bytes a row.
    let limits = Limits {
        memory: 1000 * 5 * BYTES_PER_VALUE,
    };
    assert_eq!(limits.max_rows(5), 1000);
    let f = altitude(5.0, Timing::Periodic { rate_hz: 200.0 });
    assert!(fly_within(&f, &Method::Rk4 { dt: 0.005 }, &limits).is_err());
    match fly_within(&f, &Method::Rk4 { dt: 0.005 }, &limits).unwrap_err() {
        SimError::TooManyRows { needed, limit, .. } => {
            assert_eq!((needed, limit), (Some(1001), 1000));
        }
        e => panic!("{e}"),
    }
    // Just within: it flies, and stores exactly that many rows.
    let f = altitude(4.995, Timing::Periodic { rate_hz: 200.0 });
    assert_eq!(
        fly_within(&f, &Method::Rk4 { dt: 0.005 }, &limits)
            .unwrap()
            .len(),
        1000
    );
    // A year at 200 Hz under the default budget: refused at once, nothing allocated.
    let f = altitude(3.15e7, Timing::Periodic { rate_hz: 200.0 });
    let e = fly_within(&f, &Method::Rk4 { dt: 0.005 }, &Limits::default()).unwrap_err();
    assert!(e.to_string().contains("4 GiB"), "{e}");
}

#[test]
fn an_ode45_flight_stops_at_the_budget_instead_of_exhausting_memory() {
    // abs_tol = 0 with a tight rel_tol makes ode45 take tiny steps on the 3D circle: without a
    // limit its trajectory grows to gigabytes.
    let v = Vehicle::crazyflie();
    let model = Quad3d::new(&v, G, Layout::X, true);
    let flight = Flight {
        x0: model.rest_state([1.0, 0.0, 1.0], v.hover_speed(G)),
        model,
        controller: Geometric::new(&v, G, Layout::X, GeometricGains::default()),
        timing: Timing::Continuous,
        reference: Reference::Circle {
            center: [0.0, 0.0, 1.0],
            radius: 1.0,
            period: 4.0,
            duration: 1e6,
        },
        ground: Ground::Off,
    };
    let m = Method::Ode45(Ode45Options {
        rel_tol: 1e-12,
        abs_tol: AbsTol::Scalar(0.0),
        ..Default::default()
    });
    // 22 values a row (t, 17 states, 4 commands): 20 000 rows.
    let limits = Limits {
        memory: 20_000 * 22 * BYTES_PER_VALUE,
    };
    match fly_within(&flight, &m, &limits).unwrap_err() {
        SimError::TooManyRows { limit, .. } => assert_eq!(limit, 20_000),
        e => panic!("{e}"),
    }
}
