"""quadsim.ode45 / euler / rk4 from Python: MATLAB's published numbers, bit-for-bit equality with
the Rust solver on every MATLAB case its tests use, events, dense output, bad input."""

import math

import numpy as np
import pytest

import quadsim


def f64(bits):
    return np.array(bits, dtype=np.uint64).view(np.float64)


PROBLEMS = {
    "linear": lambda t, y: [-2.0 * y[0] + t],
    "vdp": lambda t, y: [y[1], (1.0 - y[0] * y[0]) * y[1] - y[0]],
    "grow": lambda t, y: [y[0]],
    "two": lambda t, y: [-2.0 * y[0] + t, -0.5 * y[1]],
    "ball": lambda t, y: [y[1], -9.81],
}


def test_matlab_published_statistics():
    # MATLAB R2019 (MATLAB Answers 480688): ode45(@(t,x) -2*x+t, [0 10], 0) takes 14 successful
    # steps, 2 failed attempts, 97 function evaluations, and returns 57 rows.
    r = quadsim.ode45(lambda t, y: -2 * y + t, [0, 10], 0.0)
    assert (r.stats.successful_steps, r.stats.failed_attempts, r.stats.function_evaluations) == (
        14,
        2,
        97,
    )
    assert r.t.shape == (57,) and r.y.shape == (57, 1)
    exact = r.t / 2 - 0.25 + 0.25 * np.exp(-2 * r.t)
    assert np.max(np.abs(r.y[:, 0] - exact)) < 1e-3
    assert "14 successful steps" in str(r.stats)


def run_case(c):
    fun = PROBLEMS[c["problem"]]
    tspan = f64(c["tspan"])
    y0 = f64(c["y0"])
    o = c["options"]
    if c["method"] in ("euler", "rk4"):
        solver = getattr(quadsim, c["method"])
        return solver(fun, tspan, y0, steps=o["steps"])
    atol = f64(o["atol"])
    kw = dict(
        rtol=float(f64([o["rtol"]])[0]),
        atol=float(atol[0]) if o["atol_scalar"] else atol,
        refine=o["refine"],
    )
    if o["max_step"] is not None:
        kw["max_step"] = float(f64([o["max_step"]])[0])
    if o["initial_step"] is not None:
        kw["initial_step"] = float(f64([o["initial_step"]])[0])
    if c["problem"] == "ball":
        def ground(t, y):
            return y[0], 1, -1
        kw["events"] = ground
    return quadsim.ode45(fun, tspan, y0, **kw)


def test_every_matlab_case_equals_the_rust_solver_bitwise(matlab_cases):
    assert len(matlab_cases) >= 15
    for c in matlab_cases:
        r = run_case(c)
        t, y = f64(c["t"]), f64(c["y"]).reshape(len(c["t"]), -1)
        assert r.t.shape == t.shape, c["name"]
        # Bits, not values: -0.0 vs 0.0 or the last ulp would fail here.
        assert np.array_equal(r.t.view(np.uint64), t.view(np.uint64)), c["name"]
        assert np.array_equal(r.y.view(np.uint64), y.view(np.uint64)), c["name"]
        s = r.stats
        assert [s.successful_steps, s.failed_attempts, s.function_evaluations] == c["stats"], c["name"]
        assert len(r.te) == len(c["events"]), c["name"]
        for k, e in enumerate(c["events"]):
            assert r.te.view(np.uint64)[k] == np.uint64(e["t"])
            assert np.array_equal(r.ye[k].view(np.uint64), np.array(e["y"], dtype=np.uint64))
            assert r.ie[k] == e["index"]


def test_long_tspan_outputs_at_those_times():
    ts = np.arange(101) * 0.1
    r = quadsim.ode45(lambda t, y: -2 * y + t, ts, [0.0])
    assert np.array_equal(r.t, ts)


def test_events_matlab_and_scipy_forms_locate_the_ground():
    # A ball dropped from 10 m hits the ground at sqrt(2·10/9.81) s.
    expect = math.sqrt(2 * 10 / 9.81)
    ball = PROBLEMS["ball"]
    m = quadsim.ode45(ball, [0, 100], [10.0, 0.0], events=lambda t, y: (y[0], 1, -1))
    def hit(t, y):
        return y[0]
    hit.terminal = True
    hit.direction = -1
    s = quadsim.ode45(ball, [0, 100], [10.0, 0.0], events=[hit])
    for r in (m, s):
        assert r.te.shape == (1,) and abs(r.te[0] - expect) < 1e-10
        assert r.ie[0] == 0
        assert r.t[-1] == r.te[0]
    assert np.array_equal(m.y, s.y)
    # Non-terminal: the integration goes on to tf, the crossing is still reported.
    nt = quadsim.ode45(ball, [0, 2], [10.0, 0.0], events=lambda t, y: (y[0], 0, 0))
    assert nt.t[-1] == 2 and len(nt.te) == 1


def test_dense_output_is_the_solution_between_rows():
    r = quadsim.ode45(lambda t, y: -2 * y + t, [0, 10], [0.0], rtol=1e-10, atol=1e-12)
    ts = np.linspace(0, 10, 333)
    v = r.sol(ts)
    assert v.shape == (333, 1)
    exact = ts / 2 - 0.25 + 0.25 * np.exp(-2 * ts)
    assert np.max(np.abs(v[:, 0] - exact)) < 1e-8
    assert r.sol(2.5).shape == (1,)
    # At the output rows the dense output is the rows.
    assert np.array_equal(r.sol(r.t[7]), r.y[7])
    with pytest.raises(ValueError, match="outside the integrated interval"):
        r.sol(11.0)


def test_euler_has_the_lab_semantics():
    # y' = 1 + 0·y: x(k+1) = x(k) + delta, with delta = (tf − t0)/N; y' = y: (1 + delta)^N.
    r = quadsim.euler(lambda t, y: y, (0.0, 1.0), [1.0], steps=100)
    assert r.t.shape == (101,) and r.y[-1, 0] == pytest.approx((1.01) ** 100, rel=1e-14)
    assert r.stats.function_evaluations == 100
    d = quadsim.euler(lambda t, y: y, (0.0, 5.0), [1.0], dt=0.05)
    assert d.t.shape == (101,)
    k = quadsim.rk4(lambda t, y: y, (0.0, 1.0), [1.0], steps=10)
    assert abs(k.y[-1, 0] - math.e) < 3e-6 and k.stats.function_evaluations == 40


def test_python_exceptions_propagate_with_their_traceback():
    class Boom(Exception):
        pass

    def fun(t, y):
        if t > 1:
            raise Boom("inside fun")
        return -y

    with pytest.raises(Boom, match="inside fun") as info:
        quadsim.ode45(fun, [0, 10], [1.0])
    assert any(e.name == "fun" for e in info.traceback)


@pytest.mark.parametrize(
    "call, exc, text",
    [
        (lambda: quadsim.ode45(lambda t, y: [1.0, 2.0], [0, 1], [0.0]), ValueError, "returned 2 values at t = 0, but y0 has 1"),
        (lambda: quadsim.ode45(3, [0, 1], [0.0]), TypeError, "callable"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], [float("nan")]), ValueError, "not finite"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0], [1.0]), ValueError, "at least two values"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1, 0.5], [1.0]), ValueError, "increasing"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], []), ValueError, "empty"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], "ab"), TypeError, "not a string"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], [1.0], rtol=-1), ValueError, "RelTol"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], [1.0, 2.0], atol=[1e-6]), ValueError, "components"),
        (lambda: quadsim.ode45(lambda t, y: "x", [0, 1], [1.0]), TypeError, "not a string"),
        (lambda: quadsim.ode45(lambda t, y: [float("nan")], [0, 1], [1.0]), quadsim.SolverError, "not finite"),
        (lambda: quadsim.euler(lambda t, y: -y, (0, 1), [1.0]), ValueError, "steps"),
        (lambda: quadsim.euler(lambda t, y: -y, (0, 1), [1.0], steps=0), ValueError, "at least 1"),
        (lambda: quadsim.euler(lambda t, y: -y, (0, 1, 2), [1.0], steps=3), ValueError, "(t0, tf)"),
        (lambda: quadsim.ode45(lambda t, y: -y, [0, 1], [1.0], events=lambda t, y: (y[0], 1)), ValueError, "3 items"),
    ],
)
def test_bad_input_raises_a_clear_exception(call, exc, text):
    with pytest.raises(exc) as info:
        call()
    assert text in str(info.value)


def test_ctrl_c_interrupts_a_long_ode45(interrupt_after):
    # About 10^9 steps: without the interrupt this would run for hours.
    interrupt_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        quadsim.ode45(lambda t, y: -y, [0, 1e9], [1.0], max_step=1.0)
