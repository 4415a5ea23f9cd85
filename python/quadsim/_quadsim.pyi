"""Type stubs of the extension module ``quadsim._quadsim`` (the Rust bindings)."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = Union[float, Sequence[float], npt.NDArray[np.float64]]

class ScenarioError(ValueError):
    """A scenario that cannot be used; ``str(e)`` is ``file:line: key: message``."""

    file: str
    line: Optional[int]
    key: Optional[str]
    message: str

class SolverError(RuntimeError):
    """An ODE solver stopped (non-finite derivative, step size too small, too many steps)."""

class SimulationError(RuntimeError):
    """A flight could not be simulated."""

class Stats:
    """Solver statistics, as MATLAB's ``odeset('Stats', 'on')`` prints them."""

    successful_steps: int
    failed_attempts: int
    function_evaluations: int

class OdeResult:
    """A solver's result: ``t`` (rows), ``y`` (rows × states), ``stats``, events, ``sol(t)``."""

    @property
    def t(self) -> npt.NDArray[np.float64]: ...
    @property
    def y(self) -> npt.NDArray[np.float64]: ...
    @property
    def stats(self) -> Stats: ...
    @property
    def te(self) -> npt.NDArray[np.float64]: ...
    @property
    def ye(self) -> npt.NDArray[np.float64]: ...
    @property
    def ie(self) -> npt.NDArray[np.int64]:
        """Which event function fired, 0-based (MATLAB's ``ie - 1``)."""
    @property
    def warnings(self) -> List[str]: ...
    @property
    def method(self) -> str: ...
    def sol(self, t: ArrayLike) -> npt.NDArray[np.float64]:
        """The solution at ``t`` (MATLAB's ``deval``): a state for a number, len(t) × states
        for a sequence. ode45 only; ``ValueError`` outside the integrated interval."""

EventFunction = Callable[[float, npt.NDArray[np.float64]], Any]

def ode45(
    fun: Callable[[float, npt.NDArray[np.float64]], ArrayLike],
    tspan: ArrayLike,
    y0: ArrayLike,
    *,
    rtol: float = 1e-3,
    atol: Optional[ArrayLike] = None,
    max_step: Optional[float] = None,
    initial_step: Optional[float] = None,
    refine: int = 4,
    events: Optional[Union[EventFunction, Sequence[EventFunction]]] = None,
    max_steps: Optional[int] = None,
) -> OdeResult:
    """MATLAB's ``ode45``, step for step: the same steps, rows and statistics as MATLAB with
    the same options. ``tspan`` of two values gives ``refine`` rows per step; more values give
    output at exactly those times. ``events`` is MATLAB's event function returning
    ``(value, isterminal, direction)`` or SciPy's list of ``g(t, y)`` with optional
    ``terminal`` and ``direction`` attributes."""

def euler(
    fun: Callable[[float, npt.NDArray[np.float64]], ArrayLike],
    tspan: ArrayLike,
    y0: ArrayLike,
    *,
    steps: Optional[int] = None,
    dt: Optional[float] = None,
) -> OdeResult:
    """Forward Euler, the lab's: delta = (tf − t0)/steps, x(k+1) = x(k) + delta·f(t(k), x(k))."""

def rk4(
    fun: Callable[[float, npt.NDArray[np.float64]], ArrayLike],
    tspan: ArrayLike,
    y0: ArrayLike,
    *,
    steps: Optional[int] = None,
    dt: Optional[float] = None,
) -> OdeResult:
    """Classical fourth-order Runge–Kutta on the grid of ``euler``."""

class RunResult:
    """A simulated run: ``t`` (rows) [s], ``x`` (rows × states), ``u`` (rows × inputs), with
    column names, labels and units (read-only arrays)."""

    @property
    def t(self) -> npt.NDArray[np.float64]: ...
    @property
    def x(self) -> npt.NDArray[np.float64]: ...
    @property
    def u(self) -> npt.NDArray[np.float64]: ...
    @property
    def columns(self) -> List[str]: ...
    @property
    def labels(self) -> List[str]: ...
    @property
    def units(self) -> List[str]: ...
    @property
    def input_columns(self) -> List[str]: ...
    @property
    def input_labels(self) -> List[str]: ...
    @property
    def input_units(self) -> List[str]: ...
    @property
    def method(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def function_evaluations(self) -> int: ...
    @property
    def files(self) -> List[str]: ...
    @property
    def streams(self) -> Dict[str, Dict[str, Any]]:
        """The streams recorded besides the rows (wind, sensors, estimate), by name: each a
        dict with ``t`` (samples) [s], ``values`` (samples × columns), ``columns``, ``labels``
        and ``units``; empty for an ideal flight."""
    @property
    def info(self) -> Dict[str, Any]:
        """The MAT-file's ``info`` struct (docs/mat-files.md) as a dict: structs are dicts, cell
        and struct arrays lists, text str, 1×1 doubles float, ``[]`` None."""
    def save_mat(self, path: Any) -> None:
        """Write the run's MAT-file, byte for byte the command line's."""
    def to_pandas(self) -> Any:
        """The run as a pandas DataFrame (units in ``df.attrs["units"]``)."""

def run(scenario: Any, is_path: bool, out: Optional[str] = None) -> RunResult: ...
def check(scenario: Any, is_path: bool) -> str: ...
def fly_python(
    scenario: Any,
    is_path: bool,
    controller: Callable[..., Any],
    rate_hz: Optional[float] = None,
    out: Optional[str] = None,
) -> RunResult: ...
def vehicles() -> List[Dict[str, Any]]: ...
def lab(
    out: Optional[str] = None,
    *,
    vehicle: str = "crazyflie",
    euler_dt: Optional[float] = None,
    euler_steps: Optional[int] = None,
    ascend: Optional[float] = None,
    hover: Optional[float] = None,
    descend: Optional[float] = None,
    formats: Optional[List[str]] = None,
    roll_deg: float = 0.0,
) -> Dict[str, Any]: ...
def sweep(
    path: str,
    out: str,
    samples: Optional[int] = None,
    seed: Optional[int] = None,
    jobs: Optional[int] = None,
    keep: int = 0,
    progress: bool = False,
) -> Dict[str, Any]: ...
def _toml_text(d: Dict[str, Any]) -> str: ...
def _cli(argv: List[str]) -> int: ...

class VectorKernel:
    """N 3D quadrotors under an inner loop, stepped one action period at a time in SIMD lanes
    (the physics of ``quadsim.gym``; see ``quadsim::sim::vector`` in the Rust library)."""

    def __init__(
        self,
        n: int,
        *,
        vehicle: str = "crazyflie",
        level: str = "thrust_rates",
        physics_hz: float = 500.0,
        action_hz: float = 100.0,
        motor_lag: bool = True,
        ground: bool = True,
        g: float = 9.81,
        threads: Optional[int] = None,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def dim(self) -> int: ...
    @property
    def substeps(self) -> int: ...
    @property
    def period(self) -> float: ...
    @property
    def level(self) -> str: ...
    @property
    def threads(self) -> int: ...
    def nominal(self) -> Dict[str, Any]: ...
    def rest_state(self, position: Sequence[float]) -> npt.NDArray[np.float64]: ...
    def hover_action(self) -> List[float]: ...
    def set_plants(
        self,
        index: npt.NDArray[np.int64],
        mass: npt.NDArray[np.float64],
        ixx: npt.NDArray[np.float64],
        iyy: npt.NDArray[np.float64],
        izz: npt.NDArray[np.float64],
        k_f: npt.NDArray[np.float64],
        motor_time_constant: npt.NDArray[np.float64],
    ) -> None: ...
    def step(
        self,
        states: npt.NDArray[np.float64],
        actions: npt.NDArray[np.float64],
        ok: npt.NDArray[np.bool_],
    ) -> None:
        """Advance every env one action period in place (physical actions)."""
    def step_observe(
        self,
        states: npt.NDArray[np.float64],
        actions: npt.NDArray[np.float32],
        ok: npt.NDArray[np.bool_],
        offset: Sequence[float],
        scale: Sequence[float],
        p_ref: npt.NDArray[np.float64],
        v_ref: npt.NDArray[np.float64],
        obs: npt.NDArray[np.float32],
        reward: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        distance: npt.NDArray[np.float64],
        max_distance: float,
        min_cos_tilt: float,
    ) -> None:
        """One env-step: scale the normalised actions, step, observe, in one call."""
    def observe(
        self,
        states: npt.NDArray[np.float64],
        p_ref: npt.NDArray[np.float64],
        v_ref: npt.NDArray[np.float64],
        ok: npt.NDArray[np.bool_],
        obs: npt.NDArray[np.float32],
        reward: npt.NDArray[np.float64],
        terminated: npt.NDArray[np.bool_],
        distance: npt.NDArray[np.float64],
        max_distance: float,
        min_cos_tilt: float,
        index: Optional[npt.NDArray[np.int64]] = None,
    ) -> None:
        """Observations, rewards and terminations of every env (or of ``index``)."""
