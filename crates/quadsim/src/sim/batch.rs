//! Many 3D flights side by side: SIMD lanes across flights.
//!
//! [`simulate_3d_batch`] flies flights that share their structure (see [`batchable`]) in groups
//! of [`lanes`] at once, each flight in one lane of every number (see [`crate::lanes`]): the
//! geometric controller at its fixed rate, the command held between ticks, forward Euler or
//! RK4 steps in place, the projection after each step. It computes exactly what
//! [`fly`](super::fly) computes for each flight (the same operations in the same order, lane by
//! lane, so bitwise the same rows), without building a trajectory:
//! each recorded row goes to a callback. Nothing is allocated per step or per tick.
//!
//! The instruction set is chosen at run time: AVX2 with 4 lanes where the CPU has it, else the
//! target's baseline (SSE2 on x86-64) with 4 lanes. AVX-512 with 8 lanes (F, DQ and VL) is
//! there on request ([`Width::Avx512`]); it is slower than AVX2 on both CPUs it was measured on
//! (`QS_WIDTH=avx512|avx2|baseline cargo run --release -p quadsim --example bench_cases --
//! batch`): on the AMD EPYC VM of bench/RESULTS.md 1.4–1.5·10^7 against 2.8–2.9·10^7 RK4
//! steps/s on one core, on an Intel Xeon VM (an older kernel) 2.5·10^7 against 4.2·10^7 on
//! two. LLVM still moves eight-lane values with gathers and scatters in parts of the kernel,
//! and given AVX-512 with four lanes it packs pairs of four-lane values into 512-bit registers
//! (1.7·10^7): a layout that avoids both needs explicit vector types, which stable Rust's
//! portable SIMD does not offer yet.

use super::{check_timing, check_x0, euler_steps, Extras, Flight, Method, SimError};
use crate::control::geometric::{command, Se3, Target};
use crate::control::{Geometric, Timing};
use crate::lanes::{flat, flat_mut, Lanes, Real};
use crate::model::quad3d::{deriv, normalize, Plant, CONTACT, QUAT};
use crate::model::{Dynamics, Ground, Quad3d};
use crate::reference::Reference;
use crate::sensors::Truth;
use crate::trajectory::Trajectory;

/// A closed-loop 3D flight under the geometric controller: what the batch flies.
pub type Flight3d = Flight<Quad3d, Geometric>;

/// Why flights cannot fly side by side.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BatchError {
    /// The method is ode45 (adaptive steps differ per flight).
    #[error("batched flights need a fixed-step method (euler or rk4), not ode45")]
    Adaptive,
    /// The controller runs inside the right-hand side.
    #[error("batched flights need a controller at a fixed rate")]
    Continuous,
    /// Two flights differ in structure.
    #[error("flight {0} differs from flight 1 in {1}")]
    Differs(usize, &'static str),
    /// A flight is invalid.
    #[error("flight {0}: {1}")]
    Invalid(usize, SimError),
    /// Extras given for some flights but not all.
    #[error("{0} flights' extras for {1} flights")]
    ExtrasCount(usize, usize),
}

/// The first structural difference between two flights that keeps them from sharing lanes:
/// the controller rate, the reference's segment boundaries, motor dynamics, drag,
/// aerodynamics, ground effect or ground.
fn difference(a: &Flight3d, b: &Flight3d) -> Option<&'static str> {
    if a.timing != b.timing {
        Some("the controller rate")
    } else if a.reference.boundaries() != b.reference.boundaries() {
        Some("the reference's segment times")
    } else if a.model.motor_dynamics() != b.model.motor_dynamics() {
        Some("motor dynamics")
    } else if a.model.drag() != b.model.drag() {
        Some("drag (on or off)")
    } else if a.model.aero() != b.model.aero() {
        Some("aerodynamics (on or off)")
    } else if a.model.ground_effect() != b.model.ground_effect() {
        Some("ground effect (on or off)")
    } else if a.ground != b.ground {
        Some("ground contact")
    } else {
        None
    }
}

/// Checks that `flights` can fly side by side with `method`: a fixed-step method, a controller
/// at a fixed rate, and the same rate, segment times, motor dynamics, drag, aerodynamics and
/// ground effect (each on or off) and ground in every flight; each flight valid as [`fly`](super::fly) checks it. Masses, inertias, gains, references, initial states and the like may differ.
pub fn batchable(flights: &[Flight3d], method: &Method) -> Result<(), BatchError> {
    if matches!(method, Method::Ode45(_)) {
        return Err(BatchError::Adaptive);
    }
    method.validate().map_err(|e| BatchError::Invalid(1, e))?;
    for (i, f) in flights.iter().enumerate() {
        if f.timing == Timing::Continuous {
            return Err(BatchError::Continuous);
        }
        let invalid = |e| BatchError::Invalid(i + 1, e);
        f.reference
            .validate()
            .map_err(|e| invalid(SimError::from(e)))?;
        check_x0(f.model.states(), &f.x0).map_err(invalid)?;
        check_timing(&f.timing).map_err(invalid)?;
        if let Some(what) = difference(&flights[0], f) {
            return Err(BatchError::Differs(i + 1, what));
        }
    }
    Ok(())
}

/// Which instructions the batch runner uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Width {
    /// The fastest measured: AVX2 (4 lanes) when the CPU has it, else the baseline (4 lanes).
    #[default]
    Auto,
    /// AVX-512F with 8 lanes when the CPU has it, else as `Auto`.
    Avx512,
    /// AVX2 when the CPU has it, else the baseline; 4 lanes.
    Avx2,
    /// The target's baseline instructions (SSE2 on x86-64); 4 lanes.
    Baseline,
}

/// The instructions a [`Width`] asks for, as this CPU has them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// AVX-512F, 8 lanes.
    Avx512,
    /// AVX2, 4 lanes.
    Avx2,
    /// The target's baseline, 4 lanes.
    Baseline,
}

impl Isa {
    /// The lanes per group.
    pub(crate) fn lanes(self) -> usize {
        match self {
            Isa::Avx512 => 8,
            Isa::Avx2 | Isa::Baseline => 4,
        }
    }
}

impl Width {
    /// What this width runs on this CPU (detected at run time).
    pub(crate) fn isa(self) -> Isa {
        match self {
            Width::Avx512 if has_avx512() => Isa::Avx512,
            Width::Auto | Width::Avx512 | Width::Avx2 if has_avx2() => Isa::Avx2,
            _ => Isa::Baseline,
        }
    }
}

fn has_avx512() -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512dq")
        && std::arch::is_x86_feature_detected!("avx512vl")
    {
        return true;
    }
    false
}

fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        return true;
    }
    false
}

/// The number of lanes the batch runner uses with [`Width::Auto`].
pub fn lanes() -> usize {
    4
}

/// Flies `flights` (checked by [`batchable`]) with `method` and calls `row(i, t, x, u)` for
/// every row [`fly`](super::fly) would record for flight `i` (time, state, commanded motor
/// speeds), in time order for each flight; flights of one group of lanes interleave. Returns
/// per flight whether it flew to the end: `false` where a state turned non-finite (where `fly`
/// returns a solver error); such a flight's rows stop before that state.
pub fn simulate_3d_batch(
    flights: &[Flight3d],
    method: &Method,
    row: impl FnMut(usize, f64, &[f64], &[f64; 4]),
) -> Result<Vec<bool>, BatchError> {
    simulate_3d_batch_in(Width::Auto, flights, method, row)
}

/// [`simulate_3d_batch`] with the instructions chosen by `width` (the results are the same
/// with every width).
pub fn simulate_3d_batch_in(
    width: Width,
    flights: &[Flight3d],
    method: &Method,
    row: impl FnMut(usize, f64, &[f64], &[f64; 4]),
) -> Result<Vec<bool>, BatchError> {
    simulate_3d_batch_with(width, flights, &mut [], method, row, |_, _, _, _| {})
}

/// Where a batch's streams go: `stream(i, name, t, values)` for each sample of flight `i`'s
/// stream `name` ("wind", a sensor's name, "estimate"), as [`fly_with`](super::fly_with)
/// records them.
pub type StreamSink<'a> = &'a mut dyn FnMut(usize, &'static str, f64, &[f64]);

/// [`simulate_3d_batch_in`] with each flight's [`Extras`] (`extras[i]` for `flights[i]`, or
/// none at all: an empty slice): flight `i`'s rows are bitwise what
/// [`fly_with`](super::fly_with) gives it with `extras[i]`, and its streams go to `stream`.
/// The flights' extras must share their structure: all with a wind or none, the same sensors
/// at the same rates, all with an estimator or none, the same feedback.
pub fn simulate_3d_batch_with(
    width: Width,
    flights: &[Flight3d],
    extras: &mut [Extras],
    method: &Method,
    row: impl FnMut(usize, f64, &[f64], &[f64; 4]),
    stream: impl FnMut(usize, &'static str, f64, &[f64]),
) -> Result<Vec<bool>, BatchError> {
    batch_lanes(width, flights, extras, method, &mut PerFlight(row), stream)
}

/// [`simulate_3d_batch_in`] with the rows handed over a group of lanes at a time
/// ([`LaneRows`]) rather than flight by flight: for consumers that reduce rows (metrics)
/// in lanes, without copying each lane's row out.
pub fn simulate_3d_batch_rows(
    width: Width,
    flights: &[Flight3d],
    method: &Method,
    rows: &mut impl LaneRows,
) -> Result<Vec<bool>, BatchError> {
    batch_lanes(width, flights, &mut [], method, rows, |_, _, _, _| {})
}

/// Where the rows of a group of flights flown side by side go, all lanes at once.
pub trait LaneRows {
    /// The row at time `t` of each of the flights `first..first + N`, one per lane: state
    /// `x`, commanded motor speeds `u`. `live[l]` says whether lane `l` holds a row
    /// [`fly`](super::fly) records (lanes past the last flight repeat it, and a flight's rows
    /// stop once its state is no longer finite); other lanes hold numbers to ignore. Rows come
    /// in time order for each group, and the groups one after another (`first` = 0, N, 2N, …).
    fn rows<const N: usize, const D: usize>(
        &mut self,
        first: usize,
        live: &[bool; N],
        t: f64,
        x: &[Lanes<N>; D],
        u: &[Lanes<N>; 4],
    );
}

/// A per-flight row callback `row(i, t, x, u)` as [`LaneRows`]: each live lane's row copied
/// out.
struct PerFlight<F>(F);

impl<F: FnMut(usize, f64, &[f64], &[f64; 4])> LaneRows for PerFlight<F> {
    #[inline(always)]
    fn rows<const N: usize, const D: usize>(
        &mut self,
        first: usize,
        live: &[bool; N],
        t: f64,
        x: &[Lanes<N>; D],
        u: &[Lanes<N>; 4],
    ) {
        for (lane, &l) in live.iter().enumerate() {
            if l {
                let mut row = [0.0; D];
                for (r, v) in row.iter_mut().zip(x) {
                    *r = v.0[lane];
                }
                let mut ul = [0.0; 4];
                for (r, v) in ul.iter_mut().zip(u) {
                    *r = v.0[lane];
                }
                (self.0)(first + lane, t, &row, &ul);
            }
        }
    }
}

/// How a group's rows leave the kernel: through one call that is never inlined, compiled
/// for the kernel's instructions (`I`). Inlined, a consumer's code (the sweep's metrics) made
/// the kernel function so large that LLVM left the controller's helpers out of line, compiled
/// for the baseline instructions (8 % more instructions per sweep); a closure around the call
/// would itself be compiled for the baseline instructions.
pub(crate) struct Rows<'r, R, I> {
    rows: &'r mut R,
    isa: std::marker::PhantomData<I>,
}

impl<'r, R: LaneRows, I> Rows<'r, R, I> {
    fn new(rows: &'r mut R) -> Self {
        Rows {
            rows,
            isa: std::marker::PhantomData,
        }
    }
}

/// The kernel's side of [`Rows`].
pub(crate) trait Handoff {
    /// [`LaneRows::rows`], out of line.
    fn hand<const N: usize, const D: usize>(
        &mut self,
        first: usize,
        live: &[bool; N],
        t: f64,
        x: &[Lanes<N>; D],
        u: &[Lanes<N>; 4],
    );
}

/// The target's baseline instructions.
pub(crate) struct Baseline;
/// AVX2 (the kernel runs it only where the CPU has it).
pub(crate) struct Avx2;
/// AVX-512F, DQ and VL (likewise).
pub(crate) struct Avx512;

/// [`Handoff`] for `Rows<_, $isa>`: the call out of line, compiled with `$features` (none:
/// the baseline).
macro_rules! handoff {
    ($isa:ty $(, $features:literal)?) => {
        impl<R: LaneRows> Handoff for Rows<'_, R, $isa> {
            #[inline(always)]
            fn hand<const N: usize, const D: usize>(
                &mut self,
                first: usize,
                live: &[bool; N],
                t: f64,
                x: &[Lanes<N>; D],
                u: &[Lanes<N>; 4],
            ) {
                #[inline(never)]
                #[allow(unsafe_code)]
                $(#[target_feature(enable = $features)])?
                unsafe fn out_of_line<R: LaneRows, const N: usize, const D: usize>(
                    rows: &mut R,
                    first: usize,
                    live: &[bool; N],
                    t: f64,
                    x: &[Lanes<N>; D],
                    u: &[Lanes<N>; 4],
                ) {
                    rows.rows(first, live, t, x, u)
                }
                // SAFETY: a `Rows<_, Avx2>` or `Rows<_, Avx512>` is made only where the CPU
                // was found to have those instructions (`Width::isa`); the baseline needs
                // nothing.
                #[allow(unsafe_code)]
                unsafe {
                    out_of_line(self.rows, first, live, t, x, u)
                }
            }
        }
    };
}
handoff!(Baseline);
#[cfg(target_arch = "x86_64")]
handoff!(Avx2, "avx2");
#[cfg(target_arch = "x86_64")]
handoff!(Avx512, "avx512f,avx512dq,avx512vl");

/// The batch runner behind the public entry points.
fn batch_lanes(
    width: Width,
    flights: &[Flight3d],
    extras: &mut [Extras],
    method: &Method,
    rows: &mut impl LaneRows,
    mut stream: impl FnMut(usize, &'static str, f64, &[f64]),
) -> Result<Vec<bool>, BatchError> {
    batchable(flights, method)?;
    if !extras.is_empty() {
        check_extras(flights, extras)?;
    }
    let mut ok = vec![true; flights.len()];
    let isa = width.isa();
    let (n, avx512, avx2) = (isa.lanes(), isa == Isa::Avx512, isa == Isa::Avx2);
    for (k, group) in flights.chunks(n).enumerate() {
        let first = k * n;
        let mut sink =
            |lane: usize, name: &'static str, t: f64, v: &[f64]| stream(first + lane, name, t, v);
        let ex: &mut [Extras] = if extras.is_empty() {
            &mut []
        } else {
            &mut extras[first..first + group.len()]
        };
        let done = &mut ok[first..first + group.len()];
        let mut g = Group {
            first,
            flights: group,
            extras: ex,
            sink: &mut sink,
        };
        #[cfg(target_arch = "x86_64")]
        if avx512 {
            // SAFETY: AVX-512F was detected on this CPU (`has_avx512`).
            #[allow(unsafe_code)]
            unsafe {
                group_avx512(&mut g, method, &mut Rows::<_, Avx512>::new(rows), done)
            };
            continue;
        }
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // SAFETY: AVX2 was detected on this CPU (`has_avx2`).
            #[allow(unsafe_code)]
            unsafe {
                group_avx2(&mut g, method, &mut Rows::<_, Avx2>::new(rows), done)
            };
            continue;
        }
        let _ = (avx512, avx2);
        fly_group::<4>(&mut g, method, &mut Rows::<_, Baseline>::new(rows), done);
    }
    Ok(ok)
}

/// Checks that every flight has extras and that they share their structure, and that each is
/// one `fly_with` would fly.
fn check_extras(flights: &[Flight3d], extras: &[Extras]) -> Result<(), BatchError> {
    if extras.len() != flights.len() {
        return Err(BatchError::ExtrasCount(extras.len(), flights.len()));
    }
    let shape = |e: &Extras| {
        (
            e.wind.is_some(),
            e.sensors
                .iter()
                .map(|s| (s.name(), s.rate_hz().to_bits()))
                .collect::<Vec<_>>(),
            e.estimator.is_some(),
            e.feedback,
        )
    };
    let first = shape(&extras[0]);
    for (i, (e, f)) in extras.iter().zip(flights).enumerate() {
        if shape(e) != first {
            return Err(BatchError::Differs(
                i + 1,
                "wind, sensors, estimator or feedback",
            ));
        }
        let mut probe = Trajectory::new("rk4", f.model.states().to_vec(), Vec::new());
        super::avionics(e, f.model.states(), &f.timing, &f.x0, &mut probe)
            .map_err(|err| BatchError::Invalid(i + 1, err))?;
    }
    Ok(())
}

/// One group of flights, their extras (none, or one per flight) and where their streams go.
pub(crate) struct Group<'a, 'b> {
    /// The index of the group's first flight.
    first: usize,
    flights: &'a [Flight3d],
    extras: &'a mut [Extras],
    sink: StreamSink<'b>,
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx512f,avx512dq,avx512vl")]
unsafe fn group_avx512<R: LaneRows>(
    g: &mut Group<'_, '_>,
    m: &Method,
    rows: &mut Rows<'_, R, Avx512>,
    ok: &mut [bool],
) {
    fly_group::<8>(g, m, rows, ok)
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx2")]
unsafe fn group_avx2<R: LaneRows>(
    g: &mut Group<'_, '_>,
    m: &Method,
    rows: &mut Rows<'_, R, Avx2>,
    ok: &mut [bool],
) {
    fly_group::<4>(g, m, rows, ok)
}

/// Lane `i` of each flight's value `f`; lanes past the group repeat its last flight.
#[inline(always)]
pub(crate) fn gather<const N: usize, S>(items: &[S], f: impl Fn(&S) -> f64) -> Lanes<N> {
    Lanes::from_fn(|i| f(&items[i.min(items.len() - 1)]))
}

/// Up to N flights, one per lane, with the state dimension fixed at compile time (so that
/// each loop over the state unrolls into whole-vector operations).
#[inline(always)]
fn fly_group<const N: usize>(
    g: &mut Group<'_, '_>,
    method: &Method,
    rows: &mut impl Handoff,
    ok: &mut [bool],
) {
    use crate::model::quad3d::{FULL_DIM, RIGID_DIM};
    if g.flights[0].model.motor_dynamics() {
        fly_lanes::<N, FULL_DIM>(g, method, rows, ok)
    } else {
        fly_lanes::<N, RIGID_DIM>(g, method, rows, ok)
    }
}

/// Up to N flights of state dimension D, one per lane.
#[inline(always)]
fn fly_lanes<const N: usize, const D: usize>(
    g: &mut Group<'_, '_>,
    method: &Method,
    rows: &mut impl Handoff,
    ok: &mut [bool],
) {
    let flights = g.flights;
    let count = flights.len();
    let plants: Vec<Plant<f64>> = flights.iter().map(|f| *f.model.plant()).collect();
    let ctrls: Vec<Se3<f64>> = flights.iter().map(|f| f.controller.se3()).collect();
    let plant: Plant<Lanes<N>> = plant_lanes(&plants, flights[0].ground == Ground::On);
    let ctrl: Se3<Lanes<N>> = Se3 {
        kp_pos: std::array::from_fn(|j| gather(&ctrls, |c| c.kp_pos[j])),
        kd_pos: std::array::from_fn(|j| gather(&ctrls, |c| c.kd_pos[j])),
        kp_att: gather(&ctrls, |c| c.kp_att),
        kd_att: gather(&ctrls, |c| c.kd_att),
        mass: gather(&ctrls, |c| c.mass),
        inertia: std::array::from_fn(|j| gather(&ctrls, |c| c.inertia[j])),
        g: gather(&ctrls, |c| c.g),
        inv_k_f: gather(&ctrls, |c| c.inv_k_f),
        to_thrusts: std::array::from_fn(|i| {
            std::array::from_fn(|j| gather(&ctrls, |c| c.to_thrusts[i][j]))
        }),
        omega_min: gather(&ctrls, |c| c.omega_min),
        omega_max: gather(&ctrls, |c| c.omega_max),
    };
    let mut x: [Lanes<N>; D] = std::array::from_fn(|j| gather(flights, |f| f.x0[j]));
    let same_reference = flights.iter().all(|f| f.reference == flights[0].reference);
    let bounds = flights[0].reference.boundaries();
    let Timing::Periodic { rate_hz } = flights[0].timing else {
        unreachable!("batchable() admits periodic controllers only")
    };
    let (h_max, euler) = match method {
        Method::Euler { dt } => (*dt, true),
        Method::Rk4 { dt } => (*dt, false),
        Method::Ode45(_) => unreachable!("batchable() admits fixed steps only"),
    };
    // The targets of all lanes at time t of segment seg (one evaluation when the flights
    // share their reference).
    let targets = |seg: usize, t: f64| -> Target<Lanes<N>> {
        let mut fl = [crate::control::FlatOutput::default(); N];
        let mut sc = [(0.0, 0.0); N];
        let m = if same_reference { 1 } else { count };
        for lane in 0..m {
            fl[lane] = flights[lane].reference.target(seg, t);
            sc[lane] = fl[lane].yaw.sin_cos();
        }
        let fl = &fl[..m];
        let sc = &sc[..m];
        Target {
            pos: std::array::from_fn(|j| gather(fl, |r| r.pos[j])),
            vel: std::array::from_fn(|j| gather(fl, |r| r.vel[j])),
            acc: std::array::from_fn(|j| gather(fl, |r| r.acc[j])),
            yaw_cos: gather(sc, |v| v.1),
            yaw_sin: gather(sc, |v| v.0),
            yaw_rate: gather(fl, |r| r.yaw_rate),
        }
    };
    let mut live = [false; N];
    live[..count].fill(true);
    let first = g.first;
    let mut work = Rk4Work::new();
    // Each lane's wind, held through the tick (zero without one).
    let mut wind = [Lanes::<N>::splat(0.0); 3];
    let mut av = LaneAvionics::<N, D>::new(g, &x);
    let nseg = bounds.len() - 1;
    for seg in 0..nseg {
        let (start, end) = (bounds[seg], bounds[seg + 1]);
        let ticks = euler_steps(end - start, 1.0 / rate_hz);
        let dt = (end - start) / ticks as f64;
        let waypoints = matches!(flights[0].reference, Reference::Waypoints(_)) && same_reference;
        let mut target = targets(seg, start);
        let mut t = start;
        for k in 0..ticks {
            if k > 0 && !waypoints {
                target = targets(seg, t);
            }
            let u = if let Some(a) = av.as_mut() {
                a.tick(g, &plant, &ctrl, &target, &live, t, &x, &mut wind);
                let obs = if a.on_estimate { &a.est } else { &x };
                let u = command(&ctrl, obs, &target).omega;
                a.held = Some(u);
                u
            } else {
                command(&ctrl, &x, &target).omega
            };
            // Every tick is a row (as in `fly`).
            rows.hand(first, &live, t, &x, &u);
            let t1 = if k + 1 == ticks {
                end
            } else {
                start + (k + 1) as f64 * dt
            };
            let steps = euler_steps(t1 - t, h_max);
            let h = (t1 - t) / steps as f64;
            for _ in 0..steps {
                if euler {
                    euler_step(&plant, &mut x, &u, &wind, h, &mut work);
                } else {
                    rk4_step(&plant, &mut x, &u, &wind, h, &mut work);
                }
                project(&plant, &mut x);
            }
            // A flight whose state is no longer finite has failed (its derivative was not).
            if let Some(bad) = non_finite(&x) {
                for lane in 0..count {
                    if live[lane] && bad.get(lane) {
                        live[lane] = false;
                        ok[lane] = false;
                    }
                }
            }
            t = t1;
        }
        if seg + 1 == nseg {
            let target = targets(seg, end);
            // The last row's command from the true state, as in `fly_with`.
            let u = command(&ctrl, &x, &target).omega;
            rows.hand(first, &live, end, &x, &u);
        }
    }
}

/// The lanes in which some element of `x` is infinite or NaN, or `None` where every lane is
/// finite. Vector arithmetic rather than a test per value: v − v is 0 for a finite v and NaN
/// for an infinite or NaN one, so the sum of those differences is NaN exactly in the lanes to
/// flag (the sum of zeros is 0; NaN + anything is NaN), and the sum of the lanes is NaN
/// exactly when some lane is: one scalar test in the common case.
#[inline(always)]
pub(crate) fn non_finite<const N: usize, const D: usize>(
    x: &[Lanes<N>; D],
) -> Option<crate::lanes::LaneMask<N>> {
    let mut acc = Lanes::<N>::splat(0.0);
    for v in x {
        // Deliberately v − v: 0 exactly where v is finite (clippy sees only equal operands).
        #[allow(clippy::eq_op)]
        let d = *v - *v;
        acc = acc + d;
    }
    if !acc.0.iter().fold(0.0, |s, &v| s + v).is_nan() {
        return None;
    }
    Some(crate::lanes::LaneMask::from_bools(acc.0.map(f64::is_nan)))
}

/// The extras of a group in lanes: per-lane winds, sensors and estimators (scalar, lane by
/// lane), the estimate as lanes for the controller. The work of a tick is `fly_with`'s
/// (`tick_avionics`), lane by lane.
struct LaneAvionics<const N: usize, const D: usize> {
    /// Ticks between samples of each sensor (shared by the lanes).
    every: Vec<u64>,
    /// Ticks flown.
    tick: u64,
    /// The command held until this tick (`None` before the first).
    held: Option<[Lanes<N>; 4]>,
    /// The time of each lane's last IMU sample.
    last_imu: [Option<f64>; N],
    /// The estimate as a state (the true state with position, velocity, attitude and rates
    /// replaced).
    est: [Lanes<N>; D],
    /// Whether the controller reads the estimate.
    on_estimate: bool,
    /// Whether the estimate stream records the NEES.
    nees: bool,
    /// A sample's values (no allocation per tick).
    buf: Vec<f64>,
}

impl<const N: usize, const D: usize> LaneAvionics<N, D> {
    /// `None` for a group without extras.
    fn new(g: &mut Group<'_, '_>, x: &[Lanes<N>; D]) -> Option<Self> {
        let e0 = g.extras.first()?;
        let Timing::Periodic { rate_hz } = g.flights[0].timing else {
            return None;
        };
        let every = e0
            .sensors
            .iter()
            .map(|s| (rate_hz / s.rate_hz()).round() as u64)
            .collect();
        let nees = e0
            .estimator
            .as_ref()
            .is_some_and(|e| e.nees(&g.flights[0].x0).is_some());
        let on_estimate = e0.feedback == super::Feedback::Estimate;
        for (e, f) in g.extras.iter_mut().zip(g.flights) {
            if let Some(est) = e.estimator.as_mut() {
                est.reset(f.reference.boundaries()[0], &f.x0);
            }
        }
        Some(LaneAvionics {
            every,
            tick: 0,
            held: None,
            last_imu: [None; N],
            est: *x,
            on_estimate,
            nees,
            buf: Vec::with_capacity(32),
        })
    }

    /// The extras' work at the tick at `t` with true state `x`: the winds (into `wind`), the
    /// sensors due, the estimators, the estimate (into `self.est`).
    // Lanes index several arrays at once.
    #[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
    #[inline(never)]
    fn tick(
        &mut self,
        g: &mut Group<'_, '_>,
        plant: &Plant<Lanes<N>>,
        ctrl: &Se3<Lanes<N>>,
        target: &Target<Lanes<N>>,
        live: &[bool; N],
        t: f64,
        x: &[Lanes<N>; D],
        wind: &mut [Lanes<N>; 3],
    ) {
        let count = g.flights.len();
        let row = |lane: usize| -> [f64; D] { std::array::from_fn(|j| x[j].0[lane]) };
        if g.extras[0].wind.is_some() {
            for lane in 0..count {
                if !live[lane] {
                    continue;
                }
                let pos = [x[0].0[lane], x[1].0[lane], x[2].0[lane]];
                let w = g.extras[lane]
                    .wind
                    .as_mut()
                    .map_or([0.0; 3], |w| w.sample(t, pos));
                for j in 0..3 {
                    wind[j].0[lane] = w[j];
                }
                (g.sink)(lane, "wind", t, &w);
            }
        }
        let tick = self.tick;
        self.tick += 1;
        if self.every.iter().any(|e| tick.is_multiple_of(*e)) {
            // The acceleration under the command held until this tick (at the first, the
            // first command from the true state), with the ground's rule.
            let u = self.held.unwrap_or_else(|| command(ctrl, x, target).omega);
            let mut dx = [Lanes::<N>::splat(0.0); D];
            deriv(plant, x, &u, wind, &mut dx);
            let v0 = crate::model::quad3d::VEL.start;
            for lane in 0..count {
                if !live[lane] {
                    continue;
                }
                let xl = row(lane);
                let truth = Truth {
                    t,
                    x: &xl,
                    accel: [dx[v0].0[lane], dx[v0 + 1].0[lane], dx[v0 + 2].0[lane]],
                    g: g.extras[lane].g,
                };
                let (buf, sink) = (&mut self.buf, &mut g.sink);
                super::extras::measure_due(
                    &mut g.extras[lane],
                    &self.every,
                    tick,
                    &truth,
                    &mut self.last_imu[lane],
                    |_, name, m| {
                        buf.clear();
                        m.values(buf);
                        sink(lane, name, t, buf);
                    },
                );
            }
        }
        if g.extras[0].estimator.is_some() {
            self.est = *x;
            let (p, v, q, r) = (
                crate::model::quad3d::POS.start,
                crate::model::quad3d::VEL.start,
                QUAT.start,
                crate::model::quad3d::RATES.start,
            );
            for lane in 0..count {
                let Some(est) = g.extras[lane].estimator.as_ref() else {
                    continue;
                };
                let e = est.estimate();
                for j in 0..3 {
                    self.est[p + j].0[lane] = e.pos[j];
                    self.est[v + j].0[lane] = e.vel[j];
                    self.est[r + j].0[lane] = e.rates[j];
                }
                for j in 0..4 {
                    self.est[q + j].0[lane] = e.quat[j];
                }
                if live[lane] {
                    self.buf.clear();
                    let est_row = &self.est;
                    self.buf
                        .extend((0..crate::model::quad3d::RIGID_DIM).map(|j| est_row[j].0[lane]));
                    if self.nees {
                        let xl = row(lane);
                        self.buf.push(est.nees(&xl).map_or(f64::NAN, |v| v.0));
                    }
                    (g.sink)(lane, "estimate", t, &self.buf);
                }
            }
            // Lanes past the group repeat the last flight's estimate.
            for j in 0..D {
                for lane in count..N {
                    self.est[j].0[lane] = self.est[j].0[count - 1];
                }
            }
        }
    }
}

/// The 3D model's numbers of `plants`, one per lane (lanes past them repeat the last), with
/// the ground's contact rule inside the right-hand side where `ground` is set (`fly` applies
/// the same rule around the model's free-flight derivative). The structure flags (motor lag,
/// drag, aerodynamics, ground effect) are the first plant's.
#[inline(always)]
pub(crate) fn plant_lanes<const N: usize>(plants: &[Plant<f64>], ground: bool) -> Plant<Lanes<N>> {
    let p0 = plants[0];
    Plant {
        inv_mass: gather(plants, |p| p.inv_mass),
        inertia: std::array::from_fn(|j| gather(plants, |p| p.inertia[j])),
        inv_inertia: std::array::from_fn(|j| gather(plants, |p| p.inv_inertia[j])),
        g: gather(plants, |p| p.g),
        k_f: gather(plants, |p| p.k_f),
        k_m: gather(plants, |p| p.k_m),
        rotors: std::array::from_fn(|i| {
            std::array::from_fn(|j| gather(plants, |p| p.rotors[i][j]))
        }),
        inv_tau_m: gather(plants, |p| p.inv_tau_m),
        omega_min: gather(plants, |p| p.omega_min),
        omega_max: gather(plants, |p| p.omega_max),
        drag: std::array::from_fn(|j| gather(plants, |p| p.drag[j])),
        c_d: std::array::from_fn(|j| gather(plants, |p| p.c_d[j])),
        k_d: gather(plants, |p| p.k_d),
        k_z: gather(plants, |p| p.k_z),
        k_h: gather(plants, |p| p.k_h),
        k_flap: gather(plants, |p| p.k_flap),
        ge_k: gather(plants, |p| p.ge_k),
        ge_z_min: gather(plants, |p| p.ge_z_min),
        motor_lag: p0.motor_lag,
        drag_on: p0.drag_on,
        aero_on: p0.aero_on,
        ground_effect: p0.ground_effect,
        ground,
    }
}

/// The stages and the intermediate state of one RK4 step in lanes (forward Euler uses the
/// first stage only).
pub(crate) struct Rk4Work<const N: usize, const D: usize> {
    k: [[Lanes<N>; D]; 4],
    ys: [Lanes<N>; D],
}

impl<const N: usize, const D: usize> Rk4Work<N, D> {
    /// Zeroed buffers.
    #[inline(always)]
    pub(crate) fn new() -> Self {
        let zero = [Lanes::<N>::splat(0.0); D];
        Rk4Work {
            k: [zero; 4],
            ys: zero,
        }
    }
}

/// y = x + a·k, element by element (`k·a` is `a·k` bit for bit: IEEE multiplication
/// commutes). A loop over whole lanes: each element is one vector operation.
#[inline(always)]
fn axpy<const N: usize, const D: usize>(
    y: &mut [Lanes<N>; D],
    x: &[Lanes<N>; D],
    a: f64,
    k: &[Lanes<N>; D],
) {
    if N <= 4 {
        for i in 0..D {
            y[i] = x[i] + k[i] * a;
        }
    } else {
        let (x, k) = (flat(x), flat(k));
        for (i, yi) in flat_mut(y).iter_mut().enumerate() {
            *yi = x[i] + k[i] * a;
        }
    }
}

// (Functions, not closures: a closure would be compiled without the caller's target features.)
#[inline(always)]
fn rhs<const N: usize, const D: usize>(
    p: &Plant<Lanes<N>>,
    s: &[Lanes<N>; D],
    u: &[Lanes<N>; 4],
    wind: &[Lanes<N>; 3],
    ds: &mut [Lanes<N>; D],
) {
    deriv(p, s, u, wind, ds);
}

/// One forward-Euler step of size `h` of the plant `p` under the held command `u` and wind
/// `wind` [m/s, world frame], in place: the arithmetic of `quadsim_ode::euler_step`, lane by
/// lane.
#[inline(always)]
pub(crate) fn euler_step<const N: usize, const D: usize>(
    p: &Plant<Lanes<N>>,
    x: &mut [Lanes<N>; D],
    u: &[Lanes<N>; 4],
    wind: &[Lanes<N>; 3],
    h: f64,
    w: &mut Rk4Work<N, D>,
) {
    let k1 = &mut w.k[0];
    rhs(p, x, u, wind, k1);
    if N <= 4 {
        for i in 0..D {
            x[i] = x[i] + k1[i] * h;
        }
    } else {
        for (xi, ki) in flat_mut(x).iter_mut().zip(flat(k1)) {
            *xi += ki * h;
        }
    }
}

/// One classical RK4 step of size `h` of the plant `p` under the held command `u` and wind
/// `wind` [m/s, world frame, held through the step], in place: the arithmetic of
/// `quadsim_ode::rk4_step`, lane by lane.
#[inline(always)]
pub(crate) fn rk4_step<const N: usize, const D: usize>(
    p: &Plant<Lanes<N>>,
    x: &mut [Lanes<N>; D],
    u: &[Lanes<N>; 4],
    wind: &[Lanes<N>; 3],
    h: f64,
    w: &mut Rk4Work<N, D>,
) {
    let [k1, k2, k3, k4] = &mut w.k;
    let ys = &mut w.ys;
    let half = 0.5 * h;
    rhs(p, x, u, wind, k1);
    axpy(ys, x, half, k1);
    rhs(p, ys, u, wind, k2);
    axpy(ys, x, half, k2);
    rhs(p, ys, u, wind, k3);
    axpy(ys, x, h, k3);
    rhs(p, ys, u, wind, k4);
    let sixth = h / 6.0;
    // x + (h/6)·(k1 + 2·(k2 + k3) + k4), the operations of `quadsim_ode::rk4_step` in its
    // order (products with a scalar commute bit for bit).
    if N <= 4 {
        for i in 0..D {
            x[i] = x[i] + (k1[i] + (k2[i] + k3[i]) * 2.0 + k4[i]) * sixth;
        }
    } else {
        let (a, b, c, d) = (flat(k1), flat(k2), flat(k3), flat(k4));
        for (i, xi) in flat_mut(x).iter_mut().enumerate() {
            *xi += (a[i] + (b[i] + c[i]) * 2.0 + d[i]) * sixth;
        }
    }
}

/// The projection of fixed-step methods, `fly`'s: a state below the ground (with the plant's
/// ground on) is put on it with its velocities and rates stopped, then the quaternion is
/// normalised.
#[inline(always)]
pub(crate) fn project<const N: usize, const D: usize>(p: &Plant<Lanes<N>>, x: &mut [Lanes<N>; D]) {
    let zero = Lanes::<N>::splat(0.0);
    if p.ground {
        let below = zero.gt(x[CONTACT.z]);
        if <Lanes<N> as Real>::any(below) {
            for &i in std::iter::once(&CONTACT.z).chain(CONTACT.stop) {
                x[i] = Real::select(below, zero, x[i]);
            }
        }
    }
    normalize(&mut x[QUAT]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::quad3d::FULL_DIM;
    use crate::model::{Layout, Vehicle};

    #[test]
    fn non_finite_flags_exactly_the_lanes_with_an_infinite_or_nan_value() {
        // Against f64::is_finite, value by value: extreme finite values (the largest, the
        // smallest subnormal, −0) are finite; +∞, −∞ and NaN anywhere flag their lane only.
        let specials = [
            f64::MAX,
            -f64::MAX,
            5e-324,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            1.0,
        ];
        let mut seed = 0x9e37_79b9_u64;
        for case in 0..200 {
            let x: [Lanes<4>; 17] = std::array::from_fn(|_| {
                Lanes::from_fn(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    // Mostly finite values, so that many cases have no bad lane at all.
                    let pick = (seed >> 33) as usize % 64;
                    specials.get(pick).copied().unwrap_or(pick as f64 - 30.0)
                })
            });
            let want: [bool; 4] = std::array::from_fn(|l| x.iter().any(|v| !v.0[l].is_finite()));
            let got = non_finite(&x);
            match got {
                None => assert_eq!(want, [false; 4], "case {case}"),
                Some(m) => {
                    assert!(want.contains(&true), "case {case}");
                    for (l, &w) in want.iter().enumerate() {
                        assert_eq!(m.get(l), w, "case {case}, lane {l}");
                    }
                }
            }
        }
    }

    #[test]
    fn lane_steps_pass_each_lane_s_wind_to_every_stage() {
        // Each lane's RK4 (and Euler) step in its own wind is, bit for bit, the one-flight
        // step (`quadsim_ode::rk4_step`) of `deriv_wind` in that wind: a stage that missed the
        // wind, or a lane that took another's, would differ.
        let v = Vehicle::hummingbird();
        let m = Quad3d::new(&v, 9.81, Layout::X, true)
            .with_aero(true)
            .with_drag([0.01, 0.02, 0.03]);
        let plant: Plant<Lanes<4>> = plant_lanes(&[*m.plant(); 4], false);
        let winds = [
            [3.0, -1.0, 0.5],
            [0.0; 3],
            [-2.0, 4.0, 0.0],
            [1.0, 1.0, -1.0],
        ];
        let mut x0 = m.rest_state([0.0, 0.0, 2.0], 470.0);
        x0[3..6].copy_from_slice(&[2.0, -1.0, 0.5]);
        x0[6..10].copy_from_slice(&[0.99, 0.1, -0.05, 0.07]);
        x0[10..13].copy_from_slice(&[0.3, -0.2, 0.5]);
        let cmd = [480.0, 475.0, 478.0, 481.0];
        let h = 0.01;
        let wind: [Lanes<4>; 3] = std::array::from_fn(|j| Lanes::from_fn(|l| winds[l][j]));
        let u = cmd.map(Lanes::<4>::splat);
        for euler in [false, true] {
            let mut x: [Lanes<4>; FULL_DIM] = std::array::from_fn(|j| Lanes::splat(x0[j]));
            let mut work = Rk4Work::new();
            if euler {
                euler_step(&plant, &mut x, &u, &wind, h, &mut work);
            } else {
                rk4_step(&plant, &mut x, &u, &wind, h, &mut work);
            }
            for (l, w) in winds.iter().enumerate() {
                let f = |t: f64, y: &[f64], d: &mut [f64]| m.deriv_wind(t, y, &cmd, w, d);
                let mut y = x0.clone();
                if euler {
                    let mut d = vec![0.0; FULL_DIM];
                    f(0.0, &y, &mut d);
                    for (yi, di) in y.iter_mut().zip(&d) {
                        *yi += h * di;
                    }
                } else {
                    let mut buf = vec![0.0; 5 * FULL_DIM];
                    quadsim_ode::rk4_step(&f, 0.0, h, &mut y, &mut buf).unwrap();
                }
                let got: Vec<u64> = x.iter().map(|v| v.0[l].to_bits()).collect();
                let want: Vec<u64> = y.iter().map(|v| v.to_bits()).collect();
                assert_eq!(got, want, "lane {l}, euler {euler}");
            }
            // The winds matter: lanes 0 and 1 (same state, different winds) differ.
            assert_ne!(x[3].0[0], x[3].0[1]);
        }
    }
}
