//! Simulation: a model, a schedule and an initial state become a [`Trajectory`].
//!
//! The schedule is integrated segment by segment, so every mode change falls exactly on a
//! segment boundary for every method; the segments' outputs are joined without repeating the
//! boundary row. Every simulation, open or closed loop, integrates its intervals with
//! `closed_loop::integrate`: with the ground on, ode45 locates touchdown and lift-off as events
//! (the vehicle never goes below z = 0 and rests exactly), fixed-step methods project after each
//! step; landings are inelastic stops.
//!
//! Closed-loop flights (a controller tracking setpoints) are in [`closed_loop`] (1D),
//! [`planar`] (2D) and [`flight3d`] (3D).

pub mod batch;
pub mod closed_loop;
pub mod flight3d;
pub mod planar;

use quadsim_ode::{Ode45Options, OdeError};

use crate::mission::{MissionError, Schedule, ThrustRatios};
use crate::model::{quad1d, quad2d, Column, Ground, Quad1d, Quad2d, Thrusts, Vehicle};
use crate::trajectory::Trajectory;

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

    /// Short key for file names: "euler", "rk4" or "ode45".
    pub fn key(&self) -> &'static str {
        match self {
            Method::Euler { .. } => "euler",
            Method::Rk4 { .. } => "rk4",
            Method::Ode45(_) => "ode45",
        }
    }
}

/// A model of the vehicle.
#[derive(Debug, Clone, PartialEq)]
pub enum Model {
    /// The vertical model, state [z, vz].
    Quad1d(Quad1d),
    /// The planar model, state [y, z, φ, vy, vz, ωφ].
    Quad2d(Quad2d),
}

impl Model {
    /// The state's columns.
    pub fn columns(&self) -> &'static [Column] {
        match self {
            Model::Quad1d(_) => &quad1d::STATE,
            Model::Quad2d(_) => &quad2d::STATE,
        }
    }

    /// State dimension.
    pub fn dim(&self) -> usize {
        self.columns().len()
    }

    fn ground(&self) -> Ground {
        match self {
            Model::Quad1d(m) => m.ground,
            Model::Quad2d(m) => m.ground,
        }
    }

    /// Index of the height z in the state.
    fn z_index(&self) -> usize {
        match self {
            Model::Quad1d(_) => 0,
            Model::Quad2d(_) => 1,
        }
    }

    /// Indices of the velocities (zeroed when the vehicle lands).
    fn velocity_indices(&self) -> &'static [usize] {
        match self {
            Model::Quad1d(_) => &[1],
            Model::Quad2d(_) => &[3, 4, 5],
        }
    }

    #[inline]
    fn deriv(&self, x: &[f64], u: &Thrusts, dx: &mut [f64]) {
        match self {
            Model::Quad1d(m) => m.deriv(x, u, dx),
            Model::Quad2d(m) => m.deriv(x, u, dx),
        }
    }

    /// The same model with the ground off (free flight).
    fn without_ground(&self) -> Model {
        let mut m = self.clone();
        match &mut m {
            Model::Quad1d(q) => q.ground = Ground::Off,
            Model::Quad2d(q) => q.ground = Ground::Off,
        }
        m
    }

    /// Index of the vertical velocity in the state.
    fn vertical_velocity_index(&self) -> usize {
        match self {
            Model::Quad1d(_) => 1,
            Model::Quad2d(_) => 4,
        }
    }
}

/// Everything that defines an open-loop flight.
#[derive(Debug, Clone, PartialEq)]
pub struct Flight {
    /// The vehicle's parameters (for thrust ratios and motor speeds).
    pub vehicle: Vehicle,
    /// Gravity [m/s²].
    pub g: f64,
    /// The model flown.
    pub model: Model,
    /// Mode thrust ratios.
    pub ratios: ThrustRatios,
    /// What to fly.
    pub schedule: Schedule,
    /// Initial state, in the model's state order.
    pub x0: Vec<f64>,
}

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The mission is invalid.
    #[error(transparent)]
    Mission(#[from] MissionError),
    /// The fixed step (forward Euler, RK4) is not a positive finite number.
    #[error(
        "the fixed step (forward Euler, RK4) must be a positive finite number of seconds, got {0}"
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
    /// A setpoint that is not a finite number.
    #[error("setpoint {index}: height must be a finite number of metres, got {value}")]
    Setpoint {
        /// Setpoint index (from 1).
        index: usize,
        /// The value given.
        value: f64,
    },
    /// A controller rate that is not a positive finite number.
    #[error("controller rate must be a positive finite number of Hz, got {0}")]
    Rate(f64),
    /// Gravity is not a positive finite number.
    #[error("gravity g must be a positive finite number, got {0}")]
    Gravity(f64),
    /// The solver failed in a segment.
    #[error("segment {segment} ({mode}): {source}")]
    Solver {
        /// Segment index (from 1).
        segment: usize,
        /// The segment's mode.
        mode: String,
        /// The solver's error.
        source: OdeError,
    },
}

/// Appends integration pieces to `traj`: every row through `row(traj, t, y)`, except a piece's
/// first row when it repeats the last one recorded (segment and piece boundaries); adds their
/// evaluations; leaves the final state in `x`.
pub(crate) fn join(
    traj: &mut Trajectory,
    pieces: Vec<quadsim_ode::Solution>,
    x: &mut [f64],
    mut row: impl FnMut(&mut Trajectory, f64, &[f64]),
) {
    for sol in pieces {
        let skip = usize::from(!traj.t.is_empty());
        for (t, y) in sol.t().iter().zip(sol.rows()).skip(skip) {
            row(traj, *t, y);
        }
        traj.function_evaluations += sol.stats().function_evaluations;
        x.copy_from_slice(sol.last().expect("a solution has rows").1);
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
pub(crate) fn check_timing(timing: &crate::control::Timing) -> Result<(), SimError> {
    match *timing {
        crate::control::Timing::Periodic { rate_hz } if !(rate_hz.is_finite() && rate_hz > 0.0) => {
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

/// Flies `flight` with `method`.
pub fn simulate(flight: &Flight, method: &Method) -> Result<Trajectory, SimError> {
    flight.ratios.validate()?;
    flight.schedule.validate()?;
    if !(flight.g.is_finite() && flight.g > 0.0) {
        return Err(SimError::Gravity(flight.g));
    }
    let model = &flight.model;
    check_x0(model.columns(), &flight.x0)?;
    method.validate()?;

    let mut traj = Trajectory {
        method: String::new(),
        method_key: method.key(),
        t: Vec::new(),
        x: Vec::new(),
        columns: model.columns().to_vec(),
        u: Vec::new(),
        input_columns: Vec::new(),
        function_evaluations: 0,
    };
    let mut x = flight.x0.clone();
    let mut euler_total = 0usize;
    for (i, (seg, (start, end))) in flight
        .schedule
        .segments
        .iter()
        .zip(flight.schedule.boundaries())
        .enumerate()
    {
        let u = seg.mode.thrusts(&flight.vehicle, flight.g, &flight.ratios);
        let sys = |_t: f64, x: &[f64], dx: &mut [f64]| model.deriv(x, &u, dx);
        let fail = |source: OdeError| SimError::Solver {
            segment: i + 1,
            mode: seg.mode.to_string(),
            source,
        };
        let free_model = model.without_ground();
        let free = |_t: f64, x: &[f64], dx: &mut [f64]| free_model.deriv(x, &u, dx);
        let free: &dyn quadsim_ode::OdeSystem = &free;
        let keep = closed_loop::Keep {
            ground: (model.ground() == Ground::On).then_some((
                model.z_index(),
                model.vertical_velocity_index(),
                model.velocity_indices(),
            )),
            rest_frozen: model.dim(),
            quaternion: None,
        };
        let pieces = closed_loop::integrate(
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
        join(&mut traj, pieces, &mut x, |traj, t, y| {
            traj.t.push(t);
            traj.x.extend_from_slice(y);
        });
    }
    traj.method = method.label(euler_total);
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::FlightMode;
    use crate::model::G;

    fn flight_1d(schedule: Schedule, ground: Ground, x0: Vec<f64>) -> Flight {
        let v = Vehicle::crazyflie();
        Flight {
            model: Model::Quad1d(Quad1d::new(&v, G, ground)),
            vehicle: v,
            g: G,
            ratios: ThrustRatios::default(),
            schedule,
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
            let tr = simulate(&f, &m).unwrap();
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
        let e = simulate(&f, &Method::Euler { dt: 0.05 }).unwrap();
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
            let tr = simulate(&f, &m).unwrap();
            assert!(tr.x.iter().all(|&v| v == 0.0), "{}", tr.method);
        }
        // Dropped from 1 m at 0.8 g thrust: lands at sqrt(2/(0.2 g)) and stays.
        let f = flight_1d(sched, Ground::On, vec![1.0, 0.0]);
        let tr = simulate(&f, &Method::Ode45(Ode45Options::default())).unwrap();
        let tl = (2.0 / (0.2 * G)).sqrt();
        let (tf, xf) = tr.last().unwrap();
        assert_eq!(tf, 3.0);
        assert_eq!(xf, &[0.0, 0.0]);
        assert!(tr.x.chunks(2).all(|r| r[0] >= -1e-12));
        let first_zero = tr.t[tr.x.chunks(2).position(|r| r[0].abs() < 1e-12).unwrap()];
        assert!((first_zero - tl).abs() < 1e-9, "{first_zero} vs {tl}");
        let e = simulate(&f, &Method::Euler { dt: 0.01 }).unwrap();
        assert_eq!(e.last().unwrap().1, &[0.0, 0.0]);
    }

    #[test]
    fn bad_input_is_reported() {
        let f = flight_1d(
            Schedule::single(FlightMode::Hover, 1.0),
            Ground::Off,
            vec![0.0],
        );
        let e = simulate(&f, &Method::Euler { dt: 0.05 }).unwrap_err();
        assert!(e.to_string().contains("z, vz"), "{e}");
        let f = flight_1d(
            Schedule::single(FlightMode::Hover, 1.0),
            Ground::Off,
            vec![0.0, 0.0],
        );
        assert_eq!(
            simulate(&f, &Method::Euler { dt: -0.05 }).unwrap_err(),
            SimError::EulerStep(-0.05)
        );
    }
}
