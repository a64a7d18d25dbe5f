"""Type stubs of omnibot's Rust extension (``omnibot._native``)."""

from collections.abc import Callable, Sequence
from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

__version__: str
OBS_DIM: int
TELEMETRY_COLUMNS: list[str]

class SceneError(ValueError):
    """A scene that cannot be read or breaks a rule: ``file:line:column: why`` (``line:column``
    for text)."""

class SimError(RuntimeError):
    """A run that cannot start or go on (a diverging plant, a run too long, an unknown robot, a
    controller that raised earlier)."""

class Scene:
    """A validated scene (RON): robots, plant, references, events."""

    @staticmethod
    def load(path: str | PathLike[str]) -> Scene:
        """Reads and validates a scene file; raises ``SceneError`` naming file:line:column."""
    @staticmethod
    def from_str(text: str, name: str | None = None) -> Scene:
        """Parses and validates scene text; raises ``SceneError`` naming line:column."""
    @property
    def name(self) -> str: ...
    @property
    def robot_names(self) -> list[str]: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def control_rate_hz(self) -> float: ...
    def to_json(self) -> str:
        """The scene as JSON text (the tree sweeps edit)."""
    @staticmethod
    def _from_json(text: str) -> Scene:
        """The scene of ``to_json``'s text (what unpickling calls); ``ValueError`` if it is none."""
    def __reduce__(self) -> tuple[Any, tuple[str]]: ...

Controller = Callable[
    [
        float,
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
    ],
    Sequence[float] | npt.NDArray[np.float64],
]

class PD:
    """The built-in PD law on the pose error, in volts (the Rust reference of a Python PD)."""

    k_p: tuple[float, float, float]
    k_d: tuple[float, float, float]
    def __init__(
        self,
        k_p: Sequence[float] = (800.0, 800.0, 200.0),
        k_d: Sequence[float] = (60.0, 60.0, 40.0),
    ) -> None: ...

class Sim:
    """A run of a scene on its plant (or ``plant="analytic"`` / ``"rapier"``)."""

    def __init__(
        self,
        scene: Scene | str | PathLike[str],
        plant: str | None = None,
        duration_s: float | None = None,
        allow_long: bool = False,
        record: bool = True,
    ) -> None: ...
    @property
    def t_s(self) -> float:
        """Simulated time now (s)."""
    @property
    def robot_names(self) -> list[str]: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def dt_s(self) -> float: ...
    @property
    def done(self) -> bool: ...
    def step(self, n: int = 1) -> None:
        """Advances ``n`` plant steps; raises ``SimError`` past the end of the run."""
    def run(self, duration_s: float | None = None) -> dict[str, Any]:
        """Runs to the end (or ``duration_s`` more seconds); returns the summary.json content."""
    def summary(self) -> dict[str, Any]:
        """The summary so far."""
    def state(self, name: str) -> dict[str, npt.NDArray[np.float64]]:
        """``pose``, ``twist``, ``reference``, ``reference_velocity``,
        ``reference_acceleration``, ``voltages``, ``requested_voltages``, ``estimates`` (numpy
        arrays of 3) and ``mass`` (true mass kg and inertia kg m^2 now): every value an array."""
    def telemetry(self) -> dict[str, npt.NDArray[Any]]:
        """One array per telemetry.csv column (``TELEMETRY_COLUMNS``)."""
    def render(
        self, width: int = 1280, height: int = 720, camera: str = "top"
    ) -> npt.NDArray[np.uint8]:
        """The scene now as an (H, W, 4) RGBA image; camera "top", "orbit" or "wheel"."""
    def set_controller(self, name: str, controller: Controller | PD) -> None:
        """Drives robot ``name`` with ``controller(t_s, pose, twist, ref_pose, ref_vel,
        ref_acc) -> 3 volts`` (or a ``PD``) from the next control tick, within its voltage limit.
        An exception in it stops the run and is raised by ``step``/``run``."""
    def set_voltages(self, name: str, u: Sequence[float]) -> None:
        """Holds wheel voltages ``u`` on robot ``name`` (open loop), within its limit."""
    def snapshot(self) -> bytes:
        """Everything that decides the run from here; ``Sim.restore`` goes on from it bit for
        bit. Raises ``SimError`` for a robot driven by a Python controller."""
    @staticmethod
    def restore(data: bytes, record: bool = True) -> Sim:
        """The run a snapshot holds, from its tick (telemetry kept from there). Bytes of
        another version, truncated or changed ones raise ``SimError`` with the reason."""
    def __reduce__(self) -> tuple[Any, tuple[bytes, bool]]: ...

class _EnvConfig:
    def __init__(
        self,
        scene: Scene | str | PathLike[str] | None = None,
        plant: str | None = None,
        task: str = "goal",
        start_range_m: float = ...,
        heading_range_rad: float = ...,
        goal_range_m: float = ...,
        arena_half_m: float = ...,
        voltage_weight: float = ...,
    ) -> None: ...

class _KiwiEnv:
    def __init__(self, config: _EnvConfig) -> None: ...
    voltage_limit_v: float
    ticks: tuple[int, int]
    t_s: float
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float64]: ...
    def step(
        self, a0: float, a1: float, a2: float
    ) -> tuple[npt.NDArray[np.float64], float, bool, bool]: ...
    def pose(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def _time_rust_steps(self, n: int, a0: float, a1: float, a2: float) -> float:
        """Wall seconds of n steps run inside Rust alone (for overhead benchmarks)."""
    def render(
        self, width: int = 640, height: int = 480, camera: str = "top"
    ) -> npt.NDArray[np.uint8]: ...

class _VecEnv:
    def __init__(self, num_envs: int, config: _EnvConfig) -> None: ...
    num_envs: int
    voltage_limit_v: float
    def reset(
        self, seed: int | None = None, seeds: list[int] | None = None
    ) -> npt.NDArray[np.float64]: ...
    def step(
        self, actions: npt.NDArray[np.float64]
    ) -> tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]: ...
    def render(
        self, index: int = 0, width: int = 640, height: int = 480, camera: str = "top"
    ) -> npt.NDArray[np.uint8]: ...

def sweep_plan(
    scene: Scene | str | PathLike[str],
    params: list[tuple[str, list[float]]],
    runs_per_point: int = 1,
    seed: int = 1,
    plant: str | None = None,
) -> tuple[str, list[tuple[str, str]], list[dict[str, Any]]]: ...
def sweep_run(
    base: str,
    params: list[tuple[str, str]],
    runs: list[tuple[list[float], int]],
    plant: str | None = None,
    allow_long: bool = False,
) -> list[tuple[bool, str]]: ...
