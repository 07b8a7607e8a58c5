"""Exception hierarchy of sfc_pin.

Every error the package raises derives from :class:`SfcPinError` and from the builtin
exception that matches it, so that ``except ValueError`` keeps working for callers that do
not know the package.
"""

from __future__ import annotations

from typing import Any

__all__ = [
    "BankSizeError", "CampaignError", "ConfigError", "DesignError", "FloatingBaseError",
    "FrictionError", "GainError", "InputError", "KernelError", "MeshcatError",
    "MissingDependencyError", "OutputError", "PartitionError", "PerturbationError",
    "ResourceError", "RobotFileNotFoundError", "RuleTableError", "SensorError", "SettingsError",
    "SfcPinError", "SimulationError", "SimulationSettingsError", "SingularInertiaError",
    "TrajectoryError", "UnknownControllerError", "UnknownJointError", "UnknownRobotError",
    "UnsupportedJointError", "UrdfError", "ViewerError"
]


class SfcPinError(Exception):
    """Base class of every sfc_pin error."""


class RobotFileNotFoundError(SfcPinError, FileNotFoundError):
    """A robot description (URDF) or a configuration file does not exist."""

    def __init__(self, path: str, what: str = "file") -> None:
        super().__init__(f"{what} not found: {path}")
        self.path = path


class UrdfError(SfcPinError, ValueError):
    """A URDF that cannot be parsed or whose structure is inconsistent."""


class UnknownRobotError(SfcPinError, LookupError):
    """A robot name that is neither a file nor an example-robot-data robot."""

    def __init__(self, name: str, close: list[str], known: list[str]) -> None:
        hint = f"; did you mean: {', '.join(close)}?" if close else ""
        super().__init__(
            f"unknown robot {name!r}: not a file and not an example-robot-data name{hint} "
            f"({len(known)} names known; `sfc-pin robots` lists them)"
        )
        self.name = name
        self.close = close
        self.known = known

    def __str__(self) -> str:  # LookupError would quote the message
        return str(self.args[0])


class FloatingBaseError(SfcPinError, ValueError):
    """A robot with a floating root joint, which a fixed-base controller cannot drive."""


class UnsupportedJointError(SfcPinError, ValueError):
    """A joint type the controller does not handle (e.g. spherical or planar)."""


class UnknownJointError(SfcPinError, LookupError):
    """A joint name that the robot does not have."""

    def __init__(self, name: str, known: list[str], context: str = "") -> None:
        where = f" ({context})" if context else ""
        super().__init__(f"joint {name!r} not found{where}; joints are: {', '.join(known)}")
        self.name = name
        self.known = known

    def __str__(self) -> str:
        return str(self.args[0])


class PartitionError(SfcPinError, ValueError):
    """An invalid fuzzy partition (breakpoints or output singletons)."""

    def __init__(self, message: str, joint: str | None = None, field: str | None = None,
                 value: Any = None) -> None:
        prefix = f"joint {joint!r}: " if joint is not None else ""
        super().__init__(prefix + message)
        self.joint = joint
        self.field = field
        self.value = value


class RuleTableError(PartitionError):
    """An invalid rule table (not odd-sized, or levels beyond the output singletons)."""


class ConfigError(SfcPinError, ValueError):
    """A configuration file (TOML) that cannot be read or has wrong fields."""


class TrajectoryError(SfcPinError, ValueError):
    """An invalid desired trajectory (non-finite values, time not increasing, ...)."""


class SettingsError(SfcPinError, ValueError):
    """An invalid setting: ``field`` names it, ``value`` holds what was received.

    The specific subclasses below say which kind of setting it was.
    """

    def __init__(self, message: str, field: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value


class SimulationSettingsError(SettingsError):
    """Invalid simulation settings (duration, sample period, substeps, initial state)."""


class GainError(SettingsError):
    """Invalid controller gains (not finite, not positive, wrong size)."""


class BankSizeError(SettingsError):
    """A fuzzy bank whose joints do not match the robot's."""


class UnknownControllerError(SettingsError, LookupError):
    """A controller name that is not one of the known laws (``known`` lists them)."""

    def __init__(self, name: str, known: list[str]) -> None:
        super().__init__(f"unknown controller {name!r}; controllers are: {', '.join(known)}",
                         field="controller", value=name)
        self.known = known

    def __str__(self) -> str:
        return str(self.args[0])


class DesignError(SettingsError):
    """Invalid parameters of the default fuzzy design (frequency, margin, its outcome)."""


class FrictionError(SettingsError):
    """Invalid friction parameters (negative, not finite, wrong number of joints)."""


class PerturbationError(SettingsError):
    """An invalid plant perturbation (payload mass, mass scale, unknown frame)."""


class SensorError(SettingsError):
    """Invalid sensor parameters (encoder resolution, filter cut-off, delay)."""


class InputError(SfcPinError, ValueError):
    """A call argument of the wrong shape, type or value (``argument`` names it)."""

    def __init__(self, message: str, argument: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.argument = argument
        self.value = value


class KernelError(InputError):
    """An argument the compiled kernels refuse (shape, dtype, size, non-finite values)."""


class ViewerError(SfcPinError, RuntimeError):
    """The viewer cannot do what was asked (closed server, missing geometry, bad motion)."""


class MeshcatError(ViewerError):
    """The meshcat server could not be started or stopped."""


class SingularInertiaError(SfcPinError, ValueError):
    """The inertia matrix is singular: some joints move no mass (``joints`` names them)."""

    def __init__(self, message: str, joints: list[str]) -> None:
        super().__init__(message)
        self.joints = joints


class SimulationError(SfcPinError, RuntimeError):
    """A simulation stopped because its state became non-finite or diverged.

    ``result`` holds the run up to the last good sample, so that it can be inspected and saved.
    """

    def __init__(self, message: str, time: float, joint: str, result: Any = None) -> None:
        super().__init__(message)
        self.time = time
        self.joint = joint
        self.result = result


class MissingDependencyError(SfcPinError, ImportError):
    """An optional dependency is not installed; the message names the extra to install."""

    def __init__(self, package: str, extra: str) -> None:
        super().__init__(
            f"{package} is required for this feature; install it with "
            f"`pip install 'sfc_pin[{extra}]'`"
        )
        self.package = package
        self.extra = extra


class CampaignError(ConfigError):
    """A campaign that cannot run: a wrong campaign file (``field`` names the key), an output
    folder that does not match it, or an engine that cannot be reached."""

    def __init__(self, message: str, field: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value


class OutputError(SfcPinError, OSError):
    """An output file that cannot be written where asked (a folder, a missing parent folder,
    a block device, a read-only place); ``field`` names the option, ``value`` holds the
    path."""

    def __init__(self, message: str, field: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value

    def __str__(self) -> str:  # OSError would format (errno, strerror)
        return str(self.args[0])


class ResourceError(SfcPinError, MemoryError):
    """A run or an input larger than the package accepts (samples, bytes, file size);
    ``field`` names the setting, ``value`` holds what was asked."""

    def __init__(self, message: str, field: str | None = None, value: Any = None) -> None:
        super().__init__(message)
        self.field = field
        self.value = value
