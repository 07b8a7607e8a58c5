"""Model mismatch: robots whose inertial parameters differ from a nominal one.

The tracking laws assume perfect knowledge of M, C and g. A plant built from a robot these
functions return (any plant built from a :class:`Robot`) lets a simulation show how much
error that assumption costs; the controller keeps the nominal robot.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.model.frames import frame_id
from sfc_pin.model.robot import Robot

__all__ = ["frame_names", "payload_frame_id", "tip_frame", "with_payload",
           "with_scaled_masses"]


def _copy(robot: Robot, model: pin.Model, suffix: str) -> Robot:
    """The robot with another model (a Robot is frozen: a new one, every other field
    kept)."""
    return dataclasses.replace(robot, model=model, source=f"{robot.source} ({suffix})")


def frame_names(robot: Robot) -> tuple[str, ...]:
    """Names of the robot's frames carried by a moving joint (where a payload can sit), each
    once."""
    return tuple(dict.fromkeys(f.name for f in robot.model.frames if f.parentJoint > 0))


def payload_frame_id(robot: Robot, frame: str) -> int:
    """The index of the frame named ``frame``, one of :func:`frame_names` (where a payload can
    sit; :func:`sfc_pin.model.frames.frame_id` where several frames share the name).

    Raises:
        UnknownNameError: no such frame (``field="payload_frame"``, the message lists them).
    """
    known = frame_names(robot)
    if not isinstance(frame, str) or frame not in known:
        raise UnknownNameError(f"payload frame {frame!r} not found; frames are: "
                               f"{', '.join(known)}", field="payload_frame", value=frame,
                               known=known)
    return frame_id(robot.model, frame)


def tip_frame(robot: Robot) -> str:
    """The robot's tip: the last frame of its longest kinematic chain.

    The longest chain ends at the joint with the most joints between it and the base; among
    the frames that joint carries, the tip is the one farthest from the joint's origin, a
    body frame before a fixed-joint frame at the same place (e.g. the arm's ``tool`` frame
    0.45 m beyond the elbow, the Panda's ``panda_hand_tcp`` when its fingers are locked).
    """
    model = robot.model
    if model.njoints < 2:
        raise SettingsError(f"robot {robot.name!r} has no moving joint to carry a payload",
                            field="payload_frame", value=None)
    deepest = max(range(1, model.njoints), key=lambda j: (len(model.supports[j]), -j))
    carried = [fid for fid, f in enumerate(model.frames) if f.parentJoint == deepest]
    best = max(carried, key=lambda fid: (
        round(float(np.linalg.norm(model.frames[fid].placement.translation)), 9),
        model.frames[fid].type == pin.FrameType.BODY, fid))
    return str(model.frames[best].name)


def with_payload(robot: Robot, mass: float, frame: str | None = None,
                 offset: npt.ArrayLike = (0.0, 0.0, 0.0)) -> Robot:
    """The robot carrying a point mass [kg] at a frame.

    Args:
        robot: The nominal robot.
        mass: Payload mass [kg], finite and >= 0.
        frame: Name of the frame the mass sits at; default :func:`tip_frame`.
        offset: Position of the mass in that frame [m] (default its origin).

    Raises:
        SettingsError: a negative or non-finite mass, a bad offset.
        UnknownNameError: an unknown frame (the message lists the frames).
    """
    if isinstance(mass, bool) or not (np.isfinite(mass) and mass >= 0):
        raise SettingsError(f"payload mass: expected a finite number >= 0 [kg], got "
                            f"{mass}", field="payload", value=mass)
    name = tip_frame(robot) if frame is None else frame
    fid = payload_frame_id(robot, name)
    model = pin.Model(robot.model)
    c = np.asarray(offset, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise SettingsError(f"payload offset: expected 3 finite values [m], got {offset!r}",
                            field="payload_offset", value=offset)
    f = model.frames[fid]
    where = f.placement.act(c)  # in the carrying joint's frame
    model.inertias[f.parentJoint] = model.inertias[f.parentJoint] + pin.Inertia(
        mass, where, np.zeros((3, 3)))
    return _copy(robot, model, f"+{mass:g} kg at {name}")


def with_scaled_masses(robot: Robot, factor: float) -> Robot:
    """The robot with every body's mass and rotational inertia times ``factor`` (finite,
    > 0); centres of mass unchanged."""
    if isinstance(factor, bool) or not (np.isfinite(factor) and factor > 0):
        raise SettingsError(f"mass scale: expected a finite number > 0, got {factor}",
                            field="mass_scale", value=factor)
    model = pin.Model(robot.model)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                          inertia.inertia * factor)
    return _copy(robot, model, f"masses x{factor:g}")
