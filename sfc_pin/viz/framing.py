"""A motion's bounding box [m], the camera fitted to it, a floor grid (docs/viewer.md#framing)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_kit import hex_colour, kit
from sfc_pin.viz.parts import local_box, visual_model

__all__ = ["BACKGROUND_RGB", "FLOOR_RGB", "FLOOR_ROOT", "FOV", "aim_camera", "bounds", "draw_floor"]

FLOOR_ROOT = "floor"  #: scene node (under ``/meshcat``) of the floor grid
BACKGROUND_RGB = ((0.98, 0.98, 0.98), (0.80, 0.80, 0.80))  #: the background's top, bottom
FLOOR_RGB = (0.55, 0.55, 0.58)  #: colour of the floor grid's lines
FOV = np.deg2rad(75.0)  # vertical field of view of meshcat's default camera [rad]
_FILL = 0.95  # fraction of the half field of view the motion's bounding box may fill
_FILL_HEIGHT = 0.74  # the same, vertically: bands at the top and bottom hold the captions
_AZIMUTH = np.deg2rad(30.0)  # camera azimuth away from the view axis [rad]
_ELEVATION = np.deg2rad(18.0)  # camera elevation above the horizontal [rad]


def bounds(robot: Robot, configurations: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Corners (lower, upper) [m] of a box holding the geometry over ``configurations``, and
    the vector [m] from the fixed geometry's centre to the moving one's at the first (or 0)."""
    geoms = visual_model(robot)
    data = (robot.model.createData(), geoms.createData())
    boxes = [local_box(obj) for obj in geoms.geometryObjects]
    fixed = np.array([obj.parentJoint == 0 for obj in geoms.geometryObjects])
    lo, hi, front = np.full(3, np.inf), np.full(3, -np.inf), np.zeros(3)
    for k, q in enumerate(configurations):
        pin.updateGeometryPlacements(robot.model, data[0], geoms, data[1], q)
        for i, corners in enumerate(boxes):
            world = corners @ data[1].oMg[i].rotation.T + data[1].oMg[i].translation
            lo, hi = np.minimum(lo, world.min(axis=0)), np.maximum(hi, world.max(axis=0))
        if k == 0 and fixed.any() and not fixed.all():
            centres = np.array([placement.translation for placement in data[1].oMg])
            front = centres[~fixed].mean(axis=0) - centres[fixed].mean(axis=0)
    return lo, hi, front


def aim_camera(vis: Any, lo: np.ndarray, hi: np.ndarray, front: np.ndarray) -> None:
    """Aim meshcat's camera at the box ``[lo, hi]`` [m] to fit it, from the side ``front``
    [m] points to; the scene is shifted to centre the box (docs/viewer.md#framing)."""
    centre, extent = 0.5 * (lo + hi), hi - lo
    if extent[1] <= extent[0]:
        axis, side = np.array([0.0, -1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    else:
        axis, side = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    if float(front @ axis) < -1e-3:
        axis = -axis
    u = (np.cos(_ELEVATION) * (np.cos(_AZIMUTH) * axis + np.sin(_AZIMUTH) * side)
         + np.sin(_ELEVATION) * np.array([0.0, 0.0, 1.0]))
    right = np.cross(-u, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, -u)
    corners = np.array(list(itertools.product(*zip(lo, hi, strict=True)))) - centre
    tan = np.tan(FOV / 2.0)
    distance = max(float(np.max(corners @ u + np.abs(corners @ right) / (_FILL * tan))),
                   float(np.max(corners @ u + np.abs(corners @ up) / (_FILL_HEIGHT * tan))), 0.3)
    eye = distance * u
    vis["/Background"].set_property("top_color", list(BACKGROUND_RGB[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB[1]))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis.set_transform(kit().tf.translation_matrix(-centre))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])


def draw_floor(vis: Any, lo: np.ndarray, hi: np.ndarray) -> None:
    """A grid of lines on the floor (``z = 0`` or below) under the box ``[lo, hi]`` [m]."""
    mg = kit().mg
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.2))
    x = span / 6.0  # the step: the smallest of 1, 2, 5 times a power of ten at least x
    power = 10.0 ** np.floor(np.log10(x))
    step = float(next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= x * (1 - 1e-9)))
    cx, cy = (float(c) for c in np.round(0.5 * (lo[:2] + hi[:2]) / step) * step)
    half = float(np.ceil(1.5 * span / step) * step)
    z = min(0.0, float(lo[2]))
    segments = []
    for v in np.arange(-half, half + 0.5 * step, step):
        segments += [[cx + v, cy - half, z], [cx + v, cy + half, z],
                     [cx - half, cy + v, z], [cx + half, cy + v, z]]
    vis[FLOOR_ROOT].set_object(mg.LineSegments(
        mg.PointsGeometry(np.asarray(segments, dtype=np.float32).T),
        mg.LineBasicMaterial(color=hex_colour(FLOOR_RGB), opacity=0.8)))
