"""Type stubs of the native module (crates/python/src/lib.rs)."""

from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

Value = Union[bool, int, float, str, Sequence[Any], np.generic]
"""A value a scenario or robot file can hold: a number, a string, a bool or a list of them."""

class ConfigError(ValueError):
    """A file or an override that cannot be used; the message names the file, the key and the range."""

class SimulationError(RuntimeError):
    """A run that could not be done or stopped; the program's message."""

class Scenario:
    """A scenario file and the robot files it names, read and checked as the program reads them."""

    @staticmethod
    def from_file(path: Union[str, PathLike[str]]) -> "Scenario":
        """Reads a scenario file (TOML) and its robot files."""
    def with_overrides(self, overrides: Mapping[str, Value]) -> "Scenario":
        """A copy with dotted keys of the scenario or robot file set ("body.mass_kg": 22.0,
        "initial.pose": [0, -0.5, 0]); robot keys change the plant's robot, the controller keeps the file's."""
    def run(self, log: bool = True) -> "RunResult":
        """Runs it (the GIL released)."""
    def inputs(self) -> list[tuple[str, str]]:
        """The files it was made from, [(name, text)], overridden ones as changed."""
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> str: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def period_s(self) -> float: ...
    @property
    def wheel_count(self) -> int: ...
    @property
    def overrides(self) -> dict[str, Any]: ...

class RunResult:
    """What a run gave."""

    @property
    def log(self) -> dict[str, npt.NDArray[np.float64]]:
        """Every sample, under log.csv's column names (t, x, y, theta, ..., u1..uN, saturated)."""
    @property
    def summary(self) -> dict[str, Any]:
        """summary.json's keys."""
    @property
    def warnings(self) -> list[str]: ...

class Sim:
    """A scenario's plant stepped one control period per step(u), for a controller in Python."""

    def __init__(self, scenario: Scenario) -> None: ...
    def reset(self, pose: Optional[Sequence[float]] = None, twist: Optional[Sequence[float]] = None) -> None:
        """Back to t = 0 at the scenario's start (or pose [x, y, theta] world, twist [vx, vy, omega] body)."""
    def step(self, u: Sequence[float], saturated: bool = False) -> None:
        """Records the sample at t with voltages u (V per wheel) and holds them one period;
        clipped to the supply (counted as saturated). The last call, at the end time, only records."""
    def rollout(self, controls: Sequence[Sequence[float]]) -> npt.NDArray[np.float64]:
        """One step per row of controls (T, wheels); the states after each, (T, 6)."""
    def summary(self) -> dict[str, Any]:
        """The figures of the samples so far, under summary.json's keys."""
    @property
    def t(self) -> float: ...
    @property
    def state(self) -> npt.NDArray[np.float64]:
        """[x, y, theta, vx, vy, omega]: pose (world) and body twist."""
    @property
    def pose(self) -> npt.NDArray[np.float64]: ...
    @property
    def twist(self) -> npt.NDArray[np.float64]: ...
    @property
    def estimate(self) -> npt.NDArray[np.float64]:
        """What the scenario's [feedback] shows a controller now: [x, y, theta, vx, vy, omega]
        (odometry or the fused estimate; the truth under truth feedback)."""
    @property
    def measured_wheel_speeds(self) -> npt.NDArray[np.float64]:
        """The wheel spins as the encoders measured them now, rad/s."""
    @property
    def wheel_speeds(self) -> npt.NDArray[np.float64]:
        """The true wheel spins, rad/s."""
    @property
    def done(self) -> bool: ...
    @property
    def wheel_count(self) -> int: ...
    @property
    def period_s(self) -> float: ...
    @property
    def voltage_limit_v(self) -> float: ...

class Controller:
    """A scenario's controller on its own."""

    def __init__(self, scenario: Scenario) -> None: ...
    def command(
        self,
        t: float,
        pose: Sequence[float],
        twist: Sequence[float],
        wheel_speeds: Optional[Sequence[float]] = None,
    ) -> npt.NDArray[np.float64]:
        """Voltages at t for the state shown (pose world, twist body)."""
    def reference(self, t: float) -> dict[str, npt.NDArray[np.float64]]:
        """{"pose", "velocity", "acceleration"} of the reference at t, world frame."""
    @property
    def saturated(self) -> bool:
        """Whether the limit changed the last command."""

def model(robot_path: Union[str, PathLike[str]], variant: str = "consistent") -> dict[str, npt.NDArray[np.float64]]:
    """{"G": (3, 3), "E": (3, 3), "H_prime": (3, N)} of a robot file, SI units."""

def batch(
    scenario: Scenario,
    overrides: Union[Sequence[Mapping[str, Value]], Mapping[str, Sequence[Value]]],
    threads: Optional[int] = None,
) -> dict[str, Any]:
    """One run per set of overrides, in parallel (the GIL released); a table of numpy columns:
    run, each key, each number of summary.json, and error (list of str, "" for a finished run)."""
