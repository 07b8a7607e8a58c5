"""sfc_pin: sectorial fuzzy motion-tracking control for any manipulator, on Pinocchio.

The controller of Santibanez, Kelly & Llama, ``tau = M(q) [qdd_d + Phi(e, e')] + C q' + g``,
for any fixed-base robot, in SI units ([rad], [m], [s], [N m]); the names below load on use."""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_HOMES: dict[str, tuple[str, ...]] = {
    "sfc_pin.control.design": ("design_bank",),
    "sfc_pin.control.laws": ("ComputedTorqueController", "SFCTrackingController",
                             "TrackingController"),
    "sfc_pin.control.registry": ("controller_names", "make_controller"),
    "sfc_pin.errors": ("SfcPinError",),
    "sfc_pin.fuzzy.bank": ("SectorialFuzzyBank",),
    "sfc_pin.fuzzy.rules": ("JointPartition",),
    "sfc_pin.fuzzy.sectorial": ("check_bank",),
    "sfc_pin.identify.pipeline": ("identify",),
    "sfc_pin.model.loading": ("load_robot", "robot_names"),
    "sfc_pin.model.robot": ("Robot",),
    "sfc_pin.model.trajectory": ("Trajectory", "default_trajectory", "paper_trajectory"),
    "sfc_pin.runs.execute": ("RunOutcome", "execute"),
    "sfc_pin.runs.prepare": ("prepare",),
    "sfc_pin.runs.spec": ("RobotSpec", "RunSpec"),
    "sfc_pin.runs.verdict": ("Verdict",),
    "sfc_pin.simulation.imperfections": ("Imperfections",),
    "sfc_pin.simulation.native_plant": ("PinocchioPlant",),
    "sfc_pin.simulation.plants": ("make_plant",),
    "sfc_pin.simulation.result": ("SimulationResult",),
    "sfc_pin.simulation.simulator": ("SimulationSettings", "simulate"),
}
_MODULE_OF = {name: module for module, names in _HOMES.items() for name in names}

#: The subpackages and modules reachable as attributes.
_SUBMODULES = ("app", "campaign", "control", "errors", "fuzzy", "kernels", "model", "outputs",
               "runs", "simulation", "stops", "viz")

__all__ = [
    "ComputedTorqueController", "Imperfections", "JointPartition", "PinocchioPlant", "Robot",
    "RobotSpec", "RunOutcome", "RunSpec", "SFCTrackingController", "SectorialFuzzyBank",
    "SfcPinError", "SimulationResult", "SimulationSettings", "TrackingController", "Trajectory",
    "Verdict", "__version__", "check_bank", "controller_names", "default_trajectory",
    "design_bank", "execute", "identify", "load_robot", "make_controller", "make_plant",
    "paper_trajectory", "prepare", "robot_names", "simulate",
]


def __getattr__(name: str) -> Any:
    """A top-level name or a subpackage, imported on first use."""
    module = _MODULE_OF.get(name)
    if module is not None:
        value = getattr(importlib.import_module(module), name)
        globals()[name] = value
        return value
    if name in _SUBMODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*__all__, *_SUBMODULES])


if TYPE_CHECKING:  # the names as type checkers and editors see them
    from sfc_pin.control.design import design_bank
    from sfc_pin.control.laws import (
        ComputedTorqueController,
        SFCTrackingController,
        TrackingController,
    )
    from sfc_pin.control.registry import controller_names, make_controller
    from sfc_pin.errors import SfcPinError
    from sfc_pin.fuzzy.bank import SectorialFuzzyBank
    from sfc_pin.fuzzy.rules import JointPartition
    from sfc_pin.fuzzy.sectorial import check_bank
    from sfc_pin.identify.pipeline import identify
    from sfc_pin.model.loading import load_robot, robot_names
    from sfc_pin.model.robot import Robot
    from sfc_pin.model.trajectory import Trajectory, default_trajectory, paper_trajectory
    from sfc_pin.runs.execute import RunOutcome, execute
    from sfc_pin.runs.prepare import prepare
    from sfc_pin.runs.spec import RobotSpec, RunSpec
    from sfc_pin.runs.verdict import Verdict
    from sfc_pin.simulation.imperfections import Imperfections
    from sfc_pin.simulation.native_plant import PinocchioPlant
    from sfc_pin.simulation.plants import make_plant
    from sfc_pin.simulation.result import SimulationResult
    from sfc_pin.simulation.simulator import SimulationSettings, simulate
