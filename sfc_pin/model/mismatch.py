"""Model mismatch: robots whose inertial parameters differ from a nominal one.

The tracking laws assume perfect knowledge of M, C and g. A plant built with these
functions lets a simulation show how much error that assumption costs.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot

__all__ = [
    "with_payload", "with_scaled_masses"
]


def _copy(robot: Robot, model: pin.Model, suffix: str) -> Robot:
    return Robot(name=robot.name, model=model, visual_model=robot.visual_model,
                 collision_model=robot.collision_model, joints=robot.joints,
                 source=f"{robot.source} ({suffix})")


def with_payload(robot: Robot, mass: float, com: npt.ArrayLike = (0.0, 0.0, 0.0),
                 body: int | None = None) -> Robot:
    """The robot carrying a point mass [kg] at ``com`` [m] in the frame of a body.

    Args:
        robot: The nominal robot.
        mass: Payload mass [kg], >= 0.
        com: Payload position in the body's joint frame [m].
        body: Joint index (1..njoints-1) of the carrying body; default the last one.
    """
    if not (np.isfinite(mass) and mass >= 0):
        raise SettingsError(f"payload mass: expected >= 0 [kg], got {mass}")
    model = pin.Model(robot.model)
    jid = model.njoints - 1 if body is None else int(body)
    if not 1 <= jid < model.njoints:
        raise SettingsError(f"payload body: expected 1..{model.njoints - 1}, got {body}")
    c = np.asarray(com, dtype=float)
    model.inertias[jid] = model.inertias[jid] + pin.Inertia(mass, c, np.zeros((3, 3)))
    return _copy(robot, model, f"+{mass:g} kg payload")


def with_scaled_masses(robot: Robot, factor: float) -> Robot:
    """The robot with every body's mass and rotational inertia scaled by ``factor`` (> 0)."""
    if not (np.isfinite(factor) and factor > 0):
        raise SettingsError(f"mass scale: expected > 0, got {factor}")
    model = pin.Model(robot.model)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                          inertia.inertia * factor)
    return _copy(robot, model, f"masses x{factor:g}")
