//! Benchmark cases for the cross-tool comparison (issue 5, item 3): quadsim against SciPy's
//! `solve_ivp`, Octave's `ode45`, RotorPy and `ode_solvers` (`bench/compare.sh` runs them all
//! and writes its section of `bench/RESULTS.md`).
//!
//! ```text
//! cargo run --release -p quadsim --example bench_cases -- CASE [--repeat N]
//! ```
//!
//! Cases:
//!
//! - `lab1d`: the lab's 1D ascend (total thrust 1.2·m·g, so z'' = 0.2·g) from rest on [0, 5] s,
//!   [`ode45`] with MATLAB's defaults (rtol 1e-3, atol 1e-6, refine 4); end error against the
//!   analytic z = 0.1·g·t², v = 0.2·g·t;
//! - `arenstorf`: the Arenstorf orbit over one period T, rtol = atol = 1e-9; end error is
//!   |y(T) − y0| (max norm);
//! - `flight3d`: a 10 s closed-loop flight of the 3D Crazyflie (motor dynamics on, X layout, no
//!   ground) with the [`Geometric`] controller inside the right-hand side
//!   ([`Timing::Continuous`]) tracking a circle (centre (0, 0, 1) m, radius 1 m, period 4 s)
//!   from rest at its start point, ode45 at rtol 1e-6, atol 1e-8, through [`fly`]
//!   (trajectory and recorded commands);
//! - `flight3d_rhs`: the same problem at the solver level, [`ode45`] on the closure given to
//!   ode_solvers;
//! - `flight3d_zoh`: the same flight as RotorPy flies it: the controller at 100 Hz, its
//!   command held, ode45 restarted at each tick at scipy's default tolerances;
//! - `batch`: M = 2000 independent 3 s hover flights (each from a slightly different start)
//!   with the geometric controller at 500 Hz ([`Timing::Periodic`]) and RK4 at dt = 0.002 s,
//!   one by one ([`fly`]) and in SIMD lanes (`sim::batch`, instructions set by
//!   `QS_WIDTH=avx512|avx2|baseline`, default the library's choice), each single-threaded (on
//!   a one-thread rayon pool) and over all cores with rayon, alternating `--repeat` times;
//!   reports integration steps per second and the parallel efficiency (all-core rate)/(threads
//!   × single-thread rate);
//! - `vector`: the RL vector environment's kernel (`sim::vector`): 4096 Crazyflies (motor
//!   lag on, ground on, masses ±5 % per env), actions of collective thrust and body rates
//!   ([`ActionLevel::ThrustRates`]) at 100 Hz, physics at 500 Hz (5 RK4 steps per action), one
//!   second of flight (100 steps of all envs in one call each) on one thread (and over all
//!   cores with rayon, 512 envs per task), instructions set by `QS_WIDTH` as for `batch`;
//!   reports env steps (actions) and RK4 steps per second;
//! - `fidelity`: 512 of the batch case's hover flights in SIMD lanes, bare, with RotorPy's
//!   aerodynamics, and with Dryden turbulence, a 500 Hz IMU, 100 Hz mocap and a complementary
//!   filter or an error-state EKF on top (`sim::batch::simulate_3d_batch_with`), alternating,
//!   one thread; `noise17` times the 17 normal draws per flight-tick of those extras alone;
//!   `FIDELITY_ONLY=NAME` runs the bare case and NAME only (for profiles);
//! - `ode_solvers`: lab1d, arenstorf and flight3d with `ode_solvers`' Dopri5 at the same
//!   tolerances (three lines, `"tool":"ode_solvers"`);
//! - `horizon`: the flight3d circle flown for 1 … 100 s with ode45 and with RK4 at 2 ms (one
//!   line per horizon);
//! - `ports`: the machine's rate of four-lane f64 multiplications and additions (AVX2, no fused
//!   multiply-add, the batch kernel's instructions) on one core: independent chains of
//!   multiplications only, additions only, and both mixed in the kernel's proportion (6 : 5),
//!   the median of `--repeat` runs each; the batch kernel's FLOP limit is the mixed rate over
//!   its four-lane arithmetic instructions per step (`bench/RESULTS.md`).
//!
//! lab1d, arenstorf and flight3d_rhs also report `median_refine1_s`, the time at `Refine = 1`
//! (one output row per step, like ode_solvers' sparse output).
//!
//! None of the runs keeps ode45's dense record (`dense: false`): like `[t, y] = ode45(...)` in
//! MATLAB or Octave and `solve_ivp` without `dense_output`, only the output rows are built.
//!
//! Each case prints one JSON line on stdout:
//! `{"case":..., "median_s":..., "evals":..., "end_error":..., "steps":...}` (the median wall time
//! of `--repeat` in-process runs, derivative evaluations and accepted steps of one run; `NaN`
//! where a value does not exist). `batch` and `vector` add the single-thread and all-core rates.

use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;

use ode_solvers::{Dopri5, OutputType, SVector, System};
use quadsim::control::{ActionLevel, Geometric, GeometricGains, Timing};
use quadsim::model::{Dynamics, Ground, Layout, Quad1d, Quad3d, Thrusts, Vehicle, G};
use quadsim::ode::{ode45, AbsTol, Ode45Options};
use quadsim::reference::{Reference, Waypoint};
use quadsim::sim::batch::{lanes, simulate_3d_batch_in, simulate_3d_batch_with, Flight3d, Width};
use quadsim::sim::vector::{VectorEnvs, VectorSpec};
use quadsim::sim::{fly, Method};

/// What one case reports.
struct Report {
    median_s: f64,
    evals: f64,
    end_error: f64,
    steps: f64,
    extra: String,
}

/// Median of `times` (sorted in place).
fn median(times: &mut [f64]) -> f64 {
    times.sort_by(f64::total_cmp);
    let n = times.len();
    if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    }
}

/// Runs `f` `repeat` times and returns the median wall time and the last result.
fn timed<T>(repeat: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut times = Vec::with_capacity(repeat);
    let mut last = f();
    for _ in 0..repeat {
        let start = Instant::now();
        let r = f();
        times.push(start.elapsed().as_secs_f64());
        last = std::hint::black_box(r);
    }
    (median(&mut times), last)
}

/// The median time of `run` with `opts` at `Refine = 1` (one output row per step, as
/// ode_solvers' sparse output; the same steps and evaluations), as a JSON field.
fn refine1<T>(repeat: usize, opts: &Ode45Options, run: impl Fn(&Ode45Options) -> T) -> String {
    let o = Ode45Options {
        refine: 1,
        ..opts.clone()
    };
    let (t, _) = timed(repeat, || run(&o));
    format!(",\"median_refine1_s\":{t:e}")
}

fn no_dense(rel_tol: f64, abs_tol: f64) -> Ode45Options {
    Ode45Options {
        rel_tol,
        abs_tol: AbsTol::Scalar(abs_tol),
        dense: false,
        ..Ode45Options::default()
    }
}

fn lab1d(repeat: usize) -> Result<Report, String> {
    let vehicle = Vehicle::crazyflie();
    let model = Quad1d::new(&vehicle, G);
    let u = Thrusts::equal(1.2 * vehicle.mass * G);
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| model.deriv(0.0, x, &u, dx);
    let opts = no_dense(1e-3, 1e-6);
    let (median_s, sol) = timed(repeat, || ode45(&f, &[0.0, 5.0], &[0.0, 0.0], &opts));
    let r1 = refine1(repeat, &opts, |o| ode45(&f, &[0.0, 5.0], &[0.0, 0.0], o));
    let sol = sol.map_err(|e| format!("lab1d: {e}"))?;
    let y = sol.y(sol.len() - 1);
    let (tf, a) = (5.0, 0.2 * G);
    let err = (y[0] - 0.5 * a * tf * tf).abs().max((y[1] - a * tf).abs());
    let st = sol.stats();
    Ok(Report {
        median_s,
        evals: st.function_evaluations as f64,
        end_error: err,
        steps: st.successful_steps as f64,
        extra: r1,
    })
}

// The orbit's constants are quoted with all their published digits.
#[allow(clippy::excessive_precision)]
const ARENSTORF_MU: f64 = 0.012277471;
/// The Arenstorf orbit's period.
#[allow(clippy::excessive_precision)]
const ARENSTORF_T: f64 = 17.065_216_560_157_962_558_891_720_624_9;
/// Its initial state.
#[allow(clippy::excessive_precision)]
const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.001_585_106_379_082_522_405_378_622_24];

fn arenstorf_rhs(_t: f64, y: &[f64], dy: &mut [f64]) {
    const MU: f64 = ARENSTORF_MU;
    let mu2 = 1.0 - MU;
    let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
    let d2 = ((y[0] - mu2).powi(2) + y[1] * y[1]).powf(1.5);
    dy[0] = y[2];
    dy[1] = y[3];
    dy[2] = y[0] + 2.0 * y[3] - mu2 * (y[0] + MU) / d1 - MU * (y[0] - mu2) / d2;
    dy[3] = y[1] - 2.0 * y[2] - mu2 * y[1] / d1 - MU * y[1] / d2;
}

fn arenstorf(repeat: usize) -> Result<Report, String> {
    let (f, y0, tf) = (arenstorf_rhs, ARENSTORF_Y0, ARENSTORF_T);
    let opts = no_dense(1e-9, 1e-9);
    let (median_s, sol) = timed(repeat, || ode45(&f, &[0.0, tf], &y0, &opts));
    let r1 = refine1(repeat, &opts, |o| ode45(&f, &[0.0, tf], &y0, o));
    let sol = sol.map_err(|e| format!("arenstorf: {e}"))?;
    let y = sol.y(sol.len() - 1);
    let err = y
        .iter()
        .zip(&y0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let st = sol.stats();
    Ok(Report {
        median_s,
        evals: st.function_evaluations as f64,
        end_error: err,
        steps: st.successful_steps as f64,
        extra: r1,
    })
}

/// The Crazyflie flown as in RotorPy: X layout, motor dynamics on, no ground, g = 9.81.
fn crazyflie_3d() -> (Vehicle, Quad3d, Geometric) {
    let vehicle = Vehicle::crazyflie();
    let model = Quad3d::new(&vehicle, G, Layout::X, true);
    let ctrl = Geometric::new(&vehicle, G, Layout::X, GeometricGains::default());
    (vehicle, model, ctrl)
}

/// The circle flight of `flight3d` over `duration` seconds with the controller `timing`.
fn circle_flight(duration: f64, timing: Timing) -> Flight3d {
    let (vehicle, model, controller) = crazyflie_3d();
    let x0 = model.rest_state([1.0, 0.0, 1.0], vehicle.hover_speed(G));
    Flight3d {
        model,
        controller,
        timing,
        reference: Reference::Circle {
            center: [0.0, 0.0, 1.0],
            radius: 1.0,
            period: 4.0,
            duration,
        },
        ground: Ground::Off,
        x0,
    }
}

/// Distance from the reference at time `t` for state `x` [m] (the controller's tracking error,
/// not an integration error).
fn tracking_error(flight: &Flight3d, t: f64, x: &[f64]) -> f64 {
    let r = flight.reference.at(t);
    (0..3)
        .map(|i| (x[i] - r.pos[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

fn flight3d(repeat: usize) -> Result<Report, String> {
    fly_circle(repeat, Timing::Continuous, no_dense(1e-6, 1e-8), "flight3d")
}

/// `flight3d` as RotorPy flies it: the controller at 100 Hz, its command held, ode45 restarted
/// at every tick at scipy's default tolerances (rtol 1e-3, atol 1e-6).
fn flight3d_zoh(repeat: usize) -> Result<Report, String> {
    // scipy has no default largest step; MATLAB's (a tenth of the interval) would force ten
    // steps per tick.
    let opts = Ode45Options {
        max_step: Some(0.01),
        ..no_dense(1e-3, 1e-6)
    };
    fly_circle(
        repeat,
        Timing::Periodic { rate_hz: 100.0 },
        opts,
        "flight3d_zoh",
    )
}

/// The `flight3d` problem at the solver level: quadsim's `ode45` on the very right-hand side
/// given to ode_solvers (controller inside, no trajectory, no recorded commands).
fn flight3d_rhs(repeat: usize) -> Result<Report, String> {
    let flight = circle_flight(10.0, Timing::Continuous);
    let (m, c, r) = (&flight.model, &flight.controller, &flight.reference);
    let f = |t: f64, x: &[f64], dx: &mut [f64]| m.deriv(t, x, &c.command(x, &r.at(t)).omega, dx);
    let opts = no_dense(1e-6, 1e-8);
    let (median_s, sol) = timed(repeat, || ode45(&f, &[0.0, 10.0], &flight.x0, &opts));
    let r1 = refine1(repeat, &opts, |o| ode45(&f, &[0.0, 10.0], &flight.x0, o));
    let sol = sol.map_err(|e| format!("flight3d_rhs: {e}"))?;
    let (t, x) = sol.last().ok_or("flight3d_rhs: no rows")?;
    let st = sol.stats();
    Ok(Report {
        median_s,
        evals: st.function_evaluations as f64,
        end_error: f64::NAN,
        steps: st.successful_steps as f64,
        extra: format!(
            ",\"final_tracking_error_m\":{:e}{r1}",
            tracking_error(&flight, t, x)
        ),
    })
}

fn fly_circle(
    repeat: usize,
    timing: Timing,
    opts: Ode45Options,
    case: &str,
) -> Result<Report, String> {
    let flight = circle_flight(10.0, timing);
    let method = Method::Ode45(opts);
    let (median_s, traj) = timed(repeat, || fly(&flight, &method));
    let traj = traj.map_err(|e| format!("{case}: {e}"))?;
    let (t, x) = traj.last().ok_or("empty trajectory")?;
    let track = tracking_error(&flight, t, x);
    Ok(Report {
        median_s,
        evals: traj.function_evaluations as f64,
        end_error: f64::NAN,
        steps: f64::NAN,
        extra: format!(",\"final_tracking_error_m\":{track:e}"),
    })
}

/// Number of flights in the batch.
const BATCH_M: usize = 2000;
/// Duration of one batch flight [s].
const BATCH_TF: f64 = 3.0;
/// Fixed step and controller period [s].
const BATCH_DT: f64 = 0.002;

fn batch(repeat: usize) -> Result<Report, String> {
    let (vehicle, model, controller) = crazyflie_3d();
    let hover = vehicle.hover_speed(G);
    let reference = Reference::Waypoints(vec![Waypoint {
        pos: [0.0, 0.0, 1.0],
        yaw: 0.0,
        hold: BATCH_TF,
    }]);
    let base = Flight3d {
        x0: model.rest_state([0.0, 0.0, 1.0], hover),
        model,
        controller,
        timing: Timing::Periodic {
            rate_hz: 1.0 / BATCH_DT,
        },
        reference,
        ground: Ground::Off,
    };
    let method = Method::Rk4 { dt: BATCH_DT };
    // Flight i starts up to ±0.1 m away from the setpoint, so the flights differ.
    let fly_one = |i: usize| -> Result<usize, String> {
        let mut f = base.clone();
        let s = i as f64;
        f.x0[0] = 0.1 * (0.37 * s).sin();
        f.x0[1] = 0.1 * (0.53 * s).cos();
        f.x0[2] = 1.0 + 0.1 * (0.71 * s).sin();
        fly(&f, &method)
            .map(|t| t.function_evaluations)
            .map_err(|e| format!("batch: {e}"))
    };
    // The same flights side by side in SIMD lanes (`sim::batch`), in chunks of 64 flights per
    // rayon task; the sum of the final heights checks that both paths fly the same flights.
    let flights: Vec<Flight3d> = (0..BATCH_M)
        .map(|i| {
            let mut f = base.clone();
            let s = i as f64;
            f.x0[0] = 0.1 * (0.37 * s).sin();
            f.x0[1] = 0.1 * (0.53 * s).cos();
            f.x0[2] = 1.0 + 0.1 * (0.71 * s).sin();
            f
        })
        .collect();
    // QS_WIDTH=avx512|avx2|baseline picks the instructions (to compare them).
    let width = width_from_env();
    let lanes_chunk = |chunk: &[Flight3d]| -> Result<f64, String> {
        let mut z = vec![0.0; chunk.len()];
        simulate_3d_batch_in(width, chunk, &method, |i, _t, x, _u| z[i] = x[2])
            .map_err(|e| format!("batch: {e}"))?;
        Ok(z.iter().sum())
    };
    let last_z = |i: usize| -> Result<f64, String> {
        let mut f = base.clone();
        f.x0.clone_from(&flights[i].x0);
        fly(&f, &method)
            .map_err(|e| format!("batch: {e}"))
            .map(|t| t.last().map_or(f64::NAN, |(_, x)| x[2]))
    };
    let steps_per_flight = (BATCH_TF / BATCH_DT).round() as usize;
    let total_steps = (BATCH_M * steps_per_flight) as f64;
    // The single-thread batch runs on the worker of a one-thread pool, so that it runs on the
    // same kind of thread (and allocator arena) as each of the all-core workers.
    let pool1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .map_err(|e| format!("batch: {e}"))?;
    let single = || pool1.install(|| (0..BATCH_M).map(fly_one).sum::<Result<usize, String>>());
    let all = || {
        (0..BATCH_M)
            .into_par_iter()
            .map(fly_one)
            .sum::<Result<usize, String>>()
    };
    let chunked = |c: &[Flight3d]| {
        c.chunks(64)
            .map(lanes_chunk)
            .collect::<Result<Vec<f64>, String>>()
    };
    let single_lanes = || pool1.install(|| chunked(&flights));
    let all_lanes = || {
        flights
            .par_chunks(64)
            .map(lanes_chunk)
            .collect::<Result<Vec<f64>, String>>()
    };
    // Warm-up, then single-thread and all-core batches alternate, so that a slow spell of the
    // machine hits both and the efficiency compares like with like.
    let evals1 = single()?;
    let evals_all = all()?;
    if evals1 != evals_all {
        return Err(format!("batch: {evals1} vs {evals_all} evaluations"));
    }
    let z_lanes: f64 = all_lanes()?.iter().sum();
    let z_scalar: f64 = (0..BATCH_M)
        .map(last_z)
        .collect::<Result<Vec<f64>, String>>()?
        .chunks(64)
        .map(|c| c.iter().sum::<f64>())
        .sum();
    if z_lanes.to_bits() != z_scalar.to_bits() || single_lanes()?.iter().sum::<f64>() != z_lanes {
        return Err(format!(
            "batch: lanes end at {z_lanes}, one by one at {z_scalar}"
        ));
    }
    let (mut t1, mut t_all, mut l1, mut l_all) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for _ in 0..repeat {
        let start = Instant::now();
        std::hint::black_box(single()?);
        t1.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        std::hint::black_box(all()?);
        t_all.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        std::hint::black_box(single_lanes()?);
        l1.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        std::hint::black_box(all_lanes()?);
        l_all.push(start.elapsed().as_secs_f64());
    }
    let (single_s, all_s) = (median(&mut t1), median(&mut t_all));
    let (lanes1_s, lanes_all_s) = (median(&mut l1), median(&mut l_all));
    let threads = rayon::current_num_threads();
    let rate1 = total_steps / single_s;
    let rate_all = total_steps / all_s;
    let lrate1 = total_steps / lanes1_s;
    let lrate_all = total_steps / lanes_all_s;
    Ok(Report {
        median_s: lanes_all_s,
        evals: evals_all as f64,
        end_error: f64::NAN,
        steps: total_steps,
        extra: format!(
            ",\"flights\":{BATCH_M},\"threads\":{threads},\"lanes\":{},\
             \"scalar_single_s\":{single_s:e},\"scalar_all_s\":{all_s:e},\
             \"scalar_steps_per_s_single\":{rate1:e},\"scalar_steps_per_s_all\":{rate_all:e},\
             \"scalar_parallel_efficiency\":{:.4},\
             \"single_s\":{lanes1_s:e},\"steps_per_s_single\":{lrate1:e},\
             \"steps_per_s_all\":{lrate_all:e},\"parallel_efficiency\":{:.4}",
            if width == Width::Avx512 { 8 } else { lanes() },
            rate_all / (threads as f64 * rate1),
            lrate_all / (threads as f64 * lrate1),
        ),
    })
}

/// Flights of the `fidelity` case.
const FIDELITY_M: usize = 512;

/// The batch kernel with the flight's extras on, against the bare kernel, side by side in one
/// run on one thread (issue 13's speed target: at most 2× the bare cost per RK4 step): the
/// `batch` case's hover flights (RK4 at 2 ms, the SE(3) controller at every step, motor lag)
/// bare; with RotorPy's aerodynamics; with aerodynamics, Dryden turbulence (moderate, 1 m,
/// 2 m/s mean wind) and a 500 Hz IMU; with those, 100 Hz mocap and the complementary filter
/// flying on its estimate; the same with the EKF. Variants alternate within each repetition.
fn fidelity(repeat: usize) -> Result<Report, String> {
    use quadsim::estimate::complementary::ComplementarySpec;
    use quadsim::estimate::ekf::EkfSpec;
    use quadsim::estimate::EstimatorSpec;
    use quadsim::scenario::Fidelity;
    use quadsim::sensors::{ImuSpec, MocapSpec, SensorSpecs};
    use quadsim::sim::Feedback;
    use quadsim::wind::{Dryden, WindSpec, W20_MODERATE};
    let (vehicle, model, controller) = crazyflie_3d();
    let hover = vehicle.hover_speed(G);
    let flight = |i: usize, aero: bool| {
        let s = i as f64;
        let model = model.clone().with_aero(aero);
        let mut x0 = model.rest_state([0.0, 0.0, 1.0], hover);
        x0[0] = 0.1 * (0.37 * s).sin();
        x0[1] = 0.1 * (0.53 * s).cos();
        x0[2] = 1.0 + 0.1 * (0.71 * s).sin();
        Flight3d {
            x0,
            model,
            controller: controller.clone(),
            timing: Timing::Periodic {
                rate_hz: 1.0 / BATCH_DT,
            },
            reference: Reference::Waypoints(vec![Waypoint {
                pos: [0.0, 0.0, 1.0],
                yaw: 0.0,
                hold: BATCH_TF,
            }]),
            ground: Ground::Off,
        }
    };
    let bare: Vec<Flight3d> = (0..FIDELITY_M).map(|i| flight(i, false)).collect();
    let aero: Vec<Flight3d> = (0..FIDELITY_M).map(|i| flight(i, true)).collect();
    let method = Method::Rk4 { dt: BATCH_DT };
    let width = width_from_env();
    let wind = WindSpec {
        constant: [2.0, 0.0, 0.0],
        gusts: Vec::new(),
        dryden: Some(Dryden::new(1.0, W20_MODERATE)),
    };
    let with = |estimator: Option<EstimatorSpec>| Fidelity {
        wind: wind.clone(),
        sensors: SensorSpecs {
            imu: Some(ImuSpec::default()),
            mocap: estimator.is_some().then(MocapSpec::default),
            baro: None,
        },
        feedback: if estimator.is_some() {
            Feedback::Estimate
        } else {
            Feedback::Truth
        },
        estimator,
        seed: 0,
    };
    let variants: [(&str, Option<Fidelity>); 3] = [
        ("wind_imu", Some(with(None))),
        (
            "complementary",
            Some(with(Some(EstimatorSpec::Complementary(
                ComplementarySpec::default(),
            )))),
        ),
        (
            "ekf",
            Some(with(Some(EstimatorSpec::Ekf(EkfSpec::default())))),
        ),
    ];
    // Chunks of 64 flights, as the sweep runs them; the sum of the final heights is returned
    // so the work cannot be optimised away.
    let run = |flights: &[Flight3d], fid: Option<&Fidelity>| -> Result<f64, String> {
        let mut sum = 0.0;
        for (c, chunk) in flights.chunks(64).enumerate() {
            let mut z = vec![0.0; chunk.len()];
            let mut extras = match fid {
                Some(f) => (0..chunk.len())
                    .map(|i| f.extras(G, (64 * c + i) as u64))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(|e| format!("fidelity: {e}"))?,
                None => Vec::new(),
            };
            simulate_3d_batch_with(
                width,
                chunk,
                &mut extras,
                &method,
                |i, _t, x, _u| z[i] = x[2],
                |_, _, _, _| {},
            )
            .map_err(|e| format!("fidelity: {e}"))?;
            sum += z.iter().sum::<f64>();
        }
        Ok(sum)
    };
    let steps = (FIDELITY_M as f64) * (BATCH_TF / BATCH_DT).round();
    // Warm-up, then each variant once per repetition, in turn.
    // The floor of the noise alone: the 17 standard normal draws a flight makes per tick with
    // Dryden turbulence and an IMU (5 for the turbulence filters, 6 white-noise and 6
    // bias-walk draws for the IMU), from the same per-flight ChaCha8 streams.
    let ticks = (BATCH_TF / BATCH_DT).round() as usize;
    let draws = || -> f64 {
        use quadsim::noise::{Noise, Stream};
        let mut sum = 0.0;
        for i in 0..FIDELITY_M as u64 {
            let mut turb = Noise::new(i, Stream::Turbulence);
            let mut acc = Noise::new(i, Stream::Accelerometer);
            let mut gyr = Noise::new(i, Stream::Gyroscope);
            for _ in 0..ticks {
                for _ in 0..5 {
                    sum += turb.normal();
                }
                for _ in 0..6 {
                    sum += acc.normal() + gyr.normal();
                }
            }
        }
        sum
    };
    let names = [
        "bare",
        "aero",
        "wind_imu",
        "complementary",
        "ekf",
        "noise17",
    ];
    // FIDELITY_ONLY=NAME flies the bare case and that variant only (for profiles).
    let only = std::env::var("FIDELITY_ONLY").ok();
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); names.len()];
    for rep in 0..=repeat {
        for (k, name) in names.iter().enumerate() {
            if only
                .as_deref()
                .is_some_and(|o| o != *name && *name != "bare")
            {
                continue;
            }
            let start = Instant::now();
            let z = match *name {
                "bare" => run(&bare, None)?,
                "aero" => run(&aero, None)?,
                "noise17" => draws(),
                _ => run(&aero, variants[k - 2].1.as_ref())?,
            };
            std::hint::black_box(z);
            if rep > 0 {
                times[k].push(start.elapsed().as_secs_f64());
            }
        }
    }
    let medians: Vec<f64> = times
        .iter_mut()
        .map(|t| if t.is_empty() { f64::NAN } else { median(t) })
        .collect();
    let mut extra = format!(",\"flights\":{FIDELITY_M},\"threads\":1");
    for (k, name) in names.iter().enumerate() {
        extra.push_str(&format!(
            ",\"{name}_s\":{:e},\"{name}_steps_per_s\":{:e},\"{name}_vs_bare\":{:.3}",
            medians[k],
            steps / medians[k],
            medians[k] / medians[0]
        ));
    }
    Ok(Report {
        median_s: medians[3],
        evals: f64::NAN,
        end_error: f64::NAN,
        steps,
        extra,
    })
}

/// The instructions `QS_WIDTH=avx512|avx2|baseline` asks for (default the library's choice).
fn width_from_env() -> Width {
    match std::env::var("QS_WIDTH").as_deref() {
        Ok("avx512") => Width::Avx512,
        Ok("avx2") => Width::Avx2,
        Ok("baseline") => Width::Baseline,
        _ => Width::Auto,
    }
}

/// Four-lane operations per second of `MULS` multiplication chains and `ADDS` addition
/// chains side by side (independent, so that the rate is the ports', not a latency), on this
/// thread, written with AVX2 intrinsics (`vmulpd`/`vaddpd` on ymm registers, the batch
/// kernel's instructions) so that the compiler cannot reshape the loop; `NaN` without AVX2.
fn port_rate<const MULS: usize, const ADDS: usize>(iters: u64) -> f64 {
    #[cfg(target_arch = "x86_64")]
    #[allow(unsafe_code)]
    #[target_feature(enable = "avx2")]
    unsafe fn chains<const MULS: usize, const ADDS: usize>(iters: u64) -> f64 {
        use std::arch::x86_64::*;
        // Factors near 1 and a small addend keep the values normal for 10^8 iterations; the
        // starting values are opaque to the compiler.
        let c = _mm256_set_pd(1.000_000_01, 1.000_000_02, 0.999_999_99, 1.0);
        let d = _mm256_set1_pd(std::hint::black_box(1e-9));
        let start = std::hint::black_box(1.0);
        let mut m = [_mm256_set1_pd(start); MULS];
        let mut a = [_mm256_set1_pd(start); ADDS];
        for (i, v) in m.iter_mut().enumerate() {
            *v = _mm256_add_pd(*v, _mm256_set1_pd(i as f64));
        }
        for _ in 0..iters {
            for v in &mut m {
                *v = _mm256_mul_pd(*v, c);
            }
            for v in &mut a {
                *v = _mm256_add_pd(*v, d);
            }
        }
        let mut sum = _mm256_set1_pd(0.0);
        for v in m.iter().chain(&a) {
            sum = _mm256_add_pd(sum, *v);
        }
        let mut out = [0.0; 4];
        _mm256_storeu_pd(out.as_mut_ptr(), sum);
        out.iter().sum()
    }
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        let t0 = Instant::now();
        // SAFETY: AVX2 was detected on this CPU.
        #[allow(unsafe_code)]
        std::hint::black_box(unsafe { chains::<MULS, ADDS>(iters) });
        return (iters * (MULS + ADDS) as u64) as f64 / t0.elapsed().as_secs_f64();
    }
    let _ = iters;
    f64::NAN
}

/// The `ports` case: four-lane multiplications, additions and the kernel's mix per second.
fn ports(repeat: usize) -> Result<Report, String> {
    let iters = 20_000_000;
    let (mut mul, mut add, mut mix) = (Vec::new(), Vec::new(), Vec::new());
    port_rate::<6, 5>(iters / 10); // warm-up
    for _ in 0..repeat.max(1) {
        mul.push(port_rate::<12, 0>(iters));
        add.push(port_rate::<0, 12>(iters));
        mix.push(port_rate::<6, 5>(iters));
    }
    let mix_rate = median(&mut mix);
    Ok(Report {
        median_s: f64::NAN,
        evals: f64::NAN,
        end_error: f64::NAN,
        steps: f64::NAN,
        extra: format!(
            ",\"mul_per_s\":{},\"add_per_s\":{},\"mix_per_s\":{},\"mix\":\"6:5\"",
            num(median(&mut mul)),
            num(median(&mut add)),
            num(mix_rate)
        ),
    })
}

/// Envs of the `vector` case.
const VECTOR_N: usize = 4096;
/// Action periods of one `vector` run (1 s at 100 Hz).
const VECTOR_PERIODS: usize = 100;
/// Envs per rayon task in the all-core `vector` run.
const VECTOR_CHUNK: usize = 512;

fn vector(repeat: usize) -> Result<Report, String> {
    let spec = VectorSpec {
        level: ActionLevel::ThrustRates,
        ..VectorSpec::default()
    };
    let mut env = VectorEnvs::new(spec, VECTOR_N).map_err(|e| format!("vector: {e}"))?;
    let nominal = env.spec().vehicle.clone();
    for i in 0..VECTOR_N {
        let mut v = nominal.clone();
        v.mass *= 1.0 + 0.05 * (0.37 * i as f64).sin();
        env.set_plant(i, &v).map_err(|e| format!("vector: {e}"))?;
    }
    let dim = env.dim();
    let x0: Vec<f64> = (0..VECTOR_N)
        .flat_map(|i| {
            let s = i as f64;
            env.rest_state([0.1 * (0.53 * s).cos(), 0.1 * (0.71 * s).sin(), 1.0])
        })
        .collect();
    // Hover thrust with small body rates, different per env.
    let hover = env.hover_action();
    let actions: Vec<f64> = (0..VECTOR_N)
        .flat_map(|i| {
            let s = i as f64;
            [
                hover[0] * (1.0 + 0.05 * (0.29 * s).cos()),
                0.2 * (0.61 * s).sin(),
                0.2 * (0.43 * s).cos(),
                0.1 * (0.17 * s).sin(),
            ]
        })
        .collect();
    let width = width_from_env();
    let single = |width: Width| -> Result<Vec<f64>, String> {
        let mut x = x0.clone();
        let mut ok = vec![false; VECTOR_N];
        for _ in 0..VECTOR_PERIODS {
            env.step_in(width, 0, &mut x, &actions, &mut ok)
                .map_err(|e| format!("vector: {e}"))?;
        }
        if ok.iter().all(|&o| o) {
            Ok(x)
        } else {
            Err("vector: an env's state turned non-finite".into())
        }
    };
    let all = || -> Result<Vec<f64>, String> {
        let mut x = x0.clone();
        for _ in 0..VECTOR_PERIODS {
            x.par_chunks_mut(VECTOR_CHUNK * dim)
                .zip(actions.par_chunks(VECTOR_CHUNK * 4))
                .enumerate()
                .try_for_each(|(k, (x, a))| {
                    let mut ok = [false; VECTOR_CHUNK];
                    let ok = &mut ok[..a.len() / 4];
                    env.step_in(width, k * VECTOR_CHUNK, x, a, ok)
                        .map_err(|e| format!("vector: {e}"))?;
                    ok.iter()
                        .all(|&o| o)
                        .then_some(())
                        .ok_or_else(|| "vector: an env's state turned non-finite".to_string())
                })?;
        }
        Ok(x)
    };
    // Every width and the all-core run give the same bits.
    let x1 = single(width)?;
    let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    if bits(&x1) != bits(&single(Width::Baseline)?) || bits(&x1) != bits(&all()?) {
        return Err("vector: widths or threads disagree".into());
    }
    let (mut t1, mut t_all) = (Vec::new(), Vec::new());
    for _ in 0..repeat {
        let start = Instant::now();
        std::hint::black_box(single(width)?);
        t1.push(start.elapsed().as_secs_f64());
        let start = Instant::now();
        std::hint::black_box(all()?);
        t_all.push(start.elapsed().as_secs_f64());
    }
    let (single_s, all_s) = (median(&mut t1), median(&mut t_all));
    let env_steps = (VECTOR_N * VECTOR_PERIODS) as f64;
    let rk4_steps = env_steps * env.substeps() as f64;
    let threads = rayon::current_num_threads();
    Ok(Report {
        median_s: single_s,
        evals: 4.0 * rk4_steps,
        end_error: f64::NAN,
        steps: rk4_steps,
        extra: format!(
            ",\"envs\":{VECTOR_N},\"level\":\"{}\",\"substeps\":{},\"lanes\":{},\
             \"env_steps_per_s_single\":{:e},\"rk4_steps_per_s_single\":{:e},\
             \"threads\":{threads},\"all_s\":{all_s:e},\"env_steps_per_s_all\":{:e},\
             \"rk4_steps_per_s_all\":{:e},\"parallel_efficiency\":{:.4}",
            env.spec().level.key(),
            env.substeps(),
            if width == Width::Avx512 { 8 } else { lanes() },
            env_steps / single_s,
            rk4_steps / single_s,
            env_steps / all_s,
            rk4_steps / all_s,
            single_s / (threads as f64 * all_s),
        ),
    })
}

/// Adapter: a slice right-hand side as an `ode_solvers::System`.
struct NaSys<F>(F);

impl<F, const N: usize> System<f64, SVector<f64, N>> for NaSys<F>
where
    F: Fn(f64, &[f64], &mut [f64]),
{
    fn system(&self, x: f64, y: &SVector<f64, N>, dy: &mut SVector<f64, N>) {
        (self.0)(x, y.as_slice(), dy.as_mut_slice())
    }
}

/// `ode_solvers::Dopri5` (the same Dormand–Prince pair, Hairer's step control) on `f` from
/// `y0` over [0, tf]: median wall time, evaluations, accepted steps, end state.
fn dopri5<F: Fn(f64, &[f64], &mut [f64]) + Copy, const N: usize>(
    repeat: usize,
    f: F,
    tf: f64,
    y0: [f64; N],
    rtol: f64,
    atol: f64,
) -> Result<(f64, usize, usize, [f64; N]), String> {
    let run = || {
        let mut s = Dopri5::new(
            NaSys(f),
            0.0,
            tf,
            tf,
            SVector::<f64, N>::from(y0),
            rtol,
            atol,
        );
        // Sparse output (every accepted step): the Dense type with dx = tf is broken in
        // ode_solvers 0.6.2 (see crates/quadsim-ode/benches/solvers.rs).
        s.set_output(OutputType::Sparse);
        let st = s.integrate().map_err(|e| format!("Dopri5: {e:?}"))?;
        let last = *s.y_out().last().ok_or("Dopri5: no output")?;
        Ok::<_, String>((st.num_eval as usize, st.accepted_steps as usize, last))
    };
    let (median_s, r) = timed(repeat, run);
    let (evals, steps, y) = r?;
    let mut end = [0.0; N];
    end.copy_from_slice(y.as_slice());
    Ok((median_s, evals, steps, end))
}

/// The three problems with ode_solvers' Dopri5 at the same tolerances: one JSON line each
/// (`"tool":"ode_solvers"`).
fn ode_solvers_cases(repeat: usize) -> Result<Vec<String>, String> {
    let line = |case: &str, t: f64, evals: usize, err: f64, steps: usize, extra: String| {
        format!(
            "{{\"tool\":\"ode_solvers\",\"case\":\"{case}\",\"median_s\":{},\"evals\":{evals},\
             \"end_error\":{},\"steps\":{steps}{extra}}}",
            num(t),
            num(err)
        )
    };
    let mut out = Vec::new();
    let vehicle = Vehicle::crazyflie();
    let model = Quad1d::new(&vehicle, G);
    let u = Thrusts::equal(1.2 * vehicle.mass * G);
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| model.deriv(0.0, x, &u, dx);
    let (t, evals, steps, y) = dopri5(repeat * 10, f, 5.0, [0.0, 0.0], 1e-3, 1e-6)?;
    let a = 0.2 * G;
    let err = (y[0] - 0.5 * a * 25.0).abs().max((y[1] - a * 5.0).abs());
    out.push(line("lab1d", t, evals, err, steps, String::new()));
    let (t, evals, steps, y) =
        dopri5(repeat, arenstorf_rhs, ARENSTORF_T, ARENSTORF_Y0, 1e-9, 1e-9)?;
    let err = y
        .iter()
        .zip(&ARENSTORF_Y0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    out.push(line("arenstorf", t, evals, err, steps, String::new()));
    let flight = circle_flight(10.0, Timing::Continuous);
    let (m, c, r) = (&flight.model, &flight.controller, &flight.reference);
    let f = |t: f64, x: &[f64], dx: &mut [f64]| m.deriv(t, x, &c.command(x, &r.at(t)).omega, dx);
    let mut y0 = [0.0; 17];
    y0.copy_from_slice(&flight.x0);
    let (t, evals, steps, y) = dopri5(repeat.div_ceil(4).max(3), f, 10.0, y0, 1e-6, 1e-8)?;
    let track = tracking_error(&flight, 10.0, &y);
    out.push(line(
        "flight3d",
        t,
        evals,
        f64::NAN,
        steps,
        format!(",\"final_tracking_error_m\":{track:e}"),
    ));
    Ok(out)
}

/// How the cost of one closed-loop 3D flight grows with its length: the circle flight over
/// 1 … 100 s, with ode45 (controller inside, rtol 1e-6) and with RK4 at 2 ms (controller at
/// 500 Hz), one JSON line per horizon.
fn horizon(repeat: usize) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    for duration in [1.0, 3.0, 10.0, 30.0, 100.0] {
        let reps = ((repeat as f64 * 10.0 / duration).ceil() as usize).max(3);
        let f = circle_flight(duration, Timing::Continuous);
        let m = Method::Ode45(no_dense(1e-6, 1e-8));
        let (ode45_s, tr) = timed(reps, || fly(&f, &m));
        let evals = tr
            .map_err(|e| format!("horizon: {e}"))?
            .function_evaluations;
        let f = circle_flight(duration, Timing::Periodic { rate_hz: 500.0 });
        let m = Method::Rk4 { dt: 0.002 };
        let (rk4_s, tr) = timed(reps, || fly(&f, &m));
        tr.map_err(|e| format!("horizon: {e}"))?;
        out.push(format!(
            "{{\"tool\":\"quadsim\",\"case\":\"horizon\",\"horizon_s\":{duration},\
             \"ode45_s\":{ode45_s:e},\"ode45_evals\":{evals},\"rk4_s\":{rk4_s:e},\
             \"rk4_steps\":{}}}",
            (duration / 0.002).round()
        ));
    }
    Ok(out)
}

fn num(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{}", v as i64)
    } else if v.is_finite() {
        format!("{v:e}")
    } else {
        "NaN".to_string()
    }
}

fn main() -> ExitCode {
    let usage = "usage: bench_cases lab1d|arenstorf|flight3d|flight3d_zoh|flight3d_rhs|batch|fidelity|vector|ode_solvers|horizon [--repeat N]";
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(case) = args.first() else {
        eprintln!("{usage}");
        return ExitCode::from(2);
    };
    let mut repeat = None;
    let mut rest = args[1..].iter();
    while let Some(a) = rest.next() {
        match (a.as_str(), rest.next().map(|v| v.parse::<usize>())) {
            ("--repeat", Some(Ok(n))) if n > 0 => repeat = Some(n),
            _ => {
                eprintln!("{usage}");
                return ExitCode::from(2);
            }
        }
    }
    let lines = match case.as_str() {
        "ode_solvers" => Some(ode_solvers_cases(repeat.unwrap_or(20))),
        "horizon" => Some(horizon(repeat.unwrap_or(5))),
        _ => None,
    };
    if let Some(lines) = lines {
        return match lines {
            Ok(lines) => {
                for l in lines {
                    println!("{l}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("bench_cases: {e}");
                ExitCode::from(1)
            }
        };
    }
    let result = match case.as_str() {
        "lab1d" => lab1d(repeat.unwrap_or(2000)),
        "arenstorf" => arenstorf(repeat.unwrap_or(200)),
        "flight3d" => flight3d(repeat.unwrap_or(20)),
        "flight3d_zoh" => flight3d_zoh(repeat.unwrap_or(20)),
        "flight3d_rhs" => flight3d_rhs(repeat.unwrap_or(20)),
        "batch" => batch(repeat.unwrap_or(3)),
        "fidelity" => fidelity(repeat.unwrap_or(5)),
        "vector" => vector(repeat.unwrap_or(5)),
        "ports" => ports(repeat.unwrap_or(7)),
        _ => {
            eprintln!("{usage}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(r) => {
            println!(
                "{{\"tool\":\"quadsim\",\"case\":\"{case}\",\"median_s\":{},\"evals\":{},\
                 \"end_error\":{},\"steps\":{}{}}}",
                num(r.median_s),
                num(r.evals),
                num(r.end_error),
                num(r.steps),
                r.extra
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("bench_cases: {e}");
            ExitCode::from(1)
        }
    }
}
