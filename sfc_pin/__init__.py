"""sfc_pin: sectorial fuzzy motion-tracking control for any manipulator, on Pinocchio.

The controller of Santibanez, Kelly & Llama, ``tau = M(q) [qdd_d + Phi(e, e')] + C q' + g``,
for any fixed-base robot a URDF describes. SI units throughout: [rad], [m], [rad/s],
[rad/s^2], [N m], [s].
"""

from __future__ import annotations

from sfc_pin.control.laws import ComputedTorqueController, SFCTrackingController, TrackingController
from sfc_pin.errors import (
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
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController
from sfc_pin.fuzzy.sectorial import check_bank
from sfc_pin.model.loading import MissingMeshWarning, example_robot_names, load_robot, robot_names
from sfc_pin.model.robot import JointInfo, Robot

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
