#!/usr/bin/env python3
"""The bench cases of `crates/quadsim/examples/bench_cases.rs` in Python (issue 5, item 3).

    python3 bench/compare_scipy.py [--repeat-ode N] [--repeat-rotorpy N] [--repeat-3d N]
                                   [--cases lab1d,...]

- `lab1d`, `arenstorf`: `scipy.integrate.solve_ivp(method='RK45')` (Dormand-Prince 5(4), as
  ode45) at the same tolerances as quadsim (lab1d: rtol 1e-3, atol 1e-6 on [0, 5] s; arenstorf:
  rtol = atol = 1e-9 over one period), no dense output, no t_eval.
- `flight3d`: RotorPy 3.0.0 as a user runs it: `Multirotor` with the Crazyflie parameters
  (aerodynamics off, no ground, motor dynamics with tau_m), `SE3Control`, a `ThreeDCircularTraj`
  (centre (0, 0, 1) m, radius 1 m in x and y, 0 in z, 0.25 Hz, starting at (1, 0, 1)), stepped
  every 0.01 s for 10 s: `control = SE3Control.update(t, state, traj.update(t))`, then
  `Multirotor.step(state, control, 0.01)` (solve_ivp RK45 per step at scipy's defaults).
- `flight3d_ode`: quadsim's `flight3d` itself written out in Python (the same model, controller,
  reference, vehicle and initial state, see `flight3d_rhs`) with the controller inside the
  right-hand side, integrated once over [0, 10] s by `solve_ivp(method='RK45')` at quadsim's
  tolerances (rtol 1e-6, atol 1e-8), no dense output, no t_eval; steps = len(sol.t) - 1.

Each case prints one JSON line on stdout, like the Rust example:
{"tool": ..., "case": ..., "median_s": ..., "evals": ..., "end_error": ..., "steps": ...}
(wall time: median over the repeats; evaluations and steps of one run); flight3d and
flight3d_ode add "final_tracking_error_m", the distance of the final position from the
reference position at t = 10 s.
"""

import argparse
import json
import math
import statistics
import time

import numpy as np
import scipy.integrate

G = 9.81
MU = 0.012277471
T_ARENSTORF = 17.0652165601579625588917206249
Y0_ARENSTORF = np.array([0.994, 0.0, 0.0, -2.00158510637908252240537862224])


def timed(fn, repeat):
    fn()  # warm-up
    walls = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), out


def lab1d(repeat):
    a = 0.2 * G

    def f(t, x):
        return np.array([x[1], a])

    wall, sol = timed(
        lambda: scipy.integrate.solve_ivp(f, (0.0, 5.0), [0.0, 0.0], method="RK45", rtol=1e-3, atol=1e-6),
        repeat,
    )
    assert sol.success, sol.message
    y = sol.y[:, -1]
    err = max(abs(y[0] - 0.5 * a * 25.0), abs(y[1] - a * 5.0))
    return wall, sol.nfev, err, len(sol.t) - 1


def arenstorf(repeat):
    mu2 = 1.0 - MU

    def f(t, y):
        d1 = ((y[0] + MU) ** 2 + y[1] ** 2) ** 1.5
        d2 = ((y[0] - mu2) ** 2 + y[1] ** 2) ** 1.5
        return np.array(
            [
                y[2],
                y[3],
                y[0] + 2.0 * y[3] - mu2 * (y[0] + MU) / d1 - MU * (y[0] - mu2) / d2,
                y[1] - 2.0 * y[2] - mu2 * y[1] / d1 - MU * y[1] / d2,
            ]
        )

    wall, sol = timed(
        lambda: scipy.integrate.solve_ivp(
            f, (0.0, T_ARENSTORF), Y0_ARENSTORF, method="RK45", rtol=1e-9, atol=1e-9
        ),
        repeat,
    )
    assert sol.success, sol.message
    err = float(np.max(np.abs(sol.y[:, -1] - Y0_ARENSTORF)))
    return wall, sol.nfev, err, len(sol.t) - 1


def flight3d(repeat):
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
    from rotorpy.vehicles.crazyflie_params import quad_params
    from rotorpy.vehicles.multirotor import Multirotor

    dt, tf = 0.01, 10.0
    n = int(round(tf / dt))
    hover = float(np.sqrt(quad_params["mass"] * G / (4.0 * quad_params["k_eta"])))
    x0 = {
        "x": np.array([1.0, 0.0, 1.0]),
        "v": np.zeros(3),
        "q": np.array([0.0, 0.0, 0.0, 1.0]),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }
    traj = ThreeDCircularTraj(
        center=np.array([0.0, 0.0, 1.0]), radius=np.array([1.0, 1.0, 0.0]), freq=np.array([0.25, 0.25, 0.25])
    )

    def run(count=None):
        veh = Multirotor(
            quad_params,
            initial_state={k: v.copy() for k, v in x0.items()},
            control_abstraction="cmd_motor_speeds",
            aero=False,
            enable_ground=False,
        )
        if count is not None:
            inner = veh._s_dot_fn

            def counted(t, s, cmd):
                count[0] += 1
                return inner(t, s, cmd)

            veh._s_dot_fn = counted
        ctrl = SE3Control(quad_params)
        state = {k: v.copy() for k, v in x0.items()}
        t = 0.0
        for k in range(n):
            t = k * dt
            control = ctrl.update(t, state, traj.update(t))
            state = veh.step(state, control, dt)
        return state

    count = [0]
    final = run(count)
    track = float(np.linalg.norm(final["x"] - traj.update(tf)["x"]))
    walls = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        run()
        walls.append(time.perf_counter() - t0)
    return statistics.median(walls), count[0], float("nan"), n, {"final_tracking_error_m": track}


# flight3d_ode: a port of quadsim's Quad3d::deriv (model/quad3d.rs: Layout::X, SPIN, motor lag,
# quaternion norm penalty, rotation from the normalised quaternion, no drag, ground off) closed by
# Geometric::command (control/geometric.rs, default gains) tracking Reference::Circle
# (mission.rs), for Vehicle::crazyflie() (model/params.rs) and quadsim's G = 9.81. The
# right-hand side is plain Python on floats: measured on this 17-state RHS, a numpy version
# (small arrays, np.cross, matrix products) made the whole solve about 7x slower (0.7 s vs 0.1 s).
F3_M, F3_I = 0.030, (1.43e-5, 1.43e-5, 2.89e-5)
F3_KF, F3_KM, F3_TAU = 2.3e-8, 7.8e-10, 0.072
F3_WMIN, F3_WMAX = 0.0, 2500.0
F3_KP, F3_KD, F3_KR, F3_KW = (6.5, 6.5, 15.0), (4.0, 4.0, 9.0), 310.0, 57.0
F3_SPIN = (1.0, -1.0, 1.0, -1.0)
_F3_A = 0.043 * math.sqrt(0.5)
F3_ROTORS = ((_F3_A, _F3_A), (_F3_A, -_F3_A), (-_F3_A, -_F3_A), (-_F3_A, _F3_A))
F3_CENTER, F3_RADIUS, F3_OMEGA = (0.0, 0.0, 1.0), 1.0, 2.0 * math.pi / 4.0  # period 4 s
# Mixer::from_rotors: [T, tau_x, tau_y, tau_z] = M F; its inverse, computed once.
F3_MIX = tuple(
    tuple(float(v) for v in row)
    for row in np.linalg.inv(
        np.array(
            [
                [1.0] * 4,
                [r[1] for r in F3_ROTORS],
                [-r[0] for r in F3_ROTORS],
                [s * F3_KM / F3_KF for s in F3_SPIN],
            ]
        )
    )
)


def flight3d_ref(t):
    """Reference::Circle::at: position, velocity, acceleration (yaw = yaw rate = 0; the formula
    runs on past the duration)."""
    s, c = math.sin(F3_OMEGA * t), math.cos(F3_OMEGA * t)
    r, w = F3_RADIUS, F3_OMEGA
    return (
        (F3_CENTER[0] + r * c, F3_CENTER[1] + r * s, F3_CENTER[2]),
        (-r * w * s, r * w * c, 0.0),
        (-r * w * w * c, -r * w * w * s, 0.0),
    )


def flight3d_rhs(t, x):
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, p, q, r, w1, w2, w3, w4 = x
    # Rotation body -> world of the normalised quaternion (nalgebra's to_rotation_matrix).
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    w, i, j, k = qw / n, qx / n, qy / n, qz / n
    ww, ii, jj, kk = w * w, i * i, j * j, k * k
    ij, wk, wj, ik, jk, wi = 2 * i * j, 2 * w * k, 2 * w * j, 2 * i * k, 2 * j * k, 2 * w * i
    r00, r01, r02 = ww + ii - jj - kk, ij - wk, wj + ik
    r10, r11, r12 = wk + ij, ww - ii + jj - kk, jk - wi
    r20, r21, r22 = ik - wj, wi + jk, ww - ii - jj + kk
    # Geometric::command.
    (rx, ry, rz), (rvx, rvy, rvz), (ax, ay, az) = flight3d_ref(t)
    fx = F3_M * (-F3_KP[0] * (px - rx) - F3_KD[0] * (vx - rvx) + ax)
    fy = F3_M * (-F3_KP[1] * (py - ry) - F3_KD[1] * (vy - rvy) + ay)
    fz = F3_M * (-F3_KP[2] * (pz - rz) - F3_KD[2] * (vz - rvz) + az) + F3_M * G
    thrust = fx * r02 + fy * r12 + fz * r22
    n = math.sqrt(fx * fx + fy * fy + fz * fz)
    if n > 1e-12:
        b3x, b3y, b3z = fx / n, fy / n, fz / n
    else:
        b3x, b3y, b3z = r02, r12, r22
    b2x, b2y, b2z = 0.0, b3z, -b3y  # b3 x c1 with c1 = (cos yaw, sin yaw, 0) = (1, 0, 0)
    n = math.sqrt(b2y * b2y + b2z * b2z)
    if n > 1e-12:
        b2x, b2y, b2z = b2x / n, b2y / n, b2z / n
    else:
        b2x, b2y, b2z = r01, r11, r21
    b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    # e_R = vee(S), S = (Rd^T R - R^T Rd)/2; (Rd^T R)[a, b] = (column a of Rd) . (column b of R).
    s12 = (b2x * r02 + b2y * r12 + b2z * r22) - (r01 * b3x + r11 * b3y + r21 * b3z)
    s02 = (b1x * r02 + b1y * r12 + b1z * r22) - (r00 * b3x + r10 * b3y + r20 * b3z)
    s01 = (b1x * r01 + b1y * r11 + b1z * r21) - (r00 * b2x + r10 * b2y + r20 * b2z)
    erx, ery, erz = -0.5 * s12, 0.5 * s02, -0.5 * s01
    ixx, iyy, izz = F3_I
    # u2 = I (-kR e_R - kw e_w) + w x I w, with e_w = w - (0, 0, yaw rate) = w.
    u2x = ixx * (-F3_KR * erx - F3_KW * p) + (q * (izz * r) - r * (iyy * q))
    u2y = iyy * (-F3_KR * ery - F3_KW * q) + (r * (ixx * p) - p * (izz * r))
    u2z = izz * (-F3_KR * erz - F3_KW * r) + (p * (iyy * q) - q * (ixx * p))
    cmd = [
        min(max(math.sqrt(max(m0 * thrust + m1 * u2x + m2 * u2y + m3 * u2z, 0.0) / F3_KF), F3_WMIN), F3_WMAX)
        for m0, m1, m2, m3 in F3_MIX
    ]
    # Quad3d::deriv with motor lag (the command is already within [omega_min, omega_max]).
    ws = (w1, w2, w3, w4)
    tot = tx = ty = tz = 0.0
    for wm, (rxi, ryi), si in zip(ws, F3_ROTORS, F3_SPIN):
        f = F3_KF * wm * wm
        tot += f
        tx += ryi * f
        ty -= rxi * f
        tz += si * F3_KM * wm * wm
    err = qw * qw + qx * qx + qy * qy + qz * qz - 1.0
    return [
        vx,
        vy,
        vz,
        r02 * tot / F3_M,
        r12 * tot / F3_M,
        r22 * tot / F3_M - G,
        0.5 * (-qx * p - qy * q - qz * r) - err * qw,
        0.5 * (qw * p + qy * r - qz * q) - err * qx,
        0.5 * (qw * q - qx * r + qz * p) - err * qy,
        0.5 * (qw * r + qx * q - qy * p) - err * qz,
        (tx - (izz - iyy) * q * r) / ixx,
        (ty - (ixx - izz) * p * r) / iyy,
        (tz - (iyy - ixx) * p * q) / izz,
        (cmd[0] - w1) / F3_TAU,
        (cmd[1] - w2) / F3_TAU,
        (cmd[2] - w3) / F3_TAU,
        (cmd[3] - w4) / F3_TAU,
    ]


def flight3d_ode(repeat):
    hover = math.sqrt(F3_M * G / 4.0 / F3_KF)  # Vehicle::hover_speed: sqrt((m g/4)/kF)
    x0 = [1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0] + [hover] * 4
    wall, sol = timed(
        lambda: scipy.integrate.solve_ivp(flight3d_rhs, (0.0, 10.0), x0, method="RK45", rtol=1e-6, atol=1e-8),
        repeat,
    )
    assert sol.success, sol.message
    track = math.dist(sol.y[:3, -1], flight3d_ref(sol.t[-1])[0])
    return wall, sol.nfev, float("nan"), len(sol.t) - 1, {"final_tracking_error_m": track}


CASES = {"lab1d": lab1d, "arenstorf": arenstorf, "flight3d": flight3d, "flight3d_ode": flight3d_ode}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat-ode", type=int, default=20, help="repeats for lab1d, arenstorf")
    ap.add_argument("--repeat-rotorpy", type=int, default=3, help="repeats for flight3d")
    ap.add_argument("--repeat-3d", type=int, default=3, help="repeats for flight3d_ode")
    ap.add_argument("--cases", default="lab1d,arenstorf,flight3d,flight3d_ode")
    a = ap.parse_args()
    for name in a.cases.split(","):
        repeat = {"flight3d": a.repeat_rotorpy, "flight3d_ode": a.repeat_3d}.get(name, a.repeat_ode)
        res = CASES[name](repeat)
        wall, evals, err, steps = res[:4]
        tool = "rotorpy" if name == "flight3d" else "scipy"
        row = {"tool": tool, "case": name, "median_s": wall, "evals": int(evals), "end_error": err, "steps": int(steps)}
        if len(res) > 4:
            row.update(res[4])
        print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
