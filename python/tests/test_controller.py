"""Your own controller in Python: flown by the same flight loop (tick grid, ground contact,
outputs) as the built-in ones; checked against closed-form physics and the ODE core."""

import math
import os

import numpy as np
import pytest

import quadsim

CF = next(v for v in quadsim.vehicles() if v["name"] == "crazyflie")
M, KF, G = CF["mass_kg"], CF["kF_N_per_rad2_s2"], 9.81
HOVER = math.sqrt(M * G / (4 * KF))


def scenario(kind="3d", ground=False, z0=1.0, method="rk4", dt=0.002, rate=500, hold=2.0, lag=False):
    s = {
        "name": "py_controller",
        "model": {"kind": kind, "ground": ground},
        "initial": {"position": [0.0, 0.0, z0]},
        "solver": {"method": method, "dt": dt},
        "controller": {"kind": {"1d": "altitude", "2d": "planar", "3d": "geometric"}[kind], "rate_hz": rate},
        "mission": {"waypoints": [{"position": [0.0, 0.0, 1.0], "hold": hold}]},
    }
    if kind == "3d":
        s["model"]["motor_dynamics"] = lag
    if method == "ode45":
        s["solver"] = {"method": "ode45"}
    return s


def test_hover_speeds_hold_the_vehicle_still():
    calls = []

    def hover(t, x, ref):
        calls.append(t)
        return [HOVER] * 4

    r = quadsim.run(scenario(), controller=hover)
    assert r.x.shape[1] == 13 and r.input_columns == ["w1_cmd", "w2_cmd", "w3_cmd", "w4_cmd"]
    assert np.max(np.abs(r.x[:, 2] - 1.0)) < 1e-9
    assert np.allclose(r.u, HOVER)
    # One call per tick at 500 Hz over 2 s, plus the final row's.
    assert len(calls) == 1001 and calls[1] == pytest.approx(0.002)
    assert np.array_equal(r.t, np.asarray(calls))


def test_constant_thrust_rows_equal_the_ode_core_on_the_same_grid():
    # 1D, z'' = F/m − g with F = 1.1·m·g from z = 1: the flight loop's RK4 rows at 100 Hz are
    # the ODE core's RK4 on the same grid (the model's arithmetic is its own, so to rounding).
    F = 1.1 * M * G
    r = quadsim.run(scenario("1d", method="rk4", dt=0.01, rate=100, hold=2.0), controller=lambda t, x, ref: F)
    k = quadsim.rk4(lambda t, y: [y[1], F / M - G], (0.0, 2.0), [1.0, 0.0], steps=200)
    assert r.t.shape == k.t.shape
    assert np.allclose(r.t, k.t, rtol=0, atol=1e-12)
    assert np.allclose(r.x, k.y, rtol=1e-12, atol=1e-12)
    # And z(t) = 1 + (0.1·g)·t²/2 exactly for RK4 on a quadratic.
    assert r.x[-1, 0] == pytest.approx(1 + 0.1 * G * 4 / 2, rel=1e-12)


def test_a_python_pd_controller_flies_the_1d_model_to_its_waypoint():
    # PD with ωn = 4 rad/s, ζ = 1: from 0 to 1 m the error after 4 s is below e^(−ωn t)(1 + ωn t)
    # ≈ 2e-6 of the step (plus the 200 Hz hold's small effect).
    wn = 4.0

    def pd(t, x, ref):
        z, vz = x
        a = wn**2 * (ref["pos"][2] - z) + 2 * wn * (ref["vel"][2] - vz)
        return M * (G + a)

    r = quadsim.run(scenario("1d", ground=True, z0=0.0, method="rk4", dt=0.005, rate=200, hold=4.0), controller=pd)
    assert abs(r.x[-1, 0] - 1.0) < 1e-3
    assert r.input_columns == ["F1", "F2", "F3", "F4"] and r.input_units == ["N"] * 4
    assert np.allclose(r.u.sum(axis=1)[0], M * (G + wn**2))


def test_the_ground_stops_a_vehicle_with_its_motors_off():
    # Dropped from 0.5 m with the motors off, it lands after sqrt(2h/g) s and stays down.
    r = quadsim.run(scenario(ground=True, z0=0.5, hold=1.0), controller=lambda t, x, ref: [0.0] * 4)
    z, vz = r.x[:, 2], r.x[:, 5]
    assert np.all(z >= 0) and z[-1] == 0 and vz[-1] == 0
    landed = r.t[np.argmax(z == 0)]
    assert abs(landed - math.sqrt(2 * 0.5 / G)) <= 0.002 + 1e-9


def test_the_2d_model_and_ode45_scenarios_fly_too():
    def hover2d(t, x, ref):
        return [M * G / 4] * 4

    r = quadsim.run(scenario("2d"), controller=hover2d)
    assert r.x.shape[1] == 6 and np.max(np.abs(r.x[:, 1] - 1.0)) < 1e-9
    o = quadsim.run(scenario(method="ode45"), controller=lambda t, x, ref: [HOVER] * 4)
    assert np.max(np.abs(o.x[:, 2] - 1.0)) < 1e-9
    # A continuous-time scenario needs a rate.
    s = scenario()
    del s["controller"]["rate_hz"]
    with pytest.raises(ValueError, match="fixed rate"):
        quadsim.run(s, controller=lambda t, x, ref: [HOVER] * 4)
    h = quadsim.run(s, controller=lambda t, x, ref: [HOVER] * 4, rate_hz=100)
    assert h.t[1] == pytest.approx(0.01)


def test_controller_errors_propagate_and_bad_commands_are_refused():
    class Boom(Exception):
        pass

    def boom(t, x, ref):
        if t > 0.5:
            raise Boom("controller failed")
        return [HOVER] * 4

    with pytest.raises(Boom, match="controller failed") as info:
        quadsim.run(scenario(), controller=boom)
    assert any(e.name == "boom" for e in info.traceback)
    with pytest.raises(ValueError, match="returned 3 values; it must return four motor speeds"):
        quadsim.run(scenario(), controller=lambda t, x, ref: [1.0, 2.0, 3.0])
    with pytest.raises(TypeError, match="callable"):
        quadsim.run(scenario(), controller=42)
    with pytest.raises(ValueError, match="rate_hz"):
        quadsim.run(scenario(), controller=lambda t, x, ref: [HOVER] * 4, rate_hz=-1)
    for bad in (float("nan"), float("inf")):
        with pytest.raises(ValueError, match="non-finite command"):
            quadsim.run(scenario(), controller=lambda t, x, ref: [bad] * 4)


def test_ctrl_c_interrupts_a_long_flight(interrupt_after):
    interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        # 3·10^6 ticks of a Python call each: about 10 s without the interrupt.
        quadsim.run(scenario(hold=3e4, rate=100, dt=0.01), controller=lambda t, x, ref: [HOVER] * 4)


def test_a_python_controllers_run_writes_the_scenarios_files(tmp_path):
    scipy_io = pytest.importorskip("scipy.io")
    r = quadsim.run(scenario(), controller=lambda t, x, ref: [HOVER] * 4, out=tmp_path / "out")
    names = sorted(os.path.basename(f) for f in r.files)
    assert "py_controller.mat" in names and "py_controller.csv" in names
    assert any(n.endswith(".png") for n in names)
    m = scipy_io.loadmat(tmp_path / "out" / "py_controller.mat")
    assert np.array_equal(m["x"], r.x) and np.array_equal(m["u"], r.u)
    controller = m["info"]["controller"][0, 0]
    assert controller["name"][0, 0][0] == "python" and controller["key"][0, 0][0] == "python"
    assert r.info["controller"] == {"name": "python", "key": "python", "rate_hz": 500.0, "gains": {}}
    r.save_mat(tmp_path / "again.mat")
    assert (tmp_path / "again.mat").read_bytes() == (tmp_path / "out" / "py_controller.mat").read_bytes()
