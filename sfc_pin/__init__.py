"""sfc_pin: sectorial fuzzy motion-tracking control for any manipulator, on Pinocchio.

The controller of Santibanez, Kelly & Llama, ``tau = M(q) [qdd_d + Phi(e, e')] + C q' + g``,
for any fixed-base robot a URDF describes. SI units throughout: [rad], [m], [rad/s],
[rad/s^2], [N m], [s].
"""

from __future__ import annotations

from .bank import SectorialFuzzyBank
from .control import ComputedTorqueController, SFCTrackingController, TrackingController
from .errors import (
    ConfigError,
    FloatingBaseError,
    MissingDependencyError,
    PartitionError,
    RobotFileNotFoundError,
    RuleTableError,
    SettingsError,
    SfcPinError,
    SimulationError,
    SingularInertiaError,
    TrajectoryError,
    UnknownJointError,
    UnknownRobotError,
    UnsupportedJointError,
    UrdfError,
)
from .loading import MissingMeshWarning, example_robot_names, load_robot, robot_names
from .robot import JointInfo, Robot
from .rules import TABLE_1, JointPartition, SectorialFuzzyController
from .sectorial import check_bank

__version__ = "0.1.0"

__all__ = [
    "TABLE_1",
    "ComputedTorqueController",
    "ConfigError",
    "FloatingBaseError",
    "JointInfo",
    "JointPartition",
    "MissingDependencyError",
    "MissingMeshWarning",
    "PartitionError",
    "Robot",
    "RobotFileNotFoundError",
    "RuleTableError",
    "SFCTrackingController",
    "SectorialFuzzyBank",
    "SectorialFuzzyController",
    "SettingsError",
    "SfcPinError",
    "SimulationError",
    "SingularInertiaError",
    "TrackingController",
    "TrajectoryError",
    "UnknownJointError",
    "UnknownRobotError",
    "UnsupportedJointError",
    "UrdfError",
    "__version__",
    "check_bank",
    "example_robot_names",
    "load_robot",
    "robot_names",
]
