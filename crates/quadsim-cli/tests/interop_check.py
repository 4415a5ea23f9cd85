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
- `info` is a struct with exactly the fields docs/mat-files.md lists, in its order (the same as
  `quadsim run`'s, then exercise and mode); its text fields decode cleanly; `info.vehicle` has
  every vehicle parameter, `info.vehicle.mass_kg` the vehicle's mass (0.03 kg by default);
  `info.states`, `state_units`, `inputs` and `input_units` are cell arrays of strings that
  name the CSV's columns (`name [unit]`); `info.method` is a struct (name containing
  "Forward Euler" with `dt_s` the step of `t`, or "ode45" with MATLAB's default options);
  `info.layout` says the layout the shapes have;
- the open-loop runs record the total thrust as `u` (the CSV's `F [N]` column): in each mode it
  is the lab's ratio (ascend 1.2, hover 1.0, descend 0.8) times m·g, computed here from
  `--mass-kg` and g = 9.81 m/s², and `info.modes` lists the modes with these thrusts; the
  closed loop lists its two setpoints with no thrust (`[]`) and its PID's gains.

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
# docs/mat-files.md: `quadsim run`'s fields, then the lab's two.
RUN_INFO_FIELDS = (
    "name",
    "description",
    "model",
    "vehicle",
    "g_m_per_s2",
    "method",
    "controller",
    "modes",
    "states",
    "state_units",
    "inputs",
    "input_units",
    "layout",
)
INFO_FIELDS = RUN_INFO_FIELDS + ("exercise", "mode")
VEHICLE_FIELDS = (
    "name",
    "mass_kg",
    "Ixx_kg_m2",
    "Iyy_kg_m2",
    "Izz_kg_m2",
    "arm_m",
    "kF_N_per_rad2_s2",
    "kM_Nm_per_rad2_s2",
    "motor_time_constant_s",
    "omega_min_rad_s",
    "omega_max_rad_s",
    "source",
)
# The lab's default thrust ratios (docs/spec/lab.md) and gravity.
RATIOS = {"ascend": 1.2, "hover": 1.0, "descend": 0.8}
G = 9.81
# The modes of each open-loop run: (name, start, end).
MODES = {
    "schedule": [("ascend", 0.0, 5.0), ("hover", 5.0, 10.0), ("descend", 10.0, 15.0)],
    "ascend": [("ascend", 0.0, 5.0)],
    "hover": [("hover", 0.0, 5.0)],
    "descend": [("descend", 0.0, 5.0)],
}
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


def empty(name, value):
    """MATLAB's `[]`: a 0x0 double."""
    check_double(name, value, (0, 0))


def cellstr(name, value):
    """A 1xn cell array of char rows as loadmat returns it by default: a (1, n) object array of
    char arrays."""
    if not (isinstance(value, np.ndarray) and value.dtype == object and value.ndim == 2 and value.shape[0] == 1):
        raise Mismatch(f"{name}: expected a 1xn cell array, got {type(value).__name__} {value!r}")
    return [text(f"{name}{{{i + 1}}}", v) for i, v in enumerate(value[0])]


def struct_array(name, value, fields):
    """A 1xn struct array as loadmat returns it by default: a (1, n) structured array."""
    if not isinstance(value, np.ndarray) or value.dtype.names is None or value.shape[:1] != (1,):
        raise Mismatch(f"{name}: expected a 1xn struct array, got {type(value).__name__} {value!r}")
    if tuple(value.dtype.names) != tuple(fields):
        raise Mismatch(f"{name}: fields {value.dtype.names}, expected {fields}")
    return list(value[0])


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


def check_thrust(mode, info, t, u, inputs, mass):
    """The controller and modes of `info`, and the thrust the open-loop runs record."""
    controller = struct("info.controller", info["controller"], ("name", "key", "rate_hz", "gains"))
    modes = struct_array("info.modes", info["modes"], ("name", "start_s", "end_s", "ratio", "F_N"))
    empty("info.controller.rate_hz", controller["rate_hz"])
    if mode == "closed_loop":
        if text("info.controller.name", controller["name"]) != "altitude PID":
            raise Mismatch("the closed loop's controller is not the altitude PID")
        gains = controller["gains"][0, 0]
        got = {k: scalar(k, gains[k]) for k in gains.dtype.names}
        if got != {"kp_1_per_s2": 4.0, "ki_1_per_s3": 0.1, "kd_1_per_s": 3.0}:
            raise Mismatch(f"info.controller.gains is {got!r}")
        got = [(text("name", md["name"]), scalar("start_s", md["start_s"]), scalar("end_s", md["end_s"])) for md in modes]
        if got != [("hold (0, 0, 2) m", 0.0, 10.0), ("hold (0, 0, 0) m", 10.0, 15.0)]:
            raise Mismatch(f"info.modes of the closed loop are {got!r}")
        for md in modes:
            empty("info.modes.ratio", md["ratio"])
            empty("info.modes.F_N", md["F_N"])
        if inputs != ["thrust", "omega"]:
            raise Mismatch(f"the closed loop's inputs are {inputs!r}")
        return
    if text("info.controller.name", controller["name"]) != "open loop":
        raise Mismatch("an open-loop run's controller is not 'open loop'")
    # A struct with no fields: loadmat gives a 1x1 object array holding None.
    gains = controller["gains"]
    if gains.shape != (1, 1) or gains.dtype.names is not None:
        raise Mismatch(f"an open-loop run has gains: {gains!r}")
    if inputs != ["F"]:
        raise Mismatch(f"an open-loop run's inputs are {inputs!r}, expected ['F']")
    want = MODES[mode]
    if len(modes) != len(want):
        raise Mismatch(f"info.modes has {len(modes)} modes, expected {len(want)}")
    for k, (md, (name, start, end)) in enumerate(zip(modes, want)):
        thrust = RATIOS[name] * (mass * G)
        got = tuple(scalar(f, md[f]) for f in ("start_s", "end_s", "ratio", "F_N"))
        if text("info.modes.name", md["name"]) != name or got != (start, end, RATIOS[name], thrust):
            raise Mismatch(f"info.modes({k + 1}) is {md!r}, expected {name} {start}-{end} s at {thrust!r} N")
        # A switch time's row belongs to the mode that ends there (the thrust that brought the
        # vehicle to it); t = 0 to the first.
        rows = ((t > start) | ((t == start) & (k == 0))) & (t <= end)
        if not rows.any() or not np.all(np.abs(u[rows, 0] - thrust) <= 4 * np.finfo(float).eps * thrust):
            raise Mismatch(f"F in {name} ({start}-{end} s) is not {RATIOS[name]}·m·g = {thrust!r} N: {np.unique(u[rows, 0])!r}")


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
    # The CSV holds the states, then the inputs that info.inputs names.
    info0 = struct("info", m["info"], INFO_FIELDS)
    inputs = cellstr("info.inputs", info0["inputs"])
    input_units = cellstr("info.input_units", info0["input_units"])
    n_inputs = len(inputs)
    states = data.shape[1] - 1 - n_inputs
    if states < 1:
        raise Mismatch(f"CSV has {data.shape[1] - 1} columns after t, info.inputs names {n_inputs} inputs")
    csv_x, csv_u = data[:, 1 : 1 + states], data[:, 1 + states :]
    want_inputs = header[1 + states :]
    got_inputs = [f"{n} [{u}]" for n, u in zip(inputs, input_units)]
    if got_inputs != want_inputs:
        raise Mismatch(f"info.inputs and input_units say {got_inputs!r}, the CSV header {want_inputs!r}")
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
    if tuple(m["info"].dtype.names) != INFO_FIELDS:
        raise Mismatch(f"info has the fields {m['info'].dtype.names}, expected {INFO_FIELDS}")
    if text("info.name", info["name"]) != stem:
        raise Mismatch(f"info.name is {text('info.name', info['name'])!r}, expected {stem!r}")
    text("info.description", info["description"])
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
    layout = text("info.layout", info["layout"])
    want_layout = "time across the columns" if method == "euler" else "time down the rows"
    if layout != want_layout:
        raise Mismatch(f"info.layout is {layout!r}, expected {want_layout!r}")
    if method == "euler":
        meth = struct("info.method", info["method"], ("name", "key", "dt_s"))
        got_method = text("info.method.name", meth["name"])
        if "Forward Euler" not in got_method:
            raise Mismatch(f"info.method.name is {got_method!r}, expected it to contain 'Forward Euler'")
        dt = scalar("info.method.dt_s", meth["dt_s"])
        # The lab's segments are whole multiples of its step: t advances by dt_s.
        if not np.allclose(np.diff(csv_t), dt, rtol=1e-9, atol=0):
            raise Mismatch(f"info.method.dt_s is {dt!r}, but t advances by {np.diff(csv_t)[:3]!r}")
    else:
        fields = ("name", "key", "RelTol", "AbsTol", "MaxStep", "InitialStep", "Refine")
        meth = struct("info.method", info["method"], fields)
        got_method = text("info.method.name", meth["name"])
        if got_method != "ode45":
            raise Mismatch(f"info.method.name is {got_method!r}, expected 'ode45'")
        got = (scalar("RelTol", meth["RelTol"]), scalar("AbsTol", meth["AbsTol"]), scalar("Refine", meth["Refine"]))
        if got != (1e-3, 1e-6, 4.0):
            raise Mismatch(f"info.method RelTol, AbsTol, Refine are {got!r}, expected MATLAB's 1e-3, 1e-6, 4")
        empty("info.method.MaxStep", meth["MaxStep"])
        empty("info.method.InitialStep", meth["InitialStep"])
    if text("info.method.key", meth["key"]) != method:
        raise Mismatch(f"info.method.key is not {method!r}")
    got_states = cellstr("info.states", info["states"])
    units = cellstr("info.state_units", info["state_units"])
    want_states = header[1 : 1 + states]
    if [f"{n} [{u}]" for n, u in zip(got_states, units)] != want_states:
        raise Mismatch(f"info.states {got_states!r} and units {units!r}: the CSV header says {want_states!r}")
    check_thrust(mode, info, csv_t, csv_u, inputs, mass_kg)
    vehicle = struct("info.vehicle", info["vehicle"], VEHICLE_FIELDS)
    for f in VEHICLE_TEXT:
        try:
            text(f"info.vehicle.{f}", vehicle[f])
        except Mismatch as e:
            raise Mismatch(f"{e} (stored text: {raw_text(mat_path, ('vehicle', f))!r})")
    for f in VEHICLE_FIELDS:
        if f not in VEHICLE_TEXT:
            v = scalar(f"info.vehicle.{f}", vehicle[f])
            if not (math.isfinite(v) and (v > 0 or (f == "omega_min_rad_s" and v == 0))):
                raise Mismatch(f"info.vehicle.{f} is {v!r}, expected a positive number")
    got_mass = scalar("info.vehicle.mass_kg", vehicle["mass_kg"])
    if got_mass != mass_kg:
        raise Mismatch(f"info.vehicle.mass_kg is {got_mass!r}, expected {mass_kg!r}")
    g = scalar("info.g_m_per_s2", info["g_m_per_s2"])
    if g != G:
        raise Mismatch(f"info.g_m_per_s2 is {g!r}, expected {G}")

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
