//! Closed-loop flights: a controller tracks a sequence of setpoints.
//!
//! The controller runs either inside the right-hand side ([`Timing::Continuous`]: its integral
//! is then one more state of the ODE) or at a fixed rate ([`Timing::Periodic`]: the command is
//! computed at each tick from the state at the tick and held until the next, the integral is
//! advanced by the tick length, and the plant is integrated tick by tick). Setpoints change at
//! segment boundaries, which every method hits exactly.

use std::cell::RefCell;

use quadsim_ode::{
    euler_projected, euler_step, ode45, ode45_events, rk4_projected, rk4_step, Direction,
    EventSpec, Events, OdeError, Solution,
};

use super::{check_timing, check_x0, euler_steps, join, Method, SimError};
use crate::control::{AltitudePid, AltitudeRef, Timing};
use crate::model::{quad1d, Column, Ground, Quad1d, Quad3d, Thrusts, Vehicle};
use crate::trajectory::Trajectory;

/// A height to reach and hold for a while.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Height [m].
    pub z: f64,
    /// How long it is held [s].
    pub duration: f64,
}

/// The inputs an altitude flight records: the total thrust and the per-motor speed it needs.
pub const ALTITUDE_INPUTS: [Column; 2] = [
    Column {
        name: "thrust",
        label: "Total thrust T",
        unit: "N",
    },
    Column {
        name: "omega",
        label: "Motor speed ω (each)",
        unit: "rad/s",
    },
];

/// A 1D flight under the altitude PID.
#[derive(Debug, Clone, PartialEq)]
pub struct AltitudeFlight {
    /// The vehicle (for motor speeds).
    pub vehicle: Vehicle,
    /// The plant.
    pub model: Quad1d,
    /// The controller.
    pub pid: AltitudePid,
    /// When the controller runs.
    pub timing: Timing,
    /// The setpoints, flown in order from t = 0.
    pub setpoints: Vec<Setpoint>,
    /// Initial height and vertical velocity.
    pub x0: [f64; 2],
}

fn check(flight: &AltitudeFlight) -> Result<(), SimError> {
    if flight.setpoints.is_empty() {
        return Err(SimError::Mission(crate::mission::MissionError::Empty));
    }
    for (i, s) in flight.setpoints.iter().enumerate() {
        if !(s.duration.is_finite() && s.duration > 0.0) {
            return Err(SimError::Mission(crate::mission::MissionError::Duration {
                index: i + 1,
                value: s.duration,
            }));
        }
        if !s.z.is_finite() {
            return Err(SimError::Setpoint {
                index: i + 1,
                value: s.z,
            });
        }
    }
    check_timing(&flight.timing)?;
    check_x0(&quad1d::STATE, &flight.x0)?;
    Ok(())
}

/// Flies `flight` with `method`. The trajectory's state columns are [z, vz]; its inputs the
/// commanded thrust and motor speed at each row.
pub fn simulate_altitude(flight: &AltitudeFlight, method: &Method) -> Result<Trajectory, SimError> {
    check(flight)?;
    method.validate()?;
    let model = &flight.model;
    let pid = &flight.pid;
    let keep = Keep {
        ground: (model.ground == Ground::On).then_some((0, 1, &[1][..])),
        rest_frozen: 2,
        quaternion: None,
    };
    let mut free_model = model.clone();
    free_model.ground = Ground::Off;
    let free_model = &free_model;
    let ground = keep.ground.is_some();
    let mut traj = Trajectory {
        method: String::new(),
        method_key: method.key(),
        t: Vec::new(),
        x: Vec::new(),
        columns: quad1d::STATE.to_vec(),
        u: Vec::new(),
        input_columns: ALTITUDE_INPUTS.to_vec(),
        function_evaluations: 0,
    };
    let push = |traj: &mut Trajectory, t: f64, x: &[f64], thrust: f64| {
        traj.t.push(t);
        traj.x.extend_from_slice(&x[..2]);
        traj.u.push(thrust);
        traj.u.push(flight.vehicle.motor_speed(thrust / 4.0));
    };
    // State [z, vz, ∫e].
    let mut x = [flight.x0[0], flight.x0[1], 0.0];
    let mut start = 0.0;
    let mut euler_total = 0;
    for (i, sp) in flight.setpoints.iter().enumerate() {
        let end = start + sp.duration;
        let r = AltitudeRef {
            z: sp.z,
            ..Default::default()
        };
        let fail = |source: OdeError| SimError::Solver {
            segment: i + 1,
            mode: format!("hold z = {} m", sp.z),
            source,
        };
        match flight.timing {
            Timing::Continuous => {
                let loop_with = |m: &Quad1d, s: &[f64], ds: &mut [f64]| {
                    let c = pid.command(s[0], s[1], &r, s[2]);
                    m.deriv(&s[..2], &Thrusts::equal(c.thrust), &mut ds[..2]);
                    ds[2] = c.integral_rate;
                };
                let sys = |_t: f64, s: &[f64], ds: &mut [f64]| loop_with(model, s, ds);
                let free = |_t: f64, s: &[f64], ds: &mut [f64]| loop_with(free_model, s, ds);
                let free: &dyn quadsim_ode::OdeSystem = &free;
                let pieces = integrate(
                    &sys,
                    Some(free),
                    start,
                    end,
                    &x,
                    method,
                    keep,
                    &mut euler_total,
                )
                .map_err(fail)?;
                join(&mut traj, pieces, &mut x, |traj, t, s| {
                    push(traj, t, s, pid.command(s[0], s[1], &r, s[2]).thrust)
                });
                if ground && x[0] <= 0.0 {
                    // Landed at the end of the last piece: the stop is part of the state.
                    x[0] = 0.0;
                    x[1] = x[1].max(0.0);
                }
            }
            Timing::Periodic { rate_hz } => {
                let ticks = euler_steps(sp.duration, 1.0 / rate_hz);
                let dt = sp.duration / ticks as f64;
                let mut t = start;
                for k in 0..ticks {
                    let c = pid.command(x[0], x[1], &r, x[2]);
                    if traj.t.is_empty() || k > 0 {
                        push(&mut traj, t, &x, c.thrust);
                    }
                    let t1 = if k + 1 == ticks {
                        end
                    } else {
                        start + (k + 1) as f64 * dt
                    };
                    let u = Thrusts::equal(c.thrust);
                    let sys = |_t: f64, s: &[f64], ds: &mut [f64]| model.deriv(s, &u, ds);
                    let free = |_t: f64, s: &[f64], ds: &mut [f64]| free_model.deriv(s, &u, ds);
                    let free: &dyn quadsim_ode::OdeSystem = &free;
                    let pieces = integrate(
                        &sys,
                        Some(free),
                        t,
                        t1,
                        &x[..2],
                        method,
                        keep,
                        &mut euler_total,
                    )
                    .map_err(fail)?;
                    traj.function_evaluations += pieces
                        .iter()
                        .map(|p| p.stats().function_evaluations)
                        .sum::<usize>();
                    let xe = pieces
                        .last()
                        .expect("at least one piece")
                        .last()
                        .expect("a solution has rows")
                        .1;
                    x[0] = xe[0];
                    x[1] = xe[1];
                    if ground && x[0] <= 0.0 && pieces.len() > 1 {
                        x[0] = 0.0;
                        x[1] = x[1].max(0.0);
                    }
                    x[2] += c.integral_rate * (t1 - t);
                    t = t1;
                }
                if i + 1 == flight.setpoints.len() {
                    let c = pid.command(x[0], x[1], &r, x[2]);
                    push(&mut traj, end, &x, c.thrust);
                }
            }
        }
        start = end;
    }
    traj.method = method.label(euler_total);
    Ok(traj)
}

/// What a closed-loop run is: how to integrate, when the controller runs, the segment
/// boundaries (reference jumps), the initial state, constraints and column descriptions.
pub(crate) struct LoopSpec<'a> {
    pub(crate) method: &'a Method,
    pub(crate) timing: Timing,
    pub(crate) bounds: &'a [f64],
    pub(crate) x0: &'a [f64],
    pub(crate) keep: Keep,
    pub(crate) columns: Vec<Column>,
    pub(crate) input_columns: Vec<Column>,
    pub(crate) label: &'static str,
}

/// Runs a controller without internal state against a plant, segment by segment.
///
/// `command(t, segment, x)` is the controller; `plant(x, u, dx, free)` the model under command
/// `u` (`free`: without its ground rule); `record(u, out)` appends the recorded inputs. With
/// [`Timing::Continuous`] the controller runs inside the right-hand side; with
/// [`Timing::Periodic`] at the ticks, its command held in between.
pub(crate) fn run_loop<U: Copy>(
    spec: LoopSpec<'_>,
    command: impl Fn(f64, usize, &[f64]) -> U,
    plant: impl Fn(&[f64], &U, &mut [f64], bool),
    record: impl Fn(&U, &mut Vec<f64>),
) -> Result<Trajectory, SimError> {
    let method = spec.method;
    let mut traj = Trajectory {
        method: String::new(),
        method_key: method.key(),
        t: Vec::new(),
        x: Vec::new(),
        columns: spec.columns,
        u: Vec::new(),
        input_columns: spec.input_columns,
        function_evaluations: 0,
    };
    let push = |traj: &mut Trajectory, t: f64, x: &[f64], u: &U| {
        traj.t.push(t);
        traj.x.extend_from_slice(x);
        record(u, &mut traj.u);
    };
    let mut x = spec.x0.to_vec();
    let mut work = vec![0.0; 5 * x.len()];
    let mut fixed_total = 0;
    let nseg = spec.bounds.len() - 1;
    for seg in 0..nseg {
        let (start, end) = (spec.bounds[seg], spec.bounds[seg + 1]);
        let fail = |source| SimError::Solver {
            segment: seg + 1,
            mode: spec.label.into(),
            source,
        };
        match spec.timing {
            Timing::Continuous => {
                let sys =
                    |t: f64, s: &[f64], ds: &mut [f64]| plant(s, &command(t, seg, s), ds, false);
                let free =
                    |t: f64, s: &[f64], ds: &mut [f64]| plant(s, &command(t, seg, s), ds, true);
                let free: &dyn quadsim_ode::OdeSystem = &free;
                let pieces = integrate(
                    &sys,
                    Some(free),
                    start,
                    end,
                    &x,
                    method,
                    spec.keep,
                    &mut fixed_total,
                )
                .map_err(fail)?;
                join(&mut traj, pieces, &mut x, |traj, t, s| {
                    push(traj, t, s, &command(t, seg, s))
                });
            }
            Timing::Periodic { rate_hz } => {
                let ticks = euler_steps(end - start, 1.0 / rate_hz);
                let dt = (end - start) / ticks as f64;
                let mut t = start;
                for k in 0..ticks {
                    let u = command(t, seg, &x);
                    if traj.t.is_empty() || k > 0 {
                        push(&mut traj, t, &x, &u);
                    }
                    let t1 = if k + 1 == ticks {
                        end
                    } else {
                        start + (k + 1) as f64 * dt
                    };
                    let sys = |_t: f64, s: &[f64], ds: &mut [f64]| plant(s, &u, ds, false);
                    if let Method::Euler { dt } | Method::Rk4 { dt } = method {
                        // Fixed steps in place: the same grid and arithmetic as `integrate`,
                        // without a Solution per tick (no allocation in the tick loop).
                        let n = euler_steps(t1 - t, *dt);
                        fixed_total += n;
                        let delta = (t1 - t) / n as f64;
                        let mut tk = t;
                        for _ in 0..n {
                            if matches!(method, Method::Euler { .. }) {
                                euler_step(&sys, tk, delta, &mut x, &mut work)
                            } else {
                                rk4_step(&sys, tk, delta, &mut x, &mut work)
                            }
                            .map_err(fail)?;
                            tk += delta;
                            project(&spec.keep, &mut x);
                        }
                        traj.function_evaluations += n
                            * if matches!(method, Method::Euler { .. }) {
                                1
                            } else {
                                4
                            };
                    } else {
                        let free = |_t: f64, s: &[f64], ds: &mut [f64]| plant(s, &u, ds, true);
                        let free: &dyn quadsim_ode::OdeSystem = &free;
                        let pieces = integrate(
                            &sys,
                            Some(free),
                            t,
                            t1,
                            &x,
                            method,
                            spec.keep,
                            &mut fixed_total,
                        )
                        .map_err(fail)?;
                        traj.function_evaluations += pieces
                            .iter()
                            .map(|p| p.stats().function_evaluations)
                            .sum::<usize>();
                        x.copy_from_slice(pieces.last().expect("a piece").last().expect("rows").1);
                    }
                    t = t1;
                }
                if seg + 1 == nseg {
                    let u = command(end, seg, &x);
                    push(&mut traj, end, &x, &u);
                }
            }
        }
    }
    traj.method = method.label(fixed_total);
    Ok(traj)
}

/// What a state must keep besides its ODE: the ground (indices of z, of the vertical velocity
/// and of all velocities a landing stops), the number of leading components the ground holds
/// fixed while the vehicle rests (position, velocity, attitude, rates; not motor speeds or
/// controller states), and a unit quaternion (index of qw).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Keep {
    pub(crate) ground: Option<(usize, usize, &'static [usize])>,
    pub(crate) rest_frozen: usize,
    pub(crate) quaternion: Option<usize>,
}

/// The projection of fixed-step methods: a state below the ground is put on it with its
/// velocities stopped; the quaternion is rescaled to unit norm.
fn project(keep: &Keep, y: &mut [f64]) {
    if let Some((zi, _, vels)) = keep.ground {
        if y[zi] < 0.0 {
            y[zi] = 0.0;
            for &v in vels {
                y[v] = 0.0;
            }
        }
    }
    if let Some(qi) = keep.quaternion {
        Quad3d::normalize_at(y, qi);
    }
}

/// One interval by the chosen method, keeping `keep`.
///
/// `sys` is the model with its ground-contact rule, `free` the same model in free flight (needed
/// with the ground on). Fixed-step methods integrate `sys` and project after each step: a state
/// below the ground is put on it with its velocities stopped, the quaternion rescaled to unit
/// norm. ode45 relies on the model's quaternion penalty; with the ground on it alternates
/// flight pieces (the free model, ended by a touchdown event: z falling through 0, after which
/// the vehicle stops there, an inelastic contact) and resting pieces (the contact model, which
/// holds the vehicle, ended by a lift-off event: the free vertical acceleration rising through
/// 0), so that no stage of a flight step ever sees the contact and the vehicle never goes below
/// the ground.
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate(
    sys: &dyn quadsim_ode::OdeSystem,
    free: Option<&dyn quadsim_ode::OdeSystem>,
    t0: f64,
    t1: f64,
    x: &[f64],
    method: &Method,
    keep: Keep,
    fixed_total: &mut usize,
) -> Result<Vec<Solution>, OdeError> {
    let project = |_t: f64, y: &mut [f64]| project(&keep, y);
    match method {
        Method::Euler { dt } | Method::Rk4 { dt } => {
            let n = euler_steps(t1 - t0, *dt);
            *fixed_total += n;
            let sol = if matches!(method, Method::Euler { .. }) {
                euler_projected(sys, t0, t1, x, n, project)?
            } else {
                rk4_projected(sys, t0, t1, x, n, project)?
            };
            Ok(vec![sol])
        }
        Method::Ode45(opts) => {
            let (Some((zi, vzi, vels)), Some(free)) = (keep.ground, free) else {
                return Ok(vec![ode45(sys, &[t0, t1], x, opts)?]);
            };
            let terminal = |direction| {
                vec![EventSpec {
                    terminal: true,
                    direction,
                }]
            };
            let touchdown = Events::new(
                move |_t: f64, y: &[f64], g: &mut [f64]| g[0] = y[zi],
                terminal(Direction::Falling),
            );
            let scratch = RefCell::new(vec![0.0; x.len()]);
            let free_accel = |t: f64, y: &[f64]| {
                let mut d = scratch.borrow_mut();
                free.rhs(t, y, &mut d);
                d[vzi]
            };
            let liftoff = Events::new(
                |t: f64, y: &[f64], g: &mut [f64]| g[0] = free_accel(t, y),
                terminal(Direction::Rising),
            );
            // At rest the held components are exactly constant: their derivatives are zero in
            // every stage (not only where the contact rule applies), so no step that contains
            // the lift-off mixes resting and flying stages.
            let frozen = keep.rest_frozen;
            let rest = |t: f64, y: &[f64], dy: &mut [f64]| {
                sys.rhs(t, y, dy);
                dy[..frozen].fill(0.0);
            };
            let mut pieces = Vec::new();
            let mut t = t0;
            let mut x = x.to_vec();
            // Each piece ends in a landing or a lift-off; the bound keeps even a chattering
            // controller finite.
            // After a lift-off the vehicle flies: at the located root its free acceleration
            // is zero to rounding, which must not count as resting again (a rising event
            // from exactly zero would never fire, and the vehicle would stay down).
            let mut lifted = false;
            for _ in 0..1000 {
                let resting = !lifted && x[zi] <= 0.0 && x[vzi] <= 0.0 && free_accel(t, &x) <= 0.0;
                let sol = if resting {
                    ode45_events(&rest, &[t, t1], &x, opts, &liftoff)?
                } else {
                    ode45_events(free, &[t, t1], &x, opts, &touchdown)?
                };
                let (tl, yl) = sol.last().expect("a solution has rows");
                let ended = !sol.events().is_empty();
                t = tl;
                x.copy_from_slice(yl);
                pieces.push(sol);
                if !ended || t >= t1 {
                    break;
                }
                lifted = resting;
                if !resting {
                    // Touchdown: stop on the ground.
                    x[zi] = 0.0;
                    for &v in vels {
                        x[v] = 0.0;
                    }
                }
            }
            Ok(pieces)
        }
    }
}
