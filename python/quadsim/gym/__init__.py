"""Gymnasium environments over quadsim's SIMD batch: a 3D quadrotor (the Crazyflie by default)
under an inner loop in Rust, stepped in SIMD lanes on all cores.

- ``QuadrotorVectorEnv(num_envs, task=..., action_level=...)``: a ``gymnasium.vector.VectorEnv``
  (next-step autoreset, float32 observations and actions, seeding);
- ``QuadrotorEnv(task=...)``: one env, registered as ``quadsim/Hover-v0``, ``quadsim/Goal-v0``
  and ``quadsim/Circle-v0`` (``gymnasium.make("quadsim/Hover-v0")`` after ``import quadsim.gym``).

The physics: RK4 at ``physics_hz`` (500 Hz) with motor lag, actions held for 1/``action_hz``
(100 Hz: 5 RK4 steps per env-step); the inner loop runs at every physics step. A flight in an
env is bitwise the flight alone (``quadsim.sim::vector`` in the Rust library).

Tasks (``task``), with the reference p_ref(t), v_ref(t):

- ``"hover"``: hold the goal (0, 0, 1) m from a random start near it;
- ``"goal"``: fly to a goal drawn per episode in a 2 m box around (0, 0, 1) m, from a start near
  (0, 0, 1) m;
- ``"circle"``: track a horizontal circle of radius 1 m around (0, 0, 1) m, one lap per 6 s
  (p_ref = c + r·(cos ωt − 1, sin ωt, 0)), from a start near its first point.

Observation (18 float32): p − p_ref [m] (3), v − v_ref [m/s] (3), the rotation matrix body →
world, row by row (9), body rates [rad/s] (3).

Action (4 float32 in [−1, 1], clipped), by ``action_level``:

- ``"thrust_rates"`` (default): collective thrust m·g·(1 + a0) [N], body rates ``max_rate``·a1..3
  [rad/s] (``max_rate`` 10 rad/s);
- ``"thrust_attitude"``: thrust m·g·(1 + a0), roll and pitch ``max_tilt``·a1, a2 [rad]
  (``max_tilt`` 0.6 rad), yaw π·a3 [rad];
- ``"motor_speeds"``: ω_hover·(1 + a) [rad/s] per motor (the plant clamps to its limits).

m, g and ω_hover are the nominal vehicle's: an action of zeros hovers it.

Reward per step: 1 − ‖p − p_ref‖ − 0.1·‖v − v_ref‖ − 0.05·‖ω‖ (1 at the reference, at rest).
An episode terminates when the vehicle is more than ``max_distance`` (2 m) from the reference,
tilted more than 80°, on the ground (z ≤ 0) or its state is not finite (a non-finite action
counts as that); it is truncated after ``episode_seconds`` (5 s).

Domain randomisation at reset, from a dict of the same forms as a ``[sweep]`` table
(docs/sweeps.md): each key maps to a number or to ``{"uniform": [lo, hi]}``,
``{"normal": {"mean": m, "sd": s, "low": lo, "high": hi}}`` (truncated by redrawing) or
``{"grid": [v1, v2, ...]}`` (one drawn at random). Keys: ``vehicle.mass``, ``vehicle.ixx``,
``vehicle.iyy``, ``vehicle.izz``, ``vehicle.k_f``, ``vehicle.motor_time_constant``,
``initial.position[i]``, ``initial.velocity[i]``, ``initial.attitude_deg[i]`` (roll, pitch,
yaw, Z-Y-X), ``initial.body_rates[i]``. The defaults (``DEFAULT_START``) put the start within
±0.5 m and ±0.5 m/s of the reference's first point, tilted up to ±15°, yawed up to ±30°,
turning up to ±0.5 rad/s. Draws come from the env's generator (``reset(seed=...)``): a seed gives
the same episodes.
"""

from __future__ import annotations

import math
from typing import Any, Dict, Optional

import numpy as np

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.vector import VectorEnv
    from gymnasium.vector.utils import batch_space
except ImportError as e:  # pragma: no cover - depends on the environment
    raise ImportError("quadsim.gym needs gymnasium: pip install 'quadsim[gym]'") from e

try:
    from gymnasium.vector import AutoresetMode
except ImportError:  # pragma: no cover - gymnasium < 1.1
    from gymnasium.vector.vector_env import AutoresetMode

from .._quadsim import VectorKernel

__all__ = ["QuadrotorVectorEnv", "QuadrotorEnv", "DEFAULT_START", "TASKS", "ACTION_LEVELS"]

TASKS = ("hover", "goal", "circle")
ACTION_LEVELS = ("thrust_rates", "thrust_attitude", "motor_speeds")

CENTER = np.array([0.0, 0.0, 1.0])
CIRCLE_RADIUS = 1.0
CIRCLE_PERIOD = 6.0
GOAL_BOX = 1.0
# Tilted more than 80° ends an episode.
MIN_COS_TILT = math.cos(math.radians(80.0))
OBS_BOUND = 100.0

DEFAULT_START: Dict[str, Any] = {
    **{f"initial.position[{i}]": {"uniform": [-0.5, 0.5]} for i in range(3)},
    **{f"initial.velocity[{i}]": {"uniform": [-0.5, 0.5]} for i in range(3)},
    "initial.attitude_deg[0]": {"uniform": [-15.0, 15.0]},
    "initial.attitude_deg[1]": {"uniform": [-15.0, 15.0]},
    "initial.attitude_deg[2]": {"uniform": [-30.0, 30.0]},
    **{f"initial.body_rates[{i}]": {"uniform": [-0.5, 0.5]} for i in range(3)},
}

_VEHICLE_KEYS = {
    "vehicle.mass": "mass_kg",
    "vehicle.ixx": "Ixx_kg_m2",
    "vehicle.iyy": "Iyy_kg_m2",
    "vehicle.izz": "Izz_kg_m2",
    "vehicle.k_f": "kF_N_per_rad2_s2",
    "vehicle.motor_time_constant": "motor_time_constant_s",
}
# The start's offsets in the order VectorKernel.reset_rows takes them.
_START_KEYS = [
    f"initial.{name}[{i}]" for name in ("position", "velocity", "attitude_deg", "body_rates") for i in range(3)
]
_INITIAL_KEYS = set(_START_KEYS)


def _check_randomize(randomize: Dict[str, Any]) -> Dict[str, Any]:
    out = {}
    for key, spec in randomize.items():
        if key not in _VEHICLE_KEYS and key not in _INITIAL_KEYS:
            raise ValueError(
                f"randomize: unknown key {key!r}; the keys are {sorted(_VEHICLE_KEYS)} and "
                "initial.position/velocity/attitude_deg/body_rates[0..2]"
            )
        if isinstance(spec, (int, float)) and not isinstance(spec, bool):
            if not math.isfinite(spec):
                raise ValueError(f"randomize: {key}: {spec} is not a finite number")
        elif isinstance(spec, dict) and len(spec) == 1:
            (kind, v), = spec.items()
            if kind == "uniform":
                lo, hi = v
                if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                    raise ValueError(f"randomize: {key}: uniform needs finite [low, high] with low <= high, got {v}")
            elif kind == "normal":
                m, sd = v["mean"], v["sd"]
                lo, hi = v.get("low", -math.inf), v.get("high", math.inf)
                if not (math.isfinite(m) and math.isfinite(sd) and sd >= 0 and lo < hi and lo <= m <= hi):
                    raise ValueError(f"randomize: {key}: normal needs finite mean, sd >= 0 and low < high around the mean, got {v}")
            elif kind == "grid":
                if not v or not all(math.isfinite(x) for x in v):
                    raise ValueError(f"randomize: {key}: grid needs finite values, got {v}")
            else:
                raise ValueError(f"randomize: {key}: a distribution is uniform, normal or grid, got {kind!r}")
        else:
            raise ValueError(f"randomize: {key}: give a number or one of uniform / normal / grid, got {spec!r}")
        out[key] = spec
    return out


def _draw(spec: Any, rng: np.random.Generator, n: int) -> np.ndarray:
    if not isinstance(spec, dict):
        return np.full(n, float(spec))
    (kind, v), = spec.items()
    if kind == "uniform":
        return rng.uniform(v[0], v[1], n)
    if kind == "grid":
        return np.asarray(v, dtype=float)[rng.integers(0, len(v), n)]
    m, sd = v["mean"], v["sd"]
    lo, hi = v.get("low", -math.inf), v.get("high", math.inf)
    x = rng.normal(m, sd, n)
    bad = (x < lo) | (x > hi)
    while bad.any():  # truncated by redrawing, as sweeps do
        x[bad] = rng.normal(m, sd, int(bad.sum()))
        bad = (x < lo) | (x > hi)
    return x


class _Core:
    """The envs' shared machinery: states, references, rewards, resets (n envs)."""

    def __init__(
        self,
        n: int,
        task: str,
        action_level: str,
        vehicle: str,
        physics_hz: float,
        action_hz: float,
        motor_lag: bool,
        episode_seconds: float,
        randomize: Optional[Dict[str, Any]],
        max_distance: float,
        max_rate: float,
        max_tilt: float,
        threads: Optional[int],
    ):
        if task not in TASKS:
            raise ValueError(f"task must be one of {TASKS}, got {task!r}")
        if action_level not in ACTION_LEVELS:
            raise ValueError(f"action_level must be one of {ACTION_LEVELS}, got {action_level!r}")
        for name, v in (("episode_seconds", episode_seconds), ("max_distance", max_distance), ("max_rate", max_rate), ("max_tilt", max_tilt)):
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive finite number, got {v!r}")
        self.kernel = VectorKernel(
            n,
            vehicle=vehicle,
            level=action_level,
            physics_hz=physics_hz,
            action_hz=action_hz,
            motor_lag=motor_lag,
            ground=True,
            threads=threads,
        )
        self.n = n
        self.task = task
        self.level = action_level
        self.dt = self.kernel.period
        self.max_steps = max(1, int(round(episode_seconds / self.dt)))
        self.max_distance = float(max_distance)
        self.max_rate = float(max_rate)
        self.max_tilt = float(max_tilt)
        self.nominal = self.kernel.nominal()
        self.mg = self.nominal["mass_kg"] * 9.81
        self.w_hover = self.nominal["hover_speed_rad_s"]
        spec = dict(DEFAULT_START)
        spec.update(_check_randomize(randomize or {}))
        self.randomize = spec
        self.randomizes_vehicle = any(k in _VEHICLE_KEYS for k in spec)
        # Uniform draws in one call (the common case), the others one by one.
        self._uniform = [k for k, v in spec.items() if isinstance(v, dict) and "uniform" in v]
        self._lo = np.array([spec[k]["uniform"][0] for k in self._uniform], dtype=float)
        self._hi = np.array([spec[k]["uniform"][1] for k in self._uniform], dtype=float)
        self._other = [k for k in spec if k not in self._uniform]
        # Where the uniform draws go among the start's offsets.
        self._uni_js = [j for j, k in enumerate(self._uniform) if k in _INITIAL_KEYS]
        self._uni_cols = [_START_KEYS.index(self._uniform[j]) for j in self._uni_js]
        self._other_start = [(j, k) for j, k in enumerate(_START_KEYS) if k in self._other]
        dim = self.kernel.dim
        self.states = np.zeros((n, dim))
        self.rest = self.kernel.rest_state([0.0, 0.0, 0.0])
        self.ok = np.ones(n, dtype=bool)
        self.steps = np.zeros(n, dtype=np.int64)
        self.goal = np.tile(CENTER, (n, 1))
        self.zeros3 = np.zeros((n, 3))
        # Physical action = offset + scale·clip(a, −1, 1) (the module's docs).
        if action_level == "motor_speeds":
            self.offset = [self.w_hover] * 4
            self.scale = [self.w_hover] * 4
        elif action_level == "thrust_rates":
            self.offset = [self.mg, 0.0, 0.0, 0.0]
            self.scale = [self.mg, self.max_rate, self.max_rate, self.max_rate]
        else:
            self.offset = [self.mg, 0.0, 0.0, 0.0]
            self.scale = [self.mg, self.max_tilt, self.max_tilt, math.pi]
        self.obs = np.zeros((n, 18), dtype=np.float32)
        self.reward = np.zeros(n)
        self.terminated = np.zeros(n, dtype=bool)
        self.distance = np.zeros(n)

    # The reference of each env at its step count.
    def reference(self):
        t = self.steps * self.dt
        if self.task == "circle":
            w = 2 * math.pi / CIRCLE_PERIOD
            c, s = np.cos(w * t), np.sin(w * t)
            p = self.goal.copy()
            p[:, 0] += CIRCLE_RADIUS * (c - 1)
            p[:, 1] += CIRCLE_RADIUS * s
            v = np.zeros_like(p)
            v[:, 0] = -CIRCLE_RADIUS * w * s
            v[:, 1] = CIRCLE_RADIUS * w * c
            return p, v
        return self.goal, self.zeros3

    def reset_envs(self, idx: np.ndarray, rng: np.random.Generator, state: Optional[np.ndarray] = None):
        """New episodes for envs `idx`: a drawn start (or `state`, n × dim), a goal, plants."""
        k = len(idx)
        if k == 0:
            return
        self.steps[idx] = 0
        self.ok[idx] = True
        if self.task == "goal":
            self.goal[idx] = CENTER + rng.uniform(-GOAL_BOX, GOAL_BOX, (k, 3))
        else:
            self.goal[idx] = CENTER
        draw = {}
        u = rng.uniform(self._lo, self._hi, (k, len(self._uniform))) if self._uniform else None
        for j, key in enumerate(self._uniform):
            if key in _VEHICLE_KEYS:
                draw[key] = u[:, j]
        for key in self._other:
            draw[key] = _draw(self.randomize[key], rng, k)
        if self.randomizes_vehicle:
            cols = {}
            for key, name in _VEHICLE_KEYS.items():
                cols[key] = draw[key] if key in draw else np.full(k, self.nominal[name])
            self.kernel.set_plants(
                np.asarray(idx, dtype=np.int64),
                cols["vehicle.mass"],
                cols["vehicle.ixx"],
                cols["vehicle.iyy"],
                cols["vehicle.izz"],
                cols["vehicle.k_f"],
                cols["vehicle.motor_time_constant"],
            )
        if state is not None:
            self.states[idx] = state
            return
        start, _ = self.reference()
        d = np.zeros((k, 12))
        if self._uni_js:
            d[:, self._uni_cols] = u[:, self._uni_js]
        for j, key in self._other_start:
            d[:, j] = draw[key]
        self.kernel.reset_rows(self.states, np.asarray(idx, dtype=np.int64), np.ascontiguousarray(start[idx]), d)

    def step(self, actions: np.ndarray):
        """One env-step of every env (normalised float32 actions, n × 4): the physics, then the
        observations, rewards and terminations, in one call into Rust. Returns new arrays."""
        self.steps += 1
        p_ref, v_ref = self.reference()
        # Fresh outputs every step (np.empty costs nothing until Rust writes them): the arrays a
        # step returns are never overwritten by a later step.
        n = self.n
        self.obs = np.empty((n, 18), dtype=np.float32)
        self.reward = np.empty(n)
        self.terminated = np.empty(n, dtype=bool)
        self.distance = np.empty(n)
        self.kernel.step_observe(
            self.states, actions, self.ok, self.offset, self.scale, p_ref, v_ref,
            self.obs, self.reward, self.terminated, self.distance, self.max_distance, MIN_COS_TILT,
        )
        truncated = (self.steps >= self.max_steps) & ~self.terminated
        return self.obs, self.reward, self.terminated, truncated, self.distance

    def observe_envs(self, index: Optional[np.ndarray]) -> None:
        """Recomputes the buffers' rows of the envs `index` (every env for None)."""
        p_ref, v_ref = self.reference()
        self.kernel.observe(
            self.states, p_ref, v_ref, self.ok, self.obs, self.reward, self.terminated,
            self.distance, self.max_distance, MIN_COS_TILT, index,
        )

    def outcome(self):
        """Observations, rewards, terminations, truncations and distances of every env, computed
        in Rust (`VectorKernel.observe`); copies."""
        self.observe_envs(None)
        truncated = (self.steps >= self.max_steps) & ~self.terminated
        return self.obs.copy(), self.reward.copy(), self.terminated.copy(), truncated, self.distance.copy()


def _spaces():
    # Components beyond ±100 (m, m/s, rad/s) are clipped: an env that far out has terminated.
    obs = spaces.Box(-OBS_BOUND, OBS_BOUND, shape=(18,), dtype=np.float32)
    act = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
    return obs, act


class QuadrotorVectorEnv(VectorEnv):
    """``num_envs`` quadrotors stepped together in Rust (see the module's docs for the task,
    observation, action, reward and termination). Next-step autoreset: the step after an env's
    episode ends resets it, returning its first observation with reward 0.

    ``reset(seed=..., options={"state": X})`` starts every env from the states ``X``
    (num_envs × dim, the Rust model's order: position, velocity, quaternion, body rates, motor
    speeds) instead of drawing them; ``info["state"]`` and ``states`` hold the current states.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int = 64,
        *,
        task: str = "hover",
        action_level: str = "thrust_rates",
        vehicle: str = "crazyflie",
        physics_hz: float = 500.0,
        action_hz: float = 100.0,
        motor_lag: bool = True,
        episode_seconds: float = 5.0,
        randomize: Optional[Dict[str, Any]] = None,
        max_distance: float = 2.0,
        max_rate: float = 10.0,
        max_tilt: float = 0.6,
        threads: Optional[int] = None,
    ):
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        self._core = _Core(num_envs, task, action_level, vehicle, physics_hz, action_hz, motor_lag, episode_seconds, randomize, max_distance, max_rate, max_tilt, threads)
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = _spaces()
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(None)
        self.render_mode = None

    @property
    def states(self) -> np.ndarray:
        """The envs' states (num_envs × dim, float64; a copy)."""
        return self._core.states.copy()

    @property
    def dt(self) -> float:
        """Seconds per env-step."""
        return self._core.dt

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        if seed is not None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(seed)
        c = self._core
        state = None
        if options and "state" in options:
            state = np.asarray(options["state"], dtype=np.float64)
            if state.shape != c.states.shape:
                raise ValueError(f"options['state'] must be {c.states.shape}, got {state.shape}")
        c.reset_envs(np.arange(self.num_envs), self._np_random, state)
        self._autoreset[:] = False
        obs, *_ = c.outcome()
        return obs, {}

    def step(self, actions):
        c = self._core
        a = np.ascontiguousarray(actions, dtype=np.float32)
        if a.shape != (self.num_envs, 4):
            raise ValueError(f"actions must be ({self.num_envs}, 4), got {a.shape}")
        obs, reward, terminated, truncated, _ = c.step(a)
        resetting = np.flatnonzero(self._autoreset)
        if len(resetting):
            c.reset_envs(resetting, self._np_random)
            c.observe_envs(resetting)  # their first observation
            reward[resetting] = 0.0
            terminated[resetting] = False
            truncated[resetting] = False
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, {}

    def close(self, **kwargs):
        pass


class QuadrotorEnv(gymnasium.Env):
    """One quadrotor (the vector env's machinery with one env; see the module's docs).
    ``reset(options={"state": x})`` starts from the state ``x``."""

    metadata = {"render_modes": []}

    def __init__(self, task: str = "hover", **kwargs: Any):
        kwargs.setdefault("threads", 1)
        self._core = _Core(1, task, kwargs.pop("action_level", "thrust_rates"), kwargs.pop("vehicle", "crazyflie"), kwargs.pop("physics_hz", 500.0), kwargs.pop("action_hz", 100.0), kwargs.pop("motor_lag", True), kwargs.pop("episode_seconds", 5.0), kwargs.pop("randomize", None), kwargs.pop("max_distance", 2.0), kwargs.pop("max_rate", 10.0), kwargs.pop("max_tilt", 0.6), kwargs.pop("threads"))
        if kwargs:
            raise TypeError(f"unknown arguments {sorted(kwargs)}")
        self.observation_space, self.action_space = _spaces()
        self.render_mode = None

    @property
    def state(self) -> np.ndarray:
        """The state (dim, float64; a copy)."""
        return self._core.states[0].copy()

    def reset(self, *, seed: Optional[int] = None, options: Optional[Dict[str, Any]] = None):
        super().reset(seed=seed)
        state = None
        if options and "state" in options:
            state = np.asarray(options["state"], dtype=np.float64).reshape(1, -1)
            if state.shape != self._core.states.shape:
                raise ValueError(f"options['state'] must have {self._core.states.shape[1]} values, got {state.size}")
        self._core.reset_envs(np.arange(1), self.np_random, state)
        obs, *_ = self._core.outcome()
        return obs[0], {}

    def step(self, action):
        c = self._core
        a = np.ascontiguousarray(action, dtype=np.float32)
        if a.size != 4:
            raise ValueError(f"the action must have 4 values, got {a.size}")
        obs, reward, terminated, truncated, dist = c.step(a.reshape(1, 4))
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), {"distance": float(dist[0])}


def register() -> None:
    """Registers ``quadsim/Hover-v0``, ``quadsim/Goal-v0`` and ``quadsim/Circle-v0`` (done at
    import; again is harmless)."""
    for name, task in (("Hover", "hover"), ("Goal", "goal"), ("Circle", "circle")):
        env_id = f"quadsim/{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="quadsim.gym:QuadrotorEnv", kwargs={"task": task}, vector_entry_point="quadsim.gym:QuadrotorVectorEnv")


register()
