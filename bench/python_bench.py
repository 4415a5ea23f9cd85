"""The Python package's benchmarks (issue 11, item 5), in one process, alternating the tools:

1. ``quadsim.ode45`` against ``scipy.integrate.solve_ivp`` (RK45, MATLAB's defaults for both:
   RelTol 1e-3, AbsTol 1e-6) with the same Python right-hand side; the callback dominates both,
   so the figure of merit is the time per right-hand-side call, and the overhead per call beyond
   calling the function itself from a Python loop;
2. a Python controller's cost per tick (``quadsim.run(..., controller=f)``) against the same
   flight's built-in controller;
3. the Gymnasium vector environment's env-steps per second through Python at 1, 64, 1024 and
   4096 environments, and Crazyflow's vector environment where it is installed.

Run it with the package installed (``pip install .``), from the repository's root:

    python bench/python_bench.py [--quick] [--json FILE]

It prints a Markdown table per part and the medians as JSON lines.
"""

import argparse
import json
import statistics
import sys
import time

import numpy as np

import quadsim


def timed(fn, repeat):
    ts = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return ts, out


def part_ode(repeat, results):
    from scipy.integrate import solve_ivp

    def f(t, y):
        return -2.0 * y + t

    rows = []
    problems = [
        ("y' = -2y + t on [0, 10] (MATLAB's 97 calls)", f, [0.0, 10.0], [0.0]),
        (
            "van der Pol mu = 1 on [0, 2000]",
            lambda t, y: np.array([y[1], (1 - y[0] * y[0]) * y[1] - y[0]]),
            [0.0, 2000.0],
            [2.0, 0.0],
        ),
    ]

    def alone(fun, y0):
        """Calling the function itself from a Python loop: the floor both tools stand on."""
        y = np.array(y0, dtype=float)
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            for i in range(10000):
                fun(0.1 * i, y)
            ts.append((time.perf_counter() - t0) / 10000)
        return statistics.median(ts)

    for name, fun, span, y0 in problems:
        q_times, s_times = [], []
        q_n = s_n = 0
        for _ in range(repeat):  # alternate the two tools
            t0 = time.perf_counter()
            r = quadsim.ode45(fun, span, y0)
            q_times.append(time.perf_counter() - t0)
            q_n = r.stats.function_evaluations
            t0 = time.perf_counter()
            s = solve_ivp(fun, span, y0, method="RK45", rtol=1e-3, atol=1e-6)
            s_times.append(time.perf_counter() - t0)
            s_n = s.nfev
        q, s = statistics.median(q_times), statistics.median(s_times)
        per_call_f = alone(fun, y0)
        row = {
            "part": "ode",
            "problem": name,
            "quadsim_s": q,
            "scipy_s": s,
            "quadsim_calls": q_n,
            "scipy_calls": s_n,
            "quadsim_us_per_call": 1e6 * q / q_n,
            "scipy_us_per_call": 1e6 * s / s_n,
            "f_alone_us": 1e6 * per_call_f,
        }
        results.append(row)
        rows.append(row)
    print("\n| problem | quadsim.ode45 | solve_ivp RK45 | calls (quadsim / scipy) | µs per call (quadsim / scipy) | overhead per call beyond f (quadsim / scipy) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['problem']} | {1e3 * r['quadsim_s']:.2f} ms | {1e3 * r['scipy_s']:.2f} ms | "
            f"{r['quadsim_calls']} / {r['scipy_calls']} | {r['quadsim_us_per_call']:.2f} / {r['scipy_us_per_call']:.2f} | "
            f"{r['quadsim_us_per_call'] - r['f_alone_us']:.2f} / {r['scipy_us_per_call'] - r['f_alone_us']:.2f} µs "
            f"(f alone: {r['f_alone_us']:.2f} µs) |"
        )


def part_controller(repeat, results):
    import math

    cf = next(v for v in quadsim.vehicles() if v["name"] == "crazyflie")
    hover = math.sqrt(cf["mass_kg"] * 9.81 / (4 * cf["kF_N_per_rad2_s2"]))
    scen = {
        "name": "bench_py_controller",
        "model": {"kind": "3d", "ground": False, "motor_dynamics": True},
        "initial": {"position": [0.0, 0.0, 1.0]},
        "solver": {"method": "rk4", "dt": 0.002},
        "controller": {"kind": "geometric", "rate_hz": 500},
        "mission": {"waypoints": [{"position": [0.0, 0.0, 1.0], "hold": 10.0}]},
    }

    def ctrl(t, x, ref):
        return [hover, hover, hover, hover]

    py_t, rs_t = [], []
    ticks = 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        r = quadsim.run(scen, controller=ctrl)
        py_t.append(time.perf_counter() - t0)
        ticks = len(r.t)
        t0 = time.perf_counter()
        quadsim.run(scen)
        rs_t.append(time.perf_counter() - t0)
    py, rs = statistics.median(py_t), statistics.median(rs_t)
    row = {
        "part": "controller",
        "ticks": ticks,
        "python_s": py,
        "builtin_s": rs,
        "us_per_tick_python": 1e6 * py / ticks,
        "us_per_tick_builtin": 1e6 * rs / ticks,
    }
    results.append(row)
    print("\n| 10 s 3D flight, 500 Hz, RK4 2 ms, motor lag | wall time | per tick |")
    print("|---|---|---|")
    print(f"| Python controller (returns hover speeds) | {1e3 * py:.1f} ms | {row['us_per_tick_python']:.2f} µs |")
    print(f"| built-in geometric controller | {1e3 * rs:.1f} ms | {row['us_per_tick_builtin']:.2f} µs |")


def crazyflow(python, repeat, results):
    """Crazyflow's vector environment (bench/crazyflow_env.py) with the interpreter that has
    it, alternating with quadsim's at the same sizes; the ratios at equal size."""
    import os
    import subprocess

    from quadsim.gym import bench as gym_bench

    python = python or sys.executable
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "crazyflow_env.py")
    probe = subprocess.run([python, "-c", "import crazyflow"], capture_output=True)
    if probe.returncode != 0:
        print("\n(crazyflow is not installed for " + python + ": its part is skipped)", file=sys.stderr)
        return
    sizes = (1, 64, 1024, 4096)
    rows = []
    for integrator in ("rk4", "euler"):
        cf = {n: [] for n in sizes}
        for _ in range(repeat):  # alternate: Crazyflow at every size, then quadsim at every size
            out = subprocess.run([python, script, "--sizes", ",".join(map(str, sizes)), "--repeat", "1", "--integrator", integrator], capture_output=True, text=True, check=True)
            for line in out.stdout.splitlines():
                if not line.startswith("{"):
                    continue  # MuJoCo's warnings
                r = json.loads(line)
                cf[r["num_envs"]].append(r["env_steps_per_s"])
        for n in sizes:
            qs = []
            for _ in range(repeat):
                tmp = []
                gym_bench.run(1, tmp, quick=True, sizes=(n,), attitude=True, quiet=True)
                qs.append(tmp[0]["env_steps_per_s"])
            row = {"part": "crazyflow_vs_quadsim", "integrator": integrator, "num_envs": n, "crazyflow_env_steps_per_s": statistics.median(cf[n]), "quadsim_env_steps_per_s": statistics.median(qs)}
            row["ratio"] = row["quadsim_env_steps_per_s"] / row["crazyflow_env_steps_per_s"]
            results.append(row)
            rows.append(row)
    print("\n| envs | Crazyflow integrator | Crazyflow env-steps/s | quadsim env-steps/s (thrust_attitude) | quadsim / Crazyflow |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['num_envs']} | {r['integrator']} | {r['crazyflow_env_steps_per_s']:.3g} | {r['quadsim_env_steps_per_s']:.3g} | {r['ratio']:.1f}× |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="fewer repeats (a smoke run)")
    ap.add_argument("--json", help="append the results as JSON lines to this file")
    ap.add_argument("--parts", default="ode,controller,gym", help="comma-separated parts to run")
    ap.add_argument("--crazyflow-python", help="an interpreter with crazyflow installed (default: this one, if it has it)")
    a = ap.parse_args()
    repeat = 3 if a.quick else 11
    results = []
    parts = a.parts.split(",")
    if "ode" in parts:
        part_ode(repeat, results)
    if "controller" in parts:
        part_controller(repeat, results)
    if "gym" in parts:
        try:
            from quadsim.gym import bench as gym_bench
        except ImportError as e:
            print(f"\n(gym part skipped: {e})", file=sys.stderr)
        else:
            gym_bench.run(repeat, results, quick=a.quick)
            crazyflow(a.crazyflow_python, 3 if a.quick else 5, results)
    for r in results:
        print(json.dumps(r))
    if a.json:
        with open(a.json, "a") as f:
            for r in results:
                f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    main()
