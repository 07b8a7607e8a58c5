"""Show a robot's motion in meshcat: live in a browser, or as a self-contained HTML replay.

The robot is drawn with Pinocchio's ``MeshcatVisualizer`` under the scene node
``/meshcat/robot``; a desired motion, when given, is drawn as a translucent green "ghost" copy
under ``/meshcat/ghost``. This is the only module that imports meshcat (the ``viz`` extra).

A meshcat server is a separate process. :func:`start_meshcat` returns a :class:`MeshcatServer`
that stops it on ``close()`` or at the end of a ``with`` block, and at interpreter exit or on
SIGTERM / SIGHUP for servers still running.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import functools
import io
import itertools
import os
import re
import secrets
import signal
import subprocess
import threading
import time
import types
import weakref
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .errors import MissingDependencyError, SettingsError
from .robot import Robot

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
LIVE_FPS = 30.0
"""Frame rate of :func:`show_motion` [1/s]."""
STOP_TIMEOUT = 5.0
"""How long a server may take to exit after SIGTERM before it is killed [s]."""

_FOV = np.deg2rad(75.0)  # vertical field of view of meshcat's default camera [rad]
_FILL = 0.95  # fraction of the half field of view the motion's bounding box may fill
_AZIMUTH = np.deg2rad(30.0)  # camera azimuth away from the view axis [rad]
_ELEVATION = np.deg2rad(18.0)  # camera elevation above the horizontal [rad]
_BOX_SAMPLES = 60  # configurations sampled to bound the motion


def _meshcat() -> types.SimpleNamespace:
    """The meshcat modules and Pinocchio's visualizer; MissingDependencyError when absent."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.commands
        import meshcat.geometry
        import umsgpack
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise MissingDependencyError("meshcat", extra="viz") from exc
    return types.SimpleNamespace(meshcat=meshcat, animation=meshcat.animation,
                                 commands=meshcat.commands, geometry=meshcat.geometry,
                                 umsgpack=umsgpack, Visualizer=MeshcatVisualizer)


# ----------------------------------------------------------------------------- server


_SERVERS: weakref.WeakSet[MeshcatServer] = weakref.WeakSet()
_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))
_lock = threading.RLock()  # re-entrant: __del__ or a signal may close a server inside
_atexit_registered = False


def _stop_process(proc: subprocess.Popen[bytes] | None, timeout: float = STOP_TIMEOUT) -> None:
    """Terminate ``proc`` and wait for it; kill it if it does not exit within ``timeout`` [s]."""
    if proc is None:
        return
    try:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    except BaseException:
        proc.kill()
        proc.wait()
        raise
    finally:
        for pipe in (proc.stdin, proc.stdout, proc.stderr):
            if pipe is not None:
                with contextlib.suppress(OSError):
                    pipe.close()


def _stop_all_servers() -> None:
    """Stop every server still running."""
    for server in list(_SERVERS):
        server.close()


def _on_signal(signum: int, frame: types.FrameType | None) -> None:
    """Stop the servers, then die of the signal as the default action would."""
    _stop_all_servers()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _watch_exit() -> None:
    """Stop servers at interpreter exit and on SIGTERM / SIGHUP (when left at the default)."""
    global _atexit_registered
    if not _atexit_registered:
        atexit.register(_stop_all_servers)
        _atexit_registered = True
    if threading.current_thread() is not threading.main_thread():
        return
    for sig in _SIGNALS:
        if signal.getsignal(sig) == signal.SIG_DFL:
            signal.signal(sig, _on_signal)


def _unwatch_signals() -> None:
    """Restore the default signal actions once no server is left."""
    if _SERVERS or threading.current_thread() is not threading.main_thread():
        return
    for sig in _SIGNALS:
        if signal.getsignal(sig) is _on_signal:
            signal.signal(sig, signal.SIG_DFL)


class MeshcatServer:
    """A running meshcat server and a client connected to it; a context manager.

    Attributes:
        vis: The ``meshcat.Visualizer`` client, rooted at ``/meshcat``.
    """

    def __init__(self, vis: Any) -> None:
        self.vis = vis
        self._closed = False

    @property
    def url(self) -> str:
        """Address of the viewer page (open it in a browser)."""
        return str(self.vis.url())

    @property
    def proc(self) -> subprocess.Popen[bytes] | None:
        """The server process."""
        return getattr(self.vis.window, "server_proc", None)

    @property
    def pid(self) -> int | None:
        """Process id of the server."""
        return None if self.proc is None else self.proc.pid

    @property
    def closed(self) -> bool:
        """Whether :meth:`close` has run."""
        return self._closed

    def close(self) -> None:
        """Stop the server process (terminate, then kill after ``STOP_TIMEOUT``); idempotent."""
        if self._closed:
            return
        self._closed = True
        try:
            with contextlib.suppress(Exception):
                self.vis.window.zmq_socket.close(linger=0)
            _stop_process(self.proc, STOP_TIMEOUT)
        finally:
            with _lock:
                _SERVERS.discard(self)
                _unwatch_signals()

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    def __repr__(self) -> str:
        state = "closed" if self._closed else self.url
        return f"MeshcatServer({state}, pid={self.pid})"


def start_meshcat() -> MeshcatServer:
    """Start a meshcat server on free ports and connect a client to it.

    Use it as a context manager, or call ``close()``: the server is a separate process.
    """
    mods = _meshcat()
    output = io.StringIO()
    try:
        with contextlib.redirect_stdout(output):
            vis = mods.meshcat.Visualizer()
    except RuntimeError as exc:
        raise RuntimeError(f"{exc}\n{output.getvalue()}".strip()) from exc
    server = MeshcatServer(vis)
    with _lock:
        _SERVERS.add(server)
        _watch_exit()
    return server


# ----------------------------------------------------------------------------- scene


@functools.cache
def _ghost_visualizer_class() -> type:
    """Pinocchio's visualizer, drawing COLLADA meshes from their triangles.

    A COLLADA file keeps its own materials in meshcat, which would ignore the ghost's
    colour; the triangles Pinocchio loaded take the material it is given.
    """
    mods = _meshcat()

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
    return _meshcat().geometry.TriangularMeshGeometry(vertices, faces)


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


class _Scene:
    """The robot and its optional ghost, loaded into a meshcat scene."""

    def __init__(self, vis: Any, robot: Robot, ghost: bool) -> None:
        if robot.visual_model is None or robot.visual_model.ngeoms == 0:
            raise SettingsError(f"robot {robot.name!r} has no visual geometry to show")
        mods = _meshcat()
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


# ----------------------------------------------------------------------------- motion


def _motion(robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
            q_ghost: npt.ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Checked copies of the times [s] and configurations (T, nq)."""
    ta = np.array(t, dtype=float)
    if ta.ndim != 1 or ta.size == 0:
        raise SettingsError(f"t must be a non-empty 1-D array of times [s]; got shape "
                            f"{ta.shape}")
    if not np.all(np.isfinite(ta)) or np.any(np.diff(ta) < 0.0):
        raise SettingsError("t must be finite and non-decreasing")

    def configurations(name: str, value: npt.ArrayLike) -> np.ndarray:
        arr = np.array(value, dtype=float)
        if arr.shape != (ta.size, robot.nq):
            raise SettingsError(f"{name} must have shape ({ta.size}, {robot.nq}), one "
                                f"configuration per time; got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise SettingsError(f"{name} holds non-finite values")
        return arr

    qa = configurations("q", q)
    qg = None if q_ghost is None else configurations("q_ghost", q_ghost)
    return ta, qa, qg


def _frame_samples(t: np.ndarray, fps: float) -> np.ndarray:
    """Index of the sample shown at each frame of a replay at ``fps`` [1/s]."""
    duration = float(t[-1] - t[0])
    n = int(np.floor(duration * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) / fps
    idx = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 1)
    if idx[-1] != t.size - 1 and t[-1] > times[-1]:
        idx = np.append(idx, t.size - 1)
    return idx


def _at(q: np.ndarray, q_ghost: np.ndarray | None, i: int) -> tuple[np.ndarray, ...]:
    return (q[i],) if q_ghost is None else (q[i], q_ghost[i])


def _prepare(vis: Any, robot: Robot, t: np.ndarray, q: np.ndarray,
             q_ghost: np.ndarray | None) -> _Scene:
    """Load the robot (and ghost) into ``vis``, frame the camera, show the first sample."""
    scene = _Scene(vis, robot, ghost=q_ghost is not None)
    picks = np.unique(np.linspace(0, t.size - 1, min(t.size, _BOX_SAMPLES)).astype(int))
    lo, hi = scene.bounds([_at(q, q_ghost, int(i)) for i in picks])
    _frame_camera(vis, lo, hi, scene.front(q[0]))
    scene.display(_at(q, q_ghost, 0))
    return scene


def show_motion(server: MeshcatServer, robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
                q_ghost: npt.ArrayLike | None = None, speed: float = 1.0) -> int:
    """Play a motion live in ``server``'s scene at ``speed`` times real time.

    The robot (and ghost) replace those a previous call loaded; the camera is aimed at the
    whole motion. Open ``server.url`` in a browser to watch.

    Args:
        server: A running server from :func:`start_meshcat`.
        robot: The robot to draw.
        t: Sample times [s], shape (T,), non-decreasing.
        q: Configurations, shape (T, nq).
        q_ghost: Desired configurations drawn as a translucent ghost, shape (T, nq).
        speed: Playback rate (1 is real time, 2 twice as fast).

    Returns:
        The number of frames shown (about ``LIVE_FPS`` per second of wall-clock time).
    """
    if not isinstance(server, MeshcatServer) or server.closed:
        raise SettingsError(f"server must be a running MeshcatServer; got {server!r}")
    if not (np.isfinite(speed) and speed > 0.0):
        raise SettingsError(f"speed must be a positive number; got {speed!r}")
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    scene = _prepare(server.vis, robot, ta, qa, qg)
    period = 1.0 / LIVE_FPS
    start = time.perf_counter()
    frames, tick = 1, 0
    while True:
        elapsed = time.perf_counter() - start
        now = ta[0] + elapsed * speed
        last = now >= ta[-1]
        i = ta.size - 1 if last else int(np.searchsorted(ta, now, side="right") - 1)
        scene.display(_at(qa, qg, max(i, 0)))
        frames += 1
        if last:
            return frames
        tick = max(tick + 1, int(elapsed / period) + 1)
        delay = start + tick * period - time.perf_counter()
        if delay > 0.0:
            time.sleep(delay)


def replay_html(robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
                q_ghost: npt.ArrayLike | None = None, fps: float = 30.0) -> str:
    """A self-contained HTML page replaying a motion (offline, no network needed).

    Args:
        robot: The robot to draw.
        t: Sample times [s], shape (T,), non-decreasing.
        q: Configurations, shape (T, nq).
        q_ghost: Desired configurations drawn as a translucent ghost, shape (T, nq).
        fps: Frame rate of the baked animation [1/s]; the page plays in real time.

    Returns:
        The page (about 1 MB for primitive shapes, 15-20 MB for a robot with meshes); it
        starts playing once its scene is loaded.
    """
    if not (np.isfinite(fps) and fps > 0.0):
        raise SettingsError(f"fps must be a positive number [1/s]; got {fps!r}")
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    mods = _meshcat()
    with start_meshcat() as server:
        scene = _prepare(server.vis, robot, ta, qa, qg)
        anim = mods.animation.Animation(default_framerate=fps)
        for frame, i in enumerate(_frame_samples(ta, fps)):
            scene.bake(anim, frame, _at(qa, qg, int(i)))
        command = mods.commands.SetAnimation(anim, play=True, repetitions=1)
        page = _ordered_page(str(server.vis.static_html()),
                                mods.umsgpack.packb(command.lower()))
        if page is None:
            server.vis.set_animation(anim, play=True, repetitions=1)
            page = str(server.vis.static_html())
        return page


_FETCH_BLOCK = re.compile(
    r'fetch\("(data:application/octet-binary;base64,[A-Za-z0-9+/=]*)"\)\s*'
    r"\.then\(res => res\.arrayBuffer\(\)\)\s*"
    r"\.then\(buffer => viewer\.handle_command_bytearray\(new Uint8Array\(buffer\)\)\);")

_LOADER = """
const sfcCommands = [
{urls}
];
Promise.all(sfcCommands.map(url => fetch(url).then(res => res.arrayBuffer())))
    .then(buffers => {{
        for (const buffer of buffers) {{
            try {{
                viewer.handle_command_bytearray(new Uint8Array(buffer));
            }} catch (error) {{
                console.error(error);
            }}
        }}
    }});
"""


def _ordered_page(page: str, last: bytes) -> str | None:
    """``page`` running its commands in their order once all are decoded, then ``last``.

    meshcat's static page runs each command as soon as its data is decoded, so a short
    command overtakes a large mesh: the animation could start, and end, before the meshes
    and their initial placements arrive. Returns None when the page has another layout.
    """
    blocks = list(_FETCH_BLOCK.finditer(page))
    if not blocks or any(page[a.end():b.start()].strip()
                         for a, b in itertools.pairwise(blocks)):
        return None
    urls = [m.group(1) for m in blocks]
    urls.append("data:application/octet-binary;base64," + base64.b64encode(last).decode())
    loader = _LOADER.format(urls=",\n".join(f'"{u}"' for u in urls))
    return page[:blocks[0].start()] + loader + page[blocks[-1].end():]


def write_replay_html(path: str | os.PathLike[str], robot: Robot, t: npt.ArrayLike,
                      q: npt.ArrayLike, q_ghost: npt.ArrayLike | None = None,
                      fps: float = 30.0) -> Path:
    """Write :func:`replay_html` to ``path`` atomically; a failure leaves no file.

    Returns:
        The path written.
    """
    target = Path(path)
    html = replay_html(robot, t, q, q_ghost, fps=fps)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "x", encoding="utf-8") as f:
            f.write(html)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return target
