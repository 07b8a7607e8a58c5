"""What a meshcat view of a motion holds, as meshcat commands: the robot, its ghost, the tip's
paths, a floor grid, the camera, and (live) a caption, legend and clock drawn on the camera.

The robot is drawn under the scene node ``/meshcat/robot``; a desired motion, when given, is
drawn as a "ghost" copy under ``/meshcat/ghost``: a translucent green skin over the robot's
surface plus a green outline around its silhouette, so that it shows even where the robot
tracks it exactly. The tip frame's desired path (green) and actual path (magenta) are tubes
under ``/meshcat/paths``; the floor grid (at the world's ``z = 0``, or under the lowest point
the robot reaches) is ``/meshcat/floor``.

Every piece is a plain meshcat command (a dict, see :func:`set_object` and friends), so that
one description serves the live view (:class:`LiveScene` sends them to a server) and the
replay page (:func:`replay_commands` returns them for packing). The geometry is built here
rather than by Pinocchio's ``MeshcatVisualizer``, to keep a page small: a triangle mesh is
sent as binary arrays (float32 positions, 16-bit indices where they fit, one draw group per
colour of its file), drawn with flat shading so that it needs no normals, and in the replay
page the robot and its ghost share each geometry. meshcat is imported only when a scene is
built.
"""

from __future__ import annotations

import base64
import functools
import io
import logging
import uuid as uuidlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import ViewerError
from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_server import meshcat_modules

__all__ = [
    "ACTUAL_PATH_RGB", "BACKGROUND_RGB", "DESIRED_PATH_RGB", "FLOOR_ROOT", "GHOST_EDGE_RGBA",
    "GHOST_OUTLINE", "GHOST_RGBA", "GHOST_ROOT", "HUD_ROOT", "PATHS_ROOT", "PAYLOAD_RGB",
    "REPLAY_ROOT", "ROBOT_ROOT", "LiveScene", "Part", "PayloadBody", "caption_text",
    "hex_colour", "legend_entries", "path_indices", "replay_commands", "tip_positions",
    "visual_parts"
]

ROBOT_ROOT = "robot"
"""Scene node (under ``/meshcat``) of the robot in the live view."""
GHOST_ROOT = "ghost"
"""Scene node (under ``/meshcat``) of the ghost showing the desired configuration (live)."""
REPLAY_ROOT = "robots"
"""Scene node (under ``/meshcat``) of the replay page's one object holding both robots."""
PATHS_ROOT = "paths"
"""Scene node (under ``/meshcat``) of the tip's paths: ``desired`` and ``actual``."""
FLOOR_ROOT = "floor"
"""Scene node (under ``/meshcat``) of the floor grid."""
HUD_ROOT = "/Cameras/default/rotated/<object>/sfc_hud"
"""Scene node of the live view's caption, legend and clock: a child of the camera."""

GHOST_RGBA = (0.12, 0.78, 0.28, 0.42)
"""Colour and opacity of the ghost's skin, drawn over the robot where the two coincide."""
GHOST_EDGE_RGBA = (0.0, 0.52, 0.12, 0.85)
"""Colour and opacity of the ghost's outline (its enlarged back faces)."""
GHOST_OUTLINE = 0.004
"""How far the ghost's outline stands out of its shapes [fraction of the motion's size]."""
DESIRED_PATH_RGB = (0.0, 0.62, 0.2)
"""Colour of the tip's desired path (the ghost's green, darker)."""
ACTUAL_PATH_RGB = (0.86, 0.06, 0.64)
"""Colour of the tip's actual path (magenta)."""
BACKGROUND_RGB = ((0.98, 0.98, 0.98), (0.80, 0.80, 0.80))
"""Top and bottom colours of the background gradient."""
FLOOR_RGB = (0.55, 0.55, 0.58)
"""Colour of the floor grid's lines."""
PAYLOAD_RGB = (0.96, 0.62, 0.04)
"""Colour of the payload's body (amber), drawn while it is held."""

_FOV = np.deg2rad(75.0)  # vertical field of view of meshcat's default camera [rad]
_FILL = 0.95  # fraction of the half field of view the motion's bounding box may fill
_FILL_HEIGHT = 0.74  # the same, vertically: bands at the top and bottom hold the captions
_AZIMUTH = np.deg2rad(30.0)  # camera azimuth away from the view axis [rad]
_ELEVATION = np.deg2rad(18.0)  # camera elevation above the horizontal [rad]
_BOX_SAMPLES = 60  # configurations sampled to bound the motion
_MAX_COLOURS = 16  # draw groups a mesh may have; beyond, it takes its commonest colour
_COLOURED_FORMATS = (".dae", ".obj")  # mesh files whose own colours are read (by trimesh)
_PATH_TOLERANCE = 2e-4  # a path's polyline stays this close to every sample [fraction of size]
_PATH_MAX_POINTS = 4000  # vertices of a path's polyline at most
_PATH_RADIUS = 0.0035  # radius of a path's tube [fraction of the motion's size], >= 1.5 mm
_DESIRED_WIDTH = 1.9  # radius of the desired path's tube over the actual one's
_TUBE_SIDES = 6
_HUD_DISTANCE = 1.0  # in front of the camera [m]: the HUD plane
_HUD_PX = 2.0 * np.tan(_FOV / 2.0) * _HUD_DISTANCE / 800.0  # HUD units per pixel at 800 px
_SIDE = {"FrontSide": 0, "BackSide": 1, "DoubleSide": 2}
_PAYLOAD_MARKER = 0.02  # radius of a point payload's marker [fraction of the motion's size]

_log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- commands


def set_object(path: str, obj: dict[str, Any], geometries: Sequence[dict[str, Any]] = (),
               materials: Sequence[dict[str, Any]] = (), textures: Sequence[dict[str, Any]] = (),
               images: Sequence[dict[str, Any]] = ()) -> dict[str, Any]:
    """A meshcat ``set_object`` command: three.js object JSON at ``path``."""
    data: dict[str, Any] = {"metadata": {"version": 4.5, "type": "Object"},
                            "geometries": list(geometries), "materials": list(materials),
                            "object": obj}
    if textures:
        data["textures"] = list(textures)
    if images:
        data["images"] = list(images)
    return {"type": "set_object", "path": path, "object": data}


def set_transform(path: str, matrix: np.ndarray) -> dict[str, Any]:
    """A meshcat ``set_transform`` command (``matrix`` 4x4, sent column-major)."""
    return {"type": "set_transform", "path": path,
            "matrix": [float(x) for x in np.asarray(matrix, dtype=float).T.flatten()]}


def set_property(path: str, name: str, value: Any) -> dict[str, Any]:
    """A meshcat ``set_property`` command."""
    return {"type": "set_property", "path": path, "property": name, "value": value}


def delete(path: str) -> dict[str, Any]:
    """A meshcat ``delete`` command."""
    return {"type": "delete", "path": path}


class _Raw:
    """A command dict in the form ``ViewerWindow.send`` takes."""

    def __init__(self, command: dict[str, Any]) -> None:
        self.command = command

    def lower(self) -> dict[str, Any]:
        return self.command


def send(vis: Any, command: dict[str, Any]) -> None:
    """Send one command to the server behind the meshcat client ``vis``."""
    vis.window.send(_Raw(command))


def _uuid(*parts: object) -> str:
    """A uuid that depends only on ``parts`` (the same scene gives the same commands)."""
    return str(uuidlib.uuid5(uuidlib.NAMESPACE_OID, "sfc_pin/" + "/".join(map(str, parts))))


def _typed(array: np.ndarray) -> dict[str, Any]:
    """A three.js buffer attribute holding ``array`` (rows are items) as binary data."""
    mods = meshcat_modules()
    codes = {np.dtype(np.float32): ("Float32Array", 0x17), np.dtype(np.uint16):
             ("Uint16Array", 0x14), np.dtype(np.uint32): ("Uint32Array", 0x16)}
    name, code = codes[array.dtype]
    flat = np.ascontiguousarray(array)
    return {"itemSize": 1 if flat.ndim == 1 else int(flat.shape[1]), "type": name,
            "array": mods.umsgpack.Ext(code, flat.tobytes()), "normalized": False}


def _indices(faces: np.ndarray, nvertices: int) -> np.ndarray:
    """Triangle or segment indices as 16-bit integers where they fit, else 32-bit."""
    dtype = np.uint16 if nvertices <= 65535 else np.uint32
    return np.ascontiguousarray(faces, dtype=dtype).reshape(-1)


def _buffer_geometry(uuid: str, positions: np.ndarray, index: np.ndarray | None = None,
                     groups: Sequence[dict[str, int]] = ()) -> dict[str, Any]:
    data: dict[str, Any] = {"attributes": {"position": _typed(positions.astype(np.float32))}}
    if index is not None:
        data["index"] = _typed(_indices(index, len(positions)))
    if groups:
        data["groups"] = list(groups)
    return {"uuid": uuid, "type": "BufferGeometry", "data": data}


def hex_colour(rgb: npt.ArrayLike) -> int:
    """An RGB triple (or the RGB of an RGBA) in [0, 1] as three.js's integer colour."""
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0))
               for c in np.asarray(rgb, dtype=float).reshape(-1)[:3])
    return (r << 16) | (g << 8) | b


def _matrix_list(matrix: np.ndarray) -> list[float]:
    """A 4x4 matrix as three.js's column-major list."""
    return [float(x) for x in np.asarray(matrix, dtype=float).T.flatten()]


# ----------------------------------------------------------------------------- robot geometry


@dataclass
class Part:
    """One visual geometry of the robot, ready to draw.

    Attributes:
        index: Its index in the robot's visual model.
        name: Its name there.
        moving: Whether a moving joint carries it (only those have a ghost).
        geometry: three.js geometry JSON (its ``uuid`` names it).
        colours: RGBA of each draw group (one when the geometry has no groups).
        flat: Whether it is drawn with flat shading (a triangle mesh sent without normals).
        scale: The geometry object's ``meshScale``, applied on its node.
        intrinsic: The shape's own placement in its node (three.js cylinders stand on y).
        centre: Centre of its bounding box in its node's unscaled frame [m].
        extent: Size of that box [m].
    """

    index: int
    name: str
    moving: bool
    geometry: dict[str, Any]
    colours: list[tuple[float, float, float, float]]
    flat: bool
    scale: np.ndarray
    intrinsic: np.ndarray
    centre: np.ndarray
    extent: np.ndarray


def _bvh_triangles(obj: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray] | None:
    """The triangles Pinocchio loaded for a mesh, in the file's units, or None.

    Pinocchio loaded them already multiplied by ``meshScale``, which the viewer applies
    again; it is divided out.
    """
    geom = obj.geometry
    if not (hasattr(geom, "vertices") and hasattr(geom, "tri_indices")) or geom.num_tris == 0:
        return None
    scale = np.asarray(obj.meshScale, dtype=float)
    scale = np.where(scale == 0.0, 1.0, scale)
    vertices = np.asarray(geom.vertices(), dtype=float) / scale
    faces = np.empty((geom.num_tris, 3), dtype=np.int64)
    for k in range(geom.num_tris):
        tri = geom.tri_indices(k)
        faces[k] = (tri[0], tri[1], tri[2])
    return vertices, faces


def _file_triangles(obj: pin.GeometryObject,
                    reference: np.ndarray | None) -> tuple[np.ndarray, np.ndarray,
                                                          np.ndarray] | None:
    """A mesh file's triangles with each face's RGBA colour [0-255], read by trimesh, or None.

    Only used where the URDF gives the mesh no colour of its own; the result is kept only
    when its bounding box is that of the triangles Pinocchio loaded (``reference``), so that
    units and axes agree.
    """
    if (obj.overrideMaterial or reference is None or len(reference) == 0
            or Path(obj.meshPath).suffix.lower() not in _COLOURED_FORMATS):
        return None
    trimesh_log = logging.getLogger("trimesh")
    level = trimesh_log.level
    try:
        import trimesh

        trimesh_log.setLevel(logging.ERROR)  # a file's unread textures are no news here
        scene: Any = trimesh.load(obj.meshPath, force="scene", process=False)
        vertices, faces, colours = [], [], []
        offset = 0
        for node in scene.graph.nodes_geometry:
            transform, name = scene.graph[node]
            mesh = scene.geometry[name]
            if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
                continue
            v = np.asarray(mesh.vertices, dtype=float) @ transform[:3, :3].T + transform[:3, 3]
            f = np.asarray(mesh.faces, dtype=np.int64)
            visual: Any = mesh.visual
            if getattr(visual, "kind", None) in ("face", "vertex"):
                c = np.asarray(visual.face_colors, dtype=np.uint8)[:, :4]
            else:
                main = getattr(getattr(visual, "material", None), "main_color", None)
                rgba = (np.asarray(main, dtype=np.uint8)[:4] if main is not None else
                        np.array([230, 230, 230, 255], dtype=np.uint8))
                c = np.tile(rgba, (len(f), 1))
            vertices.append(v)
            faces.append(f + offset)
            colours.append(c)
            offset += len(v)
        if not vertices:
            return None
        v_all = np.concatenate(vertices)
        size = float(np.max(np.ptp(reference, axis=0)))
        if (np.max(np.abs(v_all.min(axis=0) - reference.min(axis=0))) > 1e-3 * size + 1e-9
                or np.max(np.abs(v_all.max(axis=0) - reference.max(axis=0)))
                > 1e-3 * size + 1e-9):
            return None
        return v_all, np.concatenate(faces), np.concatenate(colours)
    except Exception as exc:  # any failure of an optional reader: use Pinocchio's triangles
        _log.debug("reading %s with trimesh failed: %s", obj.meshPath, exc)
        return None
    finally:
        trimesh_log.setLevel(level)


def _mesh_part(index: int, obj: pin.GeometryObject) -> Part | None:
    """A triangle mesh part: shared vertices, faces sorted into one group per colour."""
    loaded = _bvh_triangles(obj)
    if loaded is None:
        return None
    file = _file_triangles(obj, loaded[0])
    if file is not None:
        vertices, faces, face_rgba = file
    else:
        vertices, faces = loaded
        rgba = np.clip(np.round(np.asarray(obj.meshColor, dtype=float) * 255), 0, 255)
        face_rgba = np.tile(rgba.astype(np.uint8), (len(faces), 1))
    v32 = vertices.astype(np.float32)
    unique, inverse = np.unique(v32, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    good = ((faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2])
            & (faces[:, 0] != faces[:, 2]))
    faces, face_rgba = faces[good], face_rgba[good]
    if len(faces) == 0:
        return None
    palette, which, counts = np.unique(face_rgba, axis=0, return_inverse=True,
                                       return_counts=True)
    which = which.reshape(-1)
    if len(palette) > _MAX_COLOURS:
        palette, which = palette[[int(np.argmax(counts))]], np.zeros(len(faces), dtype=int)
    order = np.argsort(which, kind="stable")
    faces, which = faces[order], which[order]
    groups = []
    if len(palette) > 1:
        starts = np.searchsorted(which, np.arange(len(palette)))
        ends = np.searchsorted(which, np.arange(len(palette)), side="right")
        groups = [{"start": int(3 * s), "count": int(3 * (e - s)), "materialIndex": k}
                  for k, (s, e) in enumerate(zip(starts, ends, strict=True)) if e > s]
    colours = [_rgba(p / 255.0) for p in palette]
    lo, hi = unique.min(axis=0).astype(float), unique.max(axis=0).astype(float)
    geometry = _buffer_geometry(_uuid("geometry", index, obj.name), unique, faces, groups)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0, geometry=geometry,
                colours=colours, flat=True,
                scale=np.asarray(obj.meshScale, dtype=float).copy(), intrinsic=np.eye(4),
                centre=0.5 * (lo + hi), extent=hi - lo)


@functools.cache
def _primitive_loader() -> Any:
    """Pinocchio's meshcat visualizer, to turn a primitive shape into meshcat geometry."""
    mods = meshcat_modules()
    return mods.Visualizer(pin.Model(), None, pin.GeometryModel())


def _primitive_part(index: int, obj: pin.GeometryObject) -> Part | None:
    """A primitive shape (box, cylinder, sphere, capsule...) as three.js geometry."""
    import warnings

    mods = meshcat_modules()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shape = _primitive_loader().loadPrimitive(obj)
    if shape is None or not isinstance(shape, mods.geometry.Geometry):
        return None
    geometry = dict(shape.lower({}))
    geometry["uuid"] = _uuid("geometry", index, obj.name)
    box = _local_box(obj)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0, geometry=geometry,
                colours=[_rgba(obj.meshColor)],
                flat=geometry.get("type") == "BufferGeometry",
                scale=np.asarray(obj.meshScale, dtype=float).copy(),
                intrinsic=np.asarray(shape.intrinsic_transform(), dtype=float),
                centre=0.5 * (box.min(axis=0) + box.max(axis=0)),
                extent=box.max(axis=0) - box.min(axis=0))


def _rgba(values: npt.ArrayLike) -> tuple[float, float, float, float]:
    r, g, b, a = (float(c) for c in np.asarray(values, dtype=float).reshape(-1)[:4])
    return r, g, b, a


def _visuals(robot: Robot) -> pin.GeometryModel:
    """The robot's visual model; ViewerError when it has none."""
    if robot.visual_model is None or robot.visual_model.ngeoms == 0:
        raise ViewerError(f"robot {robot.name!r} has no visual geometry to show")
    return robot.visual_model


def visual_parts(robot: Robot) -> list[Part]:
    """The robot's visual geometry as drawable parts (what cannot be drawn is left out)."""
    parts = []
    for index, obj in enumerate(_visuals(robot).geometryObjects):
        triangles = hasattr(obj.geometry, "tri_indices") and hasattr(obj.geometry, "num_tris")
        part = _mesh_part(index, obj) if triangles else _primitive_part(index, obj)
        if part is not None:
            parts.append(part)
    if not parts:
        raise ViewerError(f"robot {robot.name!r} has no visual geometry that can be drawn")
    return parts


def _phong(uuid: str, rgba: Sequence[float], flat: bool) -> dict[str, Any]:
    material: dict[str, Any] = {"uuid": uuid, "type": "MeshPhongMaterial",
                                "color": hex_colour(rgba), "specular": 0x202020,
                                "shininess": 30.0, "side": _SIDE["DoubleSide"],
                                "flatShading": flat}
    if len(rgba) > 3 and float(rgba[3]) < 1.0:
        material.update(transparent=True, opacity=float(rgba[3]))
    return material


def _robot_materials(part: Part) -> list[dict[str, Any]]:
    return [_phong(_uuid("material", part.index, k), rgba, part.flat)
            for k, rgba in enumerate(part.colours)]


def _ghost_materials(part: Part) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ghost's skin and outline.

    The skin is the robot's surface in translucent green, pushed back in depth so that where
    it coincides with the robot the robot shows in its own colours; the outline (enlarged
    back faces) is a green rim around the robot's silhouette there, and around the ghost's
    where the two part.
    """
    skin = _phong(_uuid("ghost-skin", part.index), GHOST_RGBA, part.flat)
    skin.update(emissive=hex_colour(np.asarray(GHOST_RGBA[:3]) * 0.35), side=_SIDE["FrontSide"],
                transparent=True, opacity=GHOST_RGBA[3], depthWrite=False, polygonOffset=True,
                polygonOffsetFactor=2.0, polygonOffsetUnits=4.0)
    edge = {"uuid": _uuid("ghost-edge", part.index), "type": "MeshBasicMaterial",
            "color": hex_colour(GHOST_EDGE_RGBA), "side": _SIDE["BackSide"],
            "transparent": True, "opacity": GHOST_EDGE_RGBA[3], "depthWrite": False}
    return skin, edge


def _grown(part: Part, margin: float) -> np.ndarray:
    """The outline's placement in its node: the shape stretched about its centre so that its
    bounding box stands ``margin`` [m] out on every side (uniformly, by the largest side,
    where the shape's own placement is no mere permutation of axes)."""
    extent = np.maximum(part.extent, margin)
    scale = 1.0 + 2.0 * margin / extent
    axes = part.intrinsic[:3, :3] / np.maximum(np.linalg.norm(part.intrinsic[:3, :3], axis=0),
                                               1e-12)
    if not np.allclose(np.abs(axes), np.round(np.abs(axes)), atol=1e-9):
        scale = np.full(3, 1.0 + 2.0 * margin / float(np.max(extent)))
    grow = np.diag([*scale, 1.0])
    grow[:3, 3] = (1.0 - scale) * part.centre
    return grow @ part.intrinsic


def _robot_mesh(part: Part, name: str = "") -> dict[str, Any]:
    materials = [m["uuid"] for m in _robot_materials(part)]
    obj: dict[str, Any] = {"uuid": _uuid("robot-mesh", part.index), "type": "Mesh",
                           "geometry": part.geometry["uuid"],
                           "material": materials[0] if len(materials) == 1 else materials,
                           "matrix": _matrix_list(part.intrinsic)}
    if name:
        obj["name"] = name
    return obj


def _ghost_group(part: Part, margin: float, name: str = "",
                 matrix: np.ndarray | None = None) -> dict[str, Any]:
    skin, edge = _ghost_materials(part)
    obj: dict[str, Any] = {
        "uuid": _uuid("ghost-group", part.index), "type": "Group",
        "matrix": _matrix_list(np.eye(4) if matrix is None else matrix),
        "children": [
            {"uuid": _uuid("ghost-skin-mesh", part.index), "type": "Mesh",
             "geometry": part.geometry["uuid"], "material": skin["uuid"],
             "matrix": _matrix_list(part.intrinsic), "renderOrder": 2},
            {"uuid": _uuid("ghost-edge-mesh", part.index), "type": "Mesh",
             "geometry": part.geometry["uuid"], "material": edge["uuid"],
             "matrix": _matrix_list(_grown(part, margin)), "renderOrder": 1}]}
    if name:
        obj["name"] = name
    return obj


def _node_matrices(robot: Robot, parts: Sequence[Part], q: np.ndarray,
                   data: tuple[Any, Any] | None = None) -> list[np.ndarray]:
    """Each part's node transform at ``q``: its world placement times its mesh scale."""
    model, geoms = robot.model, _visuals(robot)
    pdata, gdata = data if data is not None else (model.createData(), geoms.createData())
    pin.forwardKinematics(model, pdata, q)
    pin.updateGeometryPlacements(model, pdata, geoms, gdata)
    out = []
    for part in parts:
        matrix = np.array(gdata.oMg[part.index].homogeneous, dtype=float)
        matrix[:3, :3] = matrix[:3, :3] * part.scale[None, :]
        out.append(matrix)
    return out


# ----------------------------------------------------------------------------- paths


def tip_positions(robot: Robot, q: np.ndarray, frame: str | None = None) -> np.ndarray:
    """World positions [m] of ``frame`` (default the robot's tip frame) at each row of ``q``,
    by Pinocchio's forward kinematics; shape (T, 3)."""
    from sfc_pin.model.mismatch import tip_frame

    model = robot.model
    fid = robot.frame_id(tip_frame(robot) if frame is None else frame)
    data = model.createData()
    qa = np.asarray(q, dtype=float)
    out = np.empty((qa.shape[0], 3))
    for k in range(qa.shape[0]):
        pin.forwardKinematics(model, data, qa[k])
        out[k] = pin.updateFramePlacement(model, data, fid).translation
    return out


def path_indices(points: np.ndarray, tolerance: float,
                 max_points: int = _PATH_MAX_POINTS) -> np.ndarray:
    """Indices of the samples a polyline keeps so that every sample lies within ``tolerance``
    [m] of it (Ramer-Douglas-Peucker, segment distances); the first and last always, at most
    ``max_points`` (evenly spaced samples beyond)."""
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
    """Vertices (a ring of ``sides`` around each point, centred on it) and triangles of a
    tube along a polyline."""
    n = len(points)
    tangents = np.gradient(points, axis=0) if n > 1 else np.array([[1.0, 0.0, 0.0]])
    normals = np.empty((n, 3))
    binormals = np.empty((n, 3))
    previous_t = np.array([1.0, 0.0, 0.0])
    previous_n = np.array([0.0, 0.0, 1.0])
    for k in range(n):
        t = tangents[k]
        norm = np.linalg.norm(t)
        t = previous_t if norm < 1e-12 else t / norm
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


def _path_object(path: str, points: np.ndarray, rgb: Sequence[float], radius: float,
                 name: str) -> dict[str, Any]:
    vertices, faces = _tube(points, radius)
    geometry = _buffer_geometry(_uuid("path-geometry", name), vertices, faces)
    # back faces only: a tube looks the same (unlit), and what runs inside it shows through
    material = {"uuid": _uuid("path-material", name), "type": "MeshBasicMaterial",
                "color": hex_colour(rgb), "side": _SIDE["BackSide"]}
    obj = {"uuid": _uuid("path", name), "type": "Mesh", "name": name,
           "geometry": geometry["uuid"], "material": material["uuid"],
           "matrix": _matrix_list(np.eye(4))}
    return set_object(path, obj, [geometry], [material])


# ----------------------------------------------------------------------------- floor, camera


def _nice_step(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``x``."""
    power = 10.0 ** np.floor(np.log10(x))
    return float(next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= x * (1 - 1e-9)))


def _floor_object(lo: np.ndarray, hi: np.ndarray) -> dict[str, Any]:
    """A square grid of lines on the floor under the motion's box ``[lo, hi]`` [m]."""
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.2))
    step = _nice_step(span / 6.0)
    centre = np.round(0.5 * (lo[:2] + hi[:2]) / step) * step
    half = np.ceil(1.5 * span / step) * step
    z = min(0.0, float(lo[2]))
    ticks = np.arange(-half, half + 0.5 * step, step)
    cx, cy = (float(c) for c in centre)
    segments: list[list[list[float]]] = []
    for v in ticks:
        segments.append([[cx + v, cy - half, z], [cx + v, cy + half, z]])
        segments.append([[cx - half, cy + v, z], [cx + half, cy + v, z]])
    geometry = _buffer_geometry(_uuid("floor-geometry"), np.asarray(segments).reshape(-1, 3))
    material = {"uuid": _uuid("floor-material"), "type": "LineBasicMaterial",
                "color": hex_colour(FLOOR_RGB), "transparent": True, "opacity": 0.8}
    obj = {"uuid": _uuid("floor"), "type": "LineSegments", "name": "floor",
           "geometry": geometry["uuid"], "material": material["uuid"],
           "matrix": _matrix_list(np.eye(4))}
    return set_object(f"/meshcat/{FLOOR_ROOT}", obj, [geometry], [material])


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


def _bounds(robot: Robot, configurations: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Corners (lower, upper) [m] of a box holding the geometry over ``configurations``."""
    model, geoms = robot.model, _visuals(robot)
    data, gdata = model.createData(), geoms.createData()
    boxes = [_local_box(obj) for obj in geoms.geometryObjects]
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geoms, gdata)
        for i, corners in enumerate(boxes):
            placement = gdata.oMg[i]
            world = corners @ placement.rotation.T + placement.translation
            lo = np.minimum(lo, world.min(axis=0))
            hi = np.maximum(hi, world.max(axis=0))
    return lo, hi


def _front(robot: Robot, q: np.ndarray) -> np.ndarray:
    """From the centre of the geometry fixed to the world to that of the moving geometry at
    ``q`` [m]; zero when either is absent."""
    model, geoms = robot.model, _visuals(robot)
    data, gdata = model.createData(), geoms.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geoms, gdata)
    fixed = [i for i, obj in enumerate(geoms.geometryObjects) if obj.parentJoint == 0]
    moving = [i for i in range(geoms.ngeoms) if i not in fixed]
    if not fixed or not moving:
        return np.zeros(3)

    def centre(ids: list[int]) -> np.ndarray:
        return np.mean([gdata.oMg[i].translation for i in ids], axis=0)

    return centre(moving) - centre(fixed)


def _camera_commands(lo: np.ndarray, hi: np.ndarray, front: np.ndarray) -> list[dict[str, Any]]:
    """Aim meshcat's camera at the box ``[lo, hi]`` [m] and fit the box in the view.

    The camera looks along the horizontal axis in which the box is thinnest (a planar arm is
    seen face-on), from the side that ``front`` points to (the moving links, not the base).
    The box leaves bands free at the top and the bottom of the view for the caption and the
    legend (a view as wide as it is high, or wider, is assumed).

    meshcat 0.3.2's orbit camera always looks at the world origin, so the scene under
    ``/meshcat`` is shifted to put the box's centre there; meshcat's own grid and axes, which
    would then float at an arbitrary height, are hidden (the floor grid replaces them).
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
    tan = np.tan(_FOV / 2.0)
    distance = max(float(np.max(corners @ u + np.abs(corners @ right) / (_FILL * tan))),
                   float(np.max(corners @ u + np.abs(corners @ up) / (_FILL_HEIGHT * tan))), 0.3)
    eye = distance * u
    shift = np.eye(4)
    shift[:3, 3] = -centre
    return [
        set_property("/Background", "top_color", list(BACKGROUND_RGB[0])),
        set_property("/Background", "bottom_color", list(BACKGROUND_RGB[1])),
        set_property("/Grid", "visible", False),
        set_property("/Axes", "visible", False),
        set_transform("/meshcat", shift),
        set_property("/Cameras/default/rotated/<object>", "position",
                     [float(eye[0]), float(eye[2]), float(-eye[1])]),
    ]


# ----------------------------------------------------------------------------- the motion


def caption_text(robot: str, controller: str | None = None,
                 payload: float | str | None = None) -> str:
    """The caption of a view: the robot, the controller and the payload [kg] (or its
    schedule, as ``--payload-schedule`` writes it), as far as known."""
    parts = [str(robot)]
    if controller:
        parts.append(str(controller))
    if isinstance(payload, str):
        parts.append(f"payload schedule {payload} (s:kg)")
    elif payload is not None:
        parts.append("no payload" if float(payload) == 0.0 else f"payload {float(payload):g} kg")
    return " · ".join(parts)


@dataclass
class _Motion:
    """What every view of a motion draws.

    Attributes:
        frame: The frame whose paths are drawn.
        parts: The robot's parts.
        ghosts: The parts the ghost draws (the moving ones; none without a desired motion).
        statics: The commands of the camera, the floor and the paths.
        margin: How far the ghost's outline stands out [m].
        size: The diagonal of the motion's bounding box [m].
    """

    frame: str
    parts: list[Part]
    ghosts: list[Part]
    statics: list[dict[str, Any]]
    margin: float
    size: float


def _prepare(robot: Robot, t: np.ndarray, q: np.ndarray, q_ghost: np.ndarray | None,
             frame: str | None) -> _Motion:
    """The parts, the camera, the floor and the paths of a motion."""
    from sfc_pin.model.mismatch import tip_frame

    frame = tip_frame(robot) if frame is None else frame
    parts = visual_parts(robot)
    picks = np.unique(np.linspace(0, t.size - 1, min(t.size, _BOX_SAMPLES)).astype(int))
    boxes = [q[i] for i in picks] + ([] if q_ghost is None else [q_ghost[i] for i in picks])
    lo, hi = _bounds(robot, boxes)
    actual = tip_positions(robot, q, frame)
    desired = None if q_ghost is None else tip_positions(robot, q_ghost, frame)
    for path in (actual, desired):
        if path is not None:
            lo, hi = np.minimum(lo, path.min(axis=0)), np.maximum(hi, path.max(axis=0))
    size = float(np.linalg.norm(hi - lo))
    statics = _camera_commands(lo, hi, _front(robot, q[0]))
    statics.append(_floor_object(lo, hi))
    radius = max(_PATH_RADIUS * size, 0.0015)
    tolerance = _PATH_TOLERANCE * size
    # the desired tube is the wider: where the robot tracks it, it edges the actual one
    for name, points, rgb, width in (("desired", desired, DESIRED_PATH_RGB, _DESIRED_WIDTH),
                                     ("actual", actual, ACTUAL_PATH_RGB, 1.0)):
        if points is not None:
            kept = points[path_indices(points, tolerance)]
            statics.append(_path_object(f"/meshcat/{PATHS_ROOT}/{name}", kept, rgb,
                                        width * radius, name))
    ghosts = [p for p in parts if p.moving] if q_ghost is not None else []
    return _Motion(frame=frame, parts=parts, ghosts=ghosts, statics=statics,
                   margin=GHOST_OUTLINE * size, size=size)


def _clearing_commands() -> list[dict[str, Any]]:
    return [delete(f"/meshcat/{name}") for name in
            (ROBOT_ROOT, GHOST_ROOT, REPLAY_ROOT, PATHS_ROOT, FLOOR_ROOT)] + [delete(HUD_ROOT)]


@dataclass(frozen=True)
class PayloadBody:
    """A payload as a replay draws it: a sphere about ``com`` [m] (x, y, z in ``frame``) of
    ``radius`` [m] (0, a point mass: a marker of 2 % of the motion's size), shown at the
    samples where ``mass`` [kg, one entry per sample] is positive."""

    frame: str
    com: tuple[float, float, float]
    radius: float
    mass: np.ndarray


def _payload_node(robot: Robot, q: np.ndarray, frames: np.ndarray, body: PayloadBody,
                  size: float) -> tuple[dict[str, Any], dict[str, Any], dict[str, Any],
                                        np.ndarray, np.ndarray]:
    """The payload's group (named ``payload``), its sphere's geometry and material, and its
    centre [m] and whether it is held at each frame of the animation."""
    model = robot.model
    fid = robot.frame_id(body.frame, moving=True, what="payload frame", field="payload_frame")
    data = model.createData()
    com = np.asarray(body.com, dtype=float)
    centres = np.empty((len(frames), 3))
    for k, i in enumerate(frames):
        pin.framesForwardKinematics(model, data, q[int(i)])
        centres[k] = data.oMf[fid].act(com)
    held = np.asarray(body.mass, dtype=float)[np.asarray(frames, dtype=int)] > 0.0
    radius = body.radius if body.radius > 0.0 else _PAYLOAD_MARKER * size
    geometry = {"uuid": _uuid("payload-geometry"), "type": "SphereGeometry",
                "radius": float(radius), "widthSegments": 24, "heightSegments": 16}
    material = _phong(_uuid("payload-material"), PAYLOAD_RGB, False)
    place = np.eye(4)
    place[:3, 3] = centres[0]
    group = {"uuid": _uuid("payload-group"), "type": "Group", "name": "payload",
             "matrix": _matrix_list(place), "visible": bool(held[0]),
             "children": [{"uuid": _uuid("payload-mesh"), "type": "Mesh",
                           "geometry": geometry["uuid"], "material": material["uuid"],
                           "matrix": _matrix_list(np.eye(4))}]}
    return group, geometry, material, centres, held


def replay_commands(robot: Robot, t: np.ndarray, q: np.ndarray, q_ghost: np.ndarray | None,
                    frames: np.ndarray, fps: float, frame: str | None = None,
                    payload: PayloadBody | None = None) -> list[dict[str, Any]]:
    """The commands of a replay page, the animation last.

    Both robots are one object at ``/meshcat/robots``: a group ``r<i>`` per part of the
    robot and ``g<i>`` per part of the ghost, each ghost part drawing the robot part's
    geometry (sent once). The animation moves those groups: one keyframe per entry of
    ``frames`` (sample indices), at the frame grid of ``fps`` except the last, which is at
    the last sample's time. A ``payload`` is a group ``payload`` beside them, moved with its
    frame and shown only while held.
    """
    motion = _prepare(robot, t, q, q_ghost, frame)
    parts, ghosts = motion.parts, motion.ghosts
    data = (robot.model.createData(), _visuals(robot).createData())
    robot_poses = np.array([_node_matrices(robot, parts, q[int(i)], data) for i in frames])
    ghost_poses = (np.array([_node_matrices(robot, ghosts, q_ghost[int(i)], data)
                             for i in frames]) if q_ghost is not None and ghosts else None)
    times = np.arange(len(frames), dtype=float)
    if len(frames) > 1:
        times[-1] = max((t[int(frames[-1])] - t[int(frames[0])]) * fps, times[-2])

    geometries = [p.geometry for p in parts]
    materials = [m for p in parts for m in _robot_materials(p)]
    robot_children = []
    for k, part in enumerate(parts):
        robot_children.append({"uuid": _uuid("robot-group", part.index), "type": "Group",
                               "name": f"r{part.index}",
                               "matrix": _matrix_list(robot_poses[0, k]),
                               "children": [_robot_mesh(part)]})
    ghost_children = []
    for k, part in enumerate(ghosts):
        assert ghost_poses is not None
        materials.extend(_ghost_materials(part))
        ghost_children.append(_ghost_group(part, motion.margin, f"g{part.index}",
                                           ghost_poses[0, k]))
    children = [{"uuid": _uuid("replay-robot"), "type": "Group", "name": ROBOT_ROOT,
                 "matrix": _matrix_list(np.eye(4)), "children": robot_children},
                {"uuid": _uuid("replay-ghost"), "type": "Group", "name": GHOST_ROOT,
                 "matrix": _matrix_list(np.eye(4)), "children": ghost_children}]
    root = {"uuid": _uuid("replay"), "type": "Group", "name": REPLAY_ROOT,
            "matrix": _matrix_list(np.eye(4)), "children": children}

    tracks = []
    if payload is not None:
        group, sphere, colour, centres, held = _payload_node(robot, q, frames, payload,
                                                             motion.size)
        children.append(group)
        geometries.append(sphere)
        materials.append(colour)
        tracks += [{"name": "payload.position", "type": "vector3",
                    "times": _typed(times.astype(np.float32))["array"],
                    "values": _typed(centres.astype(np.float32).reshape(-1))["array"]},
                   {"name": "payload.visible", "type": "boolean",
                    "times": _typed(times.astype(np.float32))["array"],
                    "values": held.tolist()}]
    for prefix, poses, which in (("r", robot_poses, parts), ("g", ghost_poses, ghosts)):
        if poses is None:
            continue
        for k, part in enumerate(which):
            position = poses[:, k, :3, 3]
            rotation = poses[:, k, :3, :3] / part.scale[None, None, :]
            quaternion = np.array([pin.Quaternion(r).coeffs() for r in rotation])  # x y z w
            for prop, kind, values in (("position", "vector3", position),
                                       ("quaternion", "quaternion", quaternion)):
                tracks.append({"name": f"{prefix}{part.index}.{prop}", "type": kind,
                               "times": _typed(times.astype(np.float32))["array"],
                               "values": _typed(values.astype(np.float32).reshape(-1))["array"]})
    animation = {"type": "set_animation", "path": "",
                 "animations": [{"path": f"/meshcat/{REPLAY_ROOT}",
                                 "clip": {"fps": float(fps), "name": "default",
                                          "tracks": tracks}}],
                 "options": {"play": True, "repetitions": 1}}
    return [*motion.statics,
            set_object(f"/meshcat/{REPLAY_ROOT}", root, geometries, materials),
            animation]


# ----------------------------------------------------------------------------- live view


def _hud_image(lines: Sequence[tuple[str, str, tuple[float, ...] | None]], font_size: int,
               width: int = 0) -> tuple[bytes, int, int]:
    """A PNG panel of the live view, as wide as its text (at least ``width`` pixels): each
    line is (kind, text, colour), kind ``title`` (bold), ``clock``, ``line`` (a swatch of a
    path before the text) or ``ghost`` (a swatch of the ghost)."""
    from PIL import Image, ImageDraw, ImageFont

    font: Any
    try:
        font = ImageFont.load_default(size=font_size)
        bold = ImageFont.load_default(size=int(font_size * 1.15))
    except TypeError:  # Pillow < 10.1: a bitmap font of one size
        font = bold = ImageFont.load_default()
    row = int(font_size * 1.55)
    pad = int(font_size * 0.6)
    swatch = int(2.6 * font_size)
    measure = ImageDraw.Draw(Image.new("RGBA", (1, 1)))

    def text_font(kind: str) -> Any:
        return bold if kind in ("title", "clock") else font

    widths = [int(measure.textlength(text, font=text_font(kind)))
              + (swatch if kind in ("line", "ghost") else 0) for kind, text, _ in lines]
    width = max(width, max(widths, default=0) + 2 * pad)
    width += width % 2
    height = 2 * pad + row * len(lines)
    image = Image.new("RGBA", (width, height), (255, 255, 255, 215))
    draw = ImageDraw.Draw(image)
    for k, (kind, text, colour) in enumerate(lines):
        y, x = pad + k * row, pad
        if kind in ("line", "ghost") and colour is not None:
            rgb = tuple(round(255 * c) for c in colour[:3])
            if kind == "line":
                draw.rectangle([x, y + row // 2 - 3, x + 2 * font_size, y + row // 2 + 2],
                               fill=(*rgb, 255))
            else:
                draw.rectangle([x, y + 4, x + 2 * font_size, y + row - 6],
                               fill=(*rgb, 140), outline=(*rgb, 255), width=2)
            x += swatch
        draw.text((x, y + row // 2), text, font=text_font(kind), fill=(25, 25, 25, 255),
                  anchor="lm")
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue(), width, height


def _hud_object(path: str, name: str, png: bytes, width: int, height: int,
                centre: tuple[float, float], text: str) -> dict[str, Any]:
    """A camera-facing plane showing ``png`` at about one pixel per pixel, centred at
    ``centre`` (HUD units, from the middle of the view); ``text`` is kept in its
    ``userData.text``, for a program reading the scene."""
    image = {"uuid": _uuid("hud-image", name, png),
             "url": "data:image/png;base64," + base64.b64encode(png).decode("ascii")}
    texture = {"uuid": _uuid("hud-texture", name, png), "image": image["uuid"],
               "minFilter": 1006, "magFilter": 1006, "wrap": [1001, 1001]}
    geometry = {"uuid": _uuid("hud-geometry", name, width, height), "type": "PlaneGeometry",
                "width": width * _HUD_PX, "height": height * _HUD_PX}
    material = {"uuid": _uuid("hud-material", name, png), "type": "MeshBasicMaterial",
                "color": 0xFFFFFF, "map": texture["uuid"], "transparent": True,
                "depthTest": False, "depthWrite": False}
    placement = np.eye(4)
    placement[:3, 3] = (centre[0], centre[1], -_HUD_DISTANCE)
    obj = {"uuid": _uuid("hud", name), "type": "Mesh", "name": name,
           "geometry": geometry["uuid"], "material": material["uuid"],
           "matrix": _matrix_list(placement), "renderOrder": 10, "frustumCulled": False,
           "userData": {"text": text}}
    return set_object(path, obj, [geometry], [material], [texture], [image])


def legend_entries(frame: str | None, ghost: bool) -> list[tuple[str, str, tuple[float, ...]]]:
    """The legend: (kind, text, colour) of each path and of the ghost."""
    tip = f" ({frame})" if frame else ""
    entries: list[tuple[str, str, tuple[float, ...]]] = []
    if ghost:
        entries.append(("line", f"desired tip path{tip}", DESIRED_PATH_RGB))
    entries.append(("line", f"actual tip path{tip}", ACTUAL_PATH_RGB))
    if ghost:
        entries.append(("ghost", "ghost: desired configuration", GHOST_RGBA))
    return entries


class LiveScene:
    """The robot, its ghost, the paths, the floor, the caption, the legend and the clock,
    loaded into a live meshcat scene (replacing what a previous scene loaded);
    :meth:`display` places the robots at a sample and shows its time.

    The robot's parts are nodes ``/meshcat/robot/visuals/<geometry name>``, the ghost's
    ``/meshcat/ghost/visuals/<geometry name>``; the caption, legend and clock are images on
    planes that are children of the camera (``HUD_ROOT``), their text in ``userData.text``.
    """

    def __init__(self, vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
                 q_ghost: np.ndarray | None, frame: str | None = None,
                 caption: str | None = None) -> None:
        self.vis = vis
        self.robot = robot
        self.t, self.q, self.q_ghost = t, q, q_ghost
        motion = _prepare(robot, t, q, q_ghost, frame)
        self.parts, self.ghosts = motion.parts, motion.ghosts
        self._data = (robot.model.createData(), _visuals(robot).createData())
        for command in _clearing_commands() + motion.statics:
            send(vis, command)
        self.robot_nodes = [f"/meshcat/{ROBOT_ROOT}/visuals/{p.name}" for p in self.parts]
        self.ghost_nodes = [f"/meshcat/{GHOST_ROOT}/visuals/{p.name}" for p in self.ghosts]
        for node, part in zip(self.robot_nodes, self.parts, strict=True):
            send(vis, set_object(node, _robot_mesh(part), [part.geometry],
                                 _robot_materials(part)))
        for node, part in zip(self.ghost_nodes, self.ghosts, strict=True):
            send(vis, set_object(node, _ghost_group(part, motion.margin), [part.geometry],
                                 list(_ghost_materials(part))))
        title = caption if caption is not None else caption_text(robot.name)
        half = np.tan(_FOV / 2.0) * _HUD_DISTANCE  # half the view's height, in HUD units
        png, w, h = _hud_image([("title", title, None)], 17)
        send(vis, _hud_object(f"{HUD_ROOT}/caption", "caption", png, w, h,
                              (0.0, half - (h / 2 + 10) * _HUD_PX), title))
        self._clock_y = half - (h + 10 + 22) * _HUD_PX
        legend = legend_entries(motion.frame, q_ghost is not None)
        png, w, h = _hud_image(legend, 15)
        send(vis, _hud_object(f"{HUD_ROOT}/legend", "legend", png, w, h,
                              (0.0, -half + (h / 2 + 10) * _HUD_PX),
                              "\n".join(text for _, text, _ in legend)))
        self._clock = ""
        self.display(0)

    def _show_clock(self, text: str) -> None:
        if text == self._clock:
            return
        png, w, h = _hud_image([("clock", text, None)], 20, width=150)
        send(self.vis, _hud_object(f"{HUD_ROOT}/clock", "clock", png, w, h,
                                   (0.0, self._clock_y), text))
        self._clock = text

    def display(self, i: int) -> None:
        """Place the robot (and the ghost) at sample ``i`` and show its time."""
        for node, matrix in zip(self.robot_nodes,
                                _node_matrices(self.robot, self.parts, self.q[i], self._data),
                                strict=True):
            send(self.vis, set_transform(node, matrix))
        if self.q_ghost is not None:
            for node, matrix in zip(self.ghost_nodes,
                                    _node_matrices(self.robot, self.ghosts, self.q_ghost[i],
                                                   self._data), strict=True):
                send(self.vis, set_transform(node, matrix))
        self._show_clock(f"t = {self.t[i]:.2f} s")
