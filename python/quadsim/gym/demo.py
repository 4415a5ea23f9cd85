"""Learning to hover without a deep-learning framework: augmented random search (Mania, Guy and
Recht, "Simple random search of static linear policies is competitive for reinforcement
learning", NeurIPS 2018: their ARS V1-t) of a linear policy a = clip(W·[obs, 1], −1, 1) on
``QuadrotorVectorEnv`` with collective-thrust-and-attitude actions (the attitude loop in Rust),
NumPy only.

Each iteration draws ``directions`` perturbations δ of W, flies W + ν·δ and W − ν·δ from the
same ``starts`` random starts — every rollout in one env of one vector env, all at once — and
moves W along the ``top`` best directions by their return differences, scaled by the step
size over the standard deviation of those returns. W starts at zero (hover thrust, level, yaw
0: the vehicle drifts off with its start velocity and most flights crash); the yaw row stays
zero.

    python -m quadsim.gym.demo [--iterations 150] [--seed 0]

prints the mean distance to the goal over the last second of 3 s held-out flights from 64 random
starts, before and after training (a crashed flight counts as 2 m, where its episode ends).
"""

from __future__ import annotations

import argparse
import time
from typing import Dict, Optional, Tuple

import numpy as np

from . import QuadrotorVectorEnv

LEVEL = "thrust_attitude"
FEATURES = 19  # the 18 observations and a constant


def features(obs: np.ndarray) -> np.ndarray:
    """The policy's input: the observation and a constant 1."""
    return np.concatenate([obs, np.ones((len(obs), 1), dtype=np.float32)], axis=1)


def starts_of(seed: int, count: int) -> np.ndarray:
    """``count`` random start states (the environment's default distribution), from ``seed``."""
    src = QuadrotorVectorEnv(count, action_level=LEVEL)
    src.reset(seed=seed)
    return src.states


def rollout(env: QuadrotorVectorEnv, policies: np.ndarray, starts: np.ndarray, steps: int) -> Dict[str, np.ndarray]:
    """Flies env i with the linear policy ``policies[i]`` (num_envs × 4 × 19) for ``steps``
    env-steps from start ``starts[i % len(starts)]``. Returns per env the return (rewards until
    the episode ends), whether it ended early, and the mean distance to the goal over the last
    second of a flight that did not."""
    n = env.num_envs
    obs, _ = env.reset(seed=0, options={"state": np.tile(starts, (n // len(starts), 1))})
    ret = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    last = max(1, int(round(1.0 / env.dt)))
    dist = np.zeros(n)
    for k in range(steps):
        a = np.clip(np.einsum("nij,nj->ni", policies, features(obs)), -1.0, 1.0).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        ret += np.where(alive, r, 0.0)
        if k >= steps - last:
            dist += np.where(alive, np.linalg.norm(obs[:, 0:3], axis=1), 0.0)
        alive &= ~(term | trunc)
    return {"return": ret, "crashed": ~alive, "final_distance": dist / last}


def evaluate(W: np.ndarray, seed: int = 12345, count: int = 64, seconds: float = 3.0) -> Tuple[float, float]:
    """The policy W flown from ``count`` random starts drawn by ``seed``: the mean distance to
    the goal over the last second [m] (a crashed flight counts as 2 m) and the fraction that
    crashed."""
    env = QuadrotorVectorEnv(count, action_level=LEVEL, episode_seconds=seconds + 1.0)
    steps = int(round(seconds / env.dt))
    out = rollout(env, np.broadcast_to(W, (count, 4, FEATURES)).copy(), starts_of(seed, count), steps)
    d = np.where(out["crashed"], 2.0, out["final_distance"])
    return float(d.mean()), float(out["crashed"].mean())


def train(
    iterations: int = 150,
    seed: int = 0,
    directions: int = 16,
    top: int = 8,
    starts: int = 4,
    step_size: float = 0.03,
    noise: float = 0.1,
    seconds: float = 3.0,
    verbose: bool = False,
) -> np.ndarray:
    """ARS V1-t from W = 0; returns the learned W (4 × 19)."""
    rng = np.random.default_rng(seed)
    W = np.zeros((4, FEATURES))
    env = QuadrotorVectorEnv(2 * directions * starts, action_level=LEVEL, episode_seconds=seconds + 1.0)
    steps = int(round(seconds / env.dt))
    for it in range(iterations):
        delta = rng.standard_normal((directions, 4, FEATURES))
        delta[:, 3] = 0.0  # yaw stays commanded at 0
        # Env layout [direction][sign][start]: both signs of a direction fly the same starts.
        pol = (W + noise * np.stack([delta, -delta], axis=1)).reshape(2 * directions, 4, FEATURES)
        pol = np.repeat(pol, starts, axis=0)
        out = rollout(env, pol, starts_of(int(rng.integers(2**31)), starts), steps)
        r = out["return"].reshape(directions, 2, starts).mean(axis=2)
        best = np.argsort(-np.maximum(r[:, 0], r[:, 1]))[:top]
        sd = r[best].std()
        if sd > 0:
            W = W + step_size / (top * sd) * np.einsum("k,kij->ij", r[best, 0] - r[best, 1], delta[best])
        if verbose and (it + 1) % 10 == 0:
            print(f"iteration {it + 1:4d}: mean return {r.mean():7.2f} of {steps}")
    return W


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=150)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    before = evaluate(np.zeros((4, FEATURES)))
    t0 = time.perf_counter()
    W = train(a.iterations, a.seed, verbose=True)
    secs = time.perf_counter() - t0
    after = evaluate(W)
    print(f"trained in {secs:.1f} s")
    print(f"zero policy:    mean distance over the last second {before[0]:.3f} m, {100 * before[1]:.0f} % crashed")
    print(f"learned policy: mean distance over the last second {after[0]:.3f} m, {100 * after[1]:.0f} % crashed")


if __name__ == "__main__":
    main()
