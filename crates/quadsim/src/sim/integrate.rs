//! One interval of a flight by any method, with ground contact, and the joining of integration
//! pieces into a trajectory.

use std::cell::RefCell;

use quadsim_ode::{
    euler_projected, ode45, ode45_events, rk4_projected, Direction, EventSpec, Events, OdeError,
    OdeSystem, Solution,
};

use super::{euler_steps, Method};
use crate::model::Contact;
use crate::trajectory::Trajectory;

/// The solutions an interval was integrated in, and whether its last piece ended in a landing
/// (whose stop the caller applies to the state it carries on with).
pub(crate) struct Pieces {
    pub(crate) solutions: Vec<Solution>,
    pub(crate) landed: bool,
}

impl Pieces {
    /// Right-hand-side evaluations of all pieces.
    pub(crate) fn evaluations(&self) -> usize {
        self.solutions
            .iter()
            .map(|p| p.stats().function_evaluations)
            .sum()
    }

    /// The final state, stopped on the ground after a landing.
    pub(crate) fn end_state(&self, contact: Option<Contact>, x: &mut [f64]) {
        let last = self.solutions.last().expect("an interval has a piece");
        x.copy_from_slice(last.last().expect("a solution has rows").1);
        if let (true, Some(c)) = (self.landed, contact) {
            c.stop(x);
        }
    }
}

/// One interval `[t0, t1]` from `x` by `method`.
///
/// `sys` is the right-hand side with the ground's contact rule (where there is a ground),
/// `free` the same in free flight; `contact` says where the ground acts (`None`: no ground);
/// `project` restores a state after each fixed step (the flight loop's: onto the ground, a
/// unit quaternion). Fixed-step methods integrate `sys` and project after each step. ode45
/// relies on the model's own stabilisation (the quaternion penalty); with a ground it
/// alternates flight pieces (`free`, ended by a touchdown event: z falling through 0, after
/// which the vehicle stops there, an inelastic contact) and resting pieces (`sys` with the held
/// components frozen, ended by a lift-off event: the free vertical acceleration rising through
/// 0), so that no stage of a flight step ever sees the contact and the vehicle never goes below
/// the ground.
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate(
    sys: &dyn OdeSystem,
    free: &dyn OdeSystem,
    contact: Option<Contact>,
    t0: f64,
    t1: f64,
    x: &[f64],
    method: &Method,
    fixed_total: &mut usize,
    project: &dyn Fn(&mut [f64]),
) -> Result<Pieces, OdeError> {
    let single = |sol| Pieces {
        solutions: vec![sol],
        landed: false,
    };
    match method {
        Method::Euler { dt } | Method::Rk4 { dt } => {
            let n = euler_steps(t1 - t0, *dt);
            *fixed_total += n;
            let project = |_t: f64, y: &mut [f64]| project(y);
            Ok(single(if matches!(method, Method::Euler { .. }) {
                euler_projected(sys, t0, t1, x, n, project)?
            } else {
                rk4_projected(sys, t0, t1, x, n, project)?
            }))
        }
        Method::Ode45(opts) => {
            let Some(c) = contact else {
                return Ok(single(ode45(sys, &[t0, t1], x, opts)?));
            };
            let terminal = |direction| {
                vec![EventSpec {
                    terminal: true,
                    direction,
                }]
            };
            let touchdown = Events::new(
                move |_t: f64, y: &[f64], g: &mut [f64]| g[0] = y[c.z],
                terminal(Direction::Falling),
            );
            let scratch = RefCell::new(vec![0.0; x.len()]);
            let free_accel = |t: f64, y: &[f64]| {
                let mut d = scratch.borrow_mut();
                free.rhs(t, y, &mut d);
                d[c.vz]
            };
            let liftoff = Events::new(
                |t: f64, y: &[f64], g: &mut [f64]| g[0] = free_accel(t, y),
                terminal(Direction::Rising),
            );
            // At rest the held components are exactly constant: their derivatives are zero in
            // every stage (not only where the contact rule applies), so no step that contains
            // the lift-off mixes resting and flying stages.
            let rest = |t: f64, y: &[f64], dy: &mut [f64]| {
                sys.rhs(t, y, dy);
                dy[..c.held].fill(0.0);
            };
            let mut solutions = Vec::new();
            let mut landed = false;
            let mut t = t0;
            let mut x = x.to_vec();
            // Each piece ends in a landing or a lift-off; the bound keeps even a chattering
            // controller finite. After a lift-off the vehicle flies: at the located root its
            // free acceleration is zero to rounding, which must not count as resting again (a
            // rising event from exactly zero would never fire, and the vehicle would stay
            // down).
            let mut lifted = false;
            for _ in 0..1000 {
                let resting =
                    !lifted && x[c.z] <= 0.0 && x[c.vz] <= 0.0 && free_accel(t, &x) <= 0.0;
                let sol = if resting {
                    ode45_events(&rest, &[t, t1], &x, opts, &liftoff)?
                } else {
                    ode45_events(free, &[t, t1], &x, opts, &touchdown)?
                };
                let (tl, yl) = sol.last().expect("a solution has rows");
                let ended = !sol.events().is_empty();
                t = tl;
                x.copy_from_slice(yl);
                solutions.push(sol);
                if !ended || t >= t1 {
                    // A touchdown that ends the interval: the stop belongs to the state.
                    landed = ended && !resting;
                    break;
                }
                lifted = resting;
                if !resting {
                    // Touchdown: stop on the ground.
                    c.stop(&mut x);
                }
            }
            Ok(Pieces { solutions, landed })
        }
    }
}

/// Appends integration pieces to `traj`: every row through `row(traj, t, y)`, except a piece's
/// first row when it repeats the last one recorded (segment and piece boundaries); adds their
/// evaluations.
pub(crate) fn join(
    traj: &mut Trajectory,
    pieces: &Pieces,
    mut row: impl FnMut(&mut Trajectory, f64, &[f64]),
) {
    for sol in &pieces.solutions {
        let skip = usize::from(!traj.t.is_empty());
        for (t, y) in sol.t().iter().zip(sol.rows()).skip(skip) {
            row(traj, *t, y);
        }
        traj.function_evaluations += sol.stats().function_evaluations;
    }
}
