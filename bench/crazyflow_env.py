"""Crazyflow's vector environment, measured like quadsim's (bench/python_bench.py runs it with
the interpreter that has crazyflow installed: a virtual environment of its own, since it
brings JAX and MuJoCo).

ReachPosEnv on CPU JAX (float32), the first-principles dynamics, RK4 (``--integrator``; its
environments default to Euler), the simulation at 500 Hz and
the environment at 100 Hz (5 physics steps per env-step), attitude actions (collective thrust
and roll/pitch/yaw, its inner loop at 500 Hz): the closest to quadsim's
``QuadrotorVectorEnv(action_level="thrust_attitude")``. Prints one JSON line per size:
env-steps per second through Python, the median of ``--repeat`` timed runs after a warm-up that
compiles the step.

    python bench/crazyflow_env.py --sizes 1,64,1024,4096 --repeat 3
"""

import argparse
import json
import statistics
import time

import numpy as np


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1,64,1024,4096")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--steps", type=int, default=0, help="steps per timed run (default: about 0.5 s of work)")
    ap.add_argument("--integrator", default="rk4", choices=["euler", "rk4"], help="the simulation's integrator (the environments build theirs with Euler; rk4 is quadsim's)")
    a = ap.parse_args()
    import functools

    import jax
    import crazyflow  # noqa: F401
    import crazyflow.envs.drone_env as drone_env
    from crazyflow.dynamics import Dynamics
    from crazyflow.envs import ReachPosEnv

    # DroneEnv builds its Sim without an integrator argument (Euler); pass ours.
    drone_env.Sim = functools.partial(drone_env.Sim, integrator=a.integrator)

    for n in map(int, a.sizes.split(",")):
        env = ReachPosEnv(num_envs=n, freq=100, dynamics=Dynamics.first_principles, device="cpu")
        env.reset(seed=0)
        low, high = env.single_action_space.low, env.single_action_space.high
        rng = np.random.default_rng(0)
        mid = (low + high) / 2
        actions = (mid + 0.05 * (high - low) * rng.uniform(-1, 1, (16, n, low.shape[-1]))).astype(np.float32)
        for k in range(20):  # compile and warm up
            obs, *_ = env.step(actions[k % 16])
        jax.block_until_ready(obs)
        steps = a.steps or max(20, min(5000, int(2e5 / n)))
        rates = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            for k in range(steps):
                obs, r, term, trunc, _ = env.step(actions[k % 16])
            jax.block_until_ready(r)
            rates.append(n * steps / (time.perf_counter() - t0))
        env.close()
        print(json.dumps({"part": "crazyflow", "num_envs": n, "env_steps_per_s": statistics.median(rates), "integrator": a.integrator, "jax": jax.__version__}), flush=True)


if __name__ == "__main__":
    main()
