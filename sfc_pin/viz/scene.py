"""What a meshcat view of a motion holds: the robot, its ghost, the tip's paths, a floor grid,
the camera, a held payload (replay) and, live, a caption, legend and clock on the camera.

All is drawn with meshcat's visualizer API (``vis[path].set_object``, ``set_transform``,
``set_property``, ``meshcat.animation.Animation``) and geometry, the shapes from Pinocchio's
visualizer (``loadPrimitive``, ``loadMesh``), placed by ``pin.forwardKinematics`` and
``pin.updateGeometryPlacements``. The live view (:class:`LiveScene`) drives a server's
visualizer; the replay page (:func:`replay_commands`) records the same calls.

The ghost (``/meshcat/ghost`` live) is a translucent green skin plus a green outline, so that
it shows even where the robot tracks it exactly. ``MeshcatVisualizer.loadViewerModel`` is not
used: it sends each mesh file whole for every robot (about 15 MB for the Panda, twice with a
ghost); a mesh here is Pinocchio's loaded triangles, sent once per page. meshcat is imported
only when a scene is built.
"""

from __future__ import annotations

import functools
import io
import logging
import types
import uuid as uuidlib
import warnings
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
    "PAYLOAD_ROOT", "REPLAY_ROOT", "ROBOT_ROOT", "LiveScene", "Part", "PayloadBody",
    "caption_text", "hex_colour", "legend_entries", "path_indices", "replay_commands",
    "tip_positions", "visual_parts"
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
PAYLOAD_ROOT = "payload"
"""Scene node (under ``/meshcat``) of the replay's payload body."""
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
_MAX_COLOURS = 16  # colours a mesh may have; beyond, it takes its commonest colour
_COLOURED_FORMATS = (".dae", ".obj")  # mesh files whose own colours are read (by trimesh)
_PATH_TOLERANCE = 2e-4  # a path's polyline stays this close to every sample [fraction of size]
_PATH_MAX_POINTS = 4000  # vertices of a path's polyline at most
_PATH_RADIUS = 0.0035  # radius of a path's tube [fraction of the motion's size], >= 1.5 mm
_DESIRED_WIDTH = 1.9  # radius of the desired path's tube over the actual one's
_TUBE_SIDES = 6
_HUD_DISTANCE = 0.1  # in front of the camera [m]: the HUD plane
_HUD_PX = 2.0 * np.tan(_FOV / 2.0) * _HUD_DISTANCE / 800.0  # HUD units per pixel at 800 px
_FRONT, _BACK = 0, 1  # three.js's sides of a face
_PAYLOAD_MARKER = 0.02  # radius of a point payload's marker [fraction of the motion's size]

_log = logging.getLogger(__name__)


# ----------------------------------------------------------------------------- meshcat


@functools.cache
def _kit() -> Any:
    """meshcat, Pinocchio's meshcat visualizer module and the three small classes the package
    adds to meshcat's (defined on first use: meshcat is imported only when a scene is built)."""
    mods = meshcat_modules()  # MissingDependencyError without them
    import meshcat.animation as animation
    import meshcat.geometry as mg
    import meshcat.transformations as tf
    from pinocchio.visualize import meshcat_visualizer as pinviz

    class IndexedMesh(mg.TriangularMeshGeometry):
        """meshcat's triangle mesh, its indices 16-bit where they fit: meshcat packs 32-bit
        ones only, which would make the Panda's page a third larger."""

        def lower(self, object_data: Any) -> dict[str, Any]:
            data: dict[str, Any] = super().lower(object_data)
            if len(self.vertices) <= 65535:
                data["data"]["index"] = {
                    "itemSize": 1, "type": "Uint16Array", "normalized": False,
                    "array": mods.umsgpack.Ext(0x14, self.faces.astype(np.uint16).tobytes())}
            return data

    class Group(mg.Object):
        """Meshes (and groups of them) as one meshcat object, each geometry and material
        lowered once however many meshes draw it. meshcat's Object holds one geometry and one
        material and each ``set_object`` carries its own copy: the robot, the ghost's skin and
        its outline would send every mesh three times. ``children`` are groups or
        (geometry, material, matrix, render order) of meshes."""

        def __init__(self, children: Sequence[Any], name: str = "",
                     matrix: np.ndarray | None = None, visible: bool = True) -> None:
            mg.SceneElement.__init__(self)
            self.children, self.name, self.visible = list(children), name, visible
            self.matrix = np.eye(4) if matrix is None else matrix

        def lower(self) -> dict[str, Any]:
            data: dict[str, Any] = {"metadata": {"version": 4.5, "type": "Object"},
                                    "geometries": [], "materials": []}
            seen: set[str] = set()

            def node(group: Group) -> dict[str, Any]:
                children = []
                for child in group.children:
                    if isinstance(child, Group):
                        children.append(node(child))
                        continue
                    geometry, material, matrix, order = child
                    for element in (geometry, material):
                        if element.uuid not in seen:
                            seen.add(element.uuid)
                            element.lower_in_object(data)
                    children.append({"uuid": str(uuidlib.uuid4()), "type": "Mesh",
                                     "geometry": geometry.uuid, "material": material.uuid,
                                     "matrix": list(matrix.T.flatten()), "renderOrder": order})
                return {"uuid": group.uuid, "type": "Group", "name": group.name,
                        "matrix": list(group.matrix.T.flatten()), "visible": group.visible,
                        "children": children}

            data["object"] = node(self)
            return data

    class ChildTrack(animation.AnimationTrack):
        """An animation track of a named child of the animated object (``r3.position``):
        meshcat's tracks move the object itself (``.position``)."""

        def lower(self) -> dict[str, Any]:
            return {**super().lower(), "name": self.name}

    return types.SimpleNamespace(mg=mg, animation=animation, pinviz=pinviz, tf=tf,
                                 Visualizer=mods.meshcat.Visualizer, IndexedMesh=IndexedMesh,
                                 Group=Group, ChildTrack=ChildTrack)


class _Recorder:
    """A meshcat window keeping the commands sent to it, lowered, for a page to replay."""

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []

    def send(self, command: Any) -> None:
        self.commands.append(command.lower())


def hex_colour(rgb: npt.ArrayLike) -> int:
    """An RGB triple (or the RGB of an RGBA) in [0, 1] as three.js's integer colour."""
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0))
               for c in np.asarray(rgb, dtype=float).reshape(-1)[:3])
    return (r << 16) | (g << 8) | b


def _phong(rgba: Sequence[float], flat: bool, **extra: Any) -> Any:
    """meshcat's Phong material of ``rgba`` (translucent below opacity 1); ``flat`` shades
    a mesh sent without normals."""
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return _kit().mg.MeshPhongMaterial(color=hex_colour(rgba), opacity=opacity,
                                       specular=0x202020, shininess=30.0, flatShading=flat,
                                       **extra)


# ----------------------------------------------------------------------------- robot geometry


@dataclass
class Part:
    """One visual geometry of the robot, as meshcat geometry.

    Attributes:
        index: Its index in the robot's visual model.
        name: Its name there.
        moving: Whether a moving joint carries it (only those have a ghost).
        pieces: (meshcat geometry, RGBA) of each of its colours.
        flat: Whether it is drawn with flat shading (a triangle mesh sent without normals).
        scale: The geometry object's ``meshScale``, applied on its node.
        intrinsic: The shape's own placement in its node (three.js cylinders stand on y).
        centre: Centre of its bounding box in its node's unscaled frame [m].
        extent: Size of that box [m].
    """

    index: int
    name: str
    moving: bool
    pieces: list[tuple[Any, tuple[float, ...]]]
    flat: bool
    scale: np.ndarray
    intrinsic: np.ndarray
    centre: np.ndarray
    extent: np.ndarray


def _file_triangles(obj: pin.GeometryObject,
                    reference: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """A mesh file's triangles with each face's RGBA colour [0-255], read by trimesh, or None.

    Pinocchio keeps no colour of a mesh file's own; the file is read where the URDF gives the
    mesh none, and kept only when its bounding box is that of the triangles Pinocchio loaded
    (``reference``), so that units and axes agree.
    """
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
                colours.append(np.tile(np.asarray([230, 230, 230, 255] if main is None
                                                  else main, dtype=np.uint8)[:4],
                                       (len(mesh.faces), 1)))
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
    loaded = _kit().pinviz.loadMesh(obj.geometry)  # already scaled by meshScale: divided out
    scale = np.asarray(obj.meshScale, dtype=float)
    vertices = np.asarray(loaded.vertices, dtype=float) / np.where(scale == 0.0, 1.0, scale)
    faces = np.asarray(loaded.faces, dtype=np.int64)
    file = _file_triangles(obj, vertices)
    if file is not None:
        vertices, faces, face_rgba = file
    else:
        rgba = np.clip(np.round(np.asarray(obj.meshColor, dtype=float) * 255), 0, 255)
        face_rgba = np.tile(rgba.astype(np.uint8), (len(faces), 1))
    unique, inverse = np.unique(vertices.astype(np.float32), axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    palette, which, counts = np.unique(face_rgba, axis=0, return_inverse=True,
                                       return_counts=True)
    which = which.reshape(-1)
    if len(palette) > _MAX_COLOURS:
        palette, which = palette[[int(np.argmax(counts))]], np.zeros(len(faces), dtype=int)
    pieces = []
    for k, colour in enumerate(palette):
        used, local = np.unique(faces[which == k], return_inverse=True)
        pieces.append((_kit().IndexedMesh(unique[used], local.reshape(-1, 3)),
                       tuple(float(c) for c in colour / 255.0)))
    lo, hi = unique.min(axis=0).astype(float), unique.max(axis=0).astype(float)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0, pieces=pieces,
                flat=True, scale=scale.copy(), intrinsic=np.eye(4), centre=0.5 * (lo + hi),
                extent=hi - lo)


def _primitive_part(index: int, obj: pin.GeometryObject) -> Part | None:
    """A primitive shape (box, cylinder, sphere, capsule...) by Pinocchio's loadPrimitive."""
    kit = _kit()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        shape = kit.pinviz.loadPrimitive(obj)
    if not isinstance(shape, kit.mg.Geometry):
        return None
    box = _local_box(obj)
    return Part(index=index, name=obj.name, moving=obj.parentJoint != 0,
                pieces=[(shape, tuple(float(c) for c in obj.meshColor))],
                flat=isinstance(shape, kit.mg.TriangularMeshGeometry),
                scale=np.asarray(obj.meshScale, dtype=float).copy(),
                intrinsic=np.asarray(shape.intrinsic_transform(), dtype=float),
                centre=0.5 * (box.min(axis=0) + box.max(axis=0)),
                extent=box.max(axis=0) - box.min(axis=0))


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


def _robot_meshes(part: Part) -> list[tuple[Any, ...]]:
    return [(geometry, _phong(rgba, part.flat), part.intrinsic, 0)
            for geometry, rgba in part.pieces]


def _ghost_meshes(part: Part, margin: float) -> list[tuple[Any, ...]]:
    """The ghost's outline and skin of a part.

    The skin is the robot's surface in translucent green, pushed back in depth so that where
    it coincides with the robot the robot shows in its own colours; the outline (the shape
    grown by ``margin`` [m], its back faces drawn) is a green rim around the robot's
    silhouette there, and around the ghost's where the two part.
    """
    mg = _kit().mg
    skin = _phong(GHOST_RGBA, part.flat, emissive=hex_colour(np.asarray(GHOST_RGBA[:3]) * 0.35),
                  side=_FRONT, depthWrite=False, polygonOffset=True, polygonOffsetFactor=2.0,
                  polygonOffsetUnits=4.0)
    edge = mg.MeshBasicMaterial(color=hex_colour(GHOST_EDGE_RGBA), side=_BACK,
                                opacity=GHOST_EDGE_RGBA[3], depthWrite=False)
    scale = 1.0 + 2.0 * margin / np.maximum(part.extent, margin)  # in the node's frame
    grow = np.diag([*scale, 1.0])
    grow[:3, 3] = (1.0 - scale) * part.centre
    return ([(geometry, edge, grow @ part.intrinsic, 1) for geometry, _ in part.pieces]
            + [(geometry, skin, part.intrinsic, 2) for geometry, _ in part.pieces])


def _placements(robot: Robot, parts: Sequence[Part], q: np.ndarray,
                data: tuple[Any, Any]) -> list[np.ndarray]:
    """Each part's world placement at ``q`` (4x4, no mesh scale)."""
    model, geoms = robot.model, _visuals(robot)
    pin.forwardKinematics(model, data[0], q)
    pin.updateGeometryPlacements(model, data[0], geoms, data[1])
    return [np.array(data[1].oMg[part.index].homogeneous) for part in parts]


def _scaled(matrix: np.ndarray, part: Part) -> np.ndarray:
    return np.asarray(_kit().pinviz.applyScalingOnHomegeneousTransform(matrix, part.scale))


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
    tube of ``radius`` [m] along a polyline: meshcat's lines are one pixel wide in WebGL."""
    n = len(points)
    tangents = np.gradient(points, axis=0) if n > 1 else np.array([[1.0, 0.0, 0.0]])
    normals, binormals = np.empty((n, 3)), np.empty((n, 3))
    previous_t, previous_n = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])
    for k in range(n):
        norm = np.linalg.norm(tangents[k])
        t = previous_t if norm < 1e-12 else tangents[k] / norm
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


# ----------------------------------------------------------------------------- floor, camera


def _nice_step(x: float) -> float:
    """The smallest of 1, 2, 5 times a power of ten that is at least ``x``."""
    power = 10.0 ** np.floor(np.log10(x))
    return float(next(m * power for m in (1.0, 2.0, 5.0, 10.0) if m * power >= x * (1 - 1e-9)))


def _draw_floor(vis: Any, lo: np.ndarray, hi: np.ndarray) -> None:
    """A square grid of lines on the floor (``z = 0`` or below ``lo``) under the motion's box
    ``[lo, hi]`` [m]."""
    mg = _kit().mg
    span = float(max(hi[0] - lo[0], hi[1] - lo[1], 0.2))
    step = _nice_step(span / 6.0)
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


def _bounds(robot: Robot, configurations: Sequence[np.ndarray]) -> tuple[np.ndarray, ...]:
    """Corners (lower, upper) [m] of a box holding the geometry over ``configurations``, and
    the vector [m] from the centre of the geometry fixed to the world to that of the moving
    geometry at the first (zero when either is absent)."""
    geoms = _visuals(robot)
    data = (robot.model.createData(), geoms.createData())
    boxes = [_local_box(obj) for obj in geoms.geometryObjects]
    fixed = np.array([obj.parentJoint == 0 for obj in geoms.geometryObjects])
    lo, hi, front = np.full(3, np.inf), np.full(3, -np.inf), np.zeros(3)
    for k, q in enumerate(configurations):
        pin.forwardKinematics(robot.model, data[0], q)
        pin.updateGeometryPlacements(robot.model, data[0], geoms, data[1])
        for i, corners in enumerate(boxes):
            world = corners @ data[1].oMg[i].rotation.T + data[1].oMg[i].translation
            lo, hi = np.minimum(lo, world.min(axis=0)), np.maximum(hi, world.max(axis=0))
        if k == 0 and fixed.any() and not fixed.all():
            centres = np.array([placement.translation for placement in data[1].oMg])
            front = centres[~fixed].mean(axis=0) - centres[fixed].mean(axis=0)
    return lo, hi, front


def _aim_camera(vis: Any, lo: np.ndarray, hi: np.ndarray, front: np.ndarray) -> None:
    """Aim meshcat's camera at the box ``[lo, hi]`` [m] and fit the box in the view.

    The camera looks along the horizontal axis in which the box is thinnest (a planar arm is
    seen face-on), from the side that ``front`` points to (the moving links, not the base).
    The box leaves bands free at the top and the bottom of the view for the caption and the
    legend (a view as wide as it is high, or wider, is assumed).

    meshcat 0.3.2's orbit camera always looks at the world origin and lacks Pinocchio's
    camera calls, so the scene under ``/meshcat`` is shifted to put the box's centre there
    and the camera is placed through its scene node; meshcat's own grid and axes, which
    would then float at an arbitrary height, are hidden (the floor grid replaces them).
    """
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
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])]) - centre
    tan = np.tan(_FOV / 2.0)
    distance = max(float(np.max(corners @ u + np.abs(corners @ right) / (_FILL * tan))),
                   float(np.max(corners @ u + np.abs(corners @ up) / (_FILL_HEIGHT * tan))), 0.3)
    eye = distance * u
    vis["/Background"].set_property("top_color", list(BACKGROUND_RGB[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND_RGB[1]))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis.set_transform(_kit().tf.translation_matrix(-centre))
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(eye[0]), float(eye[2]), float(-eye[1])])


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
    """What every view of a motion draws: the frame whose paths are drawn, the robot's parts,
    those the ghost draws (the moving ones; none without a desired motion), how far the
    ghost's outline stands out [m] and the diagonal of the motion's bounding box [m]."""

    frame: str
    parts: list[Part]
    ghosts: list[Part]
    margin: float
    size: float


def _draw_statics(vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
                  q_ghost: np.ndarray | None, frame: str | None) -> _Motion:
    """Draw the camera, the floor and the paths of a motion in ``vis``; its parts."""
    from sfc_pin.model.mismatch import tip_frame

    frame = tip_frame(robot) if frame is None else frame
    parts = visual_parts(robot)
    picks = np.unique(np.linspace(0, t.size - 1, min(t.size, _BOX_SAMPLES)).astype(int))
    boxes = [q[i] for i in picks] + ([] if q_ghost is None else [q_ghost[i] for i in picks])
    lo, hi, front = _bounds(robot, boxes)
    actual = tip_positions(robot, q, frame)
    desired = None if q_ghost is None else tip_positions(robot, q_ghost, frame)
    for path in (actual, desired):
        if path is not None:
            lo, hi = np.minimum(lo, path.min(axis=0)), np.maximum(hi, path.max(axis=0))
    size = float(np.linalg.norm(hi - lo))
    _aim_camera(vis, lo, hi, front)
    _draw_floor(vis, lo, hi)
    radius = max(_PATH_RADIUS * size, 0.0015)
    # the desired tube is the wider: where the robot tracks it, it edges the actual one;
    # back faces only: a tube looks the same (unlit), and what runs inside it shows through
    for name, points, rgb, width in (("desired", desired, DESIRED_PATH_RGB, _DESIRED_WIDTH),
                                     ("actual", actual, ACTUAL_PATH_RGB, 1.0)):
        if points is not None:
            vertices, faces = _tube(points[path_indices(points, _PATH_TOLERANCE * size)],
                                    width * radius)
            vis[f"{PATHS_ROOT}/{name}"].set_object(
                _kit().IndexedMesh(vertices, faces),
                _kit().mg.MeshBasicMaterial(color=hex_colour(rgb), side=_BACK))
    ghosts = [p for p in parts if p.moving] if q_ghost is not None else []
    return _Motion(frame=frame, parts=parts, ghosts=ghosts, margin=GHOST_OUTLINE * size,
                   size=size)


@dataclass(frozen=True)
class PayloadBody:
    """A payload as a replay draws it: a sphere about ``com`` [m] (x, y, z in ``frame``) of
    ``radius`` [m] (0, a point mass: a marker of 2 % of the motion's size), shown at the
    samples where ``mass`` [kg, one entry per sample] is positive."""

    frame: str
    com: tuple[float, float, float]
    radius: float
    mass: np.ndarray


def _draw_payload(vis: Any, anim: Any, robot: Robot, q: np.ndarray, frames: np.ndarray,
                  times: np.ndarray, body: PayloadBody, size: float) -> None:
    """The payload's sphere at ``/meshcat/payload``, moved with its frame and shown while
    held by ``anim`` (keyframes at ``times`` [frames] of the samples ``frames``)."""
    model = robot.model
    fid = robot.frame_id(body.frame, moving=True, what="payload frame", field="payload_frame")
    data = model.createData()
    held = np.asarray(body.mass, dtype=float)[np.asarray(frames, dtype=int)] > 0.0
    node = vis[PAYLOAD_ROOT]
    radius = body.radius if body.radius > 0.0 else _PAYLOAD_MARKER * size
    node.set_object(_kit().mg.Sphere(float(radius)), _phong(PAYLOAD_RGB, False))
    for k, (i, time) in enumerate(zip(frames, times, strict=True)):
        pin.framesForwardKinematics(model, data, q[int(i)])
        centre = data.oMf[fid].act(np.asarray(body.com, dtype=float))
        if k == 0:
            node["<object>"].set_property("position", [float(c) for c in centre])
            node["<object>"].set_property("visible", bool(held[0]))
        at = anim.at_frame(vis, float(time))[PAYLOAD_ROOT]
        at.set_transform(_kit().tf.translation_matrix(centre))
        at.set_property("visible", "boolean", bool(held[k]))


def replay_commands(robot: Robot, t: np.ndarray, q: np.ndarray, q_ghost: np.ndarray | None,
                    frames: np.ndarray, fps: float, frame: str | None = None,
                    payload: PayloadBody | None = None) -> list[dict[str, Any]]:
    """The meshcat commands of a replay page (lowered), the animation last.

    Both robots are one object at ``/meshcat/robots``: a group ``r<i>`` per part of the
    robot and ``g<i>`` per part of the ghost, sharing each geometry. The animation moves those
    groups: one keyframe per entry of ``frames`` (sample indices), at the frame grid of
    ``fps`` [1/s] except the last, which is at the last sample's time. A ``payload`` is a
    sphere at ``/meshcat/payload``, moved with its frame and shown only while held.
    """
    kit = _kit()
    recorder = _Recorder()
    vis = kit.Visualizer(window=recorder)
    motion = _draw_statics(vis, robot, t, q, q_ghost, frame)
    times = np.arange(len(frames), dtype=float)
    if len(frames) > 1:
        times[-1] = max((t[int(frames[-1])] - t[int(frames[0])]) * fps, times[-2])
    data = (robot.model.createData(), _visuals(robot).createData())
    anim = kit.animation.Animation(default_framerate=fps)
    clip = anim.at_frame(vis[REPLAY_ROOT], 0).get_clip()
    groups = []
    for prefix, configurations, parts in (("r", q, motion.parts), ("g", q_ghost, motion.ghosts)):
        if configurations is None or not parts:
            continue
        poses = np.array([_placements(robot, parts, configurations[int(i)], data)
                          for i in frames])
        for k, part in enumerate(parts):
            name = f"{prefix}{part.index}"
            meshes = (_robot_meshes(part) if prefix == "r"
                      else _ghost_meshes(part, motion.margin))
            groups.append(kit.Group(meshes, name=name, matrix=_scaled(poses[0, k], part)))
            for prop, kind, values in (
                    ("position", "vector3", [kit.animation.js_position(m) for m in poses[:, k]]),
                    ("quaternion", "quaternion",
                     [kit.animation.js_quaternion(m) for m in poses[:, k]])):
                clip.tracks[f"{name}.{prop}"] = kit.ChildTrack(
                    f"{name}.{prop}", kind, [float(x) for x in times],
                    [[float(x) for x in v] for v in values])
    vis[REPLAY_ROOT].set_object(kit.Group(groups, name=REPLAY_ROOT))
    if payload is not None:
        _draw_payload(vis, anim, robot, q, frames, times, payload, motion.size)
    vis.set_animation(anim, play=True, repetitions=1)
    return recorder.commands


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
    row, pad, swatch = int(font_size * 1.55), int(font_size * 0.6), int(2.6 * font_size)
    measure = ImageDraw.Draw(Image.new("RGBA", (1, 1)))

    def text_font(kind: str) -> Any:
        return bold if kind in ("title", "clock") else font

    widths = [int(measure.textlength(text, font=text_font(kind)))
              + (swatch if kind in ("line", "ghost") else 0) for kind, text, _ in lines]
    width = max(width, max(widths, default=0) + 2 * pad)
    width += width % 2
    image = Image.new("RGBA", (width, 2 * pad + row * len(lines)), (255, 255, 255, 215))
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
    return buffer.getvalue(), image.width, image.height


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
    ``/meshcat/ghost/visuals/<geometry name>``; the caption, legend and clock are PNG images
    on planes that are children of the camera (``HUD_ROOT``), each node's ``text`` property
    holding its text, for a program reading the scene.
    """

    def __init__(self, vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
                 q_ghost: np.ndarray | None, frame: str | None = None,
                 caption: str | None = None) -> None:
        kit = _kit()
        self.vis, self.robot = vis, robot
        self.t, self.q, self.q_ghost = t, q, q_ghost
        for name in (ROBOT_ROOT, GHOST_ROOT, REPLAY_ROOT, PATHS_ROOT, FLOOR_ROOT, PAYLOAD_ROOT,
                     HUD_ROOT):
            vis[name].delete()
        motion = _draw_statics(vis, robot, t, q, q_ghost, frame)
        self.parts, self.ghosts = motion.parts, motion.ghosts
        self._data = (robot.model.createData(), _visuals(robot).createData())
        self.robot_nodes = [vis[f"{ROBOT_ROOT}/visuals/{p.name}"] for p in self.parts]
        self.ghost_nodes = [vis[f"{GHOST_ROOT}/visuals/{p.name}"] for p in self.ghosts]
        for node, part in zip(self.robot_nodes, self.parts, strict=True):
            node.set_object(kit.Group(_robot_meshes(part)))
        for node, part in zip(self.ghost_nodes, self.ghosts, strict=True):
            node.set_object(kit.Group(_ghost_meshes(part, motion.margin)))
        title = caption if caption is not None else caption_text(robot.name)
        half = np.tan(_FOV / 2.0) * _HUD_DISTANCE  # half the view's height, in HUD units
        png, w, h = _hud_image([("title", title, None)], 17)
        self._panel("caption", png, w, h, half - (h / 2 + 10) * _HUD_PX, title)
        self._clock_y = half - (h + 10 + 22) * _HUD_PX
        legend = legend_entries(motion.frame, q_ghost is not None)
        png, w, h = _hud_image(legend, 15)
        self._panel("legend", png, w, h, -half + (h / 2 + 10) * _HUD_PX,
                    "\n".join(text for _, text, _ in legend))
        self._clock = ""
        self.display(0)

    def _panel(self, name: str, png: bytes, width: int, height: int, y: float,
               text: str) -> None:
        """A camera-facing plane showing ``png`` at about one pixel per pixel, centred at
        height ``y`` (HUD units, from the middle of the view), drawn over the scene."""
        mg = _kit().mg
        texture = mg.ImageTexture(mg.PngImage(png), minFilter=1006, magFilter=1006)  # linear
        material = mg.MeshBasicMaterial(map=texture, transparent=True, depthTest=False,
                                        depthWrite=False)
        node = self.vis[f"{HUD_ROOT}/{name}"]
        node.set_object(_kit().pinviz.Plane(width * _HUD_PX, height * _HUD_PX), material)
        node.set_transform(_kit().tf.translation_matrix((0.0, y, -_HUD_DISTANCE)))
        node.set_property("text", text)

    def display(self, i: int) -> None:
        """Place the robot (and the ghost) at sample ``i`` and show its time."""
        for nodes, parts, q in ((self.robot_nodes, self.parts, self.q),
                                (self.ghost_nodes, self.ghosts, self.q_ghost)):
            if q is not None and parts:
                for node, part, matrix in zip(nodes, parts,
                                              _placements(self.robot, parts, q[i], self._data),
                                              strict=True):
                    node.set_transform(_scaled(matrix, part))
        text = f"t = {self.t[i]:.2f} s"
        if text != self._clock:
            png, w, h = _hud_image([("clock", text, None)], 20, width=150)
            self._panel("clock", png, w, h, self._clock_y, text)
            self._clock = text
