"""Exception hierarchy of sfc_pin: every error derives from :class:`SfcPinError` and from the
builtin exception that matches it (``except ValueError`` keeps working), has a one-line
message, ``field`` (the setting, argument, key or option at fault) and ``value`` (what was
received; both keyword arguments, default None).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["FrameNotFound", "MissingDependencyError", "OutputError",
           "RobotError", "RobotFileNotFoundError", "SettingsError", "SfcPinError",
           "SimulationError", "UnknownNameError"]


class SfcPinError(Exception):
    """Base class of every sfc_pin error (``field`` names what is at fault, ``value`` holds it)."""

    def __init__(self, message: str = "", *, field: str | None = None,
                 value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value


class SettingsError(SfcPinError, ValueError):
    """A value the package cannot use, wherever it comes from: a setting, a parameter, a
    fuzzy partition, a desired trajectory, a call argument of the wrong shape, type or value
    (the compiled kernels' too), a run or input larger than accepted (the message says how
    much it would need), a configuration file (bank TOML, friction sidecar, rerun JSON) that
    cannot be read or has wrong fields. ``joint`` names the joint the value belongs to and
    prefixes the message (``joint 'j': ...``)."""

    def __init__(self, message: str = "", *, joint: str | None = None,
                 field: str | None = None, value: Any = None) -> None:
        prefix = f"joint {joint!r}: " if joint is not None else ""
        super().__init__(prefix + message, field=field, value=value)
        self.joint = joint


class RobotError(SfcPinError, ValueError):
    """A robot description the package cannot use: a URDF that cannot be parsed or is
    inconsistent, a floating base (``field="fixed_base"``), a joint type it does not handle,
    a singular inertia matrix (``field="inertia"``, ``value`` the joints moving no mass), no
    visual geometry to draw (``field="geometry"``)."""

    @property
    def joints(self) -> list[str]:
        """The joints at fault when ``value`` lists them (a singular inertia matrix), or []."""
        return list(self.value) if isinstance(self.value, (list, tuple)) else []


class UnknownNameError(SfcPinError, LookupError):
    """A name that is not known (a robot, a joint, a controller, a frame): ``value`` is the
    name, ``known`` the valid names the message lists (or counts)."""

    def __init__(self, message: str = "", *, field: str | None = None, value: Any = None,
                 known: Sequence[str] = ()) -> None:
        super().__init__(message, field=field, value=value)
        self.known = list(known)


class FrameNotFound(UnknownNameError):
    """A frame name the robot does not have (from :meth:`sfc_pin.model.robot.Robot.frame_id`
    alone): ``value`` is the name, ``known`` (and ``frames``) the frames, ``robot`` its name."""

    def __init__(self, name: Any, frames: Sequence[str], *, robot: str = "",
                 what: str = "frame", field: str | None = "frame") -> None:
        where = f" on robot {robot!r}" if robot else ""
        super().__init__(f"{what} {name!r} not found{where}; frames are: {', '.join(frames)}",
                         field=field, value=name, known=frames)
        self.robot = robot

    @property
    def frames(self) -> list[str]:
        """The frames the robot has (where the name was looked for)."""
        return self.known


class RobotFileNotFoundError(SfcPinError, FileNotFoundError):
    """A file that does not exist (a robot description, a configuration or motion file);
    ``value`` and ``path`` hold its path."""

    def __init__(self, path: str, what: str = "file", *, field: str | None = None) -> None:
        super().__init__(f"{what} not found: {path}", field=field, value=path)
        self.path = path


class SimulationError(SfcPinError, RuntimeError):
    """A simulation stopped because its state became non-finite or diverged, at ``time``
    [s] on ``joint``; ``result`` holds the run up to the last good sample."""

    def __init__(self, message: str = "", time: float | None = None, joint: str | None = None,
                 result: Any = None, *, field: str | None = None, value: Any = None) -> None:
        super().__init__(message, field=field, value=value)
        self.time = time
        self.joint = joint
        self.result = result


class OutputError(SfcPinError, OSError):
    """An output the package cannot produce where asked: a file (a folder, a missing parent
    folder, a block device, a read-only place; ``field`` the option, ``value`` the path) or
    the viewer (its meshcat server cannot be started or reached: ``field="meshcat"``)."""


class MissingDependencyError(SfcPinError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, package: str, extra: str, *, field: str | None = None,
                 value: Any = None) -> None:
        super().__init__(f"{package} is required for this feature; install it with "
                         f"`pip install 'sfc_pin[{extra}]'`", field=field, value=value)
        self.package = package
        self.extra = extra
