//! Simulation: a [`Flight`] — a model, a controller, a reference, the ground and an initial
//! state — becomes a [`Trajectory`], by one flight loop ([`fly`]) for every model, controller
//! and method.
//!
//! The reference's segments are integrated one after the other, so every reference change falls
//! exactly on a segment boundary for every method; the segments' outputs are joined without
//! repeating the boundary row. The controller runs inside the right-hand side
//! ([`Timing::Continuous`]: its own states are states of the ODE) or at a fixed rate
//! ([`Timing::Periodic`]: the command is computed at each tick from the state at the tick and
//! held until the next, the controller's states advance by their rate times the tick, and the
//! plant is integrated tick by tick, fixed steps in place; every tick is a row, and the end). With the ground on, ode45 locates
//! touchdown and lift-off as events (the vehicle never goes below z = 0 and rests exactly),
//! fixed-step methods project after each step; landings are inelastic stops.
//!
//! [`batch`] flies many closed-loop 3D flights side by side in SIMD lanes, bitwise the rows
//! [`fly`] gives each. [`vector`] steps many 3D quadrotors one action period at a time under
//! inner loops, in SIMD lanes, for a reinforcement-learning vector environment, bitwise what
//! [`fly`] computes for each.

pub mod batch;
pub mod extras;
mod integrate;
pub mod vector;

pub use extras::{Extras, Feedback};

use quadsim_ode::{FixedMethod, FixedStepper, Ode45Options, OdeError, Stepper};

use crate::control::{Controller, Observation, Timing};
use crate::model::{quad3d, Column, Dynamics, Ground};
use crate::reference::{MissionError, Reference};
use crate::sensors::Truth;
use crate::trajectory::{Stream, Trajectory};
use integrate::{integrate, join};

/// How to integrate.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// Forward Euler with step δ ≤ `dt` [s]: each segment of duration d takes
    /// N = d/dt steps (rounded up when d is not a whole multiple of dt), δ = d/N.
    Euler {
        /// Largest step [s].
        dt: f64,
    },
    /// Classical RK4 with step δ ≤ `dt` [s], on the same grid as `Euler`.
    Rk4 {
        /// Largest step [s].
        dt: f64,
    },
    /// MATLAB's ode45 with these options, restarted at every segment boundary.
    Ode45(Ode45Options),
}

impl Method {
    /// Checks a fixed step.
    pub fn validate(&self) -> Result<(), SimError> {
        match self {
            Method::Euler { dt } | Method::Rk4 { dt } if !(dt.is_finite() && *dt > 0.0) => {
                Err(SimError::EulerStep(*dt))
            }
            _ => Ok(()),
        }
    }

    /// The legend label for a run that took `fixed_steps` fixed steps in all.
    pub fn label(&self, fixed_steps: usize) -> String {
        match self {
            Method::Euler { .. } => format!("Forward Euler (N = {fixed_steps})"),
            Method::Rk4 { .. } => format!("RK4 (N = {fixed_steps})"),
            Method::Ode45(_) => "ode45".to_string(),
        }
    }

    /// The largest step and the method, for Euler and RK4; `None` for ode45.
    pub fn fixed(&self) -> Option<(f64, FixedMethod)> {
        match self {
            Method::Euler { dt } => Some((*dt, FixedMethod::Euler)),
            Method::Rk4 { dt } => Some((*dt, FixedMethod::Rk4)),
            Method::Ode45(_) => None,
        }
    }

    /// Short key for file names: "euler", "rk4" or "ode45".
    pub fn key(&self) -> &'static str {
        match self {
            Method::Euler { .. } => "euler",
            Method::Rk4 { .. } => "rk4",
            Method::Ode45(_) => "ode45",
        }
    }
}

/// What the controller sees at time `t` in `segment` of state `y` (the plant's `n` components,
/// then the controller's).
#[inline(always)]
fn observe<'a>(
    reference: &Reference,
    segment: usize,
    n: usize,
    t: f64,
    y: &'a [f64],
) -> Observation<'a> {
    let (x, state) = y.split_at(n);
    Observation {
        t,
        segment,
        x,
        state,
        target: reference.target(segment, t),
    }
}

/// Everything that defines a flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight<D, C> {
    /// The plant.
    pub model: D,
    /// The controller (an [`crate::control::OpenLoop`] for open-loop flights).
    pub controller: C,
    /// When the controller runs.
    pub timing: Timing,
    /// What the controller is given, and the segment times.
    pub reference: Reference,
    /// Whether a ground at z = 0 stops the vehicle.
    pub ground: Ground,
    /// Initial state, in the model's order.
    pub x0: Vec<f64>,
}

/// Peak memory a run takes per stored value [bytes]: the trajectory, its CSV text, MAT-file and
/// figure series together (measured 48–60 on 10^6-row runs of the 1D and the 3D model).
pub const BYTES_PER_VALUE: u64 = 64;

/// How much one flight may store.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    /// Memory for the trajectory and the outputs made from it [bytes] (default 4 GiB).
    pub memory: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { memory: 4 << 30 }
    }
}

impl Limits {
    /// The most rows of `values` numbers each (time, state, recorded inputs) a flight may store.
    pub fn max_rows(&self, values: usize) -> usize {
        let rows = self.memory / (BYTES_PER_VALUE * values.max(1) as u64);
        usize::try_from(rows).unwrap_or(usize::MAX)
    }
}

/// Rows stored by a flight over `bounds` with `timing` and `method`, where that is known before
/// it flies: one per tick and the end at a fixed rate, one per step and the end with fixed steps
/// inside the ODE; `None` for ode45 inside the ODE (its steps are known only once taken).
pub fn rows_needed(bounds: &[f64], timing: &Timing, method: &Method) -> Option<usize> {
    let per = match (timing, method.fixed()) {
        (Timing::Periodic { rate_hz }, _) => 1.0 / rate_hz,
        (Timing::Continuous, Some((dt, _))) => dt,
        (Timing::Continuous, None) => return None,
    };
    bounds.windows(2).try_fold(1usize, |n, w| {
        n.checked_add(euler_steps_checked(w[1] - w[0], per)?)
    })
}

/// [`euler_steps`], `None` where the count does not fit a `usize`.
fn euler_steps_checked(d: f64, dt: f64) -> Option<usize> {
    let r = d / dt;
    (r.is_finite() && r < usize::MAX as f64 / 2.0).then(|| euler_steps(d, dt))
}

/// `method` with ode45's steps per call capped so that one call's rows (refine per step and the
/// first) stay within `rows`, and whether the cap is ours (below the method's own).
fn capped(method: &Method, rows: usize) -> (Method, bool) {
    match method {
        Method::Ode45(o) => {
            let cap = rows.saturating_sub(1) / o.refine.max(1);
            let ours = o.max_steps.is_none_or(|m| cap < m);
            let mut o = o.clone();
            if ours {
                o.max_steps = Some(cap);
            }
            (Method::Ode45(o), ours)
        }
        m => (m.clone(), false),
    }
}

/// Flies `flight` with `method` within the default [`Limits`]. The trajectory's state columns
/// are the model's, its inputs the values the controller records.
pub fn fly<D, C>(flight: &Flight<D, C>, method: &Method) -> Result<Trajectory, SimError>
where
    D: Dynamics,
    C: Controller<Input = D::Input>,
{
    fly_within(flight, method, &Limits::default())
}

/// Flies `flight` with `method`, storing no more than `limits` allow: a flight whose rows are
/// known beforehand ([`rows_needed`]) is refused before it starts, an ode45 flight as soon as it
/// would pass the limit ([`SimError::TooManyRows`]).
pub fn fly_within<D, C>(
    flight: &Flight<D, C>,
    method: &Method,
    limits: &Limits,
) -> Result<Trajectory, SimError>
where
    D: Dynamics,
    C: Controller<Input = D::Input>,
{
    fly_with(flight, method, limits, &mut Extras::none())
}

/// The avionics of a flight with [`Extras`] at a fixed rate: which sensors sample at which
/// ticks, the streams they fill, the estimator's last IMU time.
pub(crate) struct Avionics {
    /// Ticks between samples of each sensor.
    every: Vec<u64>,
    /// Index of each sensor's stream in the trajectory.
    stream: Vec<usize>,
    /// Index of the wind's and the estimate's streams.
    wind: Option<usize>,
    estimate: Option<usize>,
    /// Whether the estimate stream records the NEES.
    nees: bool,
    /// Time of the last IMU sample.
    last_imu: Option<f64>,
    /// Ticks flown.
    tick: u64,
}

/// Checks `extras` against the flight and sets up their streams in `traj`.
pub(crate) fn avionics(
    extras: &Extras,
    states: &[Column],
    timing: &Timing,
    x0: &[f64],
    traj: &mut Trajectory,
) -> Result<Avionics, SimError> {
    let Timing::Periodic { rate_hz } = *timing else {
        return Err(SimError::ExtrasNeedRate);
    };
    let needs_3d = !extras.sensors.is_empty() || extras.estimator.is_some();
    if needs_3d
        && (states.len() < quad3d::RIGID_DIM
            || states[..quad3d::RIGID_DIM] != quad3d::COLUMNS[..quad3d::RIGID_DIM])
    {
        return Err(SimError::ExtrasNeed3d);
    }
    if extras.feedback == Feedback::Estimate && extras.estimator.is_none() {
        return Err(SimError::NoEstimator);
    }
    if extras.estimator.is_some() && !extras.sensors.iter().any(|s| s.name() == "imu") {
        return Err(SimError::EstimatorNeedsImu);
    }
    let mut every = Vec::new();
    let mut stream = Vec::new();
    for s in &extras.sensors {
        let r = s.rate_hz();
        let k = rate_hz / r;
        let n = k.round();
        if !(r.is_finite() && r > 0.0 && n >= 1.0 && (k - n).abs() <= 1e-9 * k) {
            return Err(SimError::SensorRate {
                sensor: s.name(),
                rate_hz: r,
                controller_hz: rate_hz,
            });
        }
        every.push(n as u64);
        stream.push(traj.streams.len());
        traj.streams
            .push(Stream::new(s.name(), s.columns().to_vec()));
    }
    let wind = extras.wind.as_ref().map(|_| {
        traj.streams
            .push(Stream::new("wind", extras::WIND_COLUMNS.to_vec()));
        traj.streams.len() - 1
    });
    let nees = extras
        .estimator
        .as_ref()
        .is_some_and(|e| e.nees(x0).is_some());
    let estimate = extras.estimator.as_ref().map(|_| {
        let mut columns = extras::ESTIMATE_COLUMNS.to_vec();
        if nees {
            columns.push(extras::NEES_COLUMN);
        }
        traj.streams.push(Stream::new("estimate", columns));
        traj.streams.len() - 1
    });
    Ok(Avionics {
        every,
        stream,
        wind,
        estimate,
        nees,
        last_imu: None,
        tick: 0,
    })
}

/// [`fly_within`] with `extras`: the flight in a wind, with sensors and an estimator, the
/// controller on the true state or the estimate (the order of the work at each tick:
/// [`extras`]). `extras` are used up (a wind's and a sensor's random state advance): give
/// every flight its own. With [`Extras::none`] this is [`fly_within`]. Extras need a
/// controller at a fixed rate; sensors and estimators the 3D model.
pub fn fly_with<D, C>(
    flight: &Flight<D, C>,
    method: &Method,
    limits: &Limits,
    extras: &mut Extras,
) -> Result<Trajectory, SimError>
where
    D: Dynamics,
    C: Controller<Input = D::Input>,
{
    let Flight {
        model,
        controller,
        timing,
        reference,
        ground,
        x0,
    } = flight;
    reference.validate()?;
    method.validate()?;
    check_x0(model.states(), x0)?;
    check_timing(timing)?;
    if controller.discrete() && *timing == Timing::Continuous {
        return Err(SimError::DiscreteContinuous);
    }
    let contact = match ground {
        Ground::Off => None,
        Ground::On => Some(model.contact().ok_or(SimError::NoContact)?),
    };
    let n = model.dim();
    let mut traj = Trajectory::new(
        method.key(),
        model.states().to_vec(),
        controller.recorded().to_vec(),
    );
    let mut av = if extras.is_none() {
        None
    } else {
        Some(avionics(extras, model.states(), timing, x0, &mut traj)?)
    };
    if let Some(e) = extras.estimator.as_mut() {
        e.reset(reference.boundaries()[0], x0);
    }
    // The plant's state, then the controller's.
    let mut s = vec![0.0; n + controller.states()];
    s[..n].copy_from_slice(x0);
    let mut rate = vec![0.0; controller.states()];
    let mut work = vec![0.0; 5 * n];
    let project = |y: &mut [f64]| {
        if let Some(c) = contact {
            if y[c.z] < 0.0 {
                c.stop(y);
            }
        }
        model.project(&mut y[..n]);
    };
    let mut fixed_total = 0;
    // The command held until the current tick (extras only), the estimate as a state, and a
    // derivative's buffer.
    let mut held: Option<D::Input> = None;
    let mut est_x = vec![0.0; n + controller.states()];
    let mut dx_work = vec![0.0; n];
    let bounds = reference.boundaries();
    let nseg = bounds.len() - 1;
    // Streams count as if every tick carried a sample of each (an upper bound).
    let stream_values: usize = traj.streams.iter().map(|s| 1 + s.columns.len()).sum();
    let max_rows = limits.max_rows(1 + n + controller.recorded().len() + stream_values);
    let too_many = |needed: Option<usize>| SimError::TooManyRows {
        needed,
        limit: max_rows,
        memory: limits.memory,
    };
    // Fixed steps inside the ODE and every fixed-rate flight: the rows are known now.
    if !matches!((timing, method.fixed()), (Timing::Continuous, None)) {
        match rows_needed(&bounds, timing, method) {
            Some(r) if r <= max_rows => {}
            r => return Err(too_many(r)),
        }
    }
    // ode45 at a fixed rate: one tick's solution is transient, but no larger than the limit.
    let (tick_method, _) = capped(method, max_rows);
    for seg in 0..nseg {
        let (start, end) = (bounds[seg], bounds[seg + 1]);
        let fail = |cause| SimError::Solver {
            segment: seg + 1,
            mode: controller.describe(seg, &reference.target(seg, start)),
            cause,
        };
        // The row of `obs`, whose command was `u`.
        let push = |traj: &mut Trajectory, obs: &Observation<'_>, u: &D::Input| {
            traj.t.push(obs.t);
            traj.x.extend_from_slice(obs.x);
            controller.record(obs, u, &mut traj.u);
        };
        match *timing {
            Timing::Continuous => {
                let free = |t: f64, y: &[f64], dy: &mut [f64]| {
                    let obs = observe(reference, seg, n, t, y);
                    let (dx, dxc) = dy.split_at_mut(n);
                    let u = controller.command(&obs, dxc);
                    model.deriv(t, obs.x, &u, dx);
                };
                let sys = |t: f64, y: &[f64], dy: &mut [f64]| {
                    free(t, y, dy);
                    if let Some(c) = contact {
                        c.apply(y, dy);
                    }
                };
                let remaining = max_rows.saturating_sub(traj.len()) + 1;
                let (seg_method, ours) = capped(method, remaining);
                let pieces = integrate(
                    &sys,
                    &free,
                    contact,
                    start,
                    end,
                    &s,
                    &seg_method,
                    &mut fixed_total,
                    &project,
                )
                .map_err(|e| match e {
                    OdeError::TooManySteps { .. } if ours => too_many(None),
                    e => fail(e),
                })?;
                join(&mut traj, &pieces, |traj, t, y| {
                    let obs = observe(reference, seg, n, t, y);
                    let u = controller.command(&obs, &mut rate);
                    push(traj, &obs, &u);
                });
                pieces.end_state(contact, &mut s);
                if traj.len() > max_rows {
                    return Err(too_many(Some(traj.len())));
                }
            }
            Timing::Periodic { rate_hz } => {
                let ticks = euler_steps(end - start, 1.0 / rate_hz);
                let dt = (end - start) / ticks as f64;
                let mut t = start;
                for k in 0..ticks {
                    let wind = match av.as_mut() {
                        Some(a) => tick_avionics(
                            a,
                            extras,
                            &mut traj,
                            model,
                            controller,
                            &mut held,
                            &mut rate,
                            &mut est_x,
                            &mut dx_work,
                            contact,
                            (reference, seg, t),
                            &s,
                        ),
                        None => None,
                    };
                    let u = if extras.feedback == Feedback::Estimate {
                        est_x[n..].copy_from_slice(&s[n..]);
                        let obs = observe(reference, seg, n, t, &est_x);
                        let u = controller.command(&obs, &mut rate);
                        let truth = observe(reference, seg, n, t, &s);
                        traj.t.push(t);
                        traj.x.extend_from_slice(truth.x);
                        controller.record(&obs, &u, &mut traj.u);
                        u
                    } else {
                        let obs = observe(reference, seg, n, t, &s);
                        let u = controller.command(&obs, &mut rate);
                        // Every tick is a row, a segment's first included: only the last
                        // segment records its end, so a boundary is recorded once, by the
                        // segment that starts there, with the command applied from it on.
                        push(&mut traj, &obs, &u);
                        u
                    };
                    held = Some(u);
                    let t1 = if k + 1 == ticks {
                        end
                    } else {
                        start + (k + 1) as f64 * dt
                    };
                    let free = |t: f64, x: &[f64], dx: &mut [f64]| match &wind {
                        None => model.deriv(t, x, &u, dx),
                        Some(w) => model.deriv_wind(t, x, &u, w, dx),
                    };
                    let sys = |t: f64, x: &[f64], dx: &mut [f64]| {
                        free(t, x, dx);
                        if let Some(c) = contact {
                            c.apply(x, dx);
                        }
                    };
                    let (x, xc) = s.split_at_mut(n);
                    if let Some((h, kind)) = method.fixed() {
                        // Fixed steps in place: no Solution per tick (nothing allocated).
                        let steps = euler_steps(t1 - t, h);
                        fixed_total += steps;
                        let mut stepper = FixedStepper::new(
                            &sys,
                            kind,
                            t,
                            t1,
                            steps,
                            x,
                            &mut work,
                            |_t: f64, y: &mut [f64]| project(y),
                        )
                        .map_err(fail)?;
                        while stepper.step().map_err(fail)? {}
                        traj.function_evaluations += stepper.stats().function_evaluations;
                    } else {
                        let pieces = integrate(
                            &sys,
                            &free,
                            contact,
                            t,
                            t1,
                            x,
                            &tick_method,
                            &mut fixed_total,
                            &project,
                        )
                        .map_err(fail)?;
                        traj.function_evaluations += pieces.evaluations();
                        pieces.end_state(contact, x);
                    }
                    if controller.discrete() {
                        xc.copy_from_slice(&rate);
                    } else {
                        for (v, r) in xc.iter_mut().zip(&rate) {
                            *v += r * (t1 - t);
                        }
                    }
                    t = t1;
                }
                if seg + 1 == nseg {
                    let obs = observe(reference, seg, n, end, &s);
                    let u = controller.command(&obs, &mut rate);
                    push(&mut traj, &obs, &u);
                }
            }
        }
    }
    traj.method = method.label(fixed_total);
    Ok(traj)
}

/// The work of the extras at a tick at `(reference, seg, t)` with state `s` (plant, then
/// controller): the wind (returned, to hold through the tick), the sensors due, the estimator,
/// and the estimate written into `est_x` (the true state with position, velocity, attitude and
/// rates replaced).
#[allow(clippy::too_many_arguments)]
fn tick_avionics<D, C>(
    a: &mut Avionics,
    extras: &mut Extras,
    traj: &mut Trajectory,
    model: &D,
    controller: &C,
    held: &mut Option<D::Input>,
    rate: &mut [f64],
    est_x: &mut [f64],
    dx: &mut [f64],
    contact: Option<crate::model::Contact>,
    (reference, seg, t): (&Reference, usize, f64),
    s: &[f64],
) -> Option<[f64; 3]>
where
    D: Dynamics,
    C: Controller<Input = D::Input>,
{
    let n = model.dim();
    let x = &s[..n];
    let wind = extras.wind.as_mut().map(|w| {
        let pos = if n >= 3 { [x[0], x[1], x[2]] } else { [0.0; 3] };
        w.sample(t, pos)
    });
    if let (Some(i), Some(w)) = (a.wind, wind) {
        traj.streams[i].t.push(t);
        traj.streams[i].values.extend_from_slice(&w);
    }
    let tick = a.tick;
    if a.every.iter().any(|e| tick.is_multiple_of(*e)) {
        // The command in force just before this tick; at the first, the first command
        // computed from the true state.
        let u = match *held {
            Some(u) => u,
            None => controller.command(&observe(reference, seg, n, t, s), rate),
        };
        match &wind {
            None => model.deriv(t, x, &u, dx),
            Some(w) => model.deriv_wind(t, x, &u, w, dx),
        }
        if let Some(c) = contact {
            c.apply(x, dx);
        }
        let v = quad3d::VEL.start;
        let truth = Truth {
            t,
            x,
            accel: [dx[v], dx[v + 1], dx[v + 2]],
            g: extras.g,
        };
        let streams = &mut traj.streams;
        extras::measure_due(
            extras,
            &a.every,
            tick,
            &truth,
            &mut a.last_imu,
            |i, _, m| {
                let st = &mut streams[a.stream[i]];
                st.t.push(t);
                m.values(&mut st.values);
            },
        );
    }
    a.tick += 1;
    if let Some(e) = extras.estimator.as_ref() {
        let est = e.estimate();
        est_x.copy_from_slice(s);
        let (p, v, q, r) = (
            quad3d::POS.start,
            quad3d::VEL.start,
            quad3d::QUAT.start,
            quad3d::RATES.start,
        );
        est_x[p..p + 3].copy_from_slice(&est.pos);
        est_x[v..v + 3].copy_from_slice(&est.vel);
        est_x[q..q + 4].copy_from_slice(&est.quat);
        est_x[r..r + 3].copy_from_slice(&est.rates);
        if let Some(i) = a.estimate {
            let st = &mut traj.streams[i];
            st.t.push(t);
            st.values.extend_from_slice(&est_x[..quad3d::RIGID_DIM]);
            if a.nees {
                st.values.push(e.nees(x).map_or(f64::NAN, |v| v.0));
            }
        }
    }
    wind
}

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The mission is invalid.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The fixed step (forward Euler, RK4) is not a positive finite number.
    #[error(
        "the fixed step (forward Euler, RK4) must be a positive finite number of seconds, got {}",
        crate::display::num(.0)
    )]
    EulerStep(f64),
    /// The initial state has the wrong length.
    #[error(
        "initial state has {found} components, but the model's state has {expected} ({names})"
    )]
    InitialState {
        /// Model dimension.
        expected: usize,
        /// Given length.
        found: usize,
        /// The model's state names.
        names: String,
    },
    /// An initial state component that is NaN or infinite.
    #[error("initial state {name} is not finite ({value})")]
    NonFiniteInitialState {
        /// The component's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// A controller rate that is not a positive finite number.
    #[error("controller rate must be a positive finite number of Hz, got {}", crate::display::num(.0))]
    Rate(f64),
    /// The flight would store more rows than its memory budget allows ([`Limits`]).
    #[error("the flight would store {} rows; {limit} fit its budget of {} for the trajectory and its outputs: shorten it, lower the controller rate or the output refinement, or take longer steps", needed.map_or_else(|| format!("more than {limit}"), |n| n.to_string()), human_bytes(*memory))]
    TooManyRows {
        /// Rows it needs, where counted (`None`: more than the limit).
        needed: Option<usize>,
        /// The most it may store.
        limit: usize,
        /// The memory budget [bytes].
        memory: u64,
    },
    /// A sensor that cannot be built.
    #[error("{0}")]
    Sensor(String),
    /// Wind, sensors or an estimator with a controller inside the right-hand side.
    #[error("wind, sensors and estimators are sampled at the controller's ticks: the controller needs a rate (controller.rate_hz)")]
    ExtrasNeedRate,
    /// Sensors or an estimator on a model that is not the 3D one.
    #[error("sensors and estimators measure the 3D model's state: use model 3d")]
    ExtrasNeed3d,
    /// Feedback from the estimate without an estimator.
    #[error("feedback = \"estimate\" needs an estimator")]
    NoEstimator,
    /// An estimator without an IMU.
    #[error("the estimator is driven by the IMU: add an IMU")]
    EstimatorNeedsImu,
    /// A sensor rate that does not divide the controller's.
    #[error("sensor '{sensor}': its rate {} Hz must divide the controller's {} Hz (it samples every k-th tick, k a whole number)", crate::display::num(.rate_hz), crate::display::num(.controller_hz))]
    SensorRate {
        /// The sensor.
        sensor: &'static str,
        /// Its rate [Hz].
        rate_hz: f64,
        /// The controller's [Hz].
        controller_hz: f64,
    },
    /// A controller with discrete states ([`Controller::discrete`]) cannot run inside the
    /// right-hand side.
    #[error("this controller runs at a fixed rate (its states are discrete): give it a rate")]
    DiscreteContinuous,
    /// The ground is on, but the model has no height for it to act on.
    #[error("the ground is on, but the model has no height for it to act on (Dynamics::contact)")]
    NoContact,
    /// The solver failed in a segment.
    #[error("segment {segment} ({mode}): {cause}")]
    Solver {
        /// Segment index (from 1).
        segment: usize,
        /// The segment's mode.
        mode: String,
        /// The solver's error.
        cause: OdeError,
    },
}

/// `bytes` as "4 GiB", "512 MiB".
pub fn human_bytes(bytes: u64) -> String {
    const GIB: u64 = 1 << 30;
    if bytes >= GIB && bytes.is_multiple_of(GIB) {
        format!("{} GiB", bytes / GIB)
    } else if bytes >= GIB {
        format!("{:.1} GiB", bytes as f64 / GIB as f64)
    } else {
        format!("{:.0} MiB", bytes as f64 / (1u64 << 20) as f64)
    }
}

/// Checks an initial state against the model's columns: its length, and that it is finite.
pub(crate) fn check_x0(columns: &[Column], x0: &[f64]) -> Result<(), SimError> {
    if x0.len() != columns.len() {
        return Err(SimError::InitialState {
            expected: columns.len(),
            found: x0.len(),
            names: columns
                .iter()
                .map(|c| c.name)
                .collect::<Vec<_>>()
                .join(", "),
        });
    }
    if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
        return Err(SimError::NonFiniteInitialState {
            name: columns[i].name,
            value: x0[i],
        });
    }
    Ok(())
}

/// Checks a controller's rate.
pub(crate) fn check_timing(timing: &Timing) -> Result<(), SimError> {
    match *timing {
        Timing::Periodic { rate_hz } if !(rate_hz.is_finite() && rate_hz > 0.0) => {
            Err(SimError::Rate(rate_hz))
        }
        _ => Ok(()),
    }
}

/// Number of forward-Euler steps for a segment of duration `d` with largest step `dt`:
/// d/dt when that is a whole number (to 1e-9 relative), otherwise rounded up.
pub fn euler_steps(d: f64, dt: f64) -> usize {
    let r = d / dt;
    let n = r.round();
    if n >= 1.0 && (r - n).abs() <= 1e-9 * r {
        n as usize
    } else {
        (r.ceil() as usize).max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::OpenLoop;
    use crate::model::{Quad1d, Thrusts, Vehicle, G};
    use crate::reference::{FlightMode, Schedule, ThrustRatios};

    fn flight_1d(
        schedule: Schedule,
        ground: Ground,
        x0: Vec<f64>,
    ) -> Flight<Quad1d, OpenLoop<Thrusts>> {
        let v = Vehicle::crazyflie();
        Flight {
            model: Quad1d::new(&v, G),
            controller: OpenLoop::thrusts(&schedule, &v, G, &ThrustRatios::default()).unwrap(),
            timing: Timing::Continuous,
            reference: schedule.reference(),
            ground,
            x0,
        }
    }

    #[test]
    fn euler_steps_rounding() {
        assert_eq!(euler_steps(5.0, 0.05), 100);
        assert_eq!(euler_steps(5.0, 0.3), 17);
        assert_eq!(euler_steps(0.01, 0.05), 1);
    }

    #[test]
    fn segments_join_without_duplicates_and_change_at_boundaries() {
        let s = Schedule::ascend_hover_descend(5.0);
        let f = flight_1d(s, Ground::Off, vec![0.0, 0.0]);
        for m in [
            Method::Euler { dt: 0.05 },
            Method::Ode45(Ode45Options::default()),
        ] {
            let tr = fly(&f, &m).unwrap();
            assert!(tr.t.windows(2).all(|w| w[1] > w[0]), "{}", tr.method);
            assert!(tr.t.contains(&5.0) && tr.t.contains(&10.0));
            assert_eq!(*tr.t.last().unwrap(), 15.0);
            // Velocity: a·5 after the ascent, held in hover, then −a·5 more in descent (both
            // methods are exact for piecewise-constant acceleration in velocity).
            let a = 0.2 * G;
            let i5 = tr.t.iter().position(|&t| t == 5.0).unwrap();
            let i10 = tr.t.iter().position(|&t| t == 10.0).unwrap();
            assert!((tr.row(i5)[1] - 5.0 * a).abs() < 1e-9);
            assert!((tr.row(i10)[1] - 5.0 * a).abs() < 1e-9);
            assert!(tr.last().unwrap().1[1].abs() < 1e-9);
        }
        let e = fly(&f, &Method::Euler { dt: 0.05 }).unwrap();
        assert_eq!(e.len(), 301);
        assert_eq!(e.method, "Forward Euler (N = 300)");
    }

    #[test]
    fn ground_holds_and_lands() {
        let sched = Schedule::single(FlightMode::Descend, 3.0);
        // On the ground with thrust below weight: stays at z = 0, at rest.
        let f = flight_1d(sched.clone(), Ground::On, vec![0.0, 0.0]);
        for m in [
            Method::Euler { dt: 0.05 },
            Method::Ode45(Ode45Options::default()),
        ] {
            let tr = fly(&f, &m).unwrap();
            assert!(tr.x.iter().all(|&v| v == 0.0), "{}", tr.method);
        }
        // Dropped from 1 m at 0.8 g thrust: lands at sqrt(2/(0.2 g)) and stays.
        let f = flight_1d(sched, Ground::On, vec![1.0, 0.0]);
        let tr = fly(&f, &Method::Ode45(Ode45Options::default())).unwrap();
        let tl = (2.0 / (0.2 * G)).sqrt();
        let (tf, xf) = tr.last().unwrap();
        assert_eq!(tf, 3.0);
        assert_eq!(xf, &[0.0, 0.0]);
        assert!(tr.x.chunks(2).all(|r| r[0] >= -1e-12));
        let first_zero = tr.t[tr.x.chunks(2).position(|r| r[0].abs() < 1e-12).unwrap()];
        assert!((first_zero - tl).abs() < 1e-9, "{first_zero} vs {tl}");
        let e = fly(&f, &Method::Euler { dt: 0.01 }).unwrap();
        assert_eq!(e.last().unwrap().1, &[0.0, 0.0]);
    }

    #[test]
    fn bad_input_is_reported() {
        let f = flight_1d(
            Schedule::single(FlightMode::Hover, 1.0),
            Ground::Off,
            vec![0.0],
        );
        let e = fly(&f, &Method::Euler { dt: 0.05 }).unwrap_err();
        assert!(e.to_string().contains("z, vz"), "{e}");
        let f = flight_1d(
            Schedule::single(FlightMode::Hover, 1.0),
            Ground::Off,
            vec![0.0, 0.0],
        );
        assert_eq!(
            fly(&f, &Method::Euler { dt: -0.05 }).unwrap_err(),
            SimError::EulerStep(-0.05)
        );
    }
}
