"""Type stubs of the compiled module flexslew._flexslew (re-exported by flexslew)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathOrText = Union[str, "os.PathLike[str]"]
Array = npt.NDArray[np.float64]

class FlexslewError(Exception):
    """Any error of flexslew; the message is the library's."""

class RobotFileError(FlexslewError):
    """A robot file that cannot be read or is invalid."""

    origin: str
    line: Optional[int]
    field: str
    reason: str

class InputError(FlexslewError):
    """A setting, argument or input the library does not accept."""

class PlanError(FlexslewError):
    """The minimum-time problem could not be set up or solved."""

class StageError(FlexslewError):
    """A testbed, identification, precompensation or pipeline run that failed."""

class Robot:
    """A validated robot (immutable; pickled as its robot file)."""

    @staticmethod
    def default() -> Robot:
        """The embedded default robot: the Sandia two-link flexible arm."""
    @staticmethod
    def from_toml(source: PathOrText) -> Robot:
        """A robot file: a path, or the TOML text itself. Raises RobotFileError."""
    def to_toml(self) -> str:
        """This robot as robot-file text."""
    def with_overrides(self, overrides: Mapping[str, Any]) -> Robot:
        """A copy with robot-file values replaced (dotted paths, and `tip_mass` in kg)."""
    @property
    def name(self) -> str: ...
    @property
    def length(self) -> float:
        """Total arm length, m."""
    @property
    def maneuver(self) -> Dict[str, Any]:
        """{"start": (x, y), "end": (x, y), "elbow": "positive" | "negative"}, m."""
    @property
    def torque_max(self) -> Tuple[float, float]:
        """Hub and elbow torque limits, N·m."""
    @property
    def servo_gains(self) -> Tuple[Tuple[float, float], Tuple[float, float]]:
        """((kp, kd) hub, (kp, kd) elbow)."""

class Trajectory:
    """A trajectory on a uniform time grid (columns COLUMNS, SI units)."""

    COLUMNS: List[str]
    @staticmethod
    def from_csv(source: PathOrText) -> Trajectory: ...
    @staticmethod
    def from_array(array: npt.ArrayLike) -> Trajectory:
        """From an (n, 11) array with the columns of COLUMNS."""
    def write_csv(self, path: PathOrText) -> None: ...
    @property
    def array(self) -> Array:
        """(n, 11) array, columns COLUMNS."""
    @property
    def duration(self) -> float: ...
    def __getitem__(self, column: str) -> Array: ...
    def __len__(self) -> int: ...

class Commands:
    """Servo commands (columns t, q1c, q1cdot, q2c, q2cdot)."""

    COLUMNS: List[str]
    @staticmethod
    def from_csv(source: PathOrText) -> Commands: ...
    @staticmethod
    def from_array(array: npt.ArrayLike) -> Commands: ...
    def write_csv(self, path: PathOrText) -> None: ...
    @property
    def array(self) -> Array: ...
    def __len__(self) -> int: ...

class OptimizeResult:
    """The result of optimize: arrays, and the summary fields as attributes and in
    `summary` (the CLI's `optimize --json` object)."""

    @property
    def summary(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    @property
    def x(self) -> Array:
        """Decision vector (t_f, free knots of the hub, of the elbow)."""
    @property
    def knots(self) -> Array:
        """(2, knots): full knot vectors of α, rad."""
    @property
    def decision(self) -> Dict[str, Any]: ...
    @property
    def trajectory(self) -> Trajectory: ...
    @property
    def constraints(self) -> Dict[str, float]: ...
    # Summary fields (every key of `summary` is an attribute):
    converged: bool
    feasible: bool
    status: str
    reason: str
    t_f: float
    rigid_bound_t_f: float
    iterations: int
    solve_seconds: float
    final_tip_error_m: float
    path_rms_m: float
    path_max_m: float
    residual_vibration_m: float
    def __getitem__(self, key: str) -> Any: ...
    def __getattr__(self, key: str) -> Any: ...

class TestbedRun:
    """A run on the virtual testbed."""

    LOG_COLUMNS: List[str]
    @property
    def strategy(self) -> str: ...
    @property
    def t_f(self) -> float: ...
    @property
    def metrics(self) -> Dict[str, Any]: ...
    @property
    def log(self) -> Array:
        """(n, 15) servo log, columns LOG_COLUMNS."""
    def __getitem__(self, column: str) -> Array: ...
    def write_csv(self, path: PathOrText) -> None: ...

def optimize_defaults() -> Dict[str, Any]:
    """The library's defaults of optimize's keyword arguments."""

def optimize(
    robot: Optional[Robot] = None,
    *,
    knots: Optional[int] = None,  # default 21
    steps: Optional[int] = None,  # default 200
    rest: Optional[str] = None,  # "modal" (default), "joints" or "exact"
    cutoff_hz: Optional[float] = None,  # default 25 and adaptive; given: fixed
    modal_joint_rates: Optional[bool] = None,  # default True
    path_rms: Optional[float] = None,  # m, default 1e-3
    interpolation: Optional[str] = None,  # "linear" (default) or "cubic"
    sqp_iterations: Optional[int] = None,  # default 150
    rqp_iterations: Optional[int] = None,  # default 20
    feasibility_tolerance: Optional[float] = None,  # default 1e-7
    guess_torque_fractions: Optional[Sequence[float]] = None,  # default [0.9, 0.75]
    rigid_grid: Optional[int] = None,  # default 2000
    max_final_time: Optional[float] = None,  # s, default 20
    vibration_window: Optional[float] = None,  # s, default 2
    output_rate_hz: Optional[float] = None,  # Hz, default 1000
    warm_start: Optional[npt.ArrayLike] = None,  # an earlier result's x
) -> OptimizeResult:
    """The minimum-time trajectory of the robot's maneuver (None: the library's default).
    Releases the GIL; Ctrl-C raises KeyboardInterrupt. Raises PlanError, InputError."""

def modes(
    robot: Optional[Robot] = None,
    *,
    elbow_angle: float = 0.0,
    hub: str = "clamped",
    elbow: str = "locked",
    count: int = 6,
) -> Dict[str, Array]:
    """{"frequencies_hz", "shapes" (nodes, count), "node_s"}."""

def simulate(
    robot: Optional[Robot],
    torques: npt.ArrayLike,
    *,
    duration: Optional[float] = None,
    dt: float = 1e-3,
    q0: Optional[Tuple[float, float]] = None,
) -> Dict[str, Any]:
    """Eq. (1) from rest under an (n, 3) table t, tau1, tau2; a dict of 1-d arrays."""

def testbed(
    robot: Optional[Robot],
    trajectory: Trajectory,
    strategy: str = "B",
    commands: Optional[Commands] = None,
    *,
    settle_time: Optional[float] = None,  # s, default 2
    seed: Optional[int] = None,  # default 1
    noise: Optional[bool] = None,  # default True
    quantization: Optional[bool] = None,  # default True
    tach_filter: Optional[bool] = None,  # default True
) -> TestbedRun: ...

def identify(
    log: Union[TestbedRun, PathOrText, Tuple[Sequence[float], Sequence[float], Sequence[float]]],
    *,
    joint: int = 1,
    window: Optional[Tuple[float, float]] = None,
) -> Dict[str, Any]:
    """The CLI's `identify --json` object, plus "simulated"."""

def precompensate(
    robot: Optional[Robot],
    trajectory: Trajectory,
    *,
    hub_tf: Optional[Tuple[float, float, float, float]] = None,
    servo_model: bool = False,
    elbow_tf: Optional[Tuple[float, float, float, float]] = None,
    elbow_versine: Optional[Tuple[float, float, float]] = None,
    smoothing_s: Optional[float] = None,  # default 0
    elbow_threshold: Optional[float] = None,  # default 0.1
) -> Dict[str, Any]:
    """{"commands": Commands, "elbow_window_s", "tail_s", "trajectory_samples", "tau2_max"}."""

def run(robot: Optional[Robot], out: PathOrText, *, keep_going: bool = False) -> Dict[str, Any]:
    """The whole pipeline into `out` (no HTML report); the summary as a dict."""
