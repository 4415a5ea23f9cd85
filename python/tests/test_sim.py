"""quadsim.run / lab / sweep / vehicles / check from Python, against the command line's files
(the package's `quadsim` console script), physics and scipy's MAT reader."""

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

import quadsim
from conftest import EXAMPLES, quadsim_command

scipy_io = pytest.importorskip("scipy.io")

RUNNABLE = sorted(p for p in EXAMPLES.glob("*.toml"))


def cli(*args, cwd=None, check=True):
    return subprocess.run(
        [quadsim_command(), *map(str, args)],
        cwd=cwd,
        check=check,
        capture_output=True,
        text=True,
    )


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("path", RUNNABLE, ids=lambda p: p.stem)
def test_run_equals_the_command_lines_mat_file_bitwise(path, tmp_path):
    cli("run", path, "--out", tmp_path / "cli")
    r = quadsim.run(path)
    mat = tmp_path / "cli" / f"{r.name}.mat"
    m = scipy_io.loadmat(mat)
    assert np.array_equal(bits(m["t"][:, 0]), bits(r.t))
    assert np.array_equal(bits(m["x"]), bits(r.x))
    if r.u.shape[1]:
        assert np.array_equal(bits(m["u"]), bits(r.u))
    else:
        assert "u" not in m
    # save_mat writes the command line's file, byte for byte.
    r.save_mat(tmp_path / "py.mat")
    assert (tmp_path / "py.mat").read_bytes() == mat.read_bytes()
    assert r.x.shape == (len(r.t), len(r.columns)) and len(r.units) == len(r.columns)
    assert not r.x.flags.writeable


def test_info_is_the_mat_files_info_struct(tmp_path):
    # A run: info names the columns and units as the result does, the method with its
    # settings, the segments.
    r = quadsim.run(EXAMPLES / "altitude_pid_1d.toml", out=tmp_path)
    info = r.info
    assert info["name"] == r.name and info["model"] == "1D"
    assert info["states"] == r.columns and info["state_units"] == r.units
    assert info["inputs"] == r.input_columns and info["input_units"] == r.input_units
    assert info["layout"] == "time down the rows"
    assert info["controller"]["key"] == "altitude"
    assert info["controller"]["gains"] == {"kp_1_per_s2": 4.0, "ki_1_per_s3": 0.1, "kd_1_per_s": 3.0}
    assert [(m["start_s"], m["end_s"]) for m in info["modes"]] == [(0, 6), (6, 10), (10, 14)]
    assert all(m["F_N"] is None and m["ratio"] is None for m in info["modes"])
    m = scipy_io.loadmat(tmp_path / f"{r.name}.mat", simplify_cells=True)["info"]
    assert list(m) == list(info)
    assert list(m["states"]) == info["states"] and m["method"]["name"] == r.method
    # A lab run: the open-loop thrust is recorded as u (column F), ratio·m·g.
    lab = quadsim.lab()
    v = next(v for v in quadsim.vehicles() if v["name"] == "crazyflie")
    for stem, ratio in [("exercise1_ascend_euler", 1.2), ("exercise1_descend_ode45", 0.8)]:
        e = lab[stem]
        assert e.input_columns == ["F"] and e.input_units == ["N"]
        assert e.u.shape == (len(e.t), 1)
        assert np.all(e.u[:, 0] == ratio * (v["mass_kg"] * 9.81)), stem
        assert e.info["modes"] == [
            {"name": stem.split("_")[1], "start_s": 0.0, "end_s": 5.0, "ratio": ratio, "F_N": ratio * (v["mass_kg"] * 9.81)}
        ]
        assert e.info["exercise"] == 1.0 and e.info["inputs"] == ["F"]
    ode = lab["exercise3_ode45"].info["method"]
    assert ode == {"name": "ode45", "key": "ode45", "RelTol": 1e-3, "AbsTol": 1e-6, "MaxStep": None, "InitialStep": None, "Refine": 4.0}
    assert lab["exercise3_euler"].info["method"] == {"name": "Forward Euler (N = 300)", "key": "euler", "dt_s": 0.05}
    assert lab["exercise3_euler"].info["layout"] == "time across the columns"
    # The lab's and the run's info have the same fields; the lab adds exercise and mode.
    assert list(lab["exercise3_euler"].info) == list(info) + ["exercise", "mode"]


def test_dict_and_toml_text_fly_as_the_file():
    import tomllib

    path = EXAMPLES / "geometric_circle_3d.toml"
    text = path.read_text()
    a = quadsim.run(path)
    b = quadsim.run(text)
    c = quadsim.run(tomllib.loads(text))
    for r in (b, c):
        assert np.array_equal(bits(r.x), bits(a.x)) and np.array_equal(bits(r.t), bits(a.t))


def test_to_pandas_has_time_states_inputs_and_units():
    pd = pytest.importorskip("pandas")
    r = quadsim.run(EXAMPLES / "planar_2d.toml")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["t", *r.columns, *r.input_columns]
    assert np.array_equal(df["t"].to_numpy(), r.t)
    assert df.attrs["units"]["t"] == "s" and df.attrs["units"][r.columns[0]] == r.units[0]


def test_run_with_out_writes_the_command_lines_files(tmp_path):
    r = quadsim.run(EXAMPLES / "altitude_pid_1d.toml", out=tmp_path / "py")
    cli("run", EXAMPLES / "altitude_pid_1d.toml", "--out", tmp_path / "cli")
    names = sorted(os.listdir(tmp_path / "cli"))
    assert sorted(os.path.basename(f) for f in r.files) == names
    for n in names:
        if n.endswith((".mat", ".csv")):
            assert (tmp_path / "py" / n).read_bytes() == (tmp_path / "cli" / n).read_bytes()


BAD = """name = "bad"
[model]
kind = "1d"
[vehicle]
mass = -1.0
[mission]
waypoints = [{ position = [0.0, 0.0, 1.0], hold = 1.0 }]
[controller]
kind = "altitude"
"""


def test_scenario_errors_carry_the_command_lines_text(tmp_path):
    import tomllib

    f = tmp_path / "bad.toml"
    f.write_text(BAD)
    p = cli("run", f, check=False)
    assert p.returncode == 1
    with pytest.raises(quadsim.ScenarioError) as info:
        quadsim.run(f)
    e = info.value
    assert isinstance(e, ValueError)
    assert p.stderr.strip() == f"quadsim: error: {e}"
    assert (e.file, e.line, e.key) == (str(f), 5, "vehicle.mass")
    # The same text from a string names <string>.
    with pytest.raises(quadsim.ScenarioError, match=r"^<string>:5: vehicle.mass: "):
        quadsim.run(BAD)
    with pytest.raises(quadsim.ScenarioError, match="vehicle.mass"):
        quadsim.check(tomllib.loads(BAD))
    with pytest.raises(quadsim.ScenarioError, match="cannot read"):
        quadsim.run(tmp_path / "missing.toml")
    with pytest.raises(TypeError, match="path, TOML text or a dict"):
        quadsim.run(3)
    with pytest.raises(TypeError, match="scenario value"):
        quadsim.run({"name": "x", "model": {"kind": object()}})


def test_lab_arrays_match_the_analytic_euler_and_exact_solutions(tmp_path):
    lab = quadsim.lab()
    assert len(lab) == 12 and lab.files == []
    # Exercise 1, ascend at 1.2·m·g: a = 0.2·g. Exact z(5) = a·25/2; Euler with N = 100 steps of
    # 0.05 s: z_N = a·dt²·N(N−1)/2 (the lab's 24.280 m against 24.525 m).
    a = 0.2 * 9.81
    e = lab["exercise1_ascend_euler"]
    o = lab["exercise1_ascend_ode45"]
    assert e.t.shape == (101,)
    assert e.x[-1, 0] == pytest.approx(a * 0.05**2 * 100 * 99 / 2, rel=1e-12)
    assert o.x[-1, 0] == pytest.approx(a * 25 / 2, rel=1e-9)
    # Hover motor speed: F = kF·ω², four motors carry m·g.
    v = next(v for v in quadsim.vehicles() if v["name"] == "crazyflie")
    w = np.sqrt(v["mass_kg"] * 9.81 / 4 / v["kF_N_per_rad2_s2"])
    assert lab.motor_speeds["hover"] == pytest.approx(w, rel=1e-12)
    # The same runs as the command line's MAT-files (the lab's Euler layout: t 1×(N+1)).
    cli("lab", "--out", tmp_path / "cli", "--format", "png")
    for stem, r in lab.runs.items():
        m = scipy_io.loadmat(tmp_path / "cli" / f"{stem}.mat")
        x = m["x"].T if r.method.startswith("Forward Euler") else m["x"]
        assert np.array_equal(bits(x), bits(r.x)), stem
        r.save_mat(tmp_path / "py.mat")
        assert (tmp_path / "py.mat").read_bytes() == (tmp_path / "cli" / f"{stem}.mat").read_bytes()
    fewer = quadsim.lab(euler_steps=20, vehicle="hummingbird")
    assert fewer["exercise1_ascend_euler"].t.shape == (21,)
    with pytest.raises(ValueError, match="crazyfly"):
        quadsim.lab(vehicle="crazyfly")
    with pytest.raises(ValueError, match="not both"):
        quadsim.lab(euler_dt=0.1, euler_steps=10)
    with pytest.raises(ValueError):
        quadsim.lab(ascend=0.5)


def test_lab_initial_roll_follows_the_tilted_thrust():
    import math

    lab = quadsim.lab(roll_deg=10.0)
    r = lab["exercise2_hover_ode45"]
    ay = -9.81 * math.sin(math.radians(10.0))
    assert r.x[0, 2] == math.radians(10.0)
    assert r.x[-1, 0] == pytest.approx(ay * 12.5, rel=1e-10)
    with pytest.raises(ValueError, match="between -90 and 90"):
        quadsim.lab(roll_deg=95.0)


def test_lab_with_out_writes_its_files(tmp_path):
    lab = quadsim.lab(tmp_path / "lab", formats=["png"])
    assert len(lab.files) == 12 * 2 + 6 + 2  # .mat + .csv per run, 2 figures per exercise...
    for f in lab.files:
        assert Path(f).exists()


def test_sweep_returns_the_summary_table_and_is_thread_count_independent(tmp_path):
    path = EXAMPLES / "sweep_mass_tilt_3d.toml"
    a = quadsim.sweep(path, samples=24, seed=5, jobs=1)
    b = quadsim.sweep(path, samples=24, seed=5, jobs=2, out=tmp_path / "out")
    assert a.table.shape == (24,) and a.files == []
    assert a.names[0] == "sample" and a.names[-1] == "crashed"
    for n in a.names:
        assert np.array_equal(a.table[n], b.table[n], equal_nan=True), n
    assert np.array_equal(a.table["sample"], np.arange(24))
    # The command line's summary of the same sweep holds the same numbers.
    cli("sweep", path, "--samples", 24, "--seed", 5, "--out", tmp_path / "cli")
    csv = next((tmp_path / "cli").glob("*_summary.csv"))
    rows = [l.split(",") for l in csv.read_text().splitlines() if not l.startswith("#")]
    assert rows[0] == a.names
    got = np.array([[float(v) for v in r] for r in rows[1:]])
    for j, n in enumerate(a.names):
        assert np.array_equal(got[:, j], a.table[n], equal_nan=True), n
    assert any(Path(f).name.endswith("_summary.csv") for f in b.files)
    if pytest.importorskip("pandas"):
        assert a.to_pandas().shape == (24, len(a.names))


def test_sweep_of_a_dict_and_bad_arguments():
    import tomllib

    d = tomllib.loads((EXAMPLES / "sweep_mass_tilt_3d.toml").read_text())
    s = quadsim.sweep(d, samples=4, seed=1)
    assert s.table.shape == (4,)
    with pytest.raises(ValueError, match="samples"):
        quadsim.sweep(d, samples=0)
    with pytest.raises(ValueError, match="jobs"):
        quadsim.sweep(d, samples=2, jobs=0)
    with pytest.raises(quadsim.ScenarioError):
        quadsim.sweep(EXAMPLES / "planar_2d.toml", samples=2)


def test_ctrl_c_interrupts_a_long_sweep(interrupt_after):
    interrupt_after(1.0)
    with pytest.raises(KeyboardInterrupt):
        quadsim.sweep(EXAMPLES / "sweep_mass_tilt_3d.toml", samples=10**7, seed=1)


def test_vehicles_and_check():
    vs = quadsim.vehicles()
    names = [v["name"] for v in vs]
    assert "crazyflie" in names and "hummingbird" in names
    assert all(v["mass_kg"] > 0 and v["source"] for v in vs)
    assert quadsim.check(EXAMPLES / "planar_2d.toml").startswith("planar_2d: ")


def test_console_script_runs_every_subcommand(tmp_path):
    assert cli("--version").stdout.startswith("quadsim ")
    assert "crazyflie" in cli("vehicles").stdout
    assert "ok" in cli("check", EXAMPLES / "planar_2d.toml").stdout
    p = cli("run", "/nonexistent.toml", check=False)
    assert p.returncode == 1 and "cannot read" in p.stderr
    assert cli("bogus", check=False).returncode == 2


def test_console_script_ends_quietly_on_a_closed_pipe():
    # `quadsim vehicles | head -0`: SIGPIPE ends it, as command-line tools end (no panic).
    p = subprocess.Popen([quadsim_command(), "vehicles"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()
    err = p.stderr.read().decode()
    assert p.wait() == -signal.SIGPIPE, err
    assert "panicked" not in err and "PanicException" not in err, err


QUIET_SENSORS = """
name = "quiet"
[model]
kind = "3d"
[initial]
position = [0.0, 0.0, 1.0]
[solver]
method = "rk4"
dt = 0.002
[controller]
kind = "geometric"
rate_hz = 500
[mission]
waypoints = [{ position = [0.2, 0.0, 1.0], hold = 0.4 }]
[sensors.imu]
rate_hz = 250
accel = { noise_density = 0.0, bias_random_walk = 0.0 }
gyro = { noise_density = 0.0, bias_random_walk = 0.0 }
[sensors.mocap]
rate_hz = 50
position_sigma = 0.0
attitude_sigma_deg = 0.0
[output]
formats = []
"""


def test_streams_hold_each_sensors_samples_at_its_own_rate():
    # Noise off: the gyroscope reads the true body rates and mocap the true position, at
    # every 2nd and every 10th tick of the 500 Hz controller, from the first.
    r = quadsim.run(QUIET_SENSORS)
    s = r.streams
    assert set(s) == {"imu", "mocap"}
    imu, mocap = s["imu"], s["mocap"]
    assert imu["t"].shape == (100,) and mocap["t"].shape == (20,)
    np.testing.assert_allclose(np.diff(imu["t"]), 1 / 250, rtol=1e-9)
    np.testing.assert_allclose(np.diff(mocap["t"]), 1 / 50, rtol=1e-9)
    assert imu["values"].shape == (100, len(imu["columns"])) and len(imu["units"]) == 6
    # Every tick is a row: the row at each sample time holds the true state.
    row = {round(t * 500): i for i, t in enumerate(r.t)}
    rates = [r.columns.index(c) for c in ("p", "q", "r")]
    gyro = [imu["columns"].index(c) for c in ("gx", "gy", "gz")]
    for k, t in enumerate(imu["t"]):
        truth = r.x[row[round(t * 500)], rates]
        np.testing.assert_array_equal(imu["values"][k, gyro], truth)
    pos = [r.columns.index(c) for c in ("x", "y", "z")]
    for k, t in enumerate(mocap["t"]):
        np.testing.assert_array_equal(mocap["values"][k, :3], r.x[row[round(t * 500)], pos])
    assert not imu["values"].flags.writeable
    # An ideal flight has none.
    assert quadsim.run(EXAMPLES / "geometric_circle_3d.toml").streams == {}
