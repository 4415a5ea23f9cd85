//! The vector environment (`sim::vector`) against the one-flight path and against physics:
//!
//! - every env of a step is bitwise what `sim::fly` computes for that env's flight over one
//!   action period (the inner loop as `InnerLoop`, the plant as `Quad3d`), at every action
//!   level, with per-env plants, tilted, moving and grounded starts, motor lag on and off;
//! - every SIMD width, every chunking of the envs and several threads give the same bits;
//! - hover stays put, free fall follows z0 − g·t²/2, the rate loop is first order with time
//!   constant 1/k_rate, and the default gains fly the Crazyflie with its motor lag as their
//!   linearised closed loops predict;
//! - bad input is refused (nothing changed), a NaN action or a blown-up state is flagged;
//! - a step allocates nothing.

use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::cell::Cell;

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use quadsim::control::inner::{ActionLevel, InnerGains, InnerLoop};
use quadsim::control::Timing;
use quadsim::model::quad3d::{MOTORS, POS, QUAT, RATES, VEL};
use quadsim::model::{Ground, Quad3d, Vehicle, G};
use quadsim::reference::Reference;
use quadsim::sim::batch::Width;
use quadsim::sim::vector::{VectorEnvs, VectorError, VectorSpec};
use quadsim::sim::{fly, Flight, Method};

// ---- an allocator that counts this thread's allocations ----

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator, only counting calls on the calling thread (a
// const-initialised thread-local Cell, which itself never allocates).
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: AllocLayout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: AllocLayout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: AllocLayout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

// ---- helpers ----

const WIDTHS: [Width; 4] = [Width::Auto, Width::Avx2, Width::Avx512, Width::Baseline];

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// The vehicle of env `i` of the bitwise tests: the nominal Crazyflie with its mass,
/// inertia, kF and motor time constant changed (env 0 keeps the nominal vehicle).
fn plant_vehicle(i: usize) -> Vehicle {
    let mut v = Vehicle::crazyflie();
    let s = i as f64;
    if i > 0 {
        v.mass *= 1.0 + 0.07 * (1.3 * s).sin();
        v.ixx *= 1.0 + 0.1 * (0.7 * s).cos();
        v.iyy *= 1.0 - 0.08 * (0.9 * s).sin();
        v.izz *= 1.0 + 0.05 * s.cos();
        v.k_f *= 1.0 + 0.04 * (2.1 * s).sin();
        v.motor_time_constant *= 1.0 + 0.2 * (1.7 * s).cos();
    }
    v
}

/// A unit quaternion (w, x, y, z) of rotation angle `a` about the unit axis `n`.
fn quat(a: f64, n: [f64; 3]) -> [f64; 4] {
    let (s, c) = (a / 2.0).sin_cos();
    [c, s * n[0], s * n[1], s * n[2]]
}

/// Start state of env `i`: at rest in hover (0), tilted (1), moving and spinning (2),
/// tilted about a skew axis and yawed (3), on the ground (4), then variations.
fn start_state(env: &VectorEnvs, i: usize) -> Vec<f64> {
    let mut x = env.rest_state([0.1 * i as f64, -0.2, 1.0]);
    let s = i as f64;
    match i % 5 {
        0 => {}
        1 => x[QUAT].copy_from_slice(&quat(0.3, [1.0, 0.0, 0.0])),
        2 => {
            x[VEL].copy_from_slice(&[0.5, -0.3, 0.2]);
            x[RATES].copy_from_slice(&[0.2, -0.1, 0.3]);
        }
        3 => {
            let k = 1.0 / 3f64.sqrt();
            x[QUAT].copy_from_slice(&quat(0.4 + 0.01 * s, [k, -k, k]));
            x[VEL.start + 2] = -0.4;
        }
        _ => {
            x[POS.start + 2] = 0.0;
            if env.spec().motor_lag {
                x[MOTORS].fill(1000.0 + s);
            }
        }
    }
    x
}

/// Action of env `i` in period `k` at `level`: around hover, varying with both; env 4 (on
/// the ground) starts below its weight and lifts off after a few periods.
fn action(env: &VectorEnvs, i: usize, k: usize) -> [f64; 4] {
    let v = &env.spec().vehicle;
    let (s, t) = (i as f64, k as f64);
    let weight = v.mass * env.spec().g;
    let f = if i % 5 == 4 {
        0.6 + 0.05 * t
    } else {
        1.0 + 0.1 * (0.3 * t + s).sin()
    };
    match env.spec().level {
        ActionLevel::MotorSpeeds => {
            let w = v.hover_speed(env.spec().g) * f.sqrt();
            [w * 1.01, w * 0.99, w, w * (1.0 + 0.01 * (t + s).cos())]
        }
        ActionLevel::ThrustRates => [
            weight * f,
            0.5 * (0.5 * t + s).sin(),
            -0.4 * (0.4 * t).cos(),
            0.3 * (0.2 * t + 2.0 * s).sin(),
        ],
        ActionLevel::ThrustAttitude => [
            weight * f,
            0.2 * (0.5 * t + s).sin(),
            -0.15 * (0.4 * t + s).cos(),
            0.5 * (0.1 * t + s).sin(),
        ],
    }
}

/// `fly` over one action period of env `i`'s flight from `x0` under `action`.
fn fly_period(env: &VectorEnvs, i: usize, x0: &[f64], action: [f64; 4]) -> Vec<f64> {
    let spec = env.spec();
    let flight = Flight {
        model: Quad3d::new(&plant_vehicle(i), spec.g, spec.layout, spec.motor_lag),
        controller: InnerLoop::new(&spec.vehicle, spec.layout, spec.level, spec.gains, action),
        timing: Timing::Periodic {
            rate_hz: spec.physics_hz,
        },
        reference: Reference::Open {
            durations: vec![1.0 / spec.action_hz],
        },
        ground: spec.ground,
        x0: x0.to_vec(),
    };
    let tr = fly(
        &flight,
        &Method::Rk4 {
            dt: 1.0 / spec.physics_hz,
        },
    )
    .expect("the flight flies");
    // Rows are the ticks and the end: one per physics step, and the end.
    assert_eq!(tr.len(), env.substeps() + 1);
    tr.last().unwrap().1.to_vec()
}

fn envs(spec: VectorSpec, n: usize) -> VectorEnvs {
    let mut e = VectorEnvs::new(spec, n).unwrap();
    for i in 1..n {
        e.set_plant(i, &plant_vehicle(i)).unwrap();
    }
    e
}

/// Every env's start state, flattened.
fn starts(env: &VectorEnvs) -> Vec<f64> {
    (0..env.len()).flat_map(|i| start_state(env, i)).collect()
}

fn actions_at(env: &VectorEnvs, k: usize) -> Vec<f64> {
    (0..env.len()).flat_map(|i| action(env, i, k)).collect()
}

// ---- 1. bitwise against fly ----

#[test]
fn every_env_is_bitwise_fly_at_every_level() {
    const PERIODS: usize = 40;
    for level in ActionLevel::ALL {
        for (lag, ground, physics_hz, action_hz) in [
            (true, Ground::On, 500.0, 100.0),
            (false, Ground::Off, 500.0, 100.0),
            // Not a whole ratio: 9 ticks of about (1/60)/9 s, five of which differ from
            // (1/60)/9 in the last bit as fly computes them ((k + 1)·dt − k·dt).
            (true, Ground::On, 500.0, 60.0),
        ] {
            let spec = VectorSpec {
                level,
                motor_lag: lag,
                ground,
                physics_hz,
                action_hz,
                ..VectorSpec::default()
            };
            let env = envs(spec, 6);
            let mut x = starts(&env);
            let mut alone: Vec<Vec<f64>> = (0..env.len()).map(|i| start_state(&env, i)).collect();
            let mut ok = vec![true; env.len()];
            let mut lifted = false;
            for k in 0..PERIODS {
                env.step(0, &mut x, &actions_at(&env, k), &mut ok).unwrap();
                assert!(ok.iter().all(|&o| o), "{level:?} period {k}");
                for (i, a) in alone.iter_mut().enumerate() {
                    *a = fly_period(&env, i, a, action(&env, i, k));
                    let row = &x[i * env.dim()..(i + 1) * env.dim()];
                    assert_eq!(
                        bits(row),
                        bits(a),
                        "{level:?}, lag {lag}, {ground:?}, {action_hz} Hz: env {i}, period {k}"
                    );
                }
                lifted |= alone[4][2] > 0.0;
            }
            // The grounded env rested, then lifted off (both arms of the contact rule).
            if ground == Ground::On {
                assert!(lifted, "{level:?}: env 4 never left the ground");
            }
        }
    }
}

// ---- 2. widths, chunks, threads ----

#[test]
fn every_width_every_chunking_and_threads_give_the_same_bits() {
    const PERIODS: usize = 8;
    for level in ActionLevel::ALL {
        let spec = VectorSpec {
            level,
            ..VectorSpec::default()
        };
        let env = envs(spec, 29);
        let dim = env.dim();
        let one_call = |width: Width| {
            let mut x = starts(&env);
            let mut ok = vec![false; env.len()];
            for k in 0..PERIODS {
                env.step_in(width, 0, &mut x, &actions_at(&env, k), &mut ok)
                    .unwrap();
                assert!(ok.iter().all(|&o| o));
            }
            x
        };
        let reference = one_call(Width::Auto);
        for width in WIDTHS {
            assert_eq!(bits(&one_call(width)), bits(&reference), "{width:?}");
            // Chunks of sizes that are not multiples of 4 or 8, at every offset they produce.
            for sizes in [&[1usize][..], &[3], &[5], &[13], &[1, 3, 5, 13, 7]] {
                let mut x = starts(&env);
                for k in 0..PERIODS {
                    let a = actions_at(&env, k);
                    let (mut start, mut s) = (0, 0);
                    while start < env.len() {
                        let m = sizes[s % sizes.len()].min(env.len() - start);
                        let mut ok = vec![false; m];
                        env.step_in(
                            width,
                            start,
                            &mut x[start * dim..(start + m) * dim],
                            &a[start * 4..(start + m) * 4],
                            &mut ok,
                        )
                        .unwrap();
                        assert!(ok.iter().all(|&o| o));
                        start += m;
                        s += 1;
                    }
                }
                assert_eq!(bits(&x), bits(&reference), "{width:?}, chunks {sizes:?}");
            }
        }
        // Three threads stepping disjoint chunks of one buffer (as the Python layer will).
        let mut x = starts(&env);
        for k in 0..PERIODS {
            let a = actions_at(&env, k);
            std::thread::scope(|sc| {
                let mut rest: &mut [f64] = &mut x;
                let mut start = 0;
                for m in [10, 11, 8] {
                    let (mine, tail) = rest.split_at_mut(m * dim);
                    rest = tail;
                    let (env, a) = (&env, &a);
                    sc.spawn(move || {
                        let mut ok = vec![false; m];
                        env.step(start, mine, &a[start * 4..(start + m) * 4], &mut ok)
                            .unwrap();
                        assert!(ok.iter().all(|&o| o));
                    });
                    start += m;
                }
            });
        }
        assert_eq!(bits(&x), bits(&reference), "{level:?}, threads");
    }
}

#[test]
fn vector_envs_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<VectorEnvs>();
}

// ---- 3. physics ----

/// Flies `env`'s one env from `x0` for `periods` periods under `action`, returning the state
/// after each period.
fn flight(env: &VectorEnvs, x0: Vec<f64>, action: [f64; 4], periods: usize) -> Vec<Vec<f64>> {
    let mut x = x0;
    let mut ok = [false];
    (0..periods)
        .map(|_| {
            env.step(0, &mut x, &action, &mut ok).unwrap();
            assert!(ok[0]);
            x.clone()
        })
        .collect()
}

#[test]
fn hover_stays_at_rest() {
    let v = Vehicle::crazyflie();
    for (level, action) in [
        (ActionLevel::ThrustRates, [v.mass * G, 0.0, 0.0, 0.0]),
        (ActionLevel::ThrustAttitude, [v.mass * G, 0.0, 0.0, 0.0]),
        (ActionLevel::MotorSpeeds, [v.hover_speed(G); 4]),
    ] {
        let spec = VectorSpec {
            level,
            ground: Ground::Off,
            ..VectorSpec::default()
        };
        let env = VectorEnvs::new(spec, 1).unwrap();
        assert_eq!(env.hover_action(), action);
        let x0 = env.rest_state([0.5, -1.0, 2.0]);
        // 1 s.
        let rows = flight(&env, x0.clone(), action, 100);
        for x in &rows {
            for j in 0..6 {
                assert!((x[j] - x0[j]).abs() < 1e-9, "{level:?}: {x:?}");
            }
            for j in RATES {
                assert!(x[j].abs() < 1e-9, "{level:?}: {x:?}");
            }
        }
    }
}

#[test]
fn free_fall_is_exact() {
    let spec = VectorSpec {
        level: ActionLevel::MotorSpeeds,
        motor_lag: false,
        ground: Ground::Off,
        ..VectorSpec::default()
    };
    let env = VectorEnvs::new(spec, 1).unwrap();
    let z0 = 10.0;
    let rows = flight(&env, env.rest_state([0.0, 0.0, z0]), [0.0; 4], 100);
    for (k, x) in rows.iter().enumerate() {
        let t = (k + 1) as f64 / 100.0;
        assert!(
            (x[2] - (z0 - G * t * t / 2.0)).abs() < 1e-9,
            "t = {t}: {}",
            x[2]
        );
        assert!((x[5] + G * t).abs() < 1e-9, "t = {t}: {}", x[5]);
        assert!(x[0] == 0.0 && x[1] == 0.0, "{x:?}");
    }
}

#[test]
fn free_fall_stops_on_the_ground() {
    // Motors off from 0.5 m with the ground on: lands at sqrt(2·0.5/g) = 0.319 s and rests
    // at z = 0 with its velocity stopped.
    let spec = VectorSpec {
        level: ActionLevel::MotorSpeeds,
        motor_lag: false,
        ..VectorSpec::default()
    };
    let env = VectorEnvs::new(spec, 1).unwrap();
    let rows = flight(&env, env.rest_state([0.0, 0.0, 0.5]), [0.0; 4], 50);
    // Row k is at t = (k + 1)/100 s: in the air at 0.31 s (exactly on the parabola), on the
    // ground from 0.32 s on.
    for (k, x) in rows[..31].iter().enumerate() {
        let t = (k + 1) as f64 / 100.0;
        assert!(
            (x[2] - (0.5 - G * t * t / 2.0)).abs() < 1e-9,
            "t = {t}: {x:?}"
        );
        assert!(x[2] > 0.0);
    }
    for x in &rows[31..] {
        assert_eq!((x[2], x[5]), (0.0, 0.0), "{x:?}");
    }
    assert!(rows.iter().all(|x| x[2] >= 0.0));
}

#[test]
fn the_rate_loop_is_first_order_with_time_constant_one_over_k() {
    // Motor lag off: the commanded moment is realised at once, so the roll rate obeys
    // ṗ = k·(p_des − p_n) over each held step (no gyroscopic moment for a roll alone), which
    // RK4 integrates exactly: p_n = p_des·(1 − (1 − h·k)^n). Against the continuous first
    // order p_des·(1 − e^(−k·t)): with x = h·k, (1 − x)^n ≥ e^(−n·x)·e^(−n·x²) (ln(1 − x) ≥
    // −x − x² for x ≤ ½), so 0 ≤ e^(−nx) − (1 − x)^n ≤ e^(−nx)·n·x² ≤ x/e.
    let gains = InnerGains::default();
    let spec = VectorSpec {
        motor_lag: false,
        ground: Ground::Off,
        ..VectorSpec::default()
    };
    let env = VectorEnvs::new(spec, 1).unwrap();
    let v = &env.spec().vehicle;
    let (p_des, k, h) = (1.0, gains.rate[0], 1.0 / env.spec().physics_hz);
    let rows = flight(
        &env,
        env.rest_state([0.0; 3]),
        [v.mass * G, p_des, 0.0, 0.0],
        50,
    );
    let mut near_tau = false;
    for (m, x) in rows.iter().enumerate() {
        let n = 5 * (m + 1);
        let t = n as f64 * h;
        let discrete = p_des * (1.0 - (1.0 - h * k).powi(n as i32));
        assert!(
            (x[10] - discrete).abs() < 1e-9,
            "t = {t}: {} vs {discrete}",
            x[10]
        );
        let continuous = p_des * (1.0 - (-k * t).exp());
        assert!(
            (x[10] - continuous).abs() <= p_des * h * k / std::f64::consts::E + 1e-9,
            "t = {t}: {} vs {continuous}",
            x[10]
        );
        assert!(x[11].abs() < 1e-12 && x[12].abs() < 1e-12, "{x:?}");
        // At t ≈ 1/k the rate is at 1 − 1/e of its command.
        if (t - 1.0 / k).abs() < 0.005 {
            near_tau = true;
            assert!((x[10] / p_des - (1.0 - (-k * t).exp())).abs() < 0.006);
        }
    }
    assert!(near_tau);
}

/// The step response at `t` of the linearised loop with motor lag τm: the rate loop
/// (τm·s² + s + k) when `attitude` is false, the attitude loop (τm·s³ + s² + kd·s + kp)
/// otherwise; from the matrix exponential of the state matrix (state [ω, a] or [φ, ω, a],
/// a the realised angular acceleration).
fn linear_step(gains: &InnerGains, tau_m: f64, attitude: bool, t: f64) -> f64 {
    if attitude {
        let (kp, kd) = (gains.kp_att, gains.kd_att);
        #[rustfmt::skip]
        let a = Matrix3::new(
            0.0, 1.0, 0.0,
            0.0, 0.0, 1.0,
            -kp / tau_m, -kd / tau_m, -1.0 / tau_m,
        );
        let b = Vector3::new(0.0, 0.0, kp / tau_m);
        (a.try_inverse().unwrap() * ((a * t).exp() - Matrix3::identity()) * b)[0]
    } else {
        let k = gains.rate[0];
        let a = Matrix2::new(0.0, 1.0, -k / tau_m, -1.0 / tau_m);
        let b = Vector2::new(0.0, k / tau_m);
        (a.try_inverse().unwrap() * ((a * t).exp() - Matrix2::identity()) * b)[0]
    }
}

#[test]
fn default_gains_fly_the_crazyflie_with_its_motor_lag_as_linear_theory_says() {
    // The default spec (Crazyflie, τm = 72 ms, 500 Hz), ground off. A roll-rate step of
    // 1 rad/s and a roll step of 0.2 rad from hover, held for 3 s. Linear theory (the
    // closed loops of InnerGains::default's doc): the rate overshoots by 4.4 % and is within
    // 4·10⁻⁵ of its command at 1.5 s; the roll does not overshoot and is within 2·10⁻⁵ of its
    // command (relative) at 3 s. The flown response may differ from the linear one by the
    // zero-order hold (a delay of h/2 = 1 ms against time constants of 0.1–0.3 s, under 2 %
    // of the step) and the nonlinearities (thrust ∝ ω², sin of the attitude error: under 1 %
    // for 0.2 rad): the test allows 3 % of the step.
    let gains = InnerGains::default();
    let v = Vehicle::crazyflie();
    let tau_m = v.motor_time_constant;
    for (level, step, attitude) in [
        (ActionLevel::ThrustRates, 1.0, false),
        (ActionLevel::ThrustAttitude, 0.2, true),
    ] {
        let spec = VectorSpec {
            level,
            ground: Ground::Off,
            ..VectorSpec::default()
        };
        let env = VectorEnvs::new(spec, 1).unwrap();
        let rows = flight(
            &env,
            env.rest_state([0.0, 0.0, 100.0]),
            [v.mass * G, step, 0.0, 0.0],
            300,
        );
        let mut peak = 0.0f64;
        for (m, x) in rows.iter().enumerate() {
            let t = (m + 1) as f64 / 100.0;
            let y = if attitude {
                Quad3d::euler_angles(x)[0]
            } else {
                x[10]
            };
            peak = peak.max(y);
            let lin = step * linear_step(&gains, tau_m, attitude, t);
            assert!(
                (y - lin).abs() < 0.03 * step,
                "{level:?} t = {t}: {y} vs linear {lin}"
            );
            // The other axes stay still.
            assert!(x[11].abs() < 1e-9 && x[12].abs() < 1e-9, "{level:?}: {x:?}");
        }
        let last = rows.last().unwrap();
        if attitude {
            assert!(peak < step * 1.01, "roll overshoots: {peak}");
            let roll = Quad3d::euler_angles(last)[0];
            assert!((roll - step).abs() < 1e-4, "roll {roll}");
            assert!(last[10].abs() < 1e-4, "still rolling: {}", last[10]);
        } else {
            assert!(peak > step * 1.02 && peak < step * 1.08, "rate peak {peak}");
            assert!((last[10] - step).abs() < 1e-4, "rate {}", last[10]);
        }
    }
}

#[test]
fn the_attitude_loop_without_motor_lag_is_the_second_order_loop() {
    // φ̈ = −kp·sin(φ − φ_des) − kd·φ̇: settles at φ_des with damping kd/(2√kp) = 0.86.
    let gains = InnerGains::default();
    let spec = VectorSpec {
        level: ActionLevel::ThrustAttitude,
        motor_lag: false,
        ground: Ground::Off,
        ..VectorSpec::default()
    };
    let env = VectorEnvs::new(spec, 1).unwrap();
    let v = &env.spec().vehicle;
    let rows = flight(
        &env,
        env.rest_state([0.0, 0.0, 100.0]),
        [v.mass * G, 0.2, 0.0, 0.0],
        300,
    );
    let (kp, kd) = (gains.kp_att, gains.kd_att);
    let (wn, z) = (kp.sqrt(), kd / (2.0 * kp.sqrt()));
    let wd = wn * (1.0 - z * z).sqrt();
    for (m, x) in rows.iter().enumerate() {
        let t = (m + 1) as f64 / 100.0;
        let lin = 0.2
            * (1.0
                - (-z * wn * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin()));
        let roll = Quad3d::euler_angles(x)[0];
        assert!((roll - lin).abs() < 0.03 * 0.2, "t = {t}: {roll} vs {lin}");
    }
    assert!((Quad3d::euler_angles(rows.last().unwrap())[0] - 0.2).abs() < 1e-4);
}

// ---- 4. bad input ----

#[test]
fn bad_specs_are_refused() {
    let ok = VectorSpec::default();
    let refused = |spec: VectorSpec, n: usize| VectorEnvs::new(spec, n).unwrap_err();
    assert_eq!(refused(ok.clone(), 0), VectorError::NoEnvs);
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let e = refused(
            VectorSpec {
                physics_hz: bad,
                ..ok.clone()
            },
            4,
        );
        assert!(
            matches!(
                e,
                VectorError::Rate {
                    name: "physics_hz",
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("physics_hz"), "{e}");
        let e = refused(
            VectorSpec {
                action_hz: bad,
                ..ok.clone()
            },
            4,
        );
        assert!(
            matches!(
                e,
                VectorError::Rate {
                    name: "action_hz",
                    ..
                }
            ),
            "{e}"
        );
    }
    let e = refused(
        VectorSpec {
            action_hz: 1000.0,
            ..ok.clone()
        },
        4,
    );
    assert!(matches!(e, VectorError::ActionFaster { .. }), "{e}");
    assert!(
        e.to_string().contains("1000") && e.to_string().contains("500"),
        "{e}"
    );
    let e = refused(
        VectorSpec {
            g: f64::NAN,
            ..ok.clone()
        },
        4,
    );
    assert!(matches!(e, VectorError::Gravity(g) if g.is_nan()), "{e}");
    assert!(
        e.to_string().starts_with("g must be a finite number"),
        "{e}"
    );
    let mut gains = InnerGains::default();
    gains.rate[1] = f64::INFINITY;
    let e = refused(
        VectorSpec {
            gains,
            ..ok.clone()
        },
        4,
    );
    assert!(e.to_string().contains("rate[1]"), "{e}");
    let mut v = Vehicle::crazyflie();
    v.mass = -1.0;
    let e = refused(
        VectorSpec {
            vehicle: v,
            ..ok.clone()
        },
        4,
    );
    assert!(
        matches!(e, VectorError::Vehicle(_)) && e.to_string().contains("mass"),
        "{e}"
    );
    assert!(matches!(refused(ok, usize::MAX), VectorError::TooMany(_)));
}

#[test]
fn bad_plants_and_indices_are_refused() {
    let mut env = VectorEnvs::new(VectorSpec::default(), 3).unwrap();
    let before = *env.plant(2).unwrap();
    let e = env.set_plant(3, &Vehicle::crazyflie()).unwrap_err();
    assert_eq!(e, VectorError::Index { index: 3, len: 3 });
    assert!(env.plant(3).is_err());
    let mut v = Vehicle::crazyflie();
    v.k_f = f64::NAN;
    let e = env.set_plant(2, &v).unwrap_err();
    assert!(e.to_string().contains("k_f"), "{e}");
    assert_eq!(*env.plant(2).unwrap(), before);
    env.set_plant(2, &Vehicle::hummingbird()).unwrap();
    assert_ne!(*env.plant(2).unwrap(), before);
}

#[test]
fn bad_steps_are_refused_and_change_nothing() {
    let env = VectorEnvs::new(VectorSpec::default(), 5).unwrap();
    let dim = env.dim();
    let x0: Vec<f64> = (0..5)
        .flat_map(|_| env.rest_state([0.0, 0.0, 1.0]))
        .collect();
    let a: Vec<f64> = (0..5).flat_map(|_| env.hover_action()).collect();
    let mut x = x0.clone();
    let mut ok = vec![true; 5];
    // Wrong lengths.
    let e = env.step(0, &mut x[..4 * dim], &a, &mut ok).unwrap_err();
    assert!(
        matches!(e, VectorError::Length { what: "states", found, expected, .. } if found == 4 * dim && expected == 5 * dim),
        "{e}"
    );
    assert!(e.to_string().contains("states"), "{e}");
    let e = env.step(0, &mut x, &a[..19], &mut ok).unwrap_err();
    assert!(
        matches!(
            e,
            VectorError::Length {
                what: "actions",
                found: 19,
                expected: 20,
                ..
            }
        ),
        "{e}"
    );
    // Out of range: past the end, and a start whose end overflows.
    let mut ok2 = vec![true; 2];
    let e = env
        .step(4, &mut x[..2 * dim], &a[..8], &mut ok2)
        .unwrap_err();
    assert_eq!(
        e,
        VectorError::Range {
            start: 4,
            count: 2,
            len: 5
        }
    );
    let e = env
        .step(usize::MAX, &mut x[..dim], &a[..4], &mut ok2[..1])
        .unwrap_err();
    assert!(matches!(e, VectorError::Range { .. }), "{e}");
    assert!(env.step(6, &mut [], &[], &mut []).is_err());
    assert_eq!(bits(&x), bits(&x0));
    assert!(ok.iter().all(|&o| o) && ok2.iter().all(|&o| o));
    // An empty chunk anywhere up to the end is a no-op.
    env.step(5, &mut [], &[], &mut []).unwrap();
    env.step(0, &mut [], &[], &mut []).unwrap();
}

#[test]
fn non_finite_actions_and_states_are_flagged_and_leave_others_alone() {
    for level in ActionLevel::ALL {
        let spec = VectorSpec {
            level,
            ..VectorSpec::default()
        };
        let env = envs(spec, 7);
        let dim = env.dim();
        let mut x = starts(&env);
        let clean = {
            let mut x = x.clone();
            let mut ok = vec![false; 7];
            env.step(0, &mut x, &actions_at(&env, 0), &mut ok).unwrap();
            assert!(ok.iter().all(|&o| o));
            x
        };
        let mut a = actions_at(&env, 0);
        // Env 1: a NaN action; env 3: an infinite one; env 6 (the padding lanes repeat it):
        // NaN; env 5: a state that is not finite; env 2: rates so large that the first
        // step overflows.
        a[4 + 2] = f64::NAN;
        a[12] = f64::INFINITY;
        a[24 + 3] = f64::NAN;
        x[5 * dim + 3] = f64::NAN;
        for j in RATES {
            x[2 * dim + j] = 1e200;
        }
        let x0 = x.clone();
        for width in WIDTHS {
            let mut y = x0.clone();
            let mut ok = vec![true; 7];
            env.step_in(width, 0, &mut y, &a, &mut ok).unwrap();
            assert_eq!(
                ok,
                [true, false, false, false, true, false, false],
                "{level:?} {width:?}"
            );
            for i in 0..7 {
                let row = &y[i * dim..(i + 1) * dim];
                let want = if ok[i] { &clean } else { &x0 };
                assert_eq!(
                    bits(row),
                    bits(&want[i * dim..(i + 1) * dim]),
                    "{level:?} {width:?} env {i}"
                );
            }
            // Flagged envs stay flagged and unchanged when stepped again.
            let z = y.clone();
            env.step_in(width, 0, &mut y, &a, &mut ok).unwrap();
            for i in [1, 2, 3, 5, 6] {
                assert!(!ok[i]);
                assert_eq!(
                    bits(&y[i * dim..(i + 1) * dim]),
                    bits(&z[i * dim..(i + 1) * dim])
                );
            }
        }
        x.copy_from_slice(&x0);
    }
}

// ---- 5. no allocation ----

#[test]
fn a_step_allocates_nothing() {
    for level in ActionLevel::ALL {
        let spec = VectorSpec {
            level,
            ..VectorSpec::default()
        };
        let env = envs(spec, 37);
        let mut x = starts(&env);
        let a = actions_at(&env, 0);
        let mut ok = vec![false; env.len()];
        for width in WIDTHS {
            let before = allocations();
            for _ in 0..3 {
                env.step_in(width, 0, &mut x, &a, &mut ok).unwrap();
                env.step_in(
                    width,
                    5,
                    &mut x[5 * env.dim()..18 * env.dim()],
                    &a[20..72],
                    &mut ok[5..18],
                )
                .unwrap();
            }
            assert_eq!(allocations(), before, "{level:?} {width:?}");
        }
        // (The counter counts: building the envs allocated.)
        let before = allocations();
        drop(std::hint::black_box(envs(VectorSpec::default(), 2)));
        assert!(allocations() > before);
    }
}
