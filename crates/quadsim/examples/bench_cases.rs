//! Benchmark cases for the cross-tool comparison (issue 5, item 3): quadsim against SciPy's
//! `solve_ivp`, Octave's `ode45` and RotorPy (`bench/compare.sh` runs them all and writes
//! `bench/COMPARE.md`).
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
//!   from rest at its start point, ode45 at rtol 1e-6, atol 1e-8;
//! - `batch`: M = 2000 independent 3 s hover flights (each from a slightly different start)
//!   with the geometric controller at 500 Hz ([`Timing::Periodic`]) and RK4 at dt = 0.002 s,
//!   run single-threaded (on a one-thread rayon pool) and over all cores with rayon, the two
//!   alternating `--repeat` times; reports integration steps per second of each and the parallel
//!   efficiency (all-core rate)/(threads × single-thread rate).
//!
//! None of the runs keeps ode45's dense record (`dense: false`): like `[t, y] = ode45(...)` in
//! MATLAB or Octave and `solve_ivp` without `dense_output`, only the output rows are built.
//!
//! Each case prints one JSON line on stdout:
//! `{"case":..., "median_s":..., "evals":..., "end_error":..., "steps":...}` (the median wall time
//! of `--repeat` in-process runs, derivative evaluations and accepted steps of one run; `NaN`
//! where a value does not exist). `batch` adds the single-thread and all-core rates.

use std::process::ExitCode;
use std::time::Instant;

use rayon::prelude::*;

use quadsim::control::{Geometric, GeometricGains, Timing};
use quadsim::mission::{Reference, Waypoint};
use quadsim::model::{Ground, Layout, Quad1d, Quad3d, Thrusts, Vehicle, G};
use quadsim::ode::{ode45, AbsTol, Ode45Options};
use quadsim::sim::batch::{lanes, simulate_3d_batch};
use quadsim::sim::flight3d::{simulate_3d, Flight3d};
use quadsim::sim::Method;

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
    let model = Quad1d::new(&vehicle, G, Ground::Off);
    let u = Thrusts::equal(1.2 * vehicle.mass * G);
    let f = |_t: f64, x: &[f64], dx: &mut [f64]| model.deriv(x, &u, dx);
    let opts = no_dense(1e-3, 1e-6);
    let (median_s, sol) = timed(repeat, || ode45(&f, &[0.0, 5.0], &[0.0, 0.0], &opts));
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
        extra: String::new(),
    })
}

// The orbit's constants are quoted with all their published digits.
#[allow(clippy::excessive_precision)]
fn arenstorf(repeat: usize) -> Result<Report, String> {
    const MU: f64 = 0.012277471;
    const T: f64 = 17.065_216_560_157_962_558_891_720_624_9;
    let y0 = [0.994, 0.0, 0.0, -2.001_585_106_379_082_522_405_378_622_24];
    let f = |_t: f64, y: &[f64], dy: &mut [f64]| {
        let mu2 = 1.0 - MU;
        let d1 = ((y[0] + MU).powi(2) + y[1] * y[1]).powf(1.5);
        let d2 = ((y[0] - mu2).powi(2) + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mu2 * (y[0] + MU) / d1 - MU * (y[0] - mu2) / d2;
        dy[3] = y[1] - 2.0 * y[2] - mu2 * y[1] / d1 - MU * y[1] / d2;
    };
    let opts = no_dense(1e-9, 1e-9);
    let (median_s, sol) = timed(repeat, || ode45(&f, &[0.0, T], &y0, &opts));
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
        extra: String::new(),
    })
}

/// The Crazyflie flown as in RotorPy: X layout, motor dynamics on, no ground, g = 9.81.
fn crazyflie_3d() -> (Vehicle, Quad3d, Geometric) {
    let vehicle = Vehicle::crazyflie();
    let model = Quad3d::new(&vehicle, G, Layout::X, true, Ground::Off);
    let ctrl = Geometric::new(&vehicle, &model, GeometricGains::default());
    (vehicle, model, ctrl)
}

fn flight3d(repeat: usize) -> Result<Report, String> {
    let (vehicle, model, controller) = crazyflie_3d();
    let x0 = model.rest_state([1.0, 0.0, 1.0], vehicle.hover_speed(G));
    let flight = Flight3d {
        model,
        controller,
        timing: Timing::Continuous,
        reference: Reference::Circle {
            center: [0.0, 0.0, 1.0],
            radius: 1.0,
            period: 4.0,
            duration: 10.0,
        },
        x0,
    };
    let method = Method::Ode45(no_dense(1e-6, 1e-8));
    let (median_s, traj) = timed(repeat, || simulate_3d(&flight, &method));
    let traj = traj.map_err(|e| format!("flight3d: {e}"))?;
    let (t, x) = traj.last().ok_or("flight3d: empty trajectory")?;
    // How far the vehicle is from the reference at the end (not an integration error).
    let r = flight.reference.at(t);
    let track = (0..3)
        .map(|i| (x[i] - r.pos[i]).powi(2))
        .sum::<f64>()
        .sqrt();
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
    };
    let method = Method::Rk4 { dt: BATCH_DT };
    // Flight i starts up to ±0.1 m away from the setpoint, so the flights differ.
    let fly = |i: usize| -> Result<usize, String> {
        let mut f = base.clone();
        let s = i as f64;
        f.x0[0] = 0.1 * (0.37 * s).sin();
        f.x0[1] = 0.1 * (0.53 * s).cos();
        f.x0[2] = 1.0 + 0.1 * (0.71 * s).sin();
        simulate_3d(&f, &method)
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
    let lanes_chunk = |chunk: &[Flight3d]| -> Result<f64, String> {
        let mut z = vec![0.0; chunk.len()];
        simulate_3d_batch(chunk, &method, |i, _t, x, _u| z[i] = x[2])
            .map_err(|e| format!("batch: {e}"))?;
        Ok(z.iter().sum())
    };
    let last_z = |i: usize| -> Result<f64, String> {
        let mut f = base.clone();
        f.x0.clone_from(&flights[i].x0);
        simulate_3d(&f, &method)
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
    let single = || pool1.install(|| (0..BATCH_M).map(fly).sum::<Result<usize, String>>());
    let all = || {
        (0..BATCH_M)
            .into_par_iter()
            .map(fly)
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
            lanes(),
            rate_all / (threads as f64 * rate1),
            lrate_all / (threads as f64 * lrate1),
        ),
    })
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
    let usage = "usage: bench_cases lab1d|arenstorf|flight3d|batch [--repeat N]";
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
    let result = match case.as_str() {
        "lab1d" => lab1d(repeat.unwrap_or(2000)),
        "arenstorf" => arenstorf(repeat.unwrap_or(200)),
        "flight3d" => flight3d(repeat.unwrap_or(20)),
        "batch" => batch(repeat.unwrap_or(3)),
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
