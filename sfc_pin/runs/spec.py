"""One run, described once (:class:`RunSpec`): what every command builds and executes."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Literal, get_args

from sfc_pin.control.registry import LawName, check_estimates, check_gains, controller_names
from sfc_pin.errors import SettingsError
from sfc_pin.simulation.actuation import check_jitter
from sfc_pin.simulation.budget import check_steps
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.plants import PlantName, plant_names
from sfc_pin.simulation.simulator import SimulationSettings
from sfc_pin.values import flag, integer, number, numbers

__all__ = ["BANK_WORDS", "DEFAULT_TOLERANCE", "DEFAULT_TOLERANCE_M", "TRAJECTORY_KINDS",
           "TRAJECTORY_WORDS", "BankWord", "RobotSpec", "RunSpec", "TrajectoryKind",
           "TrajectoryWord"]

#: RMS position error [rad] a rotational joint may keep and still be ``ok`` (5 deg).
DEFAULT_TOLERANCE = math.radians(5.0)
#: RMS position error [m] a prismatic joint may keep and still be ``ok``.
DEFAULT_TOLERANCE_M = 0.01

#: Trajectories named by a word (anything else is a CSV path).
TrajectoryWord = Literal["default", "paper"]
TRAJECTORY_WORDS: tuple[str, ...] = get_args(TrajectoryWord)
#: How a trajectory file is read (:attr:`RunSpec.trajectory_kind`).
TrajectoryKind = Literal["joints", "waypoints", "cartesian"]
TRAJECTORY_KINDS: tuple[str, ...] = get_args(TrajectoryKind)
#: Banks named by a word (anything else is a TOML path): the default design, the paper's.
BankWord = Literal["design", "paper"]
BANK_WORDS: tuple[str, ...] = get_args(BankWord)


def _fail(name: str, message: str, value: Any) -> SettingsError:
    return SettingsError(f"{name}: {message}, got {value!r}", field=name, value=value)


def _check_text(name: str, value: Any, expected: str) -> None:  # a non-empty string, no NUL
    if not isinstance(value, str) or not value or "\0" in value:
        raise _fail(name, expected, value)


def _plain(value: Any) -> Any:
    """``value`` with every tuple made a list, as JSON reads it back."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    return [_plain(item) for item in value] if isinstance(value, tuple | list) else value


@dataclass(frozen=True)
class RobotSpec:
    """Which robot: ``source`` (a URDF path, ``cicese_arm2`` or an example-robot-data name),
    ``lock`` (joints held fixed; None: the default locks), ``fixed_base`` (weld a floating root)."""

    source: str
    lock: tuple[str, ...] | None = None
    fixed_base: bool = False

    def __post_init__(self) -> None:
        _check_text("robot", self.source, "expected a URDF path or a robot name")
        if self.lock is not None:
            if isinstance(self.lock, str) or not all(isinstance(j, str) for j in self.lock):
                raise _fail("lock", "expected a list of joint names", self.lock)
            object.__setattr__(self, "lock", tuple(self.lock))
        flag("fixed_base", self.fixed_base)


@dataclass(frozen=True)
class RunSpec:
    """A run, validated on construction (an error names its field); the fields are ``track``'s
    options (docs/command-line.md): the plant simulates ``robot``, the laws use ``model`` (None:
    the robot). Units: ``design_payload`` [kg] (None: the heaviest the motion carries); ``kp``,
    ``kv`` [1/s^2], [1/s] (one, or one per joint; empty: the default); ``initial_error`` [rad]
    or [m] (one, sign alternating, or one per joint); ``duration``, ``dt`` and ``transient`` [s]
    (None: the second half); ``tolerance`` [rad] and ``tolerance_m`` [m], the RMS error a joint
    may keep and be ``ok``; a trajectory CSV in [s] and [rad] or [m]."""

    robot: RobotSpec
    model: str | None = None
    controller: LawName = "sfc"
    trajectory: str = "default"
    trajectory_kind: TrajectoryKind = "joints"
    frame: str | None = None
    bank: str = "design"
    design_payload: float | None = None
    kp: tuple[float, ...] = ()
    kv: tuple[float, ...] = ()
    allow_unstable: bool = False
    plant: PlantName = "native"
    friction: bool = True
    compensate_friction: bool = False
    estimate_friction: bool = True
    estimate_com: bool = False
    estimate_inertia: bool = False
    limits: bool = True
    imperfections: Imperfections = field(default_factory=Imperfections)
    initial_error: tuple[float, ...] = ()
    duration: float = 10.0
    dt: float = 1e-3
    substeps: int = 1
    saturate: bool = True
    transient: float | None = None
    tolerance: float = DEFAULT_TOLERANCE
    tolerance_m: float = DEFAULT_TOLERANCE_M

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:  # a checked value, on the frozen instance
            object.__setattr__(self, name, value)

        if not isinstance(self.robot, RobotSpec):
            raise _fail("robot", "expected a RobotSpec", self.robot)
        for name, word, known in (("controller", "law", controller_names()),
                                  ("plant", "plant", plant_names())):
            value = getattr(self, name)
            if value not in known:
                raise SettingsError(f"{name}: unknown {word} {value!r}; {word}s are: "
                                    f"{', '.join(known)}", field=name, value=value)
        if self.model is not None:
            _check_text("model", self.model, "expected a URDF path or a robot name")
        for name in ("trajectory", "bank"):
            _check_text(name, getattr(self, name), "expected a word or a file path")
        if self.trajectory_kind not in TRAJECTORY_KINDS:
            raise _fail("trajectory_kind", f"expected one of {', '.join(TRAJECTORY_KINDS)}",
                        self.trajectory_kind)
        if self.trajectory_kind != "joints" and self.trajectory in TRAJECTORY_WORDS:
            raise _fail("trajectory", f"a {self.trajectory_kind} trajectory is a CSV file",
                        self.trajectory)
        if (self.trajectory_kind == "cartesian") != (self.frame is not None):
            raise _fail("frame", "a cartesian trajectory needs the frame it moves, and only "
                                 "it takes one", self.frame)
        if self.frame is not None:
            _check_text("frame", self.frame, "expected a frame name")
        for name in ("allow_unstable", "friction", "compensate_friction", "limits",
                     "saturate", "estimate_friction", "estimate_com", "estimate_inertia"):
            flag(name, getattr(self, name))
        check_estimates(self.controller, self.estimate_friction, self.estimate_com,
                        self.estimate_inertia)
        for name in ("kp", "kv"):
            put(name, numbers(name, getattr(self, name), low=0, above=True))
        if self.design_payload is not None:
            put("design_payload", number("design_payload", self.design_payload, low=0, unit="[kg]"))
        check_gains(self.controller, self.kp or None, self.kv or None)
        put("initial_error", numbers("initial_error", self.initial_error))
        if not isinstance(self.imperfections, Imperfections):
            raise _fail("imperfections", "expected an Imperfections", self.imperfections)
        settings = SimulationSettings(duration=self.duration, dt=self.dt, saturate=self.saturate)
        put("duration", settings.duration)
        put("dt", settings.dt)
        put("_settings", settings)
        put("substeps", integer("substeps", self.substeps, low=1))
        check_steps(self.duration / self.dt, self.substeps)
        if self.transient is not None:
            start = number("transient", self.transient, low=0, unit="[s]")
            if start >= self.duration:
                raise _fail("transient", f"expected 0 <= transient < duration "
                                         f"({self.duration:g} s)", self.transient)
            put("transient", start)
        for name in ("tolerance", "tolerance_m"):
            put(name, number(name, getattr(self, name), low=0, above=True))
        check_jitter(self.imperfections.jitter, self.dt)

    @property
    def settings(self) -> SimulationSettings:
        """The sampling of the run (built once, by the checks)."""
        return self.__dict__["_settings"]

    @property
    def window_start(self) -> float:
        """Start of the metrics' window [s] (``transient``, or half the run)."""
        return 0.5 * self.duration if self.transient is None else self.transient

    def with_changes(self, **changes: Any) -> RunSpec:
        """A copy with some fields replaced (validated again)."""
        return replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """Plain data (JSON-ready), read back by :meth:`from_dict`."""
        return _plain(asdict(self))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec :meth:`to_dict` wrote (or a campaign's ``[run]``), absent fields at defaults."""
        if not isinstance(data, Mapping):
            raise _fail("run", "expected a table of the run's fields", type(data).__name__)
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(data) - known)
        if unknown:
            raise SettingsError(f"run: unknown field(s) {', '.join(unknown)}; fields are: "
                                f"{', '.join(sorted(known))}", field=unknown[0])
        values = dict(data)
        robot = values.get("robot")
        if not isinstance(robot, Mapping) or set(robot) - {"source", "lock", "fixed_base"}:
            raise _fail("robot", "expected a table of source, lock, fixed_base", robot)
        values["robot"] = RobotSpec(**robot)
        table = values.get("imperfections", {})
        if not isinstance(table, Mapping):
            raise _fail("imperfections", "expected a table", table)
        fields = Imperfections.__dataclass_fields__
        unknown = sorted(set(table) - set(fields))
        if unknown:
            raise SettingsError(f"imperfections.{unknown[0]}: unknown field; fields are: "
                                f"{', '.join(fields)}", field=f"imperfections.{unknown[0]}")
        try:
            values["imperfections"] = Imperfections(**table)
        except SettingsError as exc:
            where = f"imperfections.{exc.field}"
            raise SettingsError(f"{where}: {exc}", field=where, value=exc.value) from None
        return cls(**values)
