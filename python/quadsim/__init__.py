"""quadsim: quadcopter simulation, from the ECE 8 lab's 1D model to a full 3D vehicle.

The Python face of the quadsim simulator (written in Rust):

- ``ode45(fun, tspan, y0, ...)``: MATLAB's ode45, step for step (the same steps, rows and
  statistics as MATLAB), with ``euler`` and ``rk4`` on the lab's fixed grid;
- ``run(scenario)``: fly a scenario file, TOML text or dict; NumPy arrays ``t``, ``x``, ``u``
  with column names and units, ``to_pandas()``, ``save_mat(path)``; ``run(scenario,
  controller=f)`` flies it with your own Python controller;
- ``lab()``: the lab's runs as arrays; ``sweep(scenario, samples)``: a Monte Carlo sweep's summary
  table; ``vehicles()``: the presets;
- ``quadsim.gym``: Gymnasium environments over the SIMD batch (``pip install quadsim[gym]``).

Errors: bad input raises ``ValueError`` (``ScenarioError`` for scenarios, with the command
line's ``file:line: key: message``), a numerical breakdown ``SolverError`` or
``SimulationError`` (``RuntimeError``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as np

from . import _quadsim
from ._quadsim import (
    OdeResult,
    RunResult,
    ScenarioError,
    SimulationError,
    SolverError,
    Stats,
    euler,
    ode45,
    rk4,
)

__version__: str = _quadsim.__version__

__all__ = [
    "OdeResult",
    "RunResult",
    "ScenarioError",
    "SimulationError",
    "SolverError",
    "Stats",
    "LabResult",
    "SweepResult",
    "check",
    "euler",
    "lab",
    "ode45",
    "rk4",
    "run",
    "sweep",
    "vehicles",
]

Scenario = Union[str, "os.PathLike[str]", Dict[str, Any]]


def _scenario_arg(scenario: Scenario):
    """(value, is_path): a path-like or a string without '=' or a newline is a file path; any
    other string is TOML text; a dict is the scenario's tables."""
    if isinstance(scenario, os.PathLike):
        return os.fspath(scenario), True
    if isinstance(scenario, dict):
        return scenario, False
    if isinstance(scenario, str):
        if "\n" in scenario or "=" in scenario:
            return scenario, False
        return scenario, True
    raise TypeError(
        "scenario must be a path, TOML text or a dict, got " + type(scenario).__name__
    )


def run(
    scenario: Scenario,
    *,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    controller: Optional[Callable[[float, np.ndarray, Dict[str, Any]], Any]] = None,
    rate_hz: Optional[float] = None,
) -> RunResult:
    """Fly a scenario and return its trajectory as NumPy arrays.

    ``scenario`` is a scenario file's path, its TOML text, or a dict of its tables
    (docs/scenarios.md). With ``out``, the run's figures, ``.mat`` and ``.csv`` are written
    there as ``quadsim run FILE --out DIR`` writes them.

    With ``controller``, the scenario's model, vehicle, method, reference, ground and initial
    state are flown with ``controller(t, state, reference)`` in place of the scenario's own
    controller, at ``rate_hz`` (default: the scenario's ``controller.rate_hz``), the command
    held between ticks. ``state`` is the plant's state (``RunResult.columns`` order);
    ``reference`` a dict with ``pos``, ``vel``, ``acc`` (world frame, m, m/s, m/s²), ``yaw``
    (rad), ``yaw_rate`` (rad/s) and ``segment``. It returns four motor speeds [rad/s] for the
    3D model, four motor thrusts (or one total thrust) [N] for the 1D and 2D models. An
    exception it raises propagates with its traceback. With ``out``, the run's files are the
    scenario's, with the MAT-file's ``info.controller`` (and ``RunResult.info``) naming it
    ``"python"``.
    """
    value, is_path = _scenario_arg(scenario)
    out = None if out is None else os.fspath(out)
    if controller is not None:
        return _quadsim.fly_python(value, is_path, controller, rate_hz, out)
    if rate_hz is not None:
        raise ValueError("rate_hz= applies to a Python controller (controller=)")
    return _quadsim.run(value, is_path, out)


def check(scenario: Scenario) -> str:
    """Validate a scenario without flying it; returns a one-line description, raises
    ``ScenarioError``."""
    value, is_path = _scenario_arg(scenario)
    return _quadsim.check(value, is_path)


def vehicles() -> List[Dict[str, Any]]:
    """The vehicle presets: name, description, parameters (units in the keys) and source."""
    return _quadsim.vehicles()


class LabResult:
    """The lab's runs (``docs/spec/lab.md``).

    ``runs`` maps each run's file stem (``exercise1_ascend_euler``, ``exercise3_ode45``, ...)
    to its ``RunResult``; ``result[stem]`` is the same. ``motor_speeds`` is the per-motor
    speed of each mode [rad/s]; ``files`` the files written (when ``out`` was given).
    """

    def __init__(self, d: Dict[str, Any]):
        self.runs: Dict[str, RunResult] = d["runs"]
        self.motor_speeds: Dict[str, float] = d["motor_speeds_rad_s"]
        self.files: List[str] = d["files"]

    def __getitem__(self, stem: str) -> RunResult:
        return self.runs[stem]

    def __iter__(self):
        return iter(self.runs)

    def __len__(self) -> int:
        return len(self.runs)

    def __repr__(self) -> str:
        return f"LabResult(runs={list(self.runs)}, files={len(self.files)})"


def lab(
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    *,
    vehicle: str = "crazyflie",
    euler_dt: Optional[float] = None,
    euler_steps: Optional[int] = None,
    ascend: Optional[float] = None,
    hover: Optional[float] = None,
    descend: Optional[float] = None,
    formats: Optional[Sequence[str]] = None,
    roll_deg: float = 0.0,
) -> LabResult:
    """Run the lab's three exercises (forward Euler and ode45) and return every run as arrays.

    Files (figures, ``.mat``, ``.csv``) are written only when ``out`` is given, exactly as
    ``quadsim lab --out OUT`` writes them. The options are the command's: ``vehicle``,
    ``euler_dt`` [s] or ``euler_steps`` (per 5 s), the thrust ratios ``ascend``, ``hover``,
    ``descend`` (multiples of the weight), figure ``formats`` (``"png"``, ``"svg"``), and
    exercise 2's initial roll ``roll_deg`` [deg] (``--roll``).
    """
    d = _quadsim.lab(
        None if out is None else os.fspath(out),
        vehicle=vehicle,
        euler_dt=euler_dt,
        euler_steps=euler_steps,
        ascend=ascend,
        hover=hover,
        descend=descend,
        formats=None if formats is None else list(formats),
        roll_deg=roll_deg,
    )
    return LabResult(d)


class SweepResult:
    """A sweep's summary: ``table`` has one record per sample (``sample``, the varied values,
    the metrics, ``crashed``) as a NumPy record array; ``aggregates`` the per-metric statistics;
    ``files`` the files written (when ``out`` was given)."""

    def __init__(self, d: Dict[str, Any], keep_files: bool):
        names = d["names"]
        self.names: List[str] = names
        self.table: np.recarray = np.rec.fromarrays(d["columns"], names=names)
        self.aggregates: List[Dict[str, Any]] = d["aggregates"]
        self.samples: int = d["samples"]
        self.crashed: int = d["crashed"]
        self.failed: int = d["failed"]
        self.failures: List[Any] = d["failures"]
        self.files: List[str] = d["files"] if keep_files else []

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas() needs pandas: pip install pandas") from e
        return pd.DataFrame({n: self.table[n] for n in self.names})

    def __repr__(self) -> str:
        return (
            f"SweepResult(samples={self.samples}, crashed={self.crashed}, "
            f"failed={self.failed}, columns={self.names})"
        )


def _scenario_name(value: Any) -> str:
    name = None
    if isinstance(value, dict):
        name = value.get("name")
    else:
        try:
            import tomllib  # Python 3.11+

            name = tomllib.loads(value).get("name")
        except Exception:
            name = None
    if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
        name = "scenario"
    return name


def sweep(
    scenario: Scenario,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    jobs: Optional[int] = None,
    *,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    keep: int = 0,
    progress: bool = False,
) -> SweepResult:
    """Run a sweep (the scenario's ``[sweep]`` table, docs/sweeps.md) on ``jobs`` threads
    (default: all cores) and return its summary table. The result for a seed does not depend on
    ``jobs``. With ``out`` the summary CSV, MAT-file and figures stay there (as ``quadsim sweep
    --out``); without, they are written to a temporary folder and removed. Ctrl-C stops the
    sweep with ``KeyboardInterrupt``."""
    value, is_path = _scenario_arg(scenario)
    with tempfile.TemporaryDirectory(prefix="quadsim-sweep-") as tmp:
        if is_path:
            path = value
        else:
            if isinstance(value, dict):
                text = _quadsim._toml_text(value)
            else:
                text = value
            path = os.path.join(tmp, _scenario_name(value) + ".toml")
            with open(path, "w", encoding="utf-8") as f:
                f.write(text)
        dest = os.fspath(out) if out is not None else os.path.join(tmp, "out")
        d = _quadsim.sweep(
            path, dest, samples=samples, seed=seed, jobs=jobs, keep=keep, progress=progress
        )
        return SweepResult(d, keep_files=out is not None)


# `gymnasium.make("quadsim/Hover-v0")` works once quadsim.gym is imported; where gymnasium is
# already loaded, importing quadsim registers the environments too (gymnasium itself is not
# imported here: it is an optional dependency and slow to import).
if "gymnasium" in __import__("sys").modules:
    from . import gym as _gym  # noqa: F401

