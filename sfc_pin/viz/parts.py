"""Robot and ghost meshes for meshcat, lengths in [m] (docs/viewer.md#the-robot-and-its-ghost)."""

from __future__ import annotations

import itertools
import logging
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.errors import RobotError
from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_kit import BACK, FRONT, hex_colour, kit, phong

__all__ = ["GHOST_EDGE_RGBA", "GHOST_OUTLINE", "GHOST_RGBA", "Part", "ghost_meshes", "local_box",
           "placements", "robot_meshes", "scaled", "visual_model", "visual_parts"]

GHOST_RGBA = (0.12, 0.78, 0.28, 0.42)  #: colour and opacity of the ghost's skin
GHOST_EDGE_RGBA = (0.0, 0.52, 0.12, 0.85)  #: colour and opacity of the ghost's outline
GHOST_OUTLINE = 0.004  #: how far the ghost's outline stands out [fraction of the motion's size]
_MAX_COLOURS = 16  # colours a mesh may have; beyond, it takes its commonest colour
_COLOURED_FORMATS = (".dae", ".obj")  # mesh files whose own colours are read (by trimesh)
_log = logging.getLogger(__name__)


@dataclass
class Part:
    """One visual geometry of the robot, as meshcat geometry."""

    index: int  # in the robot's visual model
    name: str  # there
    moving: bool  # whether a moving joint carries it (only those have a ghost)
    pieces: list[tuple[Any, tuple[float, ...]]]  # (meshcat geometry, RGBA) of each colour
    flat: bool  # drawn with flat shading (a triangle mesh sent without normals)
    scale: np.ndarray  # the geometry object's ``meshScale``, applied on its node
    intrinsic: np.ndarray  # the shape's own placement in its node (three.js cylinders stand on y)
    centre: np.ndarray  # of its bounding box in its node's unscaled frame [m]
    extent: np.ndarray  # size of that box [m]


def _file_triangles(obj: pin.GeometryObject,
                    reference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A mesh file's triangles [m] and face RGBA [0-255] by trimesh, or None (the URDF gives a
    colour, or the box is not that of ``reference`` [m]: docs/viewer.md)."""
    if obj.overrideMaterial or Path(obj.meshPath).suffix.lower() not in _COLOURED_FORMATS:
        return None
    trimesh_log = logging.getLogger("trimesh")
    level = trimesh_log.level
    try:
        import trimesh

        trimesh_log.setLevel(logging.ERROR)  # a file's unread textures are no news here
        scene: Any = trimesh.load(obj.meshPath, force="scene", process=False)
        meshes = [m for m in scene.dump() if isinstance(m, trimesh.Trimesh) and len(m.faces)]
        if not meshes:
            return None
        vertices, faces = trimesh.util.append_faces([m.vertices for m in meshes],
                                                    [m.faces for m in meshes])
        colours = []
        for mesh in meshes:
            visual: Any = mesh.visual
            if visual.kind in ("face", "vertex"):
                colours.append(np.asarray(visual.face_colors, dtype=np.uint8)[:, :4])
            else:  # a material's one colour
                main = getattr(getattr(visual, "material", None), "main_color", None)
                rgba = np.asarray([230, 230, 230, 255] if main is None else main, dtype=np.uint8)
                colours.append(np.tile(rgba[:4], (len(mesh.faces), 1)))
        tolerance = 1e-3 * float(np.max(np.ptp(reference, axis=0))) + 1e-9
        if (np.max(np.abs(vertices.min(axis=0) - reference.min(axis=0))) > tolerance
                or np.max(np.abs(vertices.max(axis=0) - reference.max(axis=0))) > tolerance):
            return None
        return np.asarray(vertices, dtype=float), np.asarray(faces), np.concatenate(colours)
    except Exception as exc:  # any failure of an optional reader: use Pinocchio's triangles
        _log.debug("reading %s with trimesh failed: %s", obj.meshPath, exc)
        return None
    finally:
        trimesh_log.setLevel(level)


def _mesh_part(index: int, obj: pin.GeometryObject) -> Part | None:
    """A triangle mesh loaded by Pinocchio, one meshcat mesh per colour of its file."""
    if obj.geometry.num_tris == 0:
        return None
    loaded = kit().pinviz.loadMesh(obj.geometry)  # already scaled by meshScale: divided out
    scale = np.asarray(obj.meshScale, dtype=float)
    vertices = np.asarray(loaded.vertices, dtype=float) / np.where(scale == 0.0, 1.0, scale)
    faces = np.asarray(loaded.faces, dtype=np.int64)
    if (file := _file_triangles(obj, vertices)) is not None:
        vertices, faces, face_rgba = file
    else:
        rgba = np.clip(np.round(np.asarray(obj.meshColor, dtype=float) * 255), 0, 255)
        face_rgba = np.tile(rgba.astype(np.uint8), (len(faces), 1))
    unique, inverse = np.unique(vertices.astype(np.float32), axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    palette, which, counts = np.unique(face_rgba, axis=0, return_inverse=True, return_counts=True)
    which = which.reshape(-1)
    if len(palette) > _MAX_COLOURS:
        palette, which = palette[[int(np.argmax(counts))]], np.zeros(len(faces), dtype=int)
    pieces = []
    for k, colour in enumerate(palette):
        used, local = np.unique(faces[which == k], return_inverse=True)
        pieces.append((kit().IndexedMesh(unique[used], local.reshape(-1, 3)),
                       tuple(float(c) for c in colour / 255.0)))
    lo, hi = unique.min(axis=0).astype(float), unique.max(axis=0).astype(float)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0, pieces=pieces,
                flat=True, scale=scale.copy(), intrinsic=np.eye(4), centre=0.5 * (lo + hi),
                extent=hi - lo)


def _primitive_part(index: int, obj: pin.GeometryObject) -> Part | None:
    """A primitive shape (box, cylinder, sphere...) by Pinocchio's loadPrimitive."""
    mc = kit()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shape = mc.pinviz.loadPrimitive(obj)
    if not isinstance(shape, mc.mg.Geometry):
        return None
    box = local_box(obj)
    lo, hi = box.min(axis=0), box.max(axis=0)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0,
                pieces=[(shape, tuple(float(c) for c in obj.meshColor))],
                flat=isinstance(shape, mc.mg.TriangularMeshGeometry),
                scale=np.asarray(obj.meshScale, dtype=float).copy(),
                intrinsic=np.asarray(shape.intrinsic_transform(), dtype=float),
                centre=0.5 * (lo + hi), extent=hi - lo)


def local_box(obj: pin.GeometryObject) -> np.ndarray:
    """The 8 corners [m] of a geometry's bounding box in its own frame."""
    geom = obj.geometry
    try:
        geom.computeLocalAABB()
        lo, hi = np.asarray(geom.aabb_local.min_), np.asarray(geom.aabb_local.max_)
    except (AttributeError, RuntimeError):
        lo, hi = np.full(3, -0.05), np.full(3, 0.05)
    return np.array(list(itertools.product(*zip(lo, hi, strict=True))))


def visual_model(robot: Robot) -> pin.GeometryModel:
    """The robot's visual model; RobotError (``field="geometry"``) when it has none."""
    if robot.visual_model is None or robot.visual_model.ngeoms == 0:
        raise RobotError(f"robot {robot.name!r} has no visual geometry to show", field="geometry")
    return robot.visual_model


def visual_parts(robot: Robot) -> list[Part]:
    """The robot's visual geometry as drawable parts (what cannot be drawn is left out)."""
    parts = []
    for index, obj in enumerate(visual_model(robot).geometryObjects):
        triangles = hasattr(obj.geometry, "tri_indices") and hasattr(obj.geometry, "num_tris")
        part = _mesh_part(index, obj) if triangles else _primitive_part(index, obj)
        if part is not None:
            parts.append(part)
    if not parts:
        raise RobotError(f"robot {robot.name!r} has no visual geometry that can be drawn",
                         field="geometry")
    return parts


def robot_meshes(part: Part) -> list[tuple[Any, ...]]:
    """A part's meshes on the robot: (geometry, material, matrix, render order) per colour."""
    return [(geometry, phong(rgba, part.flat), part.intrinsic, 0) for geometry, rgba in part.pieces]


def ghost_meshes(part: Part, margin: float) -> list[tuple[Any, ...]]:
    """A part's ghost meshes as :func:`robot_meshes`: outline (grown by ``margin`` [m]), skin."""
    skin = phong(GHOST_RGBA, part.flat, emissive=hex_colour(np.asarray(GHOST_RGBA[:3]) * 0.35),
                 side=FRONT, depthWrite=False, polygonOffset=True, polygonOffsetFactor=2.0,
                 polygonOffsetUnits=4.0)
    edge = kit().mg.MeshBasicMaterial(color=hex_colour(GHOST_EDGE_RGBA), side=BACK,
                                      opacity=GHOST_EDGE_RGBA[3], depthWrite=False)
    scale = 1.0 + 2.0 * margin / np.maximum(part.extent, margin)  # in the node's frame
    grow = np.diag([*scale, 1.0])
    grow[:3, 3] = (1.0 - scale) * part.centre
    return ([(geometry, edge, grow @ part.intrinsic, 1) for geometry, _ in part.pieces]
            + [(geometry, skin, part.intrinsic, 2) for geometry, _ in part.pieces])


def placements(robot: Robot, parts: Sequence[Part], q: np.ndarray,
               data: tuple[Any, Any]) -> list[np.ndarray]:
    """Each part's world placement at ``q`` (4x4, no mesh scale)."""
    pin.updateGeometryPlacements(robot.model, data[0], visual_model(robot), data[1], q)
    return [np.array(data[1].oMg[part.index].homogeneous) for part in parts]


def scaled(matrix: np.ndarray, part: Part) -> np.ndarray:
    """A part's placement ``matrix`` (4x4) with its mesh scale applied."""
    return np.asarray(kit().pinviz.applyScalingOnHomegeneousTransform(matrix, part.scale))
