//! A vector environment: N 3D quadrotors, each flown one action period at a time under an
//! inner loop ([`crate::control::inner`]), in SIMD lanes — the physics kernel a reinforcement
//! learning layer (Gymnasium's vector environments, say) drives.
//!
//! The caller owns the states: one contiguous row-major buffer of N × [`VectorEnvs::dim`]
//! values (`model::quad3d`'s order: position, velocity, quaternion, body rates, motor speeds
//! with motor lag on). [`VectorEnvs::step`] advances a contiguous chunk of envs by one action
//! period in place; it takes `&self`, so several threads may step disjoint chunks at once.
//! Observations, rewards and resets are the caller's.
//!
//! One action period of 1/`action_hz` seconds is the tick grid [`fly`](super::fly) uses for a
//! one-segment reference of that duration with the controller at `physics_hz`
//! ([`crate::control::Timing::Periodic`]) and RK4 at dt = 1/`physics_hz`: [`VectorEnvs::substeps`]
//! = `euler_steps(1/action_hz, 1/physics_hz)` ticks, one RK4 step each (the step sizes are
//! computed as `fly` computes them, so they may differ in the last bit from tick to tick).
//! Before each step the inner loop computes the motor-speed command from the state at the
//! start of the step and holds it over the step; after each step the state is projected as
//! `fly` does (onto the ground with its velocities and rates stopped when it went below, then
//! the quaternion normalised). Each env's result is bitwise that of `sim::fly` flying
//! `Flight { model: Quad3d::new(plant, g, layout, motor_lag), controller: InnerLoop::new(nominal,
//! layout, level, gains, action), timing: Periodic { rate_hz: physics_hz }, reference:
//! Open { durations: [1/action_hz] }, ground, x0 }` with `Method::Rk4 { dt: 1/physics_hz }`
//! (`tests/vector.rs`).
//!
//! The instructions are chosen at run time as [`super::batch`] chooses them ([`Width`]): AVX2
//! with 4 lanes by default, AVX-512 with 8 on request, the target's baseline otherwise; every
//! width gives the same bits. Each env has its own plant ([`VectorEnvs::set_plant`]: domain
//! randomisation of mass, inertia, kF, τm…), gathered into lanes per group; the inner loops
//! all believe the nominal vehicle. Nothing is allocated per step.

use super::batch::{non_finite, plant_lanes, project, rk4_step, Isa, Rk4Work, Width};
use super::euler_steps;
use crate::control::inner::{track, ActionLevel, Inner, InnerGains, Setpoint};
use crate::lanes::{Lanes, Real};
use crate::model::quad3d::{Plant, FULL_DIM, MOTORS, POS, QUAT, RIGID_DIM};
use crate::model::{Ground, InvalidVehicle, Layout, Quad3d, Vehicle, G};

/// What every env of a vector environment shares.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorSpec {
    /// The nominal vehicle: what the inner loops believe, and every env's plant until
    /// [`VectorEnvs::set_plant`] changes it.
    pub vehicle: Vehicle,
    /// Gravity [m/s²].
    pub g: f64,
    /// Where the rotors sit.
    pub layout: Layout,
    /// What an action is.
    pub level: ActionLevel,
    /// The inner loops' gains.
    pub gains: InnerGains,
    /// Physics (RK4) steps and inner-loop ticks per second [Hz].
    pub physics_hz: f64,
    /// Actions per second [Hz]: one [`VectorEnvs::step`] is 1/`action_hz` seconds.
    pub action_hz: f64,
    /// Motor speeds are states lagging their command (17 states), or follow it at once (13).
    pub motor_lag: bool,
    /// Whether a ground at z = 0 stops the vehicles.
    pub ground: Ground,
}

impl Default for VectorSpec {
    /// The Crazyflie preset under g = 9.81 m/s², X layout, actions of collective thrust and
    /// body rates ([`ActionLevel::ThrustRates`]: the abstraction learned policies fly best
    /// with in Kaufmann et al., "A benchmark comparison of learned control policies for agile
    /// quadrotor flight", ICRA 2022, and RotorPy's `cmd_ctbr`), the default inner gains,
    /// physics at 500 Hz, actions at 100 Hz, motor lag on, ground on.
    fn default() -> Self {
        VectorSpec {
            vehicle: Vehicle::crazyflie(),
            g: G,
            layout: Layout::X,
            level: ActionLevel::ThrustRates,
            gains: InnerGains::default(),
            physics_hz: 500.0,
            action_hz: 100.0,
            motor_lag: true,
            ground: Ground::On,
        }
    }
}

/// Why a vector environment cannot be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VectorError {
    /// A rate that is not a positive finite number.
    #[error("{name} must be a positive finite number of Hz, got {}", crate::display::num(.value))]
    Rate {
        /// `physics_hz` or `action_hz`.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// Actions faster than the physics.
    #[error("action_hz ({action_hz} Hz) must not exceed physics_hz ({physics_hz} Hz): an action lasts at least one physics step")]
    ActionFaster {
        /// Actions per second.
        action_hz: f64,
        /// Physics steps per second.
        physics_hz: f64,
    },
    /// Gravity is not a finite number.
    #[error("g must be a finite number of m/s², got {}", crate::display::num(.0))]
    Gravity(f64),
    /// An inner-loop gain is not a finite number.
    #[error("inner-loop gain {name} must be a finite number, got {value}")]
    Gain {
        /// The gain's name.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The nominal vehicle or a plant is invalid.
    #[error(transparent)]
    Vehicle(#[from] InvalidVehicle),
    /// No envs.
    #[error("a vector environment needs at least one env, got n = 0")]
    NoEnvs,
    /// More envs than memory can describe.
    #[error("{0} envs do not fit in memory")]
    TooMany(usize),
    /// An env index past the last env.
    #[error("env {index} does not exist: there are {len} envs (0..{len})")]
    Index {
        /// The index asked for.
        index: usize,
        /// The number of envs.
        len: usize,
    },
    /// A chunk that does not lie within the envs.
    #[error("envs {start}..{start}+{count} do not exist: there are {len} envs (0..{len})")]
    Range {
        /// The chunk's first env.
        start: usize,
        /// Its number of envs (`ok.len()`).
        count: usize,
        /// The number of envs.
        len: usize,
    },
    /// A slice of the wrong length.
    #[error("{what} has {found} values, but {count} envs (ok.len()) need {expected} ({per} each)")]
    Length {
        /// `states` or `actions`.
        what: &'static str,
        /// Its length.
        found: usize,
        /// The length it needs.
        expected: usize,
        /// Values per env.
        per: usize,
        /// The chunk's number of envs (`ok.len()`).
        count: usize,
    },
}

/// N quadrotors stepped an action period at a time (see the module docs). `Sync`: threads may
/// step disjoint chunks of one buffer at once.
#[derive(Debug, Clone)]
pub struct VectorEnvs {
    spec: VectorSpec,
    /// Each env's plant (the ground flag set when the ground is on: its contact rule is
    /// applied inside the right-hand side, lane by lane).
    plants: Vec<Plant<f64>>,
    /// The nominal inner loop.
    inner: Inner<f64>,
    /// Per tick of an action period: the RK4 step size [s] and the number of steps (one,
    /// unless the rates are so close to a whole ratio that `fly` would take two).
    ticks: Vec<(f64, usize)>,
}

impl VectorEnvs {
    /// `n` envs of `spec`, every plant the nominal vehicle. Checks the rates, g, the gains and
    /// the vehicle; refuses n = 0.
    pub fn new(spec: VectorSpec, n: usize) -> Result<Self, VectorError> {
        for (name, value) in [
            ("physics_hz", spec.physics_hz),
            ("action_hz", spec.action_hz),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(VectorError::Rate { name, value });
            }
        }
        if spec.action_hz > spec.physics_hz {
            return Err(VectorError::ActionFaster {
                action_hz: spec.action_hz,
                physics_hz: spec.physics_hz,
            });
        }
        if !spec.g.is_finite() {
            return Err(VectorError::Gravity(spec.g));
        }
        if let Some((name, value)) = spec.gains.non_finite() {
            return Err(VectorError::Gain { name, value });
        }
        spec.vehicle.validate()?;
        if n == 0 {
            return Err(VectorError::NoEnvs);
        }
        let dim = if spec.motor_lag { FULL_DIM } else { RIGID_DIM };
        if n.checked_mul(dim * 8)
            .is_none_or(|b| b > isize::MAX as usize)
        {
            return Err(VectorError::TooMany(n));
        }
        let plant = Self::plant_of(&spec, &spec.vehicle);
        let mut plants = Vec::new();
        plants
            .try_reserve_exact(n)
            .map_err(|_| VectorError::TooMany(n))?;
        plants.resize(n, plant);
        // `fly`'s tick grid over one segment [0, 1/action_hz] at physics_hz, and its fixed
        // steps within each tick (sim::fly_within, Timing::Periodic).
        let (start, end) = (0.0, 0.0 + 1.0 / spec.action_hz);
        let h_max = 1.0 / spec.physics_hz;
        let n_ticks = euler_steps(end - start, 1.0 / spec.physics_hz);
        let dt = (end - start) / n_ticks as f64;
        let mut ticks = Vec::with_capacity(n_ticks);
        let mut t = start;
        for k in 0..n_ticks {
            let t1 = if k + 1 == n_ticks {
                end
            } else {
                start + (k + 1) as f64 * dt
            };
            let steps = euler_steps(t1 - t, h_max);
            ticks.push(((t1 - t) / steps as f64, steps));
            t = t1;
        }
        Ok(VectorEnvs {
            inner: Inner::new(&spec.vehicle, spec.layout, spec.gains),
            spec,
            plants,
            ticks,
        })
    }

    /// The plant of `vehicle` under `spec`.
    fn plant_of(spec: &VectorSpec, vehicle: &Vehicle) -> Plant<f64> {
        let model = Quad3d::new(vehicle, spec.g, spec.layout, spec.motor_lag);
        Plant {
            ground: spec.ground == Ground::On,
            ..*model.plant()
        }
    }

    /// The number of envs.
    pub fn len(&self) -> usize {
        self.plants.len()
    }

    /// Whether there are no envs (never: [`VectorEnvs::new`] refuses n = 0).
    pub fn is_empty(&self) -> bool {
        self.plants.is_empty()
    }

    /// Values per env state: 17 with motor lag, 13 without.
    pub fn dim(&self) -> usize {
        if self.spec.motor_lag {
            FULL_DIM
        } else {
            RIGID_DIM
        }
    }

    /// Physics (RK4) steps per action period.
    pub fn substeps(&self) -> usize {
        self.ticks.iter().map(|t| t.1).sum()
    }

    /// The length of one action period [s] (1/`action_hz`).
    pub fn period(&self) -> f64 {
        1.0 / self.spec.action_hz
    }

    /// What the envs share.
    pub fn spec(&self) -> &VectorSpec {
        &self.spec
    }

    /// The nominal inner loop.
    pub fn inner(&self) -> &Inner<f64> {
        &self.inner
    }

    /// Env `i`'s plant (its numbers as the 3D model keeps them).
    pub fn plant(&self, i: usize) -> Result<&Plant<f64>, VectorError> {
        let len = self.len();
        self.plants
            .get(i)
            .ok_or(VectorError::Index { index: i, len })
    }

    /// Makes `vehicle` env `i`'s plant (domain randomisation: mass, inertia, kF, kM, arm, τm,
    /// speed range); the inner loops keep believing the nominal vehicle. Checks the vehicle.
    pub fn set_plant(&mut self, i: usize, vehicle: &Vehicle) -> Result<(), VectorError> {
        let len = self.len();
        if i >= len {
            return Err(VectorError::Index { index: i, len });
        }
        vehicle.validate()?;
        self.plants[i] = Self::plant_of(&self.spec, vehicle);
        Ok(())
    }

    /// A state at rest at `position` [m], level, with the motors (when they are states) at the
    /// nominal vehicle's hover speed.
    pub fn rest_state(&self, position: [f64; 3]) -> Vec<f64> {
        let mut x = vec![0.0; self.dim()];
        x[POS].copy_from_slice(&position);
        x[QUAT.start] = 1.0;
        if self.spec.motor_lag {
            x[MOTORS].fill(self.spec.vehicle.hover_speed(self.spec.g));
        }
        x
    }

    /// The action that hovers the nominal vehicle at the spec's level: [m·g, 0, 0, 0] for the
    /// thrust levels, the hover speed four times for motor speeds.
    pub fn hover_action(&self) -> [f64; 4] {
        let v = &self.spec.vehicle;
        match self.spec.level {
            ActionLevel::MotorSpeeds => [v.hover_speed(self.spec.g); 4],
            ActionLevel::ThrustRates | ActionLevel::ThrustAttitude => {
                [v.mass * self.spec.g, 0.0, 0.0, 0.0]
            }
        }
    }

    /// Advances envs `start..start + m`, m = `ok.len()`, by one action period (see the module
    /// docs): `states` is m × [`VectorEnvs::dim`] values, row-major, modified in place;
    /// `actions` m × 4 (at the spec's [`ActionLevel`]). Writes `ok[i]` for every env of the
    /// chunk: `true` where its state stayed finite. Where it did not, `ok[i]` is `false` and
    /// the env stops at its last finite state: its row holds the state before the step that
    /// turned it non-finite (a row that was not finite stays as it was). An action with a
    /// value that is not finite (NaN, ±∞) is not flown: `ok[i]` is `false` and the row is left
    /// unchanged. Never panics; allocates nothing. Errors (nothing is changed): `start + m`
    /// past the envs, or `states` or `actions` of the wrong length; m = 0 is a no-op.
    pub fn step(
        &self,
        start: usize,
        states: &mut [f64],
        actions: &[f64],
        ok: &mut [bool],
    ) -> Result<(), VectorError> {
        self.step_in(Width::Auto, start, states, actions, ok)
    }

    /// [`VectorEnvs::step`] with the instructions chosen by `width` (the results are the same
    /// with every width).
    pub fn step_in(
        &self,
        width: Width,
        start: usize,
        states: &mut [f64],
        actions: &[f64],
        ok: &mut [bool],
    ) -> Result<(), VectorError> {
        let count = ok.len();
        let len = self.len();
        if start.checked_add(count).is_none_or(|end| end > len) {
            return Err(VectorError::Range { start, count, len });
        }
        for (what, found, per) in [
            ("states", states.len(), self.dim()),
            ("actions", actions.len(), 4),
        ] {
            if found != count * per {
                return Err(VectorError::Length {
                    what,
                    found,
                    expected: count * per,
                    per,
                    count,
                });
            }
        }
        if count == 0 {
            return Ok(());
        }
        let plants = &self.plants[start..start + count];
        let isa = width.isa();
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx512 {
            // SAFETY: AVX-512F was detected on this CPU (`Width::isa`).
            #[allow(unsafe_code)]
            unsafe {
                chunk_avx512(self, plants, states, actions, ok)
            };
            return Ok(());
        }
        #[cfg(target_arch = "x86_64")]
        if isa == Isa::Avx2 {
            // SAFETY: AVX2 was detected on this CPU (`Width::isa`).
            #[allow(unsafe_code)]
            unsafe {
                chunk_avx2(self, plants, states, actions, ok)
            };
            return Ok(());
        }
        let _ = isa;
        chunk::<4>(self, plants, states, actions, ok);
        Ok(())
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx512f")]
unsafe fn chunk_avx512(
    env: &VectorEnvs,
    plants: &[Plant<f64>],
    states: &mut [f64],
    actions: &[f64],
    ok: &mut [bool],
) {
    chunk::<8>(env, plants, states, actions, ok)
}

#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
#[target_feature(enable = "avx2")]
unsafe fn chunk_avx2(
    env: &VectorEnvs,
    plants: &[Plant<f64>],
    states: &mut [f64],
    actions: &[f64],
    ok: &mut [bool],
) {
    chunk::<4>(env, plants, states, actions, ok)
}

/// A checked chunk of envs (their plants, states, actions and flags), N at a time, with the
/// state dimension fixed at compile time (so that each loop over the state unrolls into
/// whole-vector operations).
#[inline(always)]
fn chunk<const N: usize>(
    env: &VectorEnvs,
    plants: &[Plant<f64>],
    states: &mut [f64],
    actions: &[f64],
    ok: &mut [bool],
) {
    if env.spec.motor_lag {
        chunk_dim::<N, FULL_DIM>(env, plants, states, actions, ok)
    } else {
        chunk_dim::<N, RIGID_DIM>(env, plants, states, actions, ok)
    }
}

#[inline(always)]
fn chunk_dim<const N: usize, const D: usize>(
    env: &VectorEnvs,
    plants: &[Plant<f64>],
    states: &mut [f64],
    actions: &[f64],
    ok: &mut [bool],
) {
    let inner = env.inner.lanes::<N>();
    let mut work = Rk4Work::<N, D>::new();
    let groups = states
        .chunks_mut(N * D)
        .zip(actions.chunks(N * 4))
        .zip(ok.chunks_mut(N).zip(plants.chunks(N)));
    for ((x, a), (ok, p)) in groups {
        group::<N, D>(env, &inner, p, x, a, ok, &mut work);
    }
}

/// Up to N envs of state dimension D, one per lane; lanes past them repeat the last env and
/// are never written back.
#[inline(always)]
fn group<const N: usize, const D: usize>(
    env: &VectorEnvs,
    inner: &Inner<Lanes<N>>,
    plants: &[Plant<f64>],
    states: &mut [f64],
    actions: &[f64],
    ok: &mut [bool],
    work: &mut Rk4Work<N, D>,
) {
    let count = ok.len();
    let plant: Plant<Lanes<N>> = plant_lanes(plants, plants[0].ground);
    let env_of = |lane: usize| lane.min(count - 1);
    let mut x: [Lanes<N>; D] =
        std::array::from_fn(|j| Lanes::from_fn(|l| states[env_of(l) * D + j]));
    // Lanes whose action is not finite are not flown (their action is replaced by zeros, so
    // that they compute harmless numbers, and their rows are not written).
    let mut held = [false; N];
    let mut act = [[0.0; 4]; N];
    for (l, (h, a)) in held.iter_mut().zip(&mut act).enumerate() {
        let e = env_of(l);
        let given = &actions[e * 4..e * 4 + 4];
        if given.iter().all(|v| v.is_finite()) {
            a.copy_from_slice(given);
        } else {
            *h = true;
        }
    }
    let act: [Lanes<N>; 4] = std::array::from_fn(|j| Lanes::from_fn(|l| act[l][j]));
    let setpoint = Setpoint::new(env.spec.level, &act);
    // Lanes whose state turned non-finite: held at their last finite state from then on.
    let mut dead = [false; N];
    // No wind (the lead feeds per-lane winds through this argument).
    let wind = [Lanes::<N>::splat(0.0); 3];
    for &(h, steps) in &env.ticks {
        let u = track(inner, &setpoint, &x);
        for _ in 0..steps {
            let before = x;
            rk4_step(&plant, &mut x, &u, &wind, h, work);
            project(&plant, &mut x);
            let mut bad = dead;
            if let Some(m) = non_finite(&x) {
                for (l, b) in bad.iter_mut().enumerate() {
                    *b |= m.get(l);
                }
            }
            if bad.iter().any(|&b| b) {
                let m = crate::lanes::LaneMask::from_bools(bad);
                for (xi, bi) in x.iter_mut().zip(&before) {
                    *xi = Real::select(m, *bi, *xi);
                }
                dead = bad;
            }
        }
    }
    for (l, ok) in ok.iter_mut().enumerate() {
        if !held[l] {
            for (j, v) in states[l * D..(l + 1) * D].iter_mut().enumerate() {
                *v = x[j].0[l];
            }
        }
        *ok = !(held[l] || dead[l]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_grid_is_fly_s() {
        let e = VectorEnvs::new(VectorSpec::default(), 1).unwrap();
        assert_eq!(e.substeps(), 5);
        assert_eq!(e.dim(), 17);
        // 1/100 s in 5 steps of 2 ms, each to the last bit as fly computes it.
        let d: f64 = 1.0 / 100.0;
        let dt = d / 5.0;
        let mut t = 0.0;
        for (k, &(h, steps)) in e.ticks.iter().enumerate() {
            let t1 = if k == 4 { d } else { (k + 1) as f64 * dt };
            assert_eq!((steps, h.to_bits()), (1, (t1 - t).to_bits()));
            t = t1;
        }
        // A ratio that is not whole: 1/30 s at 500 Hz takes 17 ticks.
        let spec = VectorSpec {
            action_hz: 30.0,
            motor_lag: false,
            ..VectorSpec::default()
        };
        let e = VectorEnvs::new(spec, 3).unwrap();
        assert_eq!((e.substeps(), e.dim(), e.len()), (17, 13, 3));
    }
}
