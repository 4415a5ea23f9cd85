#!/usr/bin/env python3
"""Checks the lab's MAT-files against SciPy and against their CSV twins.

Usage: python3 interop_check.py DIR [--mass-kg 0.03]

DIR is the output of `quadsim lab --out DIR`. For every run docs/spec/lab.md names, the `.mat` is read
with `scipy.io.loadmat(path)` and DEFAULT arguments (what a student would type), and checked:

- `t` and `x` are numpy float64 arrays of exactly the shapes of docs/spec/lab.md
  ("Data files"): forward Euler `t` 1x(N+1), `x` states x(N+1); ode45 `t` rows x 1,
  `x` rows x states, with N+1 / rows = the CSV's data rows and states = its columns - 1;
- their values are bitwise the CSV's values (the CSV is written in shortest round-trip form,
  so both hold the same doubles);
- `info` is a struct with the fields exercise, mode, model, method, states, vehicle (a struct:
  name, mass_kg, Ixx_kg_m2, arm_m, kF_N_per_rad2_s2, kM_Nm_per_rad2_s2, source) and
  g_m_per_s2; its text fields decode cleanly; `info.method` contains "Forward Euler" (Euler
  runs) or is "ode45"; `info.vehicle.mass_kg` is the vehicle's mass (0.03 kg by default).

It also checks that no stray temporary file (a name starting with '.') is left in DIR.
Prints one line per file ("ok" or "FAIL: why") and a summary line, all to stdout; exits 1 on
any failure, 2 on bad usage.
"""

import argparse
import csv
import math
import os
import sys
import warnings

try:
    import numpy as np
    import scipy.io
except ImportError as e:  # pragma: no cover - the Rust test checks for scipy first
    sys.exit(f"interop_check: cannot import numpy/scipy ({e}); pip install scipy numpy")

METHODS = ("euler", "ode45")
RUNS = (
    [(1, mode, f"exercise1_{mode}") for mode in ("ascend", "hover", "descend")]
    + [(2, "hover", "exercise2_hover")]
    + [(3, "schedule", "exercise3")]
    + [(3, "closed_loop", "exercise3_closed_loop")]
)
INFO_FIELDS = ("exercise", "mode", "model", "method", "states", "inputs", "vehicle", "g_m_per_s2")
VEHICLE_FIELDS = (
    "name",
    "mass_kg",
    "Ixx_kg_m2",
    "arm_m",
    "kF_N_per_rad2_s2",
    "kM_Nm_per_rad2_s2",
    "source",
)
VEHICLE_TEXT = ("name", "source")


class Mismatch(Exception):
    """One check that failed for one file."""


def expected_stems():
    """(exercise, mode, method, stem) for every run docs/spec/lab.md names."""
    for exercise, mode, prefix in RUNS:
        for method in METHODS:
            yield exercise, mode, method, f"{prefix}_{method}"


def read_csv(path):
    """The CSV's header and its data as a float64 array (rows x columns)."""
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise Mismatch(f"{path}: empty CSV")
    header, body = rows[0], rows[1:]
    if not header or header[0] != "t [s]":
        raise Mismatch(f"{path}: header must start with 't [s]', got {header!r}")
    if len(header) < 2:
        raise Mismatch(f"{path}: header has no state column: {header!r}")
    if not body:
        raise Mismatch(f"{path}: no data rows")
    data = np.empty((len(body), len(header)), dtype=np.float64)
    for i, row in enumerate(body):
        if len(row) != len(header):
            raise Mismatch(
                f"{path}: data row {i + 1} has {len(row)} fields, header has {len(header)}"
            )
        for j, field in enumerate(row):
            try:
                data[i, j] = float(field)
            except ValueError:
                raise Mismatch(f"{path}: data row {i + 1}, column {j + 1}: {field!r} is not a number")
    return header, data


def fmt_shape(shape):
    return "x".join(str(n) for n in shape)


def check_double(name, value, shape):
    """`value` is a numpy float64 array of exactly `shape`."""
    if not isinstance(value, np.ndarray):
        raise Mismatch(f"{name}: expected a numpy array, got {type(value).__name__}")
    if value.dtype != np.float64:
        raise Mismatch(f"{name}: expected dtype float64, got {value.dtype}")
    if value.shape != tuple(shape):
        raise Mismatch(f"{name}: expected shape {fmt_shape(shape)}, got {fmt_shape(value.shape)}")


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def check_equal(name, got, want, index_text):
    """Bitwise equality of two float64 arrays of the same shape (NaN and -0.0 included)."""
    g, w = bits(got), bits(want)
    if np.array_equal(g, w):
        return
    bad = np.argwhere(g != w)
    idx = tuple(int(i) for i in bad[0])
    gv, wv = float(got[idx]), float(want[idx])
    raise Mismatch(
        f"{name}: {len(bad)} value(s) differ from the CSV; first at {index_text(idx)}: "
        f"mat {gv!r} (0x{int(g[idx]):016x}) vs csv {wv!r} (0x{int(w[idx]):016x})"
    )


def text(name, value):
    """A MATLAB char row as loadmat returns it by default: array(['...'], dtype='<U..')."""
    if isinstance(value, np.ndarray) and value.dtype.kind == "U" and value.size <= 1:
        s = str(value.reshape(-1)[0]) if value.size == 1 else ""
    else:
        raise Mismatch(f"{name}: expected a char array, got {type(value).__name__} {value!r}")
    if "\ufffd" in s:
        raise Mismatch(f"{name}: loadmat's default decoding gave U+FFFD replacement characters: {s!r}")
    return s


def scalar(name, value):
    check_double(name, value, (1, 1))
    return float(value[0, 0])


def struct(name, value, fields):
    """A 1x1 MATLAB struct as loadmat returns it by default: a (1, 1) structured array."""
    if not isinstance(value, np.ndarray) or value.dtype.names is None:
        raise Mismatch(f"{name}: expected a struct, got {type(value).__name__} {value!r}")
    if value.shape != (1, 1):
        raise Mismatch(f"{name}: expected a 1x1 struct, got {fmt_shape(value.shape)}")
    missing = [f for f in fields if f not in value.dtype.names]
    if missing:
        raise Mismatch(f"{name}: missing field(s) {missing}; has {list(value.dtype.names)}")
    return value[0, 0]


def raw_text(path, field_path):
    """What a char field holds when decoded as UTF-16 (the code units MATLAB stores), for the
    error message only."""
    try:
        m = scipy.io.loadmat(path, uint16_codec="utf-16-le")
        v = m["info"][0, 0]
        for f in field_path:
            v = v[f]
            if v.dtype.names is not None:
                v = v[0, 0]
        return str(v.reshape(-1)[0])
    except Exception as e:  # noqa: BLE001 - diagnostics only
        return f"<cannot decode: {e}>"


def check_run(folder, exercise, mode, method, stem, mass_kg):
    """Checks one run; returns the line to print."""
    mat_path = os.path.join(folder, stem + ".mat")
    csv_path = os.path.join(folder, stem + ".csv")
    for p in (mat_path, csv_path):
        if not os.path.isfile(p):
            raise Mismatch(f"missing file {p}")
    header, data = read_csv(csv_path)
    rows = data.shape[0]
    csv_t = data[:, 0]

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            m = scipy.io.loadmat(mat_path)
        except Exception as e:
            raise Mismatch(f"scipy.io.loadmat failed: {type(e).__name__}: {e}")
    if caught:
        raise Mismatch(
            "scipy.io.loadmat warned: " + "; ".join(str(w.message) for w in caught)
        )
    if not str(m.get("__header__", b"")).startswith("b'MATLAB 5.0 MAT-file"):
        raise Mismatch(f"unexpected header {m.get('__header__')!r}")
    for var in ("t", "x", "info"):
        if var not in m:
            names = sorted(k for k in m if not k.startswith("__"))
            raise Mismatch(f"variable '{var}' missing; file has {names}")
    t, x = m["t"], m["x"]
    # The CSV holds the states, then the inputs that info.inputs names (closed-loop runs).
    info0 = struct("info", m["info"], INFO_FIELDS)
    inputs_text = text("info.inputs", info0["inputs"])
    n_inputs = len(inputs_text.split(", ")) if inputs_text else 0
    states = data.shape[1] - 1 - n_inputs
    if states < 1:
        raise Mismatch(f"CSV has {data.shape[1] - 1} columns after t, info.inputs names {n_inputs} inputs")
    csv_x, csv_u = data[:, 1 : 1 + states], data[:, 1 + states :]
    want_inputs = ", ".join(header[1 + states :])
    if inputs_text != want_inputs:
        raise Mismatch(f"info.inputs is {inputs_text!r}, the CSV header says {want_inputs!r}")
    if n_inputs:
        if "u" not in m:
            raise Mismatch("info.inputs names inputs but variable 'u' is missing")
        u = m["u"]
        if method == "euler":
            check_double("u", u, (n_inputs, rows))
            check_equal("u", u.T, csv_u, lambda i: f"u({i[1] + 1},{i[0] + 1})")
        else:
            check_double("u", u, (rows, n_inputs))
            check_equal("u", u, csv_u, lambda i: f"u({i[0] + 1},{i[1] + 1})")

    if method == "euler":
        t_shape, x_shape = (1, rows), (states, rows)
    else:
        t_shape, x_shape = (rows, 1), (rows, states)
    check_double("t", t, t_shape)
    check_double("x", x, x_shape)
    if method == "euler":
        check_equal("t", t[0, :], csv_t, lambda i: f"t(1,{i[0] + 1})")
        check_equal(
            "x", x.T, csv_x, lambda i: f"x({i[1] + 1},{i[0] + 1}) (CSV row {i[0] + 1}, {header[i[1] + 1]!r})"
        )
    else:
        check_equal("t", t[:, 0], csv_t, lambda i: f"t({i[0] + 1},1)")
        check_equal(
            "x", x, csv_x, lambda i: f"x({i[0] + 1},{i[1] + 1}) (CSV row {i[0] + 1}, {header[i[1] + 1]!r})"
        )

    info = struct("info", m["info"], INFO_FIELDS)
    ex = scalar("info.exercise", info["exercise"])
    if ex != exercise:
        raise Mismatch(f"info.exercise is {ex!r}, expected {exercise}")
    got_mode = text("info.mode", info["mode"])
    if got_mode != mode:
        raise Mismatch(f"info.mode is {got_mode!r}, expected {mode!r}")
    model = text("info.model", info["model"])
    want_model = "2D" if exercise == 2 else "1D"
    if model != want_model:
        raise Mismatch(f"info.model is {model!r}, expected {want_model!r}")
    got_method = text("info.method", info["method"])
    if method == "euler" and "Forward Euler" not in got_method:
        raise Mismatch(f"info.method is {got_method!r}, expected it to contain 'Forward Euler'")
    if method == "ode45" and got_method != "ode45":
        raise Mismatch(f"info.method is {got_method!r}, expected 'ode45'")
    got_states = text("info.states", info["states"])
    want_states = ", ".join(header[1 : 1 + states])
    if got_states != want_states:
        raise Mismatch(f"info.states is {got_states!r}, the CSV header says {want_states!r}")
    vehicle = struct("info.vehicle", info["vehicle"], VEHICLE_FIELDS)
    for f in VEHICLE_TEXT:
        try:
            text(f"info.vehicle.{f}", vehicle[f])
        except Mismatch as e:
            raise Mismatch(f"{e} (stored text: {raw_text(mat_path, ('vehicle', f))!r})")
    for f in VEHICLE_FIELDS:
        if f not in VEHICLE_TEXT:
            v = scalar(f"info.vehicle.{f}", vehicle[f])
            if not (math.isfinite(v) and v > 0):
                raise Mismatch(f"info.vehicle.{f} is {v!r}, expected a positive number")
    got_mass = scalar("info.vehicle.mass_kg", vehicle["mass_kg"])
    if got_mass != mass_kg:
        raise Mismatch(f"info.vehicle.mass_kg is {got_mass!r}, expected {mass_kg!r}")
    g = scalar("info.g_m_per_s2", info["g_m_per_s2"])
    if not (math.isfinite(g) and g > 0):
        raise Mismatch(f"info.g_m_per_s2 is {g!r}, expected a positive number")

    return (
        f"ok    {stem}.mat: t {fmt_shape(t.shape)}, x {fmt_shape(x.shape)} float64, "
        f"{rows} rows x {states} states equal to {stem}.csv; info.method {got_method!r}"
    )


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", help="output folder of `quadsim lab --out DIR`")
    parser.add_argument(
        "--mass-kg", type=float, default=0.03, help="expected info.vehicle.mass_kg (default 0.03)"
    )
    args = parser.parse_args(argv)
    folder = args.folder
    if not os.path.isdir(folder):
        print(f"interop_check: {folder} is not a folder", file=sys.stderr)
        return 2

    failures = []
    checked = 0
    for exercise, mode, method, stem in expected_stems():
        checked += 1
        try:
            print(check_run(folder, exercise, mode, method, stem, args.mass_kg))
        except Mismatch as e:
            failures.append(f"{stem}.mat: {e}")
            print(f"FAIL  {stem}.mat: {e}")

    stray = sorted(n for n in os.listdir(folder) if n.startswith("."))
    if stray:
        failures.append(f"stray temporary file(s) in {folder}: {', '.join(stray)}")
        print(f"FAIL  {failures[-1]}")
    else:
        print(f"ok    no stray temporary files in {folder}")

    if failures:
        print(
            f"interop_check: FAILED: {len(failures)} problem(s) in {folder}, see the FAIL lines "
            f"({checked} MAT-files checked, scipy {scipy.__version__}, numpy {np.__version__})"
        )
        return 1
    print(
        f"interop_check: all {checked} MAT-files load with scipy.io.loadmat defaults and match "
        f"their CSVs (scipy {scipy.__version__}, numpy {np.__version__})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
