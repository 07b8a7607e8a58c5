"""Model mismatch: robots whose inertial parameters differ from a nominal one (docs/models.md)."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.values import number

__all__ = ["payload_inertia", "rotational_matrix", "sphere_inertia", "tip_frame", "with_payload",
           "with_scaled_masses"]


def tip_frame(robot: Robot) -> str:
    """The robot's tip frame, :attr:`sfc_pin.model.robot.Robot.tip_frame` (found once)."""
    return robot.tip_frame


def sphere_inertia(mass: float, radius: float) -> np.ndarray:
    """Principal moments ``2/5 m r^2`` [kg m^2] of a solid sphere, ``mass`` [kg], ``radius`` [m]."""
    return np.full(3, 0.4 * float(mass) * float(radius) ** 2)


def _floats(value: npt.ArrayLike) -> np.ndarray:
    """``value`` as a float array; an empty one where it is not numbers (refused by shape)."""
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError):
        return np.full(0, np.nan)


def rotational_matrix(inertia: npt.ArrayLike) -> np.ndarray:
    """``inertia`` [kg m^2], 3 principal moments or a rigid body's 3x3 matrix, as a symmetric
    matrix; SettingsError unless it is a rigid body's (positive semi-definite, its principal
    moments obeying the triangle inequality)."""
    i = _floats(inertia)
    if i.shape == (3,):
        i = np.diag(i)
    ok = i.shape == (3, 3) and bool(np.all(np.isfinite(i)))
    if ok:
        scale = max(float(np.abs(i).max()), 1e-300)
        moments = np.linalg.eigvalsh(0.5 * (i + i.T))
        ok = bool(np.allclose(i, i.T, rtol=0.0, atol=1e-12 * scale)
                  and moments.min() >= -1e-12 * scale
                  and moments.sum() - 2.0 * moments.max() >= -1e-9 * scale)
    if not ok:
        raise SettingsError("payload inertia: expected 3 principal moments or a symmetric 3x3 "
                            "matrix [kg m^2], positive semi-definite, its moments obeying the "
                            f"triangle inequality, got {inertia!r}", field="payload_inertia",
                            value=inertia)
    return 0.5 * (i + i.T)


def payload_inertia(robot: Robot, mass: float, frame: str | None = None, *,
                    com: npt.ArrayLike = (0.0, 0.0, 0.0),
                    inertia: npt.ArrayLike | None = None) -> tuple[int, pin.Inertia]:
    """The joint carrying ``frame`` and the payload's spatial inertia in its frame (mass [kg],
    centre of mass [m], rotational inertia [kg m^2]): what :func:`with_payload` adds."""
    number("payload mass", mass, low=0, unit="[kg]", field="payload")
    name = tip_frame(robot) if frame is None else frame
    fid = robot.frame_id(name, moving=True, what="payload frame", field="payload_frame")
    c = _floats(com)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise SettingsError(f"payload centre of mass: expected 3 finite values [m], got "
                            f"{com!r}", field="payload_com", value=com)
    placement = robot.model.frames[fid].placement
    r = np.asarray(placement.rotation)
    rot = np.zeros((3, 3)) if inertia is None else r @ rotational_matrix(inertia) @ r.T
    return (int(robot.model.frames[fid].parentJoint),
            pin.Inertia(float(mass), placement.act(c), rot))


def with_payload(robot: Robot, mass: float, frame: str | None = None,
                 offset: npt.ArrayLike | None = None, *, com: npt.ArrayLike | None = None,
                 inertia: npt.ArrayLike | None = None) -> Robot:
    """The robot carrying a payload of ``mass`` [kg] (finite, >= 0) at ``frame`` (default
    :func:`tip_frame`), its centre of mass at ``com`` [m] in that frame (``offset``, the older
    name; default the origin): a point mass, or a rigid body of rotational ``inertia`` about
    that centre in the frame's axes [kg m^2], 3 principal moments or a 3x3 matrix (e.g.
    :func:`sphere_inertia`). SettingsError for a bad mass, centre or inertia, FrameNotFound."""
    if offset is not None and com is not None:
        raise SettingsError("payload: give its centre of mass as com or offset, not both",
                            field="payload_com", value=(offset, com))
    where = com if com is not None else (offset if offset is not None else (0.0, 0.0, 0.0))
    jid, body = payload_inertia(robot, mass, frame, com=where, inertia=inertia)
    model = pin.Model(robot.model)
    model.inertias[jid] = model.inertias[jid] + body
    suffix = f"+{mass:g} kg at {tip_frame(robot) if frame is None else frame}"
    return dataclasses.replace(robot, model=model, source=f"{robot.source} ({suffix})")


def with_scaled_masses(robot: Robot, factor: float) -> Robot:
    """The robot with every body's mass and rotational inertia times ``factor`` (finite, > 0)."""
    number("mass scale", factor, low=0, above=True, field="mass_scale")
    model = pin.Model(robot.model)
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                          inertia.inertia * factor)
    return dataclasses.replace(robot, model=model, source=f"{robot.source} (masses x{factor:g})")
