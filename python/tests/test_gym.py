"""The Gymnasium environments: the vector env against single envs bit for bit, Gymnasium's own
checker, seeding, autoreset, domain randomisation against closed-form physics, bad input."""

import math

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import quadsim.gym as qg  # noqa: E402
from gymnasium.utils.env_checker import check_env  # noqa: E402


def still(**extra):
    """Randomisation that starts every env at rest, level, at the reference."""
    d = {k: 0.0 for k in qg.DEFAULT_START}
    d.update(extra)
    return d


@pytest.mark.parametrize("level", qg.ACTION_LEVELS)
def test_the_vector_env_equals_n_single_envs_bitwise(level):
    n, steps = 7, 60  # 7: one full lane group and a partial one
    vec = qg.QuadrotorVectorEnv(n, action_level=level, threads=2)
    obs, _ = vec.reset(seed=11)
    x0 = vec.states
    rng = np.random.default_rng(3)
    actions = rng.uniform(-0.1, 0.1, (steps, n, 4)).astype(np.float32)
    singles = [qg.QuadrotorEnv(action_level=level) for _ in range(n)]
    for i, e in enumerate(singles):
        o, _ = e.reset(options={"state": x0[i]})
        assert np.array_equal(o, obs[i])
    for k in range(steps):
        obs, r, term, trunc, _ = vec.step(actions[k])
        s = vec.states
        for i, e in enumerate(singles):
            o, ri, ti, tri, _ = e.step(actions[k, i])
            assert np.array_equal(o.view(np.uint32), obs[i].view(np.uint32))
            assert ri == r[i] and (ti, tri) == (term[i], trunc[i])
            assert np.array_equal(e.state.view(np.uint64), s[i].view(np.uint64))
        if term.any() or trunc.any():
            break  # the vector env resets an ended env on the next step, a single one does not
    assert k >= 20


@pytest.mark.parametrize("env_id", ["quadsim/Hover-v0", "quadsim/Goal-v0", "quadsim/Circle-v0"])
def test_registered_envs_pass_gymnasiums_checker(env_id):
    env = gymnasium.make(env_id)
    check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == (18,)
    assert env.action_space.shape == (4,) and env.action_space.dtype == np.float32


def test_make_imports_the_module_itself():
    env = gymnasium.make("quadsim.gym:quadsim/Circle-v0")
    assert env.reset(seed=1)[0].shape == (18,)


def test_vector_env_spaces_and_make_vec():
    env = qg.QuadrotorVectorEnv(5)
    assert env.single_observation_space.shape == (18,)
    assert env.observation_space.shape == (5, 18) and env.action_space.shape == (5, 4)
    assert env.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    v = gymnasium.make_vec("quadsim/Hover-v0", num_envs=3, vectorization_mode="vector_entry_point")
    o, _ = v.reset(seed=2)
    assert o.shape == (3, 18)


def test_seeds_reproduce_the_episodes():
    def run(seed):
        env = qg.QuadrotorVectorEnv(16, randomize={"vehicle.mass": {"uniform": [0.027, 0.033]}})
        out = [env.reset(seed=seed)[0]]
        a = np.full((16, 4), 0.05, dtype=np.float32)
        for _ in range(300):  # past several autoresets
            out.append(env.step(a)[0])
        return np.stack(out)

    a, b, c = run(5), run(5), run(6)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_next_step_autoreset():
    env = qg.QuadrotorVectorEnv(4, randomize=still())
    env.reset(seed=0)
    a = np.zeros((4, 4), dtype=np.float32)
    a[2] = np.nan  # env 2's action is not flown: it ends
    obs, r, term, trunc, _ = env.step(a)
    assert term.tolist() == [False, False, True, False] and r[2] == 0.0
    obs, r, term, trunc, _ = env.step(np.zeros((4, 4), dtype=np.float32))
    # The step after the end: env 2 starts again (at the reference, at rest: obs 0 but R).
    assert not term.any() and r[2] == 0.0
    assert np.allclose(obs[2, :6], 0.0) and np.allclose(obs[2, 6:15], np.eye(3).ravel())
    # Truncation after episode_seconds.
    env = qg.QuadrotorVectorEnv(2, randomize=still(), episode_seconds=0.05)
    env.reset(seed=0)
    for k in range(5):
        _, _, term, trunc, _ = env.step(np.zeros((2, 4), dtype=np.float32))
    assert trunc.all() and not term.any()


def test_mass_randomisation_changes_the_plant_as_physics_says():
    # Zero actions command the nominal vehicle's hover thrust m0·g, level and not turning:
    # a vehicle of mass m accelerates at (m0/m − 1)·g, z(t) = 1 + (m0/m − 1)·g·t²/2.
    m0 = qg.QuadrotorVectorEnv(1)._core.nominal["mass_kg"]
    masses = [0.9 * m0, m0, 1.1 * m0]
    env = qg.QuadrotorVectorEnv(3, randomize=still(**{"vehicle.mass": {"grid": masses}}))
    env.reset(seed=0)
    steps = 30
    for _ in range(steps):
        obs, *_ = env.step(np.zeros((3, 4), dtype=np.float32))
    t = steps * env.dt
    z = env.states[:, 2]
    # Which mass each env drew is not known here; the heights must be one of the three.
    expect = sorted(1 + (m0 / m - 1) * 9.81 * t * t / 2 for m in masses)
    for zi in z:
        assert min(abs(zi - e) for e in expect) < 1e-6 * max(1.0, abs(zi)), (zi, expect)


def test_reward_and_termination_follow_their_definitions():
    env = qg.QuadrotorVectorEnv(1, randomize=still(**{"initial.position[0]": 0.3, "initial.velocity[1]": 0.4}))
    obs, _ = env.reset(seed=0)
    assert obs[0, 0] == pytest.approx(0.3) and obs[0, 4] == pytest.approx(0.4)
    obs, r, *_ = env.step(np.zeros((1, 4), dtype=np.float32))
    x = env.states[0]
    ep = np.linalg.norm(x[0:3] - [0, 0, 1])
    ev = np.linalg.norm(x[3:6])
    assert r[0] == pytest.approx(1 - ep - 0.1 * ev - 0.05 * np.linalg.norm(x[10:13]), rel=1e-12)
    # Out of bounds: 2 m from the goal ends the episode.
    far = qg.QuadrotorVectorEnv(1, randomize=still(**{"initial.position[0]": 2.5}))
    far.reset(seed=0)
    _, _, term, _, _ = far.step(np.zeros((1, 4), dtype=np.float32))
    assert term[0]


def test_circle_reference_moves_on_the_circle():
    env = qg.QuadrotorVectorEnv(1, task="circle", randomize=still())
    obs, _ = env.reset(seed=0)
    assert np.allclose(obs[0, 0:3], 0.0)  # starts on the circle's first point
    w = 2 * math.pi / 6.0
    assert obs[0, 4] == pytest.approx(-1.0 * w, rel=1e-6)  # v − v_ref with v_ref = (0, r·ω, 0)


@pytest.mark.parametrize(
    "make, exc, text",
    [
        (lambda: qg.QuadrotorVectorEnv(0), ValueError, "num_envs"),
        (lambda: qg.QuadrotorVectorEnv(2, task="loop"), ValueError, "task"),
        (lambda: qg.QuadrotorVectorEnv(2, action_level="torque"), ValueError, "action_level"),
        (lambda: qg.QuadrotorVectorEnv(2, randomize={"vehicle.colour": 1.0}), ValueError, "unknown key"),
        (lambda: qg.QuadrotorVectorEnv(2, randomize={"vehicle.mass": {"uniform": [2, 1]}}), ValueError, "low <= high"),
        (lambda: qg.QuadrotorVectorEnv(2, randomize={"vehicle.mass": {"uniform": [-1, 0]}}).reset(seed=0), ValueError, "mass"),
        (lambda: qg.QuadrotorVectorEnv(2, physics_hz=50, action_hz=100), ValueError, "must not exceed"),
        (lambda: qg.QuadrotorVectorEnv(2, vehicle="blimp"), ValueError, "blimp"),
        (lambda: qg.QuadrotorVectorEnv(2, episode_seconds=0), ValueError, "episode_seconds"),
    ],
)
def test_bad_arguments_are_refused(make, exc, text):
    with pytest.raises(exc, match=text):
        make()


def test_bad_actions_and_states_are_refused():
    env = qg.QuadrotorVectorEnv(3)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"\(3, 4\)"):
        env.step(np.zeros((2, 4), dtype=np.float32))
    with pytest.raises(ValueError, match="state"):
        env.reset(options={"state": np.zeros((2, 17))})
    # Infinite actions are clipped to the box; NaN ends the episode without touching the state.
    x = env.states
    a = np.zeros((3, 4), dtype=np.float32)
    a[0] = np.inf
    a[1] = np.nan
    _, _, term, _, _ = env.step(a)
    assert term[1] and np.array_equal(env.states[1], x[1])


def test_the_demo_learns_to_hover_from_random_starts():
    from quadsim.gym import demo

    # The held-out starts (seed 12345): the threshold is half their mean distance from the goal,
    # i.e. the learned policy must at least halve the error it starts with, on every flight
    # (none may crash).
    starts = demo.starts_of(12345, 64)
    start_distance = np.linalg.norm(starts[:, 0:3] - [0.0, 0.0, 1.0], axis=1).mean()
    assert 0.4 < start_distance < 0.6  # E|U(-0.5, 0.5)^3| = 0.48 m
    zero, zero_crashed = demo.evaluate(np.zeros((4, demo.FEATURES)))
    assert zero > 1.0 and zero_crashed > 0.5  # doing nothing drifts off and crashes
    W = demo.train(seed=0)
    learned, crashed = demo.evaluate(W)
    assert crashed == 0.0
    assert learned < 0.5 * start_distance, (learned, start_distance)
