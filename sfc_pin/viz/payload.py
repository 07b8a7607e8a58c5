"""The payload a replay draws: a sphere [m] about its centre of mass at its frame, shown at
the samples where its mass [kg] is positive.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_kit import kit, phong

__all__ = ["PAYLOAD_RGB", "PAYLOAD_ROOT", "PayloadBody", "draw_payload"]

PAYLOAD_ROOT = "payload"
"""Scene node (under ``/meshcat``) of the replay's payload body."""
PAYLOAD_RGB = (0.96, 0.62, 0.04)
"""Colour of the payload's body (amber), drawn while it is held."""
_PAYLOAD_MARKER = 0.02  # radius of a point payload's marker [fraction of the motion's size]


@dataclass(frozen=True)
class PayloadBody:
    """A payload as a replay draws it: a sphere about ``com`` [m] (x, y, z in ``frame``) of
    ``radius`` [m] (0, a point mass: a marker of 2 % of the motion's size), shown at the
    samples where ``mass`` [kg, one entry per sample] is positive."""

    frame: str
    com: tuple[float, float, float]
    radius: float
    mass: np.ndarray


def draw_payload(vis: Any, anim: Any, robot: Robot, q: np.ndarray, frames: np.ndarray,
                 times: np.ndarray, body: PayloadBody, size: float) -> None:
    """The payload's sphere at ``/meshcat/payload``, moved with its frame and shown while
    held by ``anim`` (keyframes at ``times`` [frames] of the samples ``frames``)."""
    model = robot.model
    fid = robot.frame_id(body.frame, moving=True, what="payload frame", field="payload_frame")
    data = model.createData()
    held = np.asarray(body.mass, dtype=float)[np.asarray(frames, dtype=int)] > 0.0
    node = vis[PAYLOAD_ROOT]
    radius = body.radius if body.radius > 0.0 else _PAYLOAD_MARKER * size
    node.set_object(kit().mg.Sphere(float(radius)), phong(PAYLOAD_RGB, False))
    for k, (i, time) in enumerate(zip(frames, times, strict=True)):
        pin.framesForwardKinematics(model, data, q[int(i)])
        centre = data.oMf[fid].act(np.asarray(body.com, dtype=float))
        if k == 0:
            node["<object>"].set_property("position", [float(c) for c in centre])
            node["<object>"].set_property("visible", bool(held[0]))
        at = anim.at_frame(vis, float(time))[PAYLOAD_ROOT]
        at.set_transform(kit().tf.translation_matrix(centre))
        at.set_property("visible", "boolean", bool(held[k]))
