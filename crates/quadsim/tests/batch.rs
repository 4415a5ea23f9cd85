//! The SIMD batch runner against the one-flight path: for every flight of a batch,
//! `simulate_3d_batch` must report exactly (bitwise) the rows `sim::fly` records, whatever
//! lane the flight lands in, for references that differ per flight, ground contact, motor
//! dynamics off, drag, forward Euler, and flights that fail.

use quadsim::control::{Geometric, GeometricGains, Timing};
use quadsim::model::{Ground, Layout, Quad3d, Vehicle, G};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::batch::{batchable, lanes, simulate_3d_batch_in, BatchError, Flight3d, Width};
use quadsim::sim::{fly, Method};

fn wp(pos: [f64; 3], yaw: f64, hold: f64) -> Waypoint {
    Waypoint { pos, yaw, hold }
}

/// Flight `i` of a family: mass, inertia, gains and start vary with `i`.
fn flight(i: usize, reference: Reference, lag: bool, ground: Ground, rate_hz: f64) -> Flight3d {
    flight_of(i, reference, lag, ground, rate_hz, |_| {})
}

/// [`flight`] with the vehicle edited by `edit` before the model is built.
fn flight_of(
    i: usize,
    reference: Reference,
    lag: bool,
    ground: Ground,
    rate_hz: f64,
    edit: impl Fn(&mut Vehicle),
) -> Flight3d {
    let s = i as f64;
    let mut v = Vehicle::crazyflie();
    v.mass *= 1.0 + 0.02 * (0.7 * s).sin();
    v.ixx *= 1.0 + 0.05 * (1.3 * s).cos();
    edit(&mut v);
    let model = Quad3d::new(&v, G, Layout::X, lag);
    let mut gains = GeometricGains::default();
    gains.kp_pos[0] *= 1.0 + 0.1 * (0.9 * s).sin();
    let mut x0 = model.rest_state(
        [0.05 * (0.37 * s).sin(), 0.05 * (0.53 * s).cos(), 0.3],
        v.hover_speed(G),
    );
    // A small initial roll.
    let a = 0.1 * (1.7 * s).sin();
    x0[6] = (a / 2.0).cos();
    x0[7] = (a / 2.0).sin();
    Flight3d {
        controller: Geometric::new(&v, G, Layout::X, gains),
        model,
        timing: Timing::Periodic { rate_hz },
        reference,
        ground,
        x0,
    }
}

type Rows = Vec<(f64, Vec<f64>, [f64; 4])>;

/// The rows of `fly` (None where it fails).
fn alone(f: &Flight3d, m: &Method) -> Option<Rows> {
    let tr = fly(f, m).ok()?;
    Some(
        (0..tr.len())
            .map(|i| {
                let u = &tr.u[4 * i..4 * i + 4];
                (tr.t[i], tr.row(i).to_vec(), [u[0], u[1], u[2], u[3]])
            })
            .collect(),
    )
}

fn batched_in(width: Width, flights: &[Flight3d], m: &Method) -> Vec<Option<Rows>> {
    let mut rows: Vec<Rows> = vec![Vec::new(); flights.len()];
    let ok = simulate_3d_batch_in(width, flights, m, |i, t, x, u| {
        rows[i].push((t, x.to_vec(), *u))
    })
    .expect("batchable");
    rows.into_iter()
        .zip(ok)
        .map(|(r, ok)| ok.then_some(r))
        .collect()
}

fn batched(flights: &[Flight3d], m: &Method) -> Vec<Option<Rows>> {
    batched_in(Width::Auto, flights, m)
}

fn bits(r: &Rows) -> Vec<u64> {
    r.iter()
        .flat_map(|(t, x, u)| {
            std::iter::once(*t)
                .chain(x.iter().copied())
                .chain(u.iter().copied())
        })
        .map(f64::to_bits)
        .collect()
}

/// Every width (AVX-512 and AVX2 where the CPU has them, the baseline) gives `simulate_3d`'s
/// rows.
fn assert_same(flights: &[Flight3d], m: &Method) {
    for width in [Width::Auto, Width::Avx512, Width::Avx2, Width::Baseline] {
        assert_same_in(width, flights, m);
    }
}

fn assert_same_in(width: Width, flights: &[Flight3d], m: &Method) {
    let got = batched_in(width, flights, m);
    for (i, (f, g)) in flights.iter().zip(&got).enumerate() {
        let want = alone(f, m);
        match (&want, g) {
            (Some(w), Some(g)) => {
                assert_eq!(w.len(), g.len(), "{width:?} flight {i}: row count");
                assert!(bits(w) == bits(g), "{width:?} flight {i}: rows differ");
            }
            (None, None) => {}
            _ => panic!(
                "flight {i}: alone ok = {}, batched ok = {}",
                want.is_some(),
                g.is_some()
            ),
        }
    }
}

#[test]
fn waypoint_flights_match_fly_bitwise_in_every_lane() {
    // 11 flights: more than one group of lanes (4 or 8), the last one partial.
    let flights: Vec<Flight3d> = (0..11)
        .map(|i| {
            let r = Reference::Waypoints(vec![
                wp([0.0, 0.0, 1.0], 0.0, 0.5),
                wp([0.3 * i as f64 / 10.0, -0.2, 1.2], 0.3, 0.7),
            ]);
            flight(i, r, true, Ground::Off, 500.0)
        })
        .collect();
    assert!(flights.len() > 8 && !flights.len().is_multiple_of(lanes()));
    assert_same(&flights, &Method::Rk4 { dt: 0.002 });
    // The step smaller than the controller period: several steps per tick.
    assert_same(&flights, &Method::Rk4 { dt: 0.0007 });
}

#[test]
fn circles_euler_no_motor_lag_and_drag_match_bitwise() {
    let flights: Vec<Flight3d> = (0..6)
        .map(|i| {
            let r = Reference::Circle {
                center: [0.0, 0.0, 1.0],
                radius: 0.5 + 0.1 * i as f64,
                period: 4.0,
                duration: 1.0,
            };
            let mut f = flight(i, r, false, Ground::Off, 250.0);
            f.model = f.model.with_drag([0.01, 0.012, 0.005 * (i + 1) as f64]);
            f
        })
        .collect();
    assert_same(&flights, &Method::Euler { dt: 0.001 });
    assert_same(&flights, &Method::Rk4 { dt: 0.004 });
}

#[test]
fn landings_on_the_ground_match_bitwise() {
    // Hover, then a waypoint below the ground: every flight comes down and rests.
    let flights: Vec<Flight3d> = (0..9)
        .map(|i| {
            let r = Reference::Waypoints(vec![
                wp([0.0, 0.0, 0.3], 0.0, 0.3),
                wp([0.0, 0.0, -0.2 - 0.05 * i as f64], 0.0, 1.5),
            ]);
            flight(i, r, true, Ground::On, 500.0)
        })
        .collect();
    let m = Method::Rk4 { dt: 0.002 };
    let got = batched(&flights, &m);
    // The test means something only if the flights do reach the ground.
    let landed = got
        .iter()
        .flatten()
        .filter(|r| r.iter().any(|(_, x, _)| x[2] == 0.0))
        .count();
    assert_eq!(landed, flights.len());
    assert_same(&flights, &m);
}

#[test]
fn a_failing_flight_fails_alone_and_the_others_fly_on() {
    // Flight 2's motors are far too fast for the step: RK4 is unstable on them (h/τm = 200)
    // and the motor speeds grow until they overflow.
    let flights: Vec<Flight3d> = (0..5)
        .map(|i| {
            flight_of(
                i,
                Reference::Waypoints(vec![wp([0.0, 0.0, 1.0], 0.0, 1.0)]),
                true,
                Ground::Off,
                500.0,
                |v| {
                    if i == 2 {
                        v.motor_time_constant = 1e-5;
                    }
                },
            )
        })
        .collect();
    let m = Method::Rk4 { dt: 0.002 };
    let got = batched(&flights, &m);
    assert!(got[2].is_none() && alone(&flights[2], &m).is_none());
    assert!(got.iter().enumerate().all(|(i, r)| i == 2 || r.is_some()));
    assert_same(&flights, &m);
}

#[test]
fn unbatchable_flights_are_refused_with_the_reason() {
    let r = || Reference::Waypoints(vec![wp([0.0, 0.0, 1.0], 0.0, 1.0)]);
    let a = flight(0, r(), true, Ground::Off, 500.0);
    let m = Method::Rk4 { dt: 0.002 };
    let mut b = flight(1, r(), true, Ground::Off, 250.0);
    assert_eq!(
        batchable(&[a.clone(), b.clone()], &m),
        Err(BatchError::Differs(2, "the controller rate"))
    );
    b = flight(1, r(), false, Ground::Off, 500.0);
    assert!(matches!(
        batchable(&[a.clone(), b], &m),
        Err(BatchError::Differs(2, "motor dynamics"))
    ));
    assert_eq!(
        batchable(std::slice::from_ref(&a), &Method::Ode45(Default::default())),
        Err(BatchError::Adaptive)
    );
    let mut c = a.clone();
    c.timing = Timing::Continuous;
    assert_eq!(batchable(&[c], &m), Err(BatchError::Continuous));
    let mut d = a.clone();
    d.x0.pop();
    assert!(matches!(
        batchable(&[a, d], &m),
        Err(BatchError::Invalid(2, _))
    ));
}
