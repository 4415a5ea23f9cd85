"""Env-steps per second of ``QuadrotorVectorEnv`` through Python (``bench/python_bench.py``'s
gym part): at 1, 64, 1024 and 4096 envs, the whole ``env.step`` (actions in, observations,
rewards, terminations, autoresets out) with random actions from the default random starts,
medians of ``repeat`` runs. The time inside the one Rust call of a step (``step_observe``:
physics, observations, rewards) is measured in the same run, so the Python layer's share is
(whole step − Rust call) / Rust call; the bare kernel (``VectorKernel.step``, physics only, of
hovering vehicles) is measured alternately for comparison."""

from __future__ import annotations

import statistics
import time

import numpy as np

from .._quadsim import VectorKernel
from . import QuadrotorVectorEnv


class _Timed:
    """A VectorKernel whose step_observe calls are timed."""

    def __init__(self, kernel):
        self._k = kernel
        self.seconds = 0.0

    def step_observe(self, *args):
        t0 = time.perf_counter()
        self._k.step_observe(*args)
        self.seconds += time.perf_counter() - t0

    def __getattr__(self, name):
        return getattr(self._k, name)


def _env_rate(n: int, steps: int, level: str = "thrust_rates"):
    """(env-steps/s, seconds per step inside the Rust call, seconds per step in all)."""
    env = QuadrotorVectorEnv(n, action_level=level)
    env.reset(seed=0)
    timed = _Timed(env._core.kernel)
    env._core.kernel = timed
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.05, 0.05, (16, n, 4)).astype(np.float32)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 16])
    total = time.perf_counter() - t0
    return n * steps / total, timed.seconds / steps, total / steps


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
        env_r, ker_r, share = [], [], []
        for _ in range(repeat):
            rate, rust, whole = _env_rate(n, steps, level)
            env_r.append(rate)
            share.append((whole - rust) / rust)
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
            "python_layer_fraction_of_rust_call": statistics.median(share),
            "whole_step_over_bare_kernel": k / e - 1.0,
            "rk4_steps_per_s": 5 * e,
        }
        results.append(row)
        rows.append(row)
    if quiet:
        return
    print("\n| envs | env-steps/s through Python | RK4 steps/s | Python layer / time in the Rust call | bare kernel (physics of hovering vehicles) | whole step / bare kernel − 1 |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['num_envs']} | {r['env_steps_per_s']:.3g} | {r['rk4_steps_per_s']:.3g} | "
            f"{100 * r['python_layer_fraction_of_rust_call']:.0f} % | {r['kernel_env_steps_per_s']:.3g} | "
            f"{100 * r['whole_step_over_bare_kernel']:.0f} % |"
        )
