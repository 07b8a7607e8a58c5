"""A robot and its translucent ghost in a meshcat scene, and the camera framing their motion.

The robot is drawn with Pinocchio's ``MeshcatVisualizer`` under the scene node
``/meshcat/robot``; a desired motion, when given, is drawn as a translucent green "ghost" copy
under ``/meshcat/ghost``. meshcat is imported only when a scene is built.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.errors import ViewerError
from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_server import meshcat_modules

__all__ = [
    "BACKGROUND_RGB", "GHOST_GROWTH", "GHOST_RGBA", "GHOST_ROOT", "ROBOT_ROOT", "Scene",
    "configurations_at", "prepare_scene"
]

ROBOT_ROOT = "robot"
"""Scene node (under ``/meshcat``) of the robot."""
GHOST_ROOT = "ghost"
"""Scene node (under ``/meshcat``) of the ghost showing the desired configuration."""
GHOST_RGBA = (0.15, 0.80, 0.30, 0.35)
"""Colour and opacity of the ghost."""
GHOST_GROWTH = 1.02
"""Scale of the ghost's shapes, so that where it coincides with the robot it wraps it."""
BACKGROUND_RGB = ((0.98, 0.98, 0.98), (0.80, 0.80, 0.80))
"""Top and bottom colours of the background gradient."""

_FOV = np.deg2rad(75.0)  # vertical field of view of meshcat's default camera [rad]
_FILL = 0.95  # fraction of the half field of view the motion's bounding box may fill
_AZIMUTH = np.deg2rad(30.0)  # camera azimuth away from the view axis [rad]
_ELEVATION = np.deg2rad(18.0)  # camera elevation above the horizontal [rad]
_BOX_SAMPLES = 60  # configurations sampled to bound the motion


@functools.cache
def _ghost_visualizer_class() -> type:
    """Pinocchio's visualizer, drawing COLLADA meshes from their triangles.

    A COLLADA file keeps its own materials in meshcat, which would ignore the ghost's
    colour; the triangles Pinocchio loaded take the material it is given.
    """
    mods = meshcat_modules()

    class GhostVisualizer(mods.Visualizer):  # type: ignore[name-defined]
        def loadMeshFromFile(self, geometry_object: pin.GeometryObject) -> Any:
            if Path(geometry_object.meshPath).suffix.lower() == ".dae":
                scale = np.asarray(geometry_object.meshScale, dtype=float) / GHOST_GROWTH
                mesh = _triangle_mesh(geometry_object, scale)
                if mesh is not None:
                    return mesh
            return super().loadMeshFromFile(geometry_object)

    return GhostVisualizer


def _triangle_mesh(geometry_object: pin.GeometryObject, scale: np.ndarray) -> Any:
    """A ``TriangularMeshGeometry`` of a loaded mesh, in the file's units, or None.

    Pinocchio loaded the triangles already multiplied by ``scale``, which the viewer applies
    again; it is divided out.
    """
    geom = geometry_object.geometry
    if not (hasattr(geom, "vertices") and hasattr(geom, "tri_indices")) or geom.num_tris == 0:
        return None
    scale = np.where(scale == 0.0, 1.0, scale)
    vertices = np.asarray(geom.vertices(), dtype=float) / scale
    faces = np.empty((geom.num_tris, 3), dtype=np.uint32)
    for k in range(geom.num_tris):
        tri = geom.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    return meshcat_modules().geometry.TriangularMeshGeometry(vertices, faces)


def _ghost_model(visual_model: pin.GeometryModel) -> pin.GeometryModel:
    """The moving part of ``visual_model`` (not what is fixed to the world), in the ghost's
    colour :data:`GHOST_RGBA`."""
    ghost = pin.GeometryModel()
    for obj in visual_model.geometryObjects:
        if obj.parentJoint == 0:
            continue
        copy = obj.copy()
        copy.meshColor = np.array(GHOST_RGBA)
        copy.meshScale = np.asarray(obj.meshScale, dtype=float) * GHOST_GROWTH
        copy.overrideMaterial = True
        ghost.addGeometryObject(copy)
    return ghost


class Scene:
    """The robot and its optional ghost, loaded into a meshcat scene."""

    def __init__(self, vis: Any, robot: Robot, ghost: bool) -> None:
        if robot.visual_model is None or robot.visual_model.ngeoms == 0:
            raise ViewerError(f"robot {robot.name!r} has no visual geometry to show")
        mods = meshcat_modules()
        self.vis = vis
        self.model = robot.model
        vis[ROBOT_ROOT].delete()
        vis[GHOST_ROOT].delete()
        self.parts = [self._load(mods.Visualizer, robot.visual_model, ROBOT_ROOT)]
        if ghost:
            self.parts.append(self._load(_ghost_visualizer_class(),
                                         _ghost_model(robot.visual_model), GHOST_ROOT))
        self.nodes = [
            [(i, vis[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)])
             for i, obj in enumerate(viz.visual_model.geometryObjects) if obj.parentJoint != 0]
            for viz in self.parts]

    def _load(self, cls: type, visual_model: pin.GeometryModel, root: str) -> Any:
        viz = cls(self.model, None, visual_model)
        viz.initViewer(viewer=self.vis)
        viz.loadViewerModel(rootNodeName=root)
        return viz

    def display(self, configurations: tuple[np.ndarray, ...]) -> None:
        """Place the robot (and the ghost) at the given configurations."""
        for viz, q in zip(self.parts, configurations, strict=True):
            viz.display(q)

    def bake(self, anim: Any, frame: int, configurations: tuple[np.ndarray, ...]) -> None:
        """Record the placements at ``configurations`` as keyframe ``frame`` of ``anim``."""
        for viz, nodes, q in zip(self.parts, self.nodes, configurations, strict=True):
            pin.forwardKinematics(self.model, viz.data, q)
            pin.updateGeometryPlacements(self.model, viz.data, viz.visual_model,
                                         viz.visual_data)
            for i, node in nodes:
                placement = viz.visual_data.oMg[i]
                key = anim.at_frame(node, frame)
                key.set_property("position", "vector3", placement.translation.tolist())
                key.set_property("quaternion", "quaternion",
                                 pin.Quaternion(placement.rotation).coeffs().tolist())

    def bounds(self, configurations: list[tuple[np.ndarray, ...]]) -> tuple[np.ndarray,
                                                                           np.ndarray]:
        """Corners (lower, upper) [m] of a box holding the geometry over ``configurations``."""
        lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
        boxes = [[_local_box(obj) for obj in viz.visual_model.geometryObjects]
                 for viz in self.parts]
        for qs in configurations:
            for viz, local, q in zip(self.parts, boxes, qs, strict=True):
                pin.forwardKinematics(self.model, viz.data, q)
                pin.updateGeometryPlacements(self.model, viz.data, viz.visual_model,
                                             viz.visual_data)
                for i, corners in enumerate(local):
                    placement = viz.visual_data.oMg[i]
                    world = corners @ placement.rotation.T + placement.translation
                    lo = np.minimum(lo, world.min(axis=0))
                    hi = np.maximum(hi, world.max(axis=0))
        return lo, hi

    def front(self, q: np.ndarray) -> np.ndarray:
        """From the centre of the geometry fixed to the world to that of the moving geometry
        at ``q`` [m]; zero when either is absent."""
        viz = self.parts[0]
        pin.forwardKinematics(self.model, viz.data, q)
        pin.updateGeometryPlacements(self.model, viz.data, viz.visual_model, viz.visual_data)
        fixed = [i for i, obj in enumerate(viz.visual_model.geometryObjects)
                 if obj.parentJoint == 0]
        moving = [i for i in range(viz.visual_model.ngeoms) if i not in fixed]
        if not fixed or not moving:
            return np.zeros(3)

        def centre(ids: list[int]) -> np.ndarray:
            return np.mean([viz.visual_data.oMg[i].translation for i in ids], axis=0)

        return centre(moving) - centre(fixed)


def _local_box(obj: pin.GeometryObject) -> np.ndarray:
    """The 8 corners [m] of a geometry's bounding box in its own frame."""
    geom = obj.geometry
    try:
        geom.computeLocalAABB()
        lo, hi = np.asarray(geom.aabb_local.min_), np.asarray(geom.aabb_local.max_)
    except (AttributeError, RuntimeError):
        lo, hi = np.full(3, -0.05), np.full(3, 0.05)
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def _frame_camera(vis: Any, lo: np.ndarray, hi: np.ndarray, front: np.ndarray) -> None:
    """Aim meshcat's camera at the box ``[lo, hi]`` [m] and fit the box in the view.

    The camera looks along the horizontal axis in which the box is thinnest (a planar arm is
    seen face-on), from the side that ``front`` points to (the moving links, not the base).

    meshcat 0.3.2's orbit camera always looks at the world origin, so the robots are shifted
    to put the box's centre there. The grid and axes, which would then float at an arbitrary
    height, are hidden.
    """
    centre = 0.5 * (lo + hi)
    extent = hi - lo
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
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - centre
    tan = np.tan(_FILL * _FOV / 2.0)
    lateral = np.maximum(np.abs(corners @ right), np.abs(corners @ up))
    distance = max(float(np.max(corners @ u + lateral / tan)), 0.3)
    eye = distance * u
    shift = np.eye(4)
    shift[:3, 3] = -centre
    vis.set_transform(shift)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])
    vis["/Background"].set_property("top_color", list(BACKGROUND_RGB[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB[1]))



def configurations_at(q: np.ndarray, q_ghost: np.ndarray | None,
                      i: int) -> tuple[np.ndarray, ...]:
    """The configurations of the robot (and the ghost) at sample ``i``."""
    return (q[i],) if q_ghost is None else (q[i], q_ghost[i])


def prepare_scene(vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
                  q_ghost: np.ndarray | None) -> Scene:
    """Load the robot (and ghost) into ``vis``, frame the camera, show the first sample."""
    scene = Scene(vis, robot, ghost=q_ghost is not None)
    picks = np.unique(np.linspace(0, t.size - 1, min(t.size, _BOX_SAMPLES)).astype(int))
    lo, hi = scene.bounds([configurations_at(q, q_ghost, int(i)) for i in picks])
    _frame_camera(vis, lo, hi, scene.front(q[0]))
    scene.display(configurations_at(q, q_ghost, 0))
    return scene
