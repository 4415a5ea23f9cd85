"""Learning to hover without a deep-learning framework: augmented random search (Mania, Guy and
Recht, "Simple random search of static linear policies is competitive for reinforcement
learning", NeurIPS 2018; their ARS V1-t) of a linear policy a = clip(W·obs, −1, 1) on
``QuadrotorVectorEnv`` (thrust and body-rate actions), NumPy only.

Each iteration draws ``directions`` perturbations δ of W, flies W ± ν·δ from ``starts`` random
starts each — all of them at once, one env per rollout — and moves W along the ``top``
directions by their return differences, scaled by the returns' standard deviation.

    python -m quadsim.gym.demo [--iterations 40] [--seed 0]

prints the mean distance to the goal over the last second of held-out flights, before and
after training.
"""

from __future__ import annotations

import argparse
from typing import Dict, Optional

import numpy as np

from . import QuadrotorVectorEnv


def rollout(env: QuadrotorVectorEnv, policies: np.ndarray, seed: int, steps: int) -> Dict[str, np.ndarray]:
    """Flies env i with the linear policy ``policies[i]`` (num_envs × 4 × 18) for one episode of
    ``steps`` env-steps from the starts ``seed`` draws. Returns per env the return (rewards
    summed until the episode ends), whether it ended early, and the mean distance to the goal
    over the last second of a flight that did not."""
    obs, _ = env.reset(seed=seed)
    n = env.num_envs
    ret = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    last = max(1, int(round(1.0 / env.dt)))
    dist = np.zeros(n)
    for k in range(steps):
        a = np.clip(np.einsum("nij,nj->ni", policies, obs), -1.0, 1.0).astype(np.float32)
        obs, r, term, trunc, _ = env.step(a)
        ret += np.where(alive, r, 0.0)
        if k >= steps - last:
            dist += np.where(alive, np.linalg.norm(obs[:, 0:3], axis=1), 0.0)
        alive &= ~(term | trunc)
    return {"return": ret, "crashed": ~alive, "final_distance": dist / last}


def evaluate(W: np.ndarray, seed: int, starts: int = 64, seconds: float = 3.0, threads: Optional[int] = None):
    """The policy W flown from ``starts`` random starts (drawn by ``seed``): the mean distance to
    the goal over the last second [m] of the flights and the fraction that crashed (a crashed
    flight counts as 2 m, the distance at which an episode ends)."""
    env = QuadrotorVectorEnv(starts, episode_seconds=seconds + 1.0, threads=threads)
    steps = int(round(seconds / env.dt))
    out = rollout(env, np.broadcast_to(W, (starts, 4, 18)).copy(), seed, steps)
    d = np.where(out["crashed"], 2.0, out["final_distance"])
    return float(d.mean()), float(out["crashed"].mean())


def train(
    iterations: int = 40,
    seed: int = 0,
    directions: int = 16,
    top: int = 8,
    starts: int = 4,
    step_size: float = 0.02,
    noise: float = 0.03,
    seconds: float = 2.0,
    threads: Optional[int] = None,
    verbose: bool = False,
) -> np.ndarray:
    """ARS V1-t from W = 0; returns the learned W (4 × 18)."""
    rng = np.random.default_rng(seed)
    W = np.zeros((4, 18))
    n = 2 * directions * starts
    env = QuadrotorVectorEnv(n, episode_seconds=seconds + 1.0, threads=threads)
    steps = int(round(seconds / env.dt))
    for it in range(iterations):
        delta = rng.standard_normal((directions, 4, 18))
        # Env layout: [direction][sign][start]; each (direction, sign) flies the same starts.
        pol = W + noise * np.stack([delta, -delta], axis=1)  # directions × 2 × 4 × 18
        pol = np.repeat(pol.reshape(2 * directions, 4, 18), starts, axis=0)
        out = rollout(env, pol, seed=int(rng.integers(2**31)), steps=steps)
        r = out["return"].reshape(directions, 2, starts).mean(axis=2)
        best = np.argsort(-np.maximum(r[:, 0], r[:, 1]))[:top]
        sd = r[best].std()
        if sd > 0:
            W = W + step_size / (top * sd) * np.einsum("k,kij->ij", r[best, 0] - r[best, 1], delta[best])
        if verbose:
            print(f"iteration {it + 1:3d}: mean return {r.mean():8.2f}")
    return W


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--iterations", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    before = evaluate(np.zeros((4, 18)), seed=12345)
    W = train(a.iterations, a.seed, verbose=True)
    after = evaluate(W, seed=12345)
    print(f"zero policy:    mean distance over the last second {before[0]:.3f} m, {100 * before[1]:.0f} % crashed")
    print(f"learned policy: mean distance over the last second {after[0]:.3f} m, {100 * after[1]:.0f} % crashed")


if __name__ == "__main__":
    main()
