"""meshcat for the views: three added classes, a recording window (docs/viewer.md#the-scene)."""

from __future__ import annotations

import functools
import types
import uuid as uuidlib
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from sfc_pin.viz.meshcat_server import meshcat_modules

__all__ = ["BACK", "FRONT", "Recorder", "hex_colour", "kit", "phong"]

FRONT, BACK = 0, 1  # three.js's sides of a face


@functools.cache
def kit() -> Any:
    """meshcat, Pinocchio's meshcat visualizer and the three added classes, made on first use."""
    mods = meshcat_modules()  # MissingDependencyError without them
    import meshcat.animation as animation
    import meshcat.geometry as mg
    import meshcat.transformations as tf
    from pinocchio.visualize import meshcat_visualizer as pinviz

    class IndexedMesh(mg.TriangularMeshGeometry):
        """meshcat's triangle mesh, its indices 16-bit where they fit (meshcat: 32-bit)."""

        def lower(self, object_data: Any) -> dict[str, Any]:
            data: dict[str, Any] = super().lower(object_data)
            if len(self.vertices) <= 65535:
                data["data"]["index"] = {
                    "itemSize": 1, "type": "Uint16Array", "normalized": False,
                    "array": mods.umsgpack.Ext(0x14, self.faces.astype(np.uint16).tobytes())}
            return data

    class Group(mg.Object):
        """Meshes as one object: ``children``, groups or (geometry, material, matrix, order)."""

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
        """An animation track of a named child of the animated object (``r3.position``)."""

        def lower(self) -> dict[str, Any]:
            return {**super().lower(), "name": self.name}

    return types.SimpleNamespace(mg=mg, animation=animation, pinviz=pinviz, tf=tf,
                                 Visualizer=mods.meshcat.Visualizer, IndexedMesh=IndexedMesh,
                                 Group=Group, ChildTrack=ChildTrack)


class Recorder:
    """A meshcat window keeping the commands sent to it (docs/viewer.md#the-replay-page)."""

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []
        self._ids: dict[str, str] = {}

    def send(self, command: Any) -> None:
        lowered = command.lower()
        self._renamed(lowered, number=True)  # all numbered first: a reference may come first
        self.commands.append(self._renamed(lowered))

    def _renamed(self, data: Any, number: bool = False) -> Any:
        """``data`` with every uuid replaced by its number; with ``number``, each uuid it
        names (a ``uuid`` entry) given the next number first, unless it has one."""
        if isinstance(data, dict):
            own = data.get("uuid")
            if number and isinstance(own, str) and own not in self._ids:
                self._ids[own] = str(uuidlib.UUID(int=len(self._ids) + 1))
            return {key: self._renamed(value, number) for key, value in data.items()}
        if isinstance(data, list):
            return [self._renamed(value, number) for value in data]
        if isinstance(data, str):
            return self._ids.get(data, data)
        return data


def hex_colour(rgb: npt.ArrayLike) -> int:
    """An RGB triple (or the RGB of an RGBA) in [0, 1] as three.js's integer colour."""
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0))
               for c in np.asarray(rgb, dtype=float).reshape(-1)[:3])
    return (r << 16) | (g << 8) | b


def phong(rgba: Sequence[float], flat: bool, **extra: Any) -> Any:
    """meshcat's Phong material of ``rgba``; ``flat`` shades a mesh sent without normals."""
    opacity = float(rgba[3]) if len(rgba) > 3 else 1.0
    return kit().mg.MeshPhongMaterial(color=hex_colour(rgba), opacity=opacity,
                                      specular=0x202020, shininess=30.0, flatShading=flat, **extra)
