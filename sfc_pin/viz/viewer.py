"""Show a robot's motion in meshcat: live in a browser, or as a self-contained HTML replay.

The robot is drawn under the scene node ``/meshcat/robot``; a desired motion, when given, is
drawn as a translucent green "ghost" copy under ``/meshcat/ghost`` (:mod:`sfc_pin.viz.scene`).
meshcat (the ``viz`` extra) is imported only when a function of this module,
:mod:`sfc_pin.viz.scene` or :mod:`sfc_pin.viz.meshcat_server` runs.

A meshcat server is a separate process. :func:`start_meshcat` returns a :class:`MeshcatServer`
that stops it on ``close()`` or at the end of a ``with`` block, and at interpreter exit or on
SIGTERM / SIGHUP for servers still running (:mod:`sfc_pin.viz.meshcat_server`).

The constants of the server and the scene are importable from here; they are read by (and
set in) :mod:`sfc_pin.viz.meshcat_server` and :mod:`sfc_pin.viz.scene`.
"""

from __future__ import annotations

import base64
import contextlib
import itertools
import os
import re
import secrets
import time
from pathlib import Path

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import InputError, ViewerError
from sfc_pin.model.robot import Robot
from sfc_pin.viz.meshcat_server import STOP_TIMEOUT, MeshcatServer, meshcat_modules, start_meshcat
from sfc_pin.viz.scene import (
    BACKGROUND_RGB,
    GHOST_GROWTH,
    GHOST_RGBA,
    GHOST_ROOT,
    ROBOT_ROOT,
    configurations_at,
    prepare_scene,
)

__all__ = [
    "BACKGROUND_RGB",
    "GHOST_GROWTH",
    "GHOST_RGBA",
    "GHOST_ROOT",
    "LIVE_FPS",
    "ROBOT_ROOT",
    "STOP_TIMEOUT",
    "MeshcatServer",
    "replay_html",
    "show_motion",
    "start_meshcat",
    "write_replay_html",
]

LIVE_FPS = 30.0
"""Frame rate of :func:`show_motion` [1/s]."""



def _motion(robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
            q_ghost: npt.ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Checked copies of the times [s] and configurations (T, nq)."""
    ta = np.array(t, dtype=float)
    if ta.ndim != 1 or ta.size == 0:
        raise InputError(f"t must be a non-empty 1-D array of times [s]; got shape "
                         f"{ta.shape}", argument="t")
    if not np.all(np.isfinite(ta)) or np.any(np.diff(ta) < 0.0):
        raise InputError("t must be finite and non-decreasing", argument="t")

    def configurations(name: str, value: npt.ArrayLike) -> np.ndarray:
        arr = np.array(value, dtype=float)
        if arr.shape != (ta.size, robot.nq):
            raise InputError(f"{name} must have shape ({ta.size}, {robot.nq}), one "
                             f"configuration per time; got {arr.shape}", argument=name)
        if not np.all(np.isfinite(arr)):
            raise InputError(f"{name} holds non-finite values", argument=name)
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
        raise ViewerError(f"server must be a running MeshcatServer; got {server!r}")
    if not (np.isfinite(speed) and speed > 0.0):
        raise InputError(f"speed must be a positive number; got {speed!r}",
                         argument="speed", value=speed)
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    scene = prepare_scene(server.vis, robot, ta, qa, qg)
    period = 1.0 / LIVE_FPS
    start = time.perf_counter()
    frames, tick = 1, 0
    while True:
        elapsed = time.perf_counter() - start
        now = ta[0] + elapsed * speed
        last = now >= ta[-1]
        i = ta.size - 1 if last else int(np.searchsorted(ta, now, side="right") - 1)
        scene.display(configurations_at(qa, qg, max(i, 0)))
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
        raise InputError(f"fps must be a positive number [1/s]; got {fps!r}", argument="fps",
                         value=fps)
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    mods = meshcat_modules()
    with start_meshcat() as server:
        scene = prepare_scene(server.vis, robot, ta, qa, qg)
        anim = mods.animation.Animation(default_framerate=fps)
        for frame, i in enumerate(_frame_samples(ta, fps)):
            scene.bake(anim, frame, configurations_at(qa, qg, int(i)))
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
