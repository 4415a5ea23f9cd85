#!/usr/bin/env bash
# quadsim against SciPy's solve_ivp, Octave's ode45, RotorPy and the ode_solvers crate on this
# machine (issue 5, item 3), in one command, from anywhere:
#
#     bash bench/compare.sh
#
# Builds crates/quadsim/examples/bench_cases.rs and the quadsim binary (release; into
# $CARGO_TARGET_DIR when set, else the workspace's target/), installs Octave (apt-get) and
# scipy/rotorpy (pip) only when they are missing, runs every case of every tool, times
# `quadsim sweep` from 10^3 to 10^6 samples (wall time and peak RSS), and writes the section
# between the compare.sh markers of bench/RESULTS.md (with the raw JSON lines of all runs at its
# end). Repeats can be changed with the environment: QS_REPEAT_LAB (2000),
# QS_REPEAT_ARENSTORF (200), QS_REPEAT_FLIGHT (50), QS_REPEAT_BATCH (7), PY_REPEAT_ODE (20),
# PY_REPEAT_ROTORPY (3), PY_REPEAT_3D (3), OCTAVE_REPEAT (10), OCTAVE_REPEAT_3D (3); the largest
# sweep with QS_SWEEP_MAX (1000000).
#
# Crazyflow like for like (bench/crazyflow_flight.py, the batch case's hover flights in
# Crazyflow's simulator, the whole flight one compiled JAX call): crazyflow is installed with pip
# into a virtual environment of its own, QS_CRAZYFLOW_VENV
# (~/.cache/quadsim-bench/crazyflow-venv), when it is missing there; QS_CRAZYFLOW_ROUNDS (3)
# rounds alternate `bench_cases batch --repeat QS_REPEAT_BATCH_CF` (3) with Crazyflow on one thread
# and sharded over one CPU device per core, QS_REPEAT_CRAZYFLOW (3) timed flights per batch size
# of QS_CRAZYFLOW_SIZES (256,2000,8192); about 4 minutes on 2 cores. QS_SKIP_CRAZYFLOW=1
# skips it (as does a failed install: the section then says so).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
TARGET="${CARGO_TARGET_DIR:-$ROOT/target}"
EXE="$TARGET/release/examples/bench_cases"
QUADSIM="$TARGET/release/quadsim"
RAW="$(mktemp /tmp/quadsim-compare.XXXXXX.jsonl)"
SWEEP_OUT="$(mktemp -d /tmp/quadsim-compare-sweep.XXXXXX)"
trap 'rm -rf "$RAW" "$SWEEP_OUT"' EXIT
OUT="$ROOT/bench/RESULTS.md"

echo "== building bench_cases and quadsim (release)" >&2
cargo build --release -p quadsim --example bench_cases -p quadsim-cli --bin quadsim >&2

if ! command -v octave-cli >/dev/null 2>&1; then
    echo "== installing Octave" >&2
    if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
    $SUDO apt-get update >&2
    $SUDO apt-get install -y octave >&2
fi
if ! python3 -c "import scipy, numpy" >/dev/null 2>&1; then
    echo "== installing scipy" >&2
    python3 -m pip install scipy numpy >&2
fi
if ! python3 -c "import rotorpy" >/dev/null 2>&1; then
    echo "== installing rotorpy" >&2
    python3 -m pip install rotorpy >&2
fi
# Crazyflow (JAX on CPU, MuJoCo) in a virtual environment of its own; a failed install skips its
# part instead of stopping the run.
CF_VENV="${QS_CRAZYFLOW_VENV:-$HOME/.cache/quadsim-bench/crazyflow-venv}"
CF_PY="$CF_VENV/bin/python"
CRAZYFLOW_STATUS=ok
if [ "${QS_SKIP_CRAZYFLOW:-0}" = 1 ]; then
    CRAZYFLOW_STATUS="skipped (QS_SKIP_CRAZYFLOW=1)"
elif ! "$CF_PY" -c "import crazyflow" >/dev/null 2>&1; then
    echo "== installing crazyflow into $CF_VENV" >&2
    if ! { python3 -m venv "$CF_VENV" && "$CF_PY" -m pip install crazyflow; } >&2 \
        || ! "$CF_PY" -c "import crazyflow" >/dev/null 2>&1; then
        CRAZYFLOW_STATUS="skipped: installing crazyflow into $CF_VENV failed"
        echo "== $CRAZYFLOW_STATUS" >&2
    fi
fi

: >"$RAW"
echo "== quadsim" >&2
"$EXE" lab1d --repeat "${QS_REPEAT_LAB:-2000}" >>"$RAW"
"$EXE" arenstorf --repeat "${QS_REPEAT_ARENSTORF:-200}" >>"$RAW"
"$EXE" flight3d --repeat "${QS_REPEAT_FLIGHT:-50}" >>"$RAW"
"$EXE" flight3d_rhs --repeat "${QS_REPEAT_FLIGHT:-50}" >>"$RAW"
"$EXE" flight3d_zoh --repeat "${QS_REPEAT_FLIGHT:-50}" >>"$RAW"
"$EXE" horizon >>"$RAW"
"$EXE" batch --repeat "${QS_REPEAT_BATCH:-7}" >>"$RAW"
"$EXE" ports --repeat 7 >>"$RAW"
echo "== ode_solvers" >&2
"$EXE" ode_solvers --repeat "${QS_REPEAT_ARENSTORF:-200}" >>"$RAW"
echo "== SciPy solve_ivp and RotorPy" >&2
python3 bench/compare_scipy.py --repeat-ode "${PY_REPEAT_ODE:-20}" \
    --repeat-rotorpy "${PY_REPEAT_ROTORPY:-3}" --repeat-3d "${PY_REPEAT_3D:-3}" >>"$RAW"
echo "== Octave ode45" >&2
# Octave 7 may print "error: ignoring const execution_exception& while preparing to exit" on
# stderr after a successful script; only the JSON lines on stdout count.
OCT_OUT="$(REPEAT="${OCTAVE_REPEAT:-10}" REPEAT_3D="${OCTAVE_REPEAT_3D:-3}" \
    octave-cli --no-gui --norc bench/compare_octave.m || true)"
printf '%s\n' "$OCT_OUT" | grep '^{' >>"$RAW"
if [ "$CRAZYFLOW_STATUS" = ok ]; then
    # Rounds alternate quadsim's batch case with Crazyflow's, so that both see the same state of
    # the machine; the quadsim lines are renamed batch_vs_crazyflow.
    CF_ROUNDS="${QS_CRAZYFLOW_ROUNDS:-3}"
    # Crazyflow on one core (XLA pinned to one thread), then on every core (the worlds sharded
    # over one CPU device per core).
    CF_RUNS=("--devices 1 --threads 1")
    if [ "$(nproc)" -gt 1 ]; then CF_RUNS+=("--devices $(nproc)"); fi
    echo "== Crazyflow against quadsim's batch, $CF_ROUNDS alternating rounds" >&2
    for round in $(seq "$CF_ROUNDS"); do
        "$EXE" batch --repeat "${QS_REPEAT_BATCH_CF:-3}" \
            | sed 's/"case":"batch"/"case":"batch_vs_crazyflow"/' >>"$RAW"
        for cf_args in "${CF_RUNS[@]}"; do
            echo "   round $round: Crazyflow $cf_args" >&2
            rc=0
            # shellcheck disable=SC2086 # cf_args is a list of options
            CF_OUT="$("$CF_PY" bench/crazyflow_flight.py --sizes "${QS_CRAZYFLOW_SIZES:-256,2000,8192}" \
                --repeat "${QS_REPEAT_CRAZYFLOW:-3}" $cf_args)" || rc=$?
            printf '%s\n' "$CF_OUT" | grep '^{' >>"$RAW" || true
            if [ "$rc" -ne 0 ]; then
                CRAZYFLOW_STATUS="failed: bench/crazyflow_flight.py $cf_args exited $rc in round $round"
                echo "== $CRAZYFLOW_STATUS" >&2
                break 2
            fi
        done
    done
fi
echo "== quadsim sweep, 10^3 .. ${QS_SWEEP_MAX:-1000000} samples" >&2
python3 - "$QUADSIM" "$ROOT/examples/sweep_mass_tilt_3d.toml" "$SWEEP_OUT" \
    "${QS_SWEEP_MAX:-1000000}" >>"$RAW" <<'EOF_SWEEP'
import json, os, subprocess, sys, time
exe, scenario, out, largest = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
n = 1000
while n <= largest:
    t0 = time.perf_counter()
    p = subprocess.Popen([exe, "sweep", scenario, "--samples", str(n), "--out", out],
                         stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    if status != 0:
        sys.exit(f"quadsim sweep --samples {n} failed ({status})")
    # ru_maxrss is in KiB on Linux; wait4 reports this child alone.
    print(json.dumps({"tool": "quadsim", "case": "sweep", "samples": n, "wall_s": wall,
                      "peak_rss_mib": usage.ru_maxrss / 1024, "jobs": os.cpu_count()}), flush=True)
    print(f"   {n} samples: {wall:.2f} s, {usage.ru_maxrss / 1024:.1f} MiB", file=sys.stderr)
    n *= 10
EOF_SWEEP
cat "$RAW" >&2

OCTAVE_VERSION="$(octave-cli --version 2>/dev/null | head -1 || true)"
RUSTC_VERSION="$(rustc --version)"
CPU="$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//' || true)"
export OCTAVE_VERSION RUSTC_VERSION CPU CRAZYFLOW_STATUS
python3 - "$RAW" "$OUT" <<'EOF'
import datetime
import importlib.metadata
import json
import os
import platform
import statistics
import sys

import numpy
import scipy

raw, out = sys.argv[1], sys.argv[2]
rows = [json.loads(line) for line in open(raw) if line.startswith("{")]
by = {}
for r in rows:
    if r["case"] not in ("horizon", "sweep", "batch_vs_crazyflow") and r["tool"] != "crazyflow":
        by[(r["tool"], r["case"])] = r
horizon = [r for r in rows if r["case"] == "horizon"]
sweeps = [r for r in rows if r["case"] == "sweep"]
b = by[("quadsim", "batch")]


def t(s):
    if s >= 1:
        return f"{s:.3f} s"
    if s >= 1e-3:
        return f"{s * 1e3:.3f} ms"
    return f"{s * 1e6:.2f} µs"


def e(v):
    return "–" if v != v else f"{v:.2e}"


def per_eval(r):
    return r["median_s"] / r["evals"]


L = []
L.append("## quadsim against SciPy, Octave, RotorPy and ode_solvers (`bash bench/compare.sh`)\n")
L.append(
    f"Generated by `bash bench/compare.sh` on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC; "
    f"{os.cpu_count()} cores ({os.environ.get('CPU', '?')}), load average {os.getloadavg()[0]:.2f} at the end. "
    f"{os.environ.get('RUSTC_VERSION', '')}; Python {platform.python_version()}, numpy {numpy.__version__}, "
    f"scipy {scipy.__version__}, rotorpy {importlib.metadata.version('rotorpy')}; "
    f"{os.environ.get('OCTAVE_VERSION', 'Octave ?')}; ode_solvers 0.6. One run; this shared VM scatters "
    "single timings by ±20–50 % from run to run.\n"
)
L.append(
    "Cases (`crates/quadsim/examples/bench_cases.rs`, `bench/compare_scipy.py`, `bench/compare_octave.m`):\n\n"
    "- **lab1d**: the lab's 1D ascend z'' = 0.2·g on [0, 5] s at ode45's defaults (rtol 1e-3, atol 1e-6); "
    "error against the analytic solution.\n"
    "- **arenstorf**: one period of the Arenstorf orbit at rtol = atol = 1e-9; error |y(T) − y0|.\n"
    "- **flight3d**: 10 s of the 3D Crazyflie (17 states: motor lag on, aero off) tracking a circle "
    "(r = 1 m, 4 s per lap) with the SE(3) geometric controller inside the right-hand side, RK45 at rtol 1e-6, "
    "atol 1e-8, the same equations in every tool (final tracking errors agree to 1e-10 m). *quadsim "
    "sim::fly* is the library call a user makes (trajectory with the commanded motor speeds at every "
    "output row); *quadsim ode45* integrates the very closure given to ode_solvers (solver level, like "
    "`[t, y] = ode45(...)` and `solve_ivp`).\n"
    "- **flight3d_zoh**: the same flight as RotorPy runs it (`SE3Control` + `Multirotor.step(state, control, "
    "0.01)`): controller at 100 Hz, its command held, one RK45 solve per 0.01 s at scipy's default "
    "tolerances (quadsim: `Timing::Periodic`, ode45 at rtol 1e-3, atol 1e-6, largest step 0.01 s).\n\n"
    "Wall times are medians of in-process repetitions of the solver call alone (no process start).\n"
)
L.append("| case | tool | wall time (median) | derivative evaluations | time / evaluation | end-point error | quadsim speed-up |")
L.append("|---|---|---|---|---|---|---|")
label = {
    "quadsim": "quadsim ode45",
    "ode_solvers": "ode_solvers Dopri5",
    "scipy": "SciPy solve_ivp RK45",
    "octave": "Octave ode45",
    "rotorpy": "RotorPy step loop",
}
table = [
    ("lab1d", [("quadsim", "lab1d"), ("ode_solvers", "lab1d"), ("scipy", "lab1d"), ("octave", "lab1d")], ("quadsim", "lab1d")),
    ("arenstorf", [("quadsim", "arenstorf"), ("ode_solvers", "arenstorf"), ("scipy", "arenstorf"), ("octave", "arenstorf")], ("quadsim", "arenstorf")),
    ("flight3d", [("quadsim", "flight3d_rhs"), ("quadsim", "flight3d"), ("ode_solvers", "flight3d"), ("scipy", "flight3d_ode"), ("octave", "flight3d_ode")], ("quadsim", "flight3d_rhs")),
    ("flight3d_zoh", [("quadsim", "flight3d_zoh"), ("rotorpy", "flight3d")], ("quadsim", "flight3d_zoh")),
]
for case, tools, base in table:
    q = by[base]
    for key in tools:
        r = by.get(key)
        if r is None:
            continue
        name = label[key[0]]
        if key == ("quadsim", "flight3d"):
            name = "quadsim sim::fly"
        v = r["median_s"] / q["median_s"]
        sp = "–" if key == base else (f"{v:,.0f}×" if v >= 10 else f"{v:.2f}×")
        L.append(f"| {case} | {name} | {t(r['median_s'])} | {r['evals']} | {per_eval(r) * 1e9:,.0f} ns | {e(r['end_error'])} | {sp} |")
L.append("")
track = [(k, by[k].get("final_tracking_error_m")) for k in [("quadsim", "flight3d_rhs"), ("ode_solvers", "flight3d"), ("scipy", "flight3d_ode"), ("octave", "flight3d_ode"), ("quadsim", "flight3d_zoh"), ("rotorpy", "flight3d")] if k in by]
L.append(
    "Distance from the reference at t = 10 s (the controller's tracking error, the same flight in every tool): "
    + "; ".join(f"{label[k[0]]} ({k[1]}) {v:.9f} m" for k, v in track if v is not None)
    + ".\n"
)

L.append("### Batch throughput\n")
L.append(
    f"{b['flights']} independent 3 s hover flights (each from its own start up to 0.1 m off the setpoint), "
    "geometric controller at 500 Hz, RK4 at dt = 0.002 s, 17 states: "
    f"{b['steps']:,} RK4 steps per batch. *One by one*: `sim::fly` per flight; *SIMD lanes*: "
    f"`sim::batch::simulate_3d_batch`, {b['lanes']} flights per lane group, 64 flights per rayon task "
    "(bitwise the same flights; the bench checks the end states). Medians of alternating single-thread "
    "(a one-thread rayon pool) and all-core batches.\n"
)
L.append("| path | threads | batch wall time | steps/s | parallel efficiency |")
L.append("|---|---|---|---|---|")
L.append(f"| one by one | 1 | {t(b['scalar_single_s'])} | {b['scalar_steps_per_s_single']:.3e} | – |")
L.append(f"| one by one | {b['threads']} | {t(b['scalar_all_s'])} | {b['scalar_steps_per_s_all']:.3e} | {b['scalar_parallel_efficiency'] * 100:.1f} % |")
L.append(f"| SIMD lanes | 1 | {t(b['single_s'])} | {b['steps_per_s_single']:.3e} | – |")
L.append(f"| SIMD lanes | {b['threads']} | {t(b['median_s'])} | {b['steps_per_s_all']:.3e} | {b['parallel_efficiency'] * 100:.1f} % |")
L.append("")
ports = by.get(("quadsim", "ports"))
if ports is not None and ports["mix_per_s"] == ports["mix_per_s"]:
    # Four-lane f64 arithmetic instructions (vaddpd, vsubpd, vmulpd, vdivpd, vsqrtpd, vmaxpd,
    # vminpd) the AVX2 kernel executes per RK4 step of a group of 4 flights: callgrind and
    # bench/instruction_mix.py (bench/RESULTS.md, "The batch kernel against the machine's limit").
    EXEC_PER_GROUP_STEP = 1101
    limit = ports["mix_per_s"] * 4 / EXEC_PER_GROUP_STEP
    L.append(
        "**FLOP limit** (`bench_cases ports`: independent chains of AVX2 `vmulpd`/`vaddpd`, no fused "
        f"multiply-add, as the kernel computes): {ports['mul_per_s']:.3e} four-lane multiplications/s, "
        f"{ports['add_per_s']:.3e} additions/s, {ports['mix_per_s']:.3e}/s mixed in the kernel's proportion "
        f"(6 : 5), on one core. The kernel executes {EXEC_PER_GROUP_STEP:,} four-lane arithmetic instructions "
        f"per RK4 step of a group of 4 flights, so at most {ports['mix_per_s']:.3e} × 4 / {EXEC_PER_GROUP_STEP:,} "
        f"= {limit:.3e} steps/s per core: the SIMD lanes reach {b['steps_per_s_single'] / limit * 100:.0f} % of it "
        f"on one thread and {b['steps_per_s_all'] / (b['threads'] * limit) * 100:.0f} % on {b['threads']}.\n"
    )

L.append("### Against Crazyflow, like for like\n")
cf_status = os.environ.get("CRAZYFLOW_STATUS", "ok")
qs_cf = [r for r in rows if r["case"] == "batch_vs_crazyflow"]
cf_rows = [r for r in rows if r["tool"] == "crazyflow" and r["case"] == "batch"]
if cf_status.startswith("skipped") or not (qs_cf and cf_rows):
    L.append(f"Not measured in this run: {cf_status if cf_status != 'ok' else 'no Crazyflow results'}.\n")
else:
    if cf_status != "ok":
        L.append(f"**Crazyflow's part {cf_status}**: the figures below are those measured before it stopped, the failed run's included.\n")
    cf0 = cf_rows[0]
    q1 = statistics.median(r["steps_per_s_single"] for r in qs_cf)
    qa = statistics.median(r["steps_per_s_all"] for r in qs_cf)
    qthreads = qs_cf[0]["threads"]
    L.append(
        f"The batch case's hover flights (3 s, 1500 steps of 2 ms, starts up to 0.1 m off the setpoint) in "
        f"Crazyflow {cf0['version']}'s bare simulator (`bench/crazyflow_flight.py`; JAX {cf0['jax']} on CPU, "
        f"{cf0['dtype']}): the first-principles dynamics with rotor-speed states, its RK4, state control (its "
        "Mellinger position and attitude controller and mixer) at 500 Hz, every step; the whole flight of all "
        "worlds one compiled call (`Sim.step(1500)`, Crazyflow's jit over a `lax.scan` of its step). "
        f"{len(qs_cf)} rounds alternate `bench_cases batch` with Crazyflow on one thread (XLA pinned to it: on "
        "one CPU device XLA otherwise spreads part of the work over more threads) and with its worlds sharded over "
        "one CPU device per core (Crazyflow's world mesh); each Crazyflow run times batches of "
        + ", ".join(cf0["sizes"]) + " worlds (median of "
        f"{cf0.get('repeat', '?')} flights after a compile, {min(v['compile_s'] for r in cf_rows for v in r['sizes'].values()):.1f}–"
        f"{max(v['compile_s'] for r in cf_rows for v in r['sizes'].values()):.1f} s), the table its best size. "
        "Steps/s are flight-steps per second (flights × 1500 / wall time), medians over the rounds.\n"
    )
    by_dev = {}
    for r in cf_rows:
        by_dev.setdefault((r.get("devices", 1), not r.get("pinned", False)), []).append(r)
    L.append(f"| tool | threads | steps/s | quadsim 1 thread / this | quadsim {qthreads} threads / this |")
    L.append("|---|---|---|---|---|")
    L.append(f"| quadsim SIMD lanes, {qs_cf[0]['flights']} flights | 1 | {q1:.3e} | – | – |")
    L.append(f"| quadsim SIMD lanes, {qs_cf[0]['flights']} flights | {qthreads} | {qa:.3e} | – | – |")
    size_rows = []
    for dev in sorted(by_dev):
        rs = by_dev[dev]
        per_size = {n: statistics.median(r["sizes"][n]["steps_per_s"] for r in rs if n in r["sizes"]) for n in rs[0]["sizes"]}
        busy = {n: statistics.median(r["sizes"][n]["cores_busy"] for r in rs if n in r["sizes"]) for n in rs[0]["sizes"]}
        best = max(per_size, key=per_size.get)
        v = per_size[best]
        ndev, free = dev
        what = (f"{ndev} CPU devices (world mesh)" if ndev > 1 else "one CPU device") if free else "one thread"
        threads = "1" if not free else (f"{ndev}" if ndev > 1 else "XLA's")
        L.append(f"| Crazyflow, {what}, {best} worlds | {threads} ({busy[best]:.2f} cores busy) | {v:.3e} | {q1 / v:.1f}× | {qa / v:.1f}× |")
        size_rows.append((what, per_size, busy))
    L.append("")
    L.append("Crazyflow's steps/s for each batch size (median over the rounds; cores busy = process CPU time / wall time):\n")
    L.append("| Crazyflow | " + " | ".join(f"{n} worlds" for n in size_rows[0][1]) + " |")
    L.append("|---|" + "---|" * len(size_rows[0][1]))
    for what, per_size, busy in size_rows:
        L.append(f"| {what} | " + " | ".join(f"{per_size[n]:.3e} ({busy[n]:.2f})" for n in per_size) + " |")
    L.append("")
    errs = [r["final_error_m"] for r in cf_rows]
    L.append(
        f"The flights are checked: the worlds' mean distance from the setpoint at 3 s is {max(errs):.4f} m "
        f"(Crazyflow's Mellinger controller settles {abs(1 - cf_rows[0]['final_z_mean_m']):.3f} m "
        f"{'below' if cf_rows[0]['final_z_mean_m'] < 1 else 'above'} the setpoint "
        f"and {cf_rows[0]['final_xy_error_m'] * 1e3:.1f} mm off it horizontally; the script fails above 0.05 m). "
        "What still differs: Crazyflow computes in float32, quadsim in float64; Crazyflow's model adds linear body "
        "drag, the propellers' gyroscopic and reaction torques, affine-quadratic thrust and torque curves in RPM "
        "and an asymmetric quadratic rotor-speed response where quadsim has k_f ω², a first-order motor lag and "
        "no aerodynamics; its controller is the firmware's Mellinger cascade (integral terms, PWM clipping), "
        f"quadsim's the SE(3) geometric controller; its drone is {cf_rows[0].get('drone', 'cf2x_L250')} (32.8 g), "
        "quadsim's RotorPy's Crazyflie (30 g); Crazyflow's parallelism is XLA's (one process, worlds sharded "
        "over host devices), quadsim's rayon over chunks of 64 flights in SIMD lanes.\n"
    )

L.append("### Cost against horizon length (one flight)\n")
L.append("The flight3d circle flown for 1 … 100 s: ode45 with the controller inside (rtol 1e-6), and RK4 at 2 ms with the controller at 500 Hz (`sim::fly`, whole trajectory kept).\n")
L.append("| horizon | ode45 wall | ode45 evaluations | ode45 per simulated second | RK4 wall | RK4 steps | RK4 per step |")
L.append("|---|---|---|---|---|---|---|")
for h in horizon:
    T = h["horizon_s"]
    L.append(f"| {T:g} s | {t(h['ode45_s'])} | {h['ode45_evals']} | {t(h['ode45_s'] / T)} | {t(h['rk4_s'])} | {h['rk4_steps']:.0f} | {h['rk4_s'] / h['rk4_steps'] * 1e9:.0f} ns |")
L.append("")

L.append("### Cost against sample count (`quadsim sweep`)\n")
L.append(
    "`quadsim sweep examples/sweep_mass_tilt_3d.toml --samples N` (3 s flights, RK4 at 2 ms, geometric controller "
    "at 500 Hz, mass and initial roll varied; SIMD lanes; all cores), the whole process: scenario building, flights, "
    "metrics, the summary CSV, MAT-file and figure. Peak RSS from `wait4`.\n"
)
L.append("| samples | wall time | samples/s | RK4 steps/s | peak RSS |")
L.append("|---|---|---|---|---|")
for r in sweeps:
    n = r["samples"]
    L.append(f"| {n:,} | {t(r['wall_s'])} | {n / r['wall_s']:,.0f} | {n * 1500 / r['wall_s']:.2e} | {r['peak_rss_mib']:.1f} MiB |")
L.append("")

L.append("### The issue's targets\n")
L.append("| target | measured | met? |")
L.append("|---|---|---|")


def ratio(slow, fast):
    a, q = by.get(slow), by.get(fast)
    return None if a is None or q is None else a["median_s"] / q["median_s"]


def eval_ratio(other, ours):
    # quadsim at Refine = 1 (one output row per step, as ode_solvers' sparse output).
    a, q = by.get(other), by.get(ours)
    if a is None or q is None or "median_refine1_s" not in q:
        return None
    return per_eval(a) / (q["median_refine1_s"] / q["evals"])


def target(text, value, need, fmtv):
    if value is None:
        L.append(f"| {text} | not measured | – |")
    else:
        L.append(f"| {text} | {fmtv(value)} | {'**yes**' if value >= need else '**no**'} |")


x = lambda v: f"{v:,.0f}×"
pe = lambda v: f"ode_solvers' time per evaluation = {v:.2f} × quadsim's (Refine 1)"
target("lab: ode45 ≥ 300× SciPy solve_ivp", ratio(("scipy", "lab1d"), ("quadsim", "lab1d")), 300, x)
target("lab: ode45 ≥ 1000× Octave ode45", ratio(("octave", "lab1d"), ("quadsim", "lab1d")), 1000, x)
target("lab: no slower per evaluation than ode_solvers", eval_ratio(("ode_solvers", "lab1d"), ("quadsim", "lab1d")), 1.0, pe)
target("3D: ode45 ≥ 300× SciPy solve_ivp (flight3d)", ratio(("scipy", "flight3d_ode"), ("quadsim", "flight3d_rhs")), 300, x)
target("3D: ode45 ≥ 1000× Octave ode45 (flight3d)", ratio(("octave", "flight3d_ode"), ("quadsim", "flight3d_rhs")), 1000, x)
target("3D: no slower per evaluation than ode_solvers (flight3d)", eval_ratio(("ode_solvers", "flight3d"), ("quadsim", "flight3d_rhs")), 1.0, pe)
target("10 s closed-loop 3D flight ≥ 10^4× RotorPy (flown as RotorPy flies it, flight3d_zoh)", ratio(("rotorpy", "flight3d"), ("quadsim", "flight3d_zoh")), 1e4, x)
target("10 s closed-loop 3D flight ≥ 10^4× RotorPy (quadsim sim::fly at rtol 1e-6)", ratio(("rotorpy", "flight3d"), ("quadsim", "flight3d")), 1e4, x)
target(f"batch ≥ 2·10^7 steps/s on 2 cores ({b['threads']} threads here, SIMD lanes)", b["steps_per_s_all"], 2e7, lambda v: f"{v:.3e} steps/s")
target("batch parallel efficiency ≥ 90 % (SIMD lanes)", b["parallel_efficiency"], 0.9, lambda v: f"{v * 100:.1f} %")
# Issue 15 (the batch kernel near the machine's limit).
target(f"issue 15: batch ≥ 5·10^7 steps/s on 2 cores ({b['threads']} threads here, SIMD lanes)", b["steps_per_s_all"], 5e7, lambda v: f"{v:.3e} steps/s")
cf_best = {}
for r in rows:
    if r["tool"] == "crazyflow" and r["case"] == "batch":
        for n, v in r["sizes"].items():
            cf_best.setdefault((r.get("devices", 1), r.get("pinned", False), n), []).append(v["steps_per_s"])
qs_cf_all = [r["steps_per_s_all"] for r in rows if r["case"] == "batch_vs_crazyflow"]
if cf_best and qs_cf_all:
    best = max(statistics.median(v) for v in cf_best.values())
    target("issue 15: ≥ 25× Crazyflow like for like (quadsim on all cores / Crazyflow's best: any size, one thread or all cores)", statistics.median(qs_cf_all) / best, 25, lambda v: f"{v:.1f}×")
else:
    target("issue 15: ≥ 25× Crazyflow like for like", None, 25, str)
big = [r for r in sweeps if r["samples"] == 1_000_000]
target("issue 15: a 10^6-sample sweep under 40 s (whole process)", (40 / big[0]["wall_s"]) if big else None, 1.0, lambda v: f"{40 / v:.1f} s, {big[0]['peak_rss_mib']:.1f} MiB peak RSS")
L.append("")
L.append(
    "Notes. The tools do not take the same number of steps at the same nominal tolerance (the evaluation "
    "column): SciPy's RK45 uses an RMS error norm and no default largest step, ode_solvers Hairer's step "
    "control; Octave 7's ode45 is not MATLAB's step for step; quadsim's is. Hence the per-evaluation rows for "
    "the comparison with ode_solvers, where quadsim runs at Refine = 1 (the same output as ode_solvers' "
    "sparse output: one row per step; MATLAB's default Refine = 4 adds three interpolated rows per step, "
    "the quadsim rows of the table). Python and Octave costs are interpreter costs per evaluation (µs), "
    "quadsim's are a few hundred nanoseconds for the 17-state model with its controller, so at equal "
    "evaluation counts the ratio is bounded near 10^3 (SciPy, RotorPy) and the lab problem (97 evaluations, "
    "2 µs) is bounded by SciPy's fixed call overhead.\n"
)
L.append("Raw JSON lines of this run:\n")
L.append("```")
L.extend(line.rstrip() for line in open(raw) if line.startswith("{"))
L.append("```")
section = "\n".join(L)

BEGIN = "<!-- BEGIN bench/compare.sh: generated, do not edit by hand -->"
END = "<!-- END bench/compare.sh -->"
text = open(out).read() if os.path.exists(out) else "# quadsim benchmark results\n"
block = f"{BEGIN}\n{section}\n{END}"
if BEGIN in text and END in text:
    a, rest = text.split(BEGIN, 1)
    _, z = rest.split(END, 1)
    text = a + block + z
else:
    first, _, others = text.partition("\n")
    text = f"{first}\n\n{block}\n{others}"
open(out, "w").write(text)
print(section)
EOF
echo "== wrote $OUT" >&2
