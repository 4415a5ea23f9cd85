//! Zero heap allocation in the hot loop, shown with a counting global allocator: the `ode45`
//! stepper allocates nothing per step, the fixed-step stepper nothing at all (construction
//! included, on caller-owned buffers), and a whole `ode45` run only grows its output buffers
//! (amortised doubling: a logarithmic number of allocations, not one per step).
//!
//! Allocations are counted per thread (the test's own, where the code under test runs), so the
//! test harness allocating on its main thread meanwhile does not count; the file still holds a
//! single test.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use quadsim_ode::{ode45, AbsTol, FixedMethod, FixedStepper, Ode45Options, Ode45Stepper, Stepper};

struct Counting;

thread_local! {
    // A const-initialised thread-local: reading it never allocates.
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn count() {
    // During thread teardown the thread-local may be gone; such allocations are not the test's.
    let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: forwards to the system allocator, only counting calls.
#[allow(unsafe_code)]
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations made so far by this thread.
fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

/// A 13-state rigid body (position, velocity, quaternion, body rates) with constant thrust and
/// torque: the shape of the quadcopter models.
fn rigid_body(_t: f64, x: &[f64], d: &mut [f64]) {
    let (qw, qx, qy, qz) = (x[6], x[7], x[8], x[9]);
    let (p, q, r) = (x[10], x[11], x[12]);
    let thrust = 0.03 * 9.81 * 1.1 / 0.03;
    d[0] = x[3];
    d[1] = x[4];
    d[2] = x[5];
    d[3] = 2.0 * (qx * qz + qw * qy) * thrust;
    d[4] = 2.0 * (qy * qz - qw * qx) * thrust;
    d[5] = (1.0 - 2.0 * (qx * qx + qy * qy)) * thrust - 9.81;
    d[6] = 0.5 * (-qx * p - qy * q - qz * r);
    d[7] = 0.5 * (qw * p + qy * r - qz * q);
    d[8] = 0.5 * (qw * q - qx * r + qz * p);
    d[9] = 0.5 * (qw * r + qx * q - qy * p);
    let (ixx, iyy, izz) = (1.43e-5, 1.43e-5, 2.89e-5);
    d[10] = (1e-7 - (izz - iyy) * q * r) / ixx;
    d[11] = (-1e-7 - (ixx - izz) * p * r) / iyy;
    d[12] = (0.0 - (iyy - ixx) * p * q) / izz;
}

#[test]
fn hot_loop_allocates_nothing() {
    let mut y0 = [0.0; 13];
    y0[6] = 1.0;
    y0[10] = 0.5;
    y0[11] = -0.3;
    y0[12] = 0.2;
    let opts = Ode45Options {
        rel_tol: 1e-10,
        abs_tol: AbsTol::Scalar(1e-12),
        dense: false,
        ..Default::default()
    };

    // The stepper: zero allocations over thousands of steps.
    let mut s = Ode45Stepper::new(&rigid_body, 0.0, 60.0, &y0, &opts).unwrap();
    let before = allocs();
    let mut steps = 0;
    while s.step().unwrap() {
        steps += 1;
    }
    let during = allocs() - before;
    assert!(steps > 500, "only {steps} steps");
    assert_eq!(during, 0, "{during} allocations in {steps} steps");

    // The fixed-step stepper, both methods, with a projection (the unit quaternion): zero
    // allocations from construction to the last of thousands of steps.
    for method in [FixedMethod::Euler, FixedMethod::Rk4] {
        let mut y = y0;
        let mut work = [0.0; 5 * 13];
        let normalize = |_t: f64, x: &mut [f64]| {
            let n = (x[6] * x[6] + x[7] * x[7] + x[8] * x[8] + x[9] * x[9]).sqrt();
            x[6..10].iter_mut().for_each(|q| *q /= n);
        };
        let before = allocs();
        let mut s = FixedStepper::new(
            &rigid_body,
            method,
            0.0,
            60.0,
            6000,
            &mut y,
            &mut work,
            normalize,
        )
        .unwrap();
        let mut steps = 0;
        while s.step().unwrap() {
            steps += 1;
        }
        let during = allocs() - before;
        assert_eq!(steps, 6000);
        assert_eq!(
            during, 0,
            "{method:?}: {during} allocations in {steps} steps"
        );
        assert!(y.iter().all(|v| v.is_finite()));
    }

    // A whole ode45 run: allocations grow like log(steps) (output buffer doubling), so ten
    // times the steps costs only a handful more allocations.
    let count = |tf: f64| {
        let before = allocs();
        let sol = ode45(&rigid_body, &[0.0, tf], &y0, &opts).unwrap();
        (allocs() - before, sol.stats().successful_steps)
    };
    let (a1, s1) = count(2.0);
    let (a10, s10) = count(60.0);
    assert!(s10 > 8 * s1, "{s1} vs {s10} steps");
    assert!(
        a10 <= a1 + 12,
        "{a1} allocations for {s1} steps but {a10} for {s10}"
    );
    assert!(a10 < 60, "{a10} allocations for {s10} steps");
}
