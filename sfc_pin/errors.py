"""Exception hierarchy of sfc_pin: each error is an :class:`SfcPinError` and the matching
builtin, with a one-line message, ``field`` and ``value`` (docs/reliability.md)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["FrameNotFound", "MissingDependencyError", "OutputError",
           "RobotError", "RobotFileNotFoundError", "SettingsError", "SfcPinError",
           "SimulationError", "UnknownNameError"]


class SfcPinError(Exception):
    """Base class of every sfc_pin error (``field`` names what is at fault, ``value`` holds it)."""

    def __init__(self, message: str = "", *, field: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value


class SettingsError(SfcPinError, ValueError):
    """A value the package cannot use; ``joint`` prefixes the message (``joint 'j': ...``)."""

    def __init__(self, message: str = "", *, joint: str | None = None,
                 field: str | None = None, value: Any = None) -> None:
        prefix = f"joint {joint!r}: " if joint is not None else ""
        super().__init__(prefix + message, field=field, value=value)
        self.joint = joint


class RobotError(SfcPinError, ValueError):
    """A robot description the package cannot use (``field``: "fixed_base", "inertia", ...)."""

    @property
    def joints(self) -> list[str]:
        """The joints at fault when ``value`` lists them (a singular inertia matrix), or []."""
        return list(self.value) if isinstance(self.value, (list, tuple)) else []


class UnknownNameError(SfcPinError, LookupError):
    """A name that is not known: ``value`` is the name, ``known`` the valid names."""

    def __init__(self, message: str = "", *, field: str | None = None, value: Any = None,
                 known: Sequence[str] = ()) -> None:
        super().__init__(message, field=field, value=value)
        self.known = list(known)


class FrameNotFound(UnknownNameError):
    """A frame the robot does not have: ``value`` the name, ``frames`` its frames, ``robot``."""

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
    """A file that does not exist; ``value`` and ``path`` hold its path."""

    def __init__(self, path: str, what: str = "file", *, field: str | None = None) -> None:
        super().__init__(f"{what} not found: {path}", field=field, value=path)
        self.path = path


class SimulationError(SfcPinError, RuntimeError):
    """A run that diverged at ``time`` [s] on ``joint``; ``result``: it to its last good sample."""

    def __init__(self, message: str = "", time: float | None = None, joint: str | None = None,
                 result: Any = None, *, field: str | None = None, value: Any = None) -> None:
        super().__init__(message, field=field, value=value)
        self.time = time
        self.joint = joint
        self.result = result


class OutputError(SfcPinError, OSError):
    """An output that cannot be produced where asked (``field``: the option, or "meshcat")."""


class MissingDependencyError(SfcPinError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, package: str, extra: str, *, field: str | None = None,
                 value: Any = None) -> None:
        super().__init__(f"{package} is required for this feature; install it with "
                         f"`pip install 'sfc_pin[{extra}]'`", field=field, value=value)
        self.package = package
        self.extra = extra
