"""sfc_pin: sectorial fuzzy motion-tracking control for any manipulator, on Pinocchio.

The controller of Santibanez, Kelly & Llama, ``tau = M(q) [qdd_d + Phi(e, e')] + C q' + g``,
for any fixed-base robot a URDF describes. SI units throughout: [rad], [m], [rad/s],
[rad/s^2], [N m], [s].
"""

from __future__ import annotations

from sfc_pin.control.baselines import (
    BoundedComputedTorqueController,
    MatchedComputedTorqueController,
)
from sfc_pin.control.design import BankDesign, DefaultMotion, default_motion, design_bank
from sfc_pin.control.laws import ComputedTorqueController, SFCTrackingController, TrackingController
from sfc_pin.control.registry import controller_names, make_controller
from sfc_pin.errors import (
    CampaignError,
    ConfigError,
    InputError,
    MissingDependencyError,
    OutputError,
    PartitionError,
    RobotError,
    RobotFileNotFoundError,
    SettingsError,
    SfcPinError,
    SimulationError,
    TrajectoryError,
    UnknownNameError,
    ViewerError,
)

# names still used by modules being changed; to be removed (not in __all__)
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController
from sfc_pin.fuzzy.sectorial import check_bank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import (
    DEFAULT_LOCKS,
    MissingMeshWarning,
    example_robot_names,
    load_robot,
    robot_names,
)
from sfc_pin.model.mismatch import tip_frame, with_payload, with_scaled_masses
from sfc_pin.model.robot import JointInfo, Robot
from sfc_pin.model.trajectory import (
    ArrayTrajectory,
    CsvTrajectory,
    DesiredMotion,
    StepSineTrajectory,
    Trajectory,
    check_limits,
    default_trajectory,
    paper_trajectory,
)
from sfc_pin.runs.execute import RunOutcome, execute
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.runs.verdict import Verdict
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import Plant
from sfc_pin.simulation.plants import make_plant, plant_names
from sfc_pin.simulation.result import SimulationResult, TrackingMetrics
from sfc_pin.simulation.sensing import DelayedSensor, EncoderSensor, IdealSensor, Sensor
from sfc_pin.simulation.simulator import SimulationSettings, simulate, stop_on_saturation

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_LOCKS",
    "TABLE_1",
    "ArrayTrajectory",
    "BankDesign",
    "BoundedComputedTorqueController",
    "CampaignError",
    "ComputedTorqueController",
    "ConfigError",
    "CsvTrajectory",
    "DefaultMotion",
    "DelayedSensor",
    "DesiredMotion",
    "EncoderSensor",
    "Friction",
    "IdealSensor",
    "Imperfections",
    "InputError",
    "JointInfo",
    "JointPartition",
    "LyapunovFunction",
    "MatchedComputedTorqueController",
    "MissingDependencyError",
    "MissingMeshWarning",
    "OutputError",
    "PartitionError",
    "PinocchioPlant",
    "Plant",
    "Robot",
    "RobotError",
    "RobotFileNotFoundError",
    "RobotSpec",
    "RunOutcome",
    "RunSpec",
    "SFCTrackingController",
    "SectorialFuzzyBank",
    "SectorialFuzzyController",
    "Sensor",
    "SettingsError",
    "SfcPinError",
    "SimulationError",
    "SimulationResult",
    "SimulationSettings",
    "StepSineTrajectory",
    "TrackingController",
    "TrackingMetrics",
    "Trajectory",
    "TrajectoryError",
    "UnknownNameError",
    "Verdict",
    "ViewerError",
    "__version__",
    "check_bank",
    "check_limits",
    "controller_names",
    "default_motion",
    "default_trajectory",
    "design_bank",
    "example_robot_names",
    "execute",
    "load_robot",
    "make_controller",
    "make_plant",
    "paper_trajectory",
    "plant_names",
    "prepare",
    "robot_names",
    "simulate",
    "stop_on_saturation",
    "tip_frame",
    "with_payload",
    "with_scaled_masses",
]
