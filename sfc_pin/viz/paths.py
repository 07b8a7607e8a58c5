"""A frame's world path [m] along a motion, drawn as tubes (docs/viewer.md#the-tips-paths)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_kit import BACK, hex_colour, kit

__all__ = ["ACTUAL_PATH_RGB", "DESIRED_PATH_RGB", "PATHS_ROOT", "draw_paths", "path_indices",
           "tip_positions"]

PATHS_ROOT = "paths"  #: scene node (under ``/meshcat``) of the ``desired`` and ``actual`` paths
DESIRED_PATH_RGB = (0.0, 0.62, 0.2)  #: colour of the desired path (the ghost's green, darker)
ACTUAL_PATH_RGB = (0.86, 0.06, 0.64)  #: colour of the actual path (magenta)
_PATH_TOLERANCE = 2e-4  # a path's polyline stays this close to every sample [fraction of size]
_PATH_MAX_POINTS = 4000  # vertices of a path's polyline at most
_PATH_RADIUS = 0.0035  # radius of a path's tube [fraction of the motion's size], >= 1.5 mm
_DESIRED_WIDTH = 1.9  # radius of the desired path's tube over the actual one's
_TUBE_SIDES = 6


def tip_positions(robot: Robot, q: np.ndarray, frame: str | None = None) -> np.ndarray:
    """World positions [m] (T, 3) of ``frame`` (default the tip frame) at each row of ``q``."""
    model, data = robot.model, robot.model.createData()
    fid = robot.frame_id(robot.tip_frame if frame is None else frame)
    out = []
    for qk in np.asarray(q, dtype=float):
        pin.forwardKinematics(model, data, qk)
        out.append(np.array(pin.updateFramePlacement(model, data, fid).translation))
    return np.array(out).reshape(-1, 3)


def path_indices(points: np.ndarray, tolerance: float,
                 max_points: int = _PATH_MAX_POINTS) -> np.ndarray:
    """Indices of the samples a polyline keeps to pass within ``tolerance`` [m] of every sample
    (Ramer-Douglas-Peucker), the first and last always, at most ``max_points`` (else evenly)."""
    n = len(points)
    if n <= 2:
        return np.arange(n)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b <= a + 1:
            continue
        seg = points[b] - points[a]
        rel = points[a + 1:b] - points[a]
        length2 = float(seg @ seg)
        s = np.clip(rel @ seg / length2, 0.0, 1.0) if length2 > 0.0 else np.zeros(len(rel))
        dist = np.linalg.norm(rel - s[:, None] * seg, axis=1)
        i = int(np.argmax(dist))
        if dist[i] > tolerance:
            m = a + 1 + i
            keep[m] = True
            stack.extend(((a, m), (m, b)))
    kept = np.flatnonzero(keep)
    if len(kept) > max_points:
        return np.unique(np.linspace(0, n - 1, max_points).round().astype(int))
    return kept


def _tube(points: np.ndarray, radius: float,
          sides: int = _TUBE_SIDES) -> tuple[np.ndarray, np.ndarray]:
    """Vertices [m] (``sides`` per point) and triangles of a tube of ``radius`` [m] on a path."""
    n = len(points)
    tangents = np.gradient(points, axis=0) if n > 1 else np.array([[1.0, 0.0, 0.0]])
    normals, binormals = np.empty((n, 3)), np.empty((n, 3))
    previous_t, previous_n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    for k, tangent in enumerate(tangents):
        norm = np.linalg.norm(tangent)
        t = previous_t if norm < 1e-12 else tangent / norm
        nk = previous_n - (previous_n @ t) * t
        if np.linalg.norm(nk) < 1e-6:
            axis = np.eye(3)[int(np.argmin(np.abs(t)))]
            nk = axis - (axis @ t) * t
        nk /= np.linalg.norm(nk)
        normals[k], binormals[k] = nk, np.cross(t, nk)
        previous_t, previous_n = t, nk
    angles = 2.0 * np.pi * np.arange(sides) / sides
    ring = (np.cos(angles)[None, :, None] * normals[:, None, :]
            + np.sin(angles)[None, :, None] * binormals[:, None, :])
    vertices = (points[:, None, :] + radius * ring).reshape(-1, 3)
    base = np.arange(n - 1)[:, None] * sides
    j = np.arange(sides)[None, :]
    a, b = base + j, base + (j + 1) % sides
    c, d = a + sides, b + sides
    faces = np.stack([np.stack([a, b, c], -1), np.stack([b, d, c], -1)], axis=2)  # outward
    return vertices, faces.reshape(-1, 3)


def draw_paths(vis: Any, actual: np.ndarray, desired: np.ndarray | None, size: float) -> None:
    """The tip's ``actual`` and ``desired`` paths (T, 3) [m] as tubes sized by ``size`` [m]."""
    for name, points, rgb, width in (("desired", desired, DESIRED_PATH_RGB, _DESIRED_WIDTH),
                                     ("actual", actual, ACTUAL_PATH_RGB, 1.0)):
        if points is not None:
            vertices, faces = _tube(points[path_indices(points, _PATH_TOLERANCE * size)],
                                    width * max(_PATH_RADIUS * size, 0.0015))
            vis[f"{PATHS_ROOT}/{name}"].set_object(
                kit().IndexedMesh(vertices, faces),
                kit().mg.MeshBasicMaterial(color=hex_colour(rgb), side=BACK))
