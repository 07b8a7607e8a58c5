"""Show a motion in meshcat, live or as an HTML replay page (extra ``viz``; docs/viewer.md)."""

from __future__ import annotations

import base64
import functools
import html
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from sfc_pin import outputs
from sfc_pin.errors import OutputError, SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.viz import scene
from sfc_pin.viz.framing import BACKGROUND_RGB
from sfc_pin.viz.hud import HUD_ROOT, caption_text, legend_entries
from sfc_pin.viz.meshcat_kit import hex_colour
from sfc_pin.viz.meshcat_server import STOP_TIMEOUT, MeshcatServer, meshcat_modules, start_meshcat
from sfc_pin.viz.parts import GHOST_OUTLINE, GHOST_RGBA
from sfc_pin.viz.paths import (
    ACTUAL_PATH_RGB,
    DESIRED_PATH_RGB,
    PATHS_ROOT,
    path_indices,
    tip_positions,
)
from sfc_pin.viz.scene import GHOST_ROOT, PAYLOAD_ROOT, REPLAY_ROOT, ROBOT_ROOT, PayloadBody

__all__ = ["ACTUAL_PATH_RGB", "BACKGROUND_RGB", "DESIRED_PATH_RGB", "GHOST_OUTLINE", "GHOST_RGBA",
           "GHOST_ROOT", "HUD_ROOT", "LIVE_FPS", "PATHS_ROOT", "PAYLOAD_ROOT", "REPLAY_ROOT",
           "ROBOT_ROOT", "STOP_TIMEOUT", "MeshcatServer", "PayloadBody", "caption_text",
           "hex_colour", "path_indices", "replay_html", "show_motion", "start_meshcat",
           "tip_positions", "write_replay_html"]

LIVE_FPS = 30.0  #: frame rate of :func:`show_motion` [1/s]


def _motion(robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
            q_ghost: npt.ArrayLike | None) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Checked copies of the times [s] and configurations (T, nq)."""
    ta = np.array(t, dtype=float)
    if ta.ndim != 1 or ta.size == 0:
        raise SettingsError(f"t must be a non-empty 1-D array of times [s]; got shape "
                            f"{ta.shape}", field="t")
    if not np.all(np.isfinite(ta)) or np.any(np.diff(ta) < 0.0):
        raise SettingsError("t must be finite and non-decreasing", field="t")

    def configurations(name: str, value: npt.ArrayLike) -> np.ndarray:
        arr = np.array(value, dtype=float)
        if arr.shape != (ta.size, robot.nq):
            raise SettingsError(f"{name} must have shape ({ta.size}, {robot.nq}), one "
                                f"configuration per time; got {arr.shape}", field=name)
        if not np.all(np.isfinite(arr)):
            raise SettingsError(f"{name} holds non-finite values", field=name)
        return arr

    return ta, configurations("q", q), (None if q_ghost is None
                                        else configurations("q_ghost", q_ghost))


def _frame_samples(t: np.ndarray, fps: float) -> np.ndarray:
    """Index of the sample shown at each frame of a replay at ``fps`` [1/s]: the last at or
    before the frame's time (a rounding error late is on time), then the last sample."""
    n = int(np.floor(float(t[-1] - t[0]) * fps + 1e-9)) + 1
    times = t[0] + np.arange(n) / fps
    late = 1e-9 * max(1.0, abs(float(t[0])), abs(float(t[-1])))
    idx = np.clip(np.searchsorted(t, times + late, side="right") - 1, 0, t.size - 1)
    if idx[-1] != t.size - 1 and t[-1] > times[-1]:
        idx = np.append(idx, t.size - 1)
    return idx


def show_motion(server: MeshcatServer, robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
                q_ghost: npt.ArrayLike | None = None, speed: float = 1.0, *,
                frame: str | None = None, controller: str | None = None,
                payload: float | str | None = None) -> int:
    """Play a motion live in ``server``'s scene (at ``server.url``) at ``speed`` times real
    time: ``t`` sample times [s] (T,), non-decreasing; ``q``, ``q_ghost`` (the desired one)
    configurations (T, nq); ``frame`` whose paths are drawn (default the tip); ``controller``
    and ``payload`` [kg] (or ``T:KG,...``) for the caption. Returns the number of frames shown."""
    if not isinstance(server, MeshcatServer) or server.closed:
        raise SettingsError(f"server must be a running MeshcatServer; got {server!r}",
                            field="server", value=server)
    if not (np.isfinite(speed) and speed > 0.0):
        raise SettingsError(f"speed must be a positive number; got {speed!r}",
                            field="speed", value=speed)
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    live = scene.LiveScene(server.vis, robot, ta, qa, qg, frame=frame,
                      caption=caption_text(robot.name, controller, payload))
    period = 1.0 / LIVE_FPS
    start = time.perf_counter()
    frames, tick = 1, 0
    while True:
        elapsed = time.perf_counter() - start
        i = int(np.searchsorted(ta, ta[0] + elapsed * speed, side="right")) - 1
        live.display(i)
        frames += 1
        if i == ta.size - 1:
            return frames
        tick = max(tick + 1, int(elapsed / period) + 1)
        time.sleep(max(start + tick * period - time.perf_counter(), 0.0))


def replay_html(robot: Robot, t: npt.ArrayLike, q: npt.ArrayLike,
                q_ghost: npt.ArrayLike | None = None, fps: float = 30.0, *,
                frame: str | None = None, controller: str | None = None,
                payload: float | str | None = None, payload_body: PayloadBody | None = None) -> str:
    """A self-contained HTML page replaying what :func:`show_motion` shows (same arguments), a
    sample per frame at ``fps`` [1/s], ``payload_body`` drawn (or none); same input, same bytes."""
    if not (np.isfinite(fps) and fps > 0.0):
        raise SettingsError(f"fps must be a positive number [1/s]; got {fps!r}", field="fps",
                            value=fps)
    ta, qa, qg = _motion(robot, t, q, q_ghost)
    mods = meshcat_modules()
    frames = _frame_samples(ta, fps)
    if payload_body is not None and np.shape(payload_body.mass) != ta.shape:
        raise SettingsError(f"payload_body.mass must have one mass [kg] per sample, shape "
                            f"{ta.shape}; got {np.shape(payload_body.mass)}", field="payload_body")
    commands = scene.replay_commands(robot, ta, qa, qg, frames, fps, frame=frame,
                                     payload=payload_body)
    tip = robot.tip_frame if frame is None else frame
    caption = caption_text(robot.name, controller, payload)
    legend = "\n".join(
        f'<li><span class="sfc-swatch sfc-{kind}" style="--c: #{hex_colour(colour):06x}"></span>'
        f"{html.escape(text)}</li>" for kind, text, colour in legend_entries(tip, qg is not None))
    urls = ",\n".join(
        '"data:application/octet-binary;base64,'
        + base64.b64encode(mods.umsgpack.packb(c)).decode("ascii") + '"' for c in commands)
    return _PAGE.format(title=html.escape(f"{caption} - replay"), caption=html.escape(caption),
                        duration=f"{ta[-1] - ta[0]:.2f}", t0=repr(float(ta[0])),
                        start=f"{ta[0]:.2f}", legend=legend, viewer_js=_viewer_js(), commands=urls)


@functools.cache
def _viewer_js() -> str:
    """meshcat's viewer script, as its server serves it."""
    path = Path(meshcat_modules().meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        return path.read_text(encoding="utf-8").replace("</script", "<\\/script")
    except OSError as exc:
        raise OutputError(f"cannot read meshcat's viewer script {path}: {exc}",
                          field="html", value=str(path)) from exc


_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
.sfc-box {{ position: absolute; left: 12px; padding: 6px 12px; color: #1a1a1a;
  background: rgba(255, 255, 255, 0.82); border-radius: 6px; pointer-events: none;
  font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Helvetica, Arial, sans-serif;
  box-shadow: 0 1px 4px rgba(0, 0, 0, 0.15); }}
#sfc-top {{ top: 12px; }}
#sfc-bottom {{ bottom: 12px; }}
#sfc-caption {{ font-weight: 600; font-size: 16px; }}
#sfc-time {{ font: 600 18px/1.35 ui-monospace, "DejaVu Sans Mono", Menlo, monospace; }}
.sfc-dim {{ color: #666; }}
#sfc-legend {{ list-style: none; margin: 0; padding: 0; }}
.sfc-swatch {{ display: inline-block; width: 28px; margin-right: 8px; vertical-align: middle; }}
.sfc-line {{ height: 5px; border-radius: 2px; background: var(--c); }}
.sfc-ghost {{ height: 13px; border: 2px solid var(--c); box-sizing: border-box;
  background: color-mix(in srgb, var(--c) 45%, transparent); border-radius: 3px; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="sfc-top" class="sfc-box">
<div id="sfc-caption">{caption}</div>
<div id="sfc-clock"><span id="sfc-time">t = {start} s</span>
<span class="sfc-dim">of {duration} s</span></div>
</div>
<div id="sfc-bottom" class="sfc-box">
<ul id="sfc-legend">
{legend}
</ul>
</div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
const sfcCommands = [
{commands}
];
function sfcBytes(url) {{
    return Uint8Array.from(atob(url.slice(url.indexOf(",") + 1)), (c) => c.charCodeAt(0));
}}
for (const url of sfcCommands) {{
    try {{
        viewer.handle_command_bytearray(sfcBytes(url));
    }} catch (error) {{
        console.error(error);
    }}
}}
const sfcStart = {t0};
const sfcTime = document.getElementById("sfc-time");
function sfcTick() {{
    const animator = viewer.animator;
    const text = "t = " + (sfcStart + (animator ? animator.time : 0)).toFixed(2) + " s";
    if (sfcTime.textContent !== text) sfcTime.textContent = text;
    requestAnimationFrame(sfcTick);
}}
requestAnimationFrame(sfcTick);
</script>
</body>
</html>
"""


def write_replay_html(path: str | os.PathLike[str], *args: Any, **kwargs: Any) -> Path:
    """Write :func:`replay_html` of ``args`` and ``kwargs`` to ``path`` atomically; the path."""
    outputs.write_text(path, replay_html(*args, **kwargs))
    return Path(path)
