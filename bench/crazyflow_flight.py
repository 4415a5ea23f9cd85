"""Crazyflow's bare simulator on quadsim's batch case, like for like (bench/compare.sh runs it
with the interpreter of a virtual environment of its own, since Crazyflow brings JAX and MuJoCo).

The case is ``bench_cases batch`` (crates/quadsim/examples/bench_cases.rs): independent 3 s hover
flights of a Crazyflie, one drone per world, each starting up to ±0.1 m off the setpoint
(0, 0, 1) — world s starts at (0.1 sin 0.37 s, 0.1 cos 0.53 s, 1 + 0.1 sin 0.71 s), at rest,
level, its rotors at hover speed — with Crazyflow 0.4's

- first-principles dynamics (``Dynamics.first_principles``: rigid body, the rotor speeds
  integrated as states like quadsim's motor lag; 17 states);
- RK4 (``Integrator.rk4``; Crazyflow's default is Euler), the simulation at 500 Hz (dt = 2 ms);
- state control (``Control.state``: its Mellinger position controller, attitude controller and
  force/torque-to-rotor-speed mixer, the Crazyflie firmware's cascade), every stage at 500 Hz,
  i.e. every step, as quadsim's SE(3) controller runs every step.

The whole 1500-step flight of all worlds is one compiled call: ``Sim.step(1500)`` is
Crazyflow's own ``jax.jit`` over a ``jax.lax.scan`` of its step pipeline (controllers, rotor
command clip, integrator, floor clip), so Python is out of the loop; the timed call is exactly
what a Crazyflow user runs. For each batch size: build the Sim, compile and run one flight
(warm-up), then the median of ``--repeat`` timed flights from the same initial data, each ended
by ``jax.block_until_ready``. Steps/s are flight-steps per second, worlds × 1500 / time, as
quadsim's figure. The flight is checked: the worlds' mean distance from the setpoint at the end
must be finite and at most ``--max-error`` m (exit status 1 otherwise). With cf2x_L250's gains
Crazyflow's Mellinger controller settles within about 1 s to a steady altitude offset of about
−3.6 cm (its thrust-to-PWM ``mass_thrust`` rescaling; the clamped integral term removes it only
slowly) and to a few millimetres horizontally: that offset is most of the reported error.

What still differs from quadsim's case:
- float32 (Crazyflow's JAX default) against quadsim's float64;
- Crazyflow's model adds linear body drag (its ``drag_matrix``), the propellers' gyroscopic and
  reaction torques, an affine-quadratic thrust and torque curve in RPM and an asymmetric,
  quadratic rotor-speed response (spin-up and spin-down), where quadsim's has thrust k_f ω²,
  a first-order motor lag and no aerodynamics (aero off in the batch case);
- its controller is the firmware's Mellinger cascade (with integral terms and PWM clipping),
  quadsim's the SE(3) geometric controller of Lee et al.;
- its drone is ``cf2x_L250`` (32.8 g Crazyflie 2.x; quadsim's Crazyflie is RotorPy's, 30 g);
- the parallelism is XLA's, quadsim's rayon over chunks of SIMD lanes. On one CPU device XLA
  still spreads some of the work over extra threads (1.3–1.7 cores busy at 256–2000 worlds
  here), so ``--threads 1`` pins it to one thread for the one-core comparison;
  ``--devices N`` shards the worlds over N host devices with Crazyflow's own world mesh
  (``Sim(mesh=world_mesh(devices))``, XLA's ``--xla_force_host_platform_device_count``), its
  way to use every core. The JSON reports the cores busy (process CPU time / wall time).

Prints one JSON line: the best size's figures, every size's, the compile time and the check.

    ~/.cache/quadsim-bench/crazyflow-venv/bin/python bench/crazyflow_flight.py \\
        --sizes 256,2000,8192 --repeat 3 [--threads 1 | --devices 2]
"""

import argparse
import json
import math
import os
import statistics
import sys
import time

STEPS = 1500  # 3 s at 500 Hz
FREQ = 500
SETPOINT = (0.0, 0.0, 1.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256,2000,8192", help="comma-separated numbers of worlds")
    ap.add_argument("--repeat", type=int, default=3, help="timed flights per size (median)")
    ap.add_argument("--devices", type=int, default=1, help="CPU devices to shard the worlds over with Crazyflow's world mesh (0: one per core)")
    ap.add_argument("--threads", type=int, default=0, help="1: pin XLA's intra-op work to one thread; 0: XLA's default")
    ap.add_argument("--drone", default="cf2x_L250")
    ap.add_argument("--max-error", type=float, default=0.05, help="largest mean final distance from the setpoint (m)")
    a = ap.parse_args()

    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    devices = a.devices or os.cpu_count()
    flags = os.environ.get("XLA_FLAGS", "").split()
    if devices > 1:
        flags.append(f"--xla_force_host_platform_device_count={devices}")
    if a.threads == 1:
        flags += ["--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1"]
    elif a.threads != 0:
        sys.exit("--threads takes 0 (XLA's default) or 1")
    os.environ["XLA_FLAGS"] = " ".join(flags)

    import contextlib
    import importlib.metadata

    # MuJoCo's MJX prints "Failed to import warp" on stdout when importing; stdout is for the
    # JSON line only.
    with contextlib.redirect_stdout(sys.stderr):
        import jax
        import jax.numpy as jnp
        import numpy as np

        from crazyflow.control import Control
        from crazyflow.dynamics import Dynamics
        from crazyflow.sim import Sim
        from crazyflow.sim.integration import Integrator
        from crazyflow.sim.sharding import world_mesh

    mesh = None
    if devices > 1:
        cpus = jax.devices("cpu")
        if len(cpus) < devices:
            sys.exit(f"crazyflow_flight: {len(cpus)} CPU devices, {devices} asked for")
        mesh = world_mesh(cpus[:devices])

    sizes = {}
    final_errors = []
    for n in map(int, a.sizes.split(",")):
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(sys.stderr):
            sim = Sim(
                n_worlds=n,
                n_drones=1,
                drone=a.drone,
                dynamics=Dynamics.first_principles,
                control=Control.state,
                integrator=Integrator.rk4,
                freq=FREQ,
                state_freq=FREQ,
                attitude_freq=FREQ,
                body_rate_freq=FREQ,
                force_torque_freq=FREQ,
                device="cpu",
                mesh=mesh,
            )
        build_s = time.perf_counter() - t0
        p = sim.data.params
        # Hover rotor speed (RPM): k0 + k1 w + k2 w^2 = m g / 4.
        k0, k1, k2 = (float(v) for v in np.asarray(p.rpm2thrust).reshape(-1)[:3])
        f = float(np.asarray(p.mass).reshape(-1)[0]) * -float(np.asarray(p.gravity_vec)[2]) / 4
        w_hover = (-k1 + math.sqrt(k1 * k1 - 4 * k2 * (k0 - f))) / (2 * k2)
        s = np.arange(n, dtype=np.float64)
        pos = np.stack([0.1 * np.sin(0.37 * s), 0.1 * np.cos(0.53 * s), 1.0 + 0.1 * np.sin(0.71 * s)], axis=-1)
        st = sim.data.states

        def placed(x, like):  # keep each array where Crazyflow put it (sharded over the mesh)
            return jax.device_put(jnp.asarray(x, dtype=like.dtype), like.sharding)

        states = st.replace(
            pos=placed(pos[:, None, :], st.pos),
            rotor_vel=placed(np.full(st.rotor_vel.shape, w_hover), st.rotor_vel),
        )
        sim.data = sim.data.replace(states=states)
        cmd = np.zeros((n, 1, 16), dtype=np.float32)
        cmd[..., 0:3] = SETPOINT
        cmd[..., 12] = 1.0  # identity attitude quaternion (xyzw): yaw 0
        sim.state_control(placed(cmd, sim.data.controls.state.staged_cmd))
        data0 = sim.data
        target = jnp.asarray(SETPOINT, dtype=data0.states.pos.dtype)

        def flight():
            sim.data = data0
            sim.step(STEPS)  # one compiled call: jit(scan(step pipeline, length=1500))
            return jax.block_until_ready(sim.data.states.pos)

        t0 = time.perf_counter()
        flight()
        first_s = time.perf_counter() - t0
        times, cpu = [], []
        for _ in range(a.repeat):
            c0, t0 = time.process_time(), time.perf_counter()
            end = flight()
            times.append(time.perf_counter() - t0)
            cpu.append((time.process_time() - c0) / times[-1])
        med = statistics.median(times)
        dist = np.asarray(jnp.linalg.norm(end[:, 0, :] - target, axis=-1), dtype=np.float64)
        err = float(dist.mean()) if np.all(np.isfinite(dist)) else float("nan")
        final_errors.append(err)
        sizes[str(n)] = {
            "median_s": med,
            "steps_per_s": n * STEPS / med,
            "first_call_s": first_s,
            "cores_busy": statistics.median(cpu),  # process CPU time / wall time while timed
            "compile_s": max(first_s - med, 0.0),
            "build_s": build_s,
            "final_error_m": err,
            "final_error_max_m": float(dist.max()),
            "final_z_mean_m": float(np.asarray(end[:, 0, 2], dtype=np.float64).mean()),
            "final_xy_error_m": float(np.linalg.norm(np.asarray(end[:, 0, :2], dtype=np.float64), axis=-1).mean()),
        }
        print(f"   crazyflow {n} worlds on {devices} device(s): {med:.3f} s, {n * STEPS / med:.3e} steps/s, first call {first_s:.1f} s, "
              f"final error {err:.2e} m", file=sys.stderr, flush=True)
        del sim, data0

    best = max(sizes, key=lambda k: sizes[k]["steps_per_s"])
    b = sizes[best]
    worst_err = max(final_errors, key=lambda v: math.inf if v != v else v)
    print(json.dumps({
        "tool": "crazyflow",
        "case": "batch",
        "version": importlib.metadata.version("crazyflow"),
        "jax": jax.__version__,
        "dtype": str(jnp.zeros(()).dtype),
        "drone": a.drone,
        "flights": int(best),
        "steps": int(best) * STEPS,
        "median_s": b["median_s"],
        "steps_per_s": b["steps_per_s"],
        "compile_s": b["compile_s"],
        "sizes": sizes,
        "final_error_m": worst_err,
        "final_z_mean_m": b["final_z_mean_m"],
        "final_xy_error_m": b["final_xy_error_m"],
        "devices": devices,
        "pinned": a.threads == 1,
        "threads": devices if a.threads == 1 else max(devices, round(b["cores_busy"])),
        "cores_busy": b["cores_busy"],
        "xla_flags": os.environ["XLA_FLAGS"],
        "repeat": a.repeat,
    }), flush=True)
    if not (worst_err <= a.max_error):
        sys.exit(f"crazyflow_flight: mean final distance from the setpoint {worst_err} m (limit {a.max_error} m)")


if __name__ == "__main__":
    main()
