"""Env-steps per second of ``QuadrotorVectorEnv`` through Python (``bench/python_bench.py``'s
gym part): at 1, 64, 1024 and 4096 envs, the whole ``env.step`` (actions in, observations,
rewards, terminations, autoresets out) against the Rust kernel's step alone on the same states,
alternating the two, medians of ``repeat`` runs."""

from __future__ import annotations

import statistics
import time

import numpy as np

from .._quadsim import VectorKernel
from . import QuadrotorVectorEnv


def _env_rate(n: int, steps: int, level: str = "thrust_rates") -> float:
    env = QuadrotorVectorEnv(n, action_level=level)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.05, 0.05, (16, n, 4)).astype(np.float32)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 16])
    return n * steps / (time.perf_counter() - t0)


def _kernel_rate(n: int, steps: int) -> float:
    k = VectorKernel(n)
    s = np.tile(k.rest_state([0.0, 0.0, 1.0]), (n, 1))
    a = np.tile(np.asarray(k.hover_action()), (n, 1))
    ok = np.ones(n, dtype=bool)
    t0 = time.perf_counter()
    for _ in range(steps):
        k.step(s, a, ok)
    return n * steps / (time.perf_counter() - t0)


def run(repeat: int, results: list, quick: bool = False, sizes=(1, 64, 1024, 4096), attitude: bool = False, quiet: bool = False) -> None:
    """Appends one result per size to ``results`` and prints a table (unless ``quiet``);
    ``attitude`` measures the thrust-and-attitude level instead of thrust and rates, and skips
    the kernel alone."""
    rows = []
    level = "thrust_attitude" if attitude else "thrust_rates"
    for n in sizes:
        # About 0.3 s per measurement (at least 50 steps).
        steps = max(50, int((3e5 if quick else 1e6) / max(n, 1) / (3 if n == 1 else 1)))
        steps = min(steps, 20000)
        env_r, ker_r = [], []
        for _ in range(repeat):
            env_r.append(_env_rate(n, steps, level))
            if not attitude:
                ker_r.append(_kernel_rate(n, steps))
        e = statistics.median(env_r)
        k = statistics.median(ker_r) if ker_r else float("nan")
        row = {
            "part": "gym",
            "num_envs": n,
            "action_level": level,
            "env_steps_per_s": e,
            "kernel_env_steps_per_s": k,
            "python_layer_fraction_of_kernel": k / e - 1.0,
            "rk4_steps_per_s": 5 * e,
        }
        results.append(row)
        rows.append(row)
    if quiet:
        return
    print("\n| envs | env-steps/s through Python | kernel alone | Python layer / kernel time | RK4 steps/s |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['num_envs']} | {r['env_steps_per_s']:.3g} | {r['kernel_env_steps_per_s']:.3g} | "
            f"{100 * r['python_layer_fraction_of_kernel']:.0f} % | {r['rk4_steps_per_s']:.3g} |"
        )
