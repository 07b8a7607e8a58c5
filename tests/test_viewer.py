"""The meshcat viewer: server lifetime, the live view and the self-contained replay page.

Every test that starts a server stops it, and checks that its process is gone.
"""

from __future__ import annotations

import base64
import functools
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import errors

from .conftest import require

umsgpack = require("umsgpack")
require("meshcat")
viewer = require("sfc_pin.viz.viewer")

PACKAGE_ROOT = Path(sfc_pin.__file__).parent.parent
PANDA_FINGERS = ["panda_finger_joint1", "panda_finger_joint2"]
_DATA = re.compile(r'"data:application/octet-binary;base64,([A-Za-z0-9+/=]*)"')


# ----------------------------------------------------------------------------- helpers


def scene_commands(html: str) -> list[dict[str, Any]]:
    """The meshcat commands a static page replays, decoded from its embedded msgpack."""
    return [umsgpack.unpackb(base64.b64decode(b64)) for b64 in _DATA.findall(html)]


def without(html: str, *prefixes: str) -> str:
    """The page with every object whose path starts with one of ``prefixes`` deleted
    (default: all under ``/meshcat``: robots, paths and floor)."""
    prefixes = prefixes or ("/meshcat/",)

    def blank(match: re.Match[str]) -> str:
        cmd = umsgpack.unpackb(base64.b64decode(match.group(1)))
        if cmd.get("type") != "set_object" or not cmd["path"].startswith(prefixes):
            return match.group(0)
        delete = umsgpack.packb({"type": "delete", "path": cmd["path"]})
        return match.group(0).replace(match.group(1), base64.b64encode(delete).decode())
    return _DATA.sub(blank, html)


def without_robots(html: str) -> str:
    """The page with the robot and its ghost deleted (paths and floor kept)."""
    return without(html, f"/meshcat/{viewer.REPLAY_ROOT}")


def typed(ext: Any, dtype: Any) -> np.ndarray:
    """The numbers of a binary array a command holds (a msgpack extension)."""
    return np.frombuffer(ext.data, dtype=dtype)


def animation_tracks(commands: list[dict[str, Any]]) -> dict[str, dict[str, tuple[Any, ...]]]:
    """The one animation's clips by path, each its tracks by name as (times [frames],
    values), the animation last of the commands."""
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim
    return {clip["path"]: {tr["name"]: (np.array([k["time"] for k in tr["keys"]], dtype=float),
                                        [k["value"] for k in tr["keys"]])
                           for tr in clip["clip"]["tracks"]}
            for clip in anim["animations"]}


def replay_parts(commands: list[dict[str, Any]]) -> tuple[Any, ...]:
    """The replay object's robot and ghost groups by name, its geometries and materials by
    uuid, the tracks of its clip by name, and that clip."""
    (obj,) = [c["object"] for c in commands
              if c["type"] == "set_object" and c["path"] == f"/meshcat/{viewer.REPLAY_ROOT}"]
    groups = {g["name"]: g for g in obj["object"]["children"]}
    geometries = {g["uuid"]: g for g in obj["geometries"]}
    materials = {m["uuid"]: m for m in obj["materials"]}
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    (clip,) = [c for c in anim["animations"] if c["path"] == f"/meshcat/{viewer.REPLAY_ROOT}"]
    return groups, geometries, materials, animation_tracks(commands)[clip["path"]], clip


def tube_centres(obj: dict[str, Any], sides: int = 6) -> np.ndarray:
    """The centre of each ring of a path's tube: the polyline it follows [m]."""
    rings = typed(obj["geometries"][0]["data"]["attributes"]["position"]["array"], np.float32)
    return rings.reshape(-1, sides, 3).astype(float).mean(axis=1)


def tip_fk(robot: sfc_pin.Robot, q: np.ndarray, frame: str) -> np.ndarray:
    """World position of ``frame`` at each row of ``q``, computed independently."""
    model = robot.model
    data = model.createData()
    fid = model.getFrameId(frame)
    out = []
    for qk in q:
        pin.framesForwardKinematics(model, data, qk)
        out.append(np.array(data.oMf[fid].translation))
    return np.array(out)


def polyline_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance [m] from each point to the polyline through ``vertices``."""
    a, b = vertices[:-1], vertices[1:]
    seg = b - a
    rel = points[:, None, :] - a[None, :, :]
    s = np.clip((rel * seg).sum(-1) / np.maximum((seg * seg).sum(-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(rel - s[..., None] * seg, axis=-1).min(axis=1)


@functools.cache
def panda_with_meshes() -> sfc_pin.Robot:
    """The Panda with its meshes, fingers locked, loaded once (a Robot cannot be changed)."""
    return sfc_pin.load_robot("panda", lock_joints=PANDA_FINGERS)


def panda_run(duration: float = 10.0, dt: float = 1e-3) -> tuple[Any, ...]:
    """The Panda (fingers locked) and a Panda-like run: times, actual and desired motion."""
    panda = panda_with_meshes()
    t = np.arange(0.0, duration + 0.5 * dt, dt)
    s = np.sin(2 * np.pi * t / duration)[:, None]
    q_d = panda.neutral() + s * np.array([0.8, -0.3, 0.4, -0.6, 0.5, 0.7, 0.6])
    q = q_d - 0.05 * np.exp(-t)[:, None] * np.ones(panda.nq)
    return panda, t, q, q_d


def objects(commands: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """The last ``set_object`` per path."""
    return {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}


def last_transforms(commands: list[dict[str, Any]]) -> dict[str, np.ndarray]:
    """The last ``set_transform`` per path, as 4x4 matrices."""
    return {c["path"]: np.array(c["matrix"], dtype=float).reshape(4, 4).T
            for c in commands if c["type"] == "set_transform"}


def material(obj: dict[str, Any]) -> dict[str, Any]:
    """The material of a lowered meshcat object."""
    return obj["materials"][0]


def process_gone(pid: int) -> bool:
    """Whether no process has id ``pid`` any more."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def arm_motion(duration: float = 1.0, n: int = 1001) -> tuple[np.ndarray, ...]:
    """Times [s], a lagging actual motion and the desired motion [rad] of the arm."""
    t = np.linspace(0.0, duration, n)
    q_d = np.sin(np.pi * t / (2 * duration))[:, None] * np.array([0.9, 0.8])
    q = q_d - (1.0 - np.exp(-3.0 * t))[:, None] * np.array([0.35, 0.5])
    return t, q, q_d


def placement(robot: sfc_pin.Robot, q: np.ndarray, name: str) -> pin.SE3:
    """World placement of visual geometry ``name`` at ``q``, computed independently."""
    model, geoms = robot.model, robot.visual_model
    data, gdata = model.createData(), geoms.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, geoms, gdata)
    return gdata.oMg[geoms.getGeometryId(name)]


@pytest.fixture
def server():
    """A running meshcat server, stopped after the test (its process must then be gone)."""
    srv = viewer.start_meshcat()
    pid = srv.pid
    yield srv
    srv.close()
    assert srv.proc.poll() is not None and process_gone(pid)


# ----------------------------------------------------------------------------- server


@pytest.mark.slow  # meshcat servers are processes
def test_server_serves_its_page_then_stops(server):
    """A started server answers on its URL; close() ends the process and frees the port."""
    assert server.url.startswith("http://127.0.0.1:")
    with urllib.request.urlopen(server.url, timeout=10) as reply:
        assert reply.status == 200 and b"meshcat" in reply.read().lower()
    proc, pid = server.proc, server.pid
    assert proc.poll() is None and not process_gone(pid)
    server.close()
    assert proc.poll() is not None
    assert process_gone(pid)
    with pytest.raises(OSError):
        urllib.request.urlopen(server.url, timeout=5)
    server.close()  # idempotent
    assert server.closed


@pytest.mark.slow
def test_two_servers_get_different_ports():
    """Servers started together do not collide; each with block stops its own."""
    with viewer.start_meshcat() as a, viewer.start_meshcat() as b:
        assert a.url != b.url
        pids = (a.pid, b.pid)
    assert all(process_gone(pid) for pid in pids)


@pytest.mark.slow
@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_exception_inside_the_context_still_stops_the_server(error):
    """An exception (or Ctrl-C) raised inside ``with start_meshcat()`` stops the server."""
    with pytest.raises(error), viewer.start_meshcat() as srv:
        proc = srv.proc
        raise error("boom")
    assert proc.poll() is not None and process_gone(proc.pid)


@pytest.mark.slow
def test_unresponsive_server_is_killed(monkeypatch):
    """A server that does not exit on SIGTERM within STOP_TIMEOUT is killed."""
    from sfc_pin.viz import meshcat_server

    monkeypatch.setattr(meshcat_server, "STOP_TIMEOUT", 0.5)
    srv = viewer.start_meshcat()
    proc = srv.proc
    os.kill(proc.pid, signal.SIGSTOP)  # a stopped process leaves SIGTERM pending
    _, status = os.waitpid(proc.pid, os.WUNTRACED)
    assert os.WIFSTOPPED(status)
    start = time.monotonic()
    srv.close()
    assert proc.returncode == -signal.SIGKILL
    assert time.monotonic() - start < 5.0
    assert process_gone(proc.pid)


_PROGRAM = textwrap.dedent("""
    import signal, sys, time
    from sfc_pin.viz import viewer
    for sig in (signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    srv = viewer.start_meshcat()
    print(srv.pid, flush=True)
    if sys.argv[1] == "wait":
        # short sleeps: a signal the kernel hands to another thread (numpy's, zmq's) is run
        # by Python in the main thread at its next bytecode, not inside one long C call
        for _ in range(1200):
            time.sleep(0.05)
""")


@pytest.mark.slow
@pytest.mark.parametrize("ending", ["exit", "sigterm", "sighup"])
def test_no_server_outlives_its_program(ending):
    """A program that never closes its server, or is killed by SIGTERM / SIGHUP, stops it."""
    env = {**os.environ, "PYTHONPATH": str(PACKAGE_ROOT)}
    prog = subprocess.Popen([sys.executable, "-c", _PROGRAM,
                             "exit" if ending == "exit" else "wait"],
                            stdout=subprocess.PIPE, env=env, cwd=PACKAGE_ROOT, text=True)
    try:
        pid = int(prog.stdout.readline())
        if ending != "exit":
            prog.send_signal(signal.SIGTERM if ending == "sigterm" else signal.SIGHUP)
        returncode = prog.wait(timeout=30)
    finally:
        if prog.poll() is None:
            prog.kill()
            prog.wait()
        prog.stdout.close()
    expected = {"exit": 0, "sigterm": -signal.SIGTERM, "sighup": -signal.SIGHUP}[ending]
    assert returncode == expected
    deadline = time.monotonic() + 30.0  # a bound on a loaded machine, not a timing
    while not process_gone(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    if not process_gone(pid):
        os.kill(pid, signal.SIGKILL)
        pytest.fail(f"meshcat server {pid} outlived its program")


def test_importing_the_package_does_not_import_meshcat():
    """meshcat is imported only when a viewer function runs (``import sfc_pin`` stays light)."""
    code = "import sys, sfc_pin, sfc_pin.viz.viewer; print('meshcat' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(PACKAGE_ROOT)}, check=True)
    assert out.stdout.strip() == "False"


def test_missing_meshcat_names_the_extra(monkeypatch, arm):
    """Without meshcat, the viewer raises MissingDependencyError naming the ``viz`` extra."""
    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(errors.MissingDependencyError, match=r"sfc_pin\[viz\]"):
        viewer.start_meshcat()
    with pytest.raises(ImportError, match="meshcat"):
        viewer.replay_html(arm, *arm_motion()[:2])


# ----------------------------------------------------------------------------- live view


@pytest.mark.slow
def test_show_motion_draws_robot_ghost_paths_floor_and_panel(server, arm):
    """show_motion loads both robots (the ghost translucent green, the robot in the URDF
    colours), the two paths, the floor and the panel on the camera, and leaves the robots at
    the last sample with the clock showing its time; fast playback shows only the frames its
    short wall time holds (2 s at speed 40 is 0.05 s: a few LIVE_FPS ticks)."""
    t, q, q_d = arm_motion(duration=2.0)
    frames = viewer.show_motion(server, arm, t, q, q_d, speed=40.0,
                                controller="sectorial fuzzy", payload=1.5)
    assert 2 <= frames <= 2.0 / 40.0 * viewer.LIVE_FPS + 3  # + the scene's first pose
    commands = scene_commands(server.vis.static_html())
    objs = objects(commands)
    names = [g.name for g in arm.visual_model.geometryObjects]
    moving = [g.name for g in arm.visual_model.geometryObjects if g.parentJoint != 0]
    for name in names:
        assert f"/meshcat/robot/visuals/{name}" in objs
    for name in moving:
        assert f"/meshcat/ghost/visuals/{name}" in objs
    assert not any(p.startswith("/meshcat/ghost/visuals/base") for p in objs)
    blue = material(objs["/meshcat/robot/visuals/link1_0"])
    assert blue["color"] == int(0.15 * 255) * 65536 + int(0.40 * 255) * 256 + int(0.80 * 255)
    assert blue.get("opacity", 1.0) == 1.0
    for name in moving:
        ghost = objs[f"/meshcat/ghost/visuals/{name}"]
        (skin,) = [m for m in ghost["materials"] if m["type"] == "MeshPhongMaterial"]
        (edge,) = [m for m in ghost["materials"] if m["type"] == "MeshBasicMaterial"]
        assert skin["transparent"] is True and 0.35 <= skin["opacity"] <= 0.5
        assert skin["color"] == viewer.hex_colour(viewer.GHOST_RGBA)
        assert edge["side"] == 1 and edge["opacity"] >= 0.5  # the outline: back faces
        # skin and outline draw the robot part's shape (the outline grown about it)
        robot_part = objs[f"/meshcat/robot/visuals/{name}"]
        assert [g["type"] for g in ghost["geometries"]] == [
            g["type"] for g in robot_part["geometries"]]
        meshes = ghost["object"]["children"]
        assert {m["material"] for m in meshes} == {skin["uuid"], edge["uuid"]}
    for name in ("desired", "actual"):
        assert f"/meshcat/paths/{name}" in objs
    assert "/meshcat/floor" in objs
    hud = {c["path"].rsplit("/", 1)[-1]: c["value"] for c in commands
           if c["type"] == "set_property" and c["path"].startswith(viewer.HUD_ROOT)
           and c["property"] == "text"}
    for name in ("caption", "clock", "legend"):  # each an image on a plane
        panel = objs[f"{viewer.HUD_ROOT}/{name}"]
        assert panel["geometries"][0]["type"] == "PlaneGeometry"
        assert panel["images"][0]["url"].startswith("data:image/png;base64,")
    assert hud["caption"] == "cicese_arm2 · sectorial fuzzy · payload 1.5 kg"
    assert hud["clock"] == "t = 2.00 s"
    assert "desired tip path (tool)" in hud["legend"]
    poses = last_transforms(commands)
    for root, q_end in (("robot", q[-1]), ("ghost", q_d[-1])):
        expected = placement(arm, q_end, "link2_0")
        got = poses[f"/meshcat/{root}/visuals/link2_0"]
        np.testing.assert_allclose(got[:3, 3], expected.translation, atol=1e-6)
        rot = got[:3, :3] / np.linalg.norm(got[:3, 0])
        np.testing.assert_allclose(rot, expected.rotation, atol=1e-6)


@pytest.mark.slow
def test_show_motion_keeps_wall_clock_pace(server, arm):
    """At speed 2 a 0.8 s motion lasts at least 0.4 s of wall-clock time (never faster than
    asked) and shows at most one frame per LIVE_FPS tick over it (a busy machine may drop
    frames, never add them or speed up); without a desired motion there is no ghost and no
    desired path."""
    t, q, _ = arm_motion(duration=0.8, n=801)
    start = time.perf_counter()
    frames = viewer.show_motion(server, arm, t, q, speed=2.0)
    elapsed = time.perf_counter() - start
    assert elapsed >= 0.4
    assert 2 <= frames <= 0.4 * viewer.LIVE_FPS + 3
    paths = {c["path"] for c in scene_commands(server.vis.static_html())
             if c["type"] == "set_object"}
    assert not any(p.startswith("/meshcat/ghost/visuals/") for p in paths)
    assert "/meshcat/paths/actual" in paths and "/meshcat/paths/desired" not in paths


@pytest.mark.slow
def test_show_motion_rejects_bad_arguments(server, arm):
    """Bad speed, shapes or frame raise SettingsError naming the argument, a closed server
    too."""
    t, q, q_d = arm_motion()
    with pytest.raises(errors.SettingsError, match="speed must be a positive"):
        viewer.show_motion(server, arm, t, q, speed=0.0)
    with pytest.raises(errors.SettingsError, match=r"q_ghost must have shape \(1001, 2\)"):
        viewer.show_motion(server, arm, t, q, q_d[:, :1])
    with pytest.raises(errors.FrameNotFound, match="frame 'nowhere' not found on robot "
                                                   "'cicese_arm2'; frames are: "):
        viewer.show_motion(server, arm, t, q, frame="nowhere")
    closed = viewer.start_meshcat()
    closed.close()
    with pytest.raises(errors.SettingsError, match="running MeshcatServer"):
        viewer.show_motion(closed, arm, t, q)


# ----------------------------------------------------------------------------- paths, caption


@pytest.mark.parametrize("robot_name", ["arm", pytest.param("panda", marks=pytest.mark.slow)])
def test_path_vertices_are_the_tips_forward_kinematics(robot_name, arm):
    """The paths' vertices are the tip frame's positions by forward kinematics of the run's
    configurations (to 1e-9 m), and the page's tubes follow them (to float32's 1e-6 m); the
    polylines keep every sample within their tolerance."""
    if robot_name == "arm":
        robot, (t, q, q_d), frame = arm, arm_motion(duration=2.0, n=2001), "tool"
    else:
        robot, t, q, q_d = panda_run(duration=2.0)
        frame = "panda_hand_tcp"
    from sfc_pin.model.mismatch import tip_frame

    assert tip_frame(robot) == frame
    for configurations in (q, q_d):
        np.testing.assert_allclose(viewer.tip_positions(robot, configurations),
                                   tip_fk(robot, configurations, frame), rtol=0, atol=1e-9)
    objs = objects(scene_commands(viewer.replay_html(robot, t, q, q_d)))
    for name, configurations in (("actual", q), ("desired", q_d)):
        exact = tip_fk(robot, configurations, frame)
        kept = viewer.path_indices(exact, 1e-4)
        assert kept[0] == 0 and kept[-1] == len(t) - 1 and len(kept) < len(t) / 4
        drawn = tube_centres(objs[f"/meshcat/paths/{name}"])
        # every drawn vertex is a sample's position, and every sample is near the polyline
        nearest = np.linalg.norm(drawn[:, None, :] - exact[None, :, :], axis=2).min(axis=1)
        assert nearest.max() < 1e-6
        assert polyline_distance(exact, drawn).max() < 1e-3
    assert objs["/meshcat/paths/desired"]["materials"][0]["color"] == viewer.hex_colour(
        viewer.DESIRED_PATH_RGB)
    assert objs["/meshcat/paths/actual"]["materials"][0]["color"] == viewer.hex_colour(
        viewer.ACTUAL_PATH_RGB)


def test_path_indices_keep_corners_and_ends():
    """A polyline through a square's corners keeps exactly those; one that goes out and back
    along a line keeps its turning point (a segment's distance, not a line's)."""
    side = np.linspace(0.0, 1.0, 101)
    square = np.vstack([np.c_[side, 0 * side, 0 * side], np.c_[1 + 0 * side, side, 0 * side],
                        np.c_[1 - side, 1 + 0 * side, 0 * side]])
    kept = viewer.path_indices(square, 1e-6)
    corners = {tuple(p) for p in square[kept]}
    assert corners == {(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)}
    there_and_back = np.c_[np.r_[side, side[::-1]], np.zeros((202, 2))]
    kept = viewer.path_indices(there_and_back, 1e-6)
    assert 1.0 in there_and_back[kept, 0] and kept[-1] == 201
    assert len(viewer.path_indices(np.zeros((1, 3)), 1e-6)) == 1
    assert len(viewer.path_indices(np.random.default_rng(0).normal(size=(500, 3)), 1e-6,
                                   max_points=50)) <= 50


def test_caption_names_robot_controller_and_payload(arm):
    """The caption holds the robot, the controller and the payload; the page shows it, with
    the clock and the legend of both paths and the ghost."""
    assert viewer.caption_text("panda", "sectorial fuzzy", 0.5) == \
        "panda · sectorial fuzzy · payload 0.5 kg"
    assert viewer.caption_text("ur5", "computed torque", 0.0) == \
        "ur5 · computed torque · no payload"
    assert viewer.caption_text("ur5") == "ur5"
    t, q, q_d = arm_motion(duration=1.25, n=126)
    page = viewer.replay_html(arm, t, q, q_d, controller="sectorial fuzzy", payload=2.0)
    assert '<div id="sfc-caption">cicese_arm2 · sectorial fuzzy · payload 2 kg</div>' in page
    assert '<span id="sfc-time">t = 0.00 s</span>' in page and "of 1.25 s" in page
    for text in ("desired tip path (tool)", "actual tip path (tool)",
                 "ghost: desired configuration"):
        assert text in page
    assert "<title>cicese_arm2 · sectorial fuzzy · payload 2 kg - replay</title>" in page
    escaped = viewer.replay_html(arm, t, q, controller="<b>&law</b>")
    assert "&lt;b&gt;&amp;law&lt;/b&gt;" in escaped and "<b>&law" not in escaped
    assert "desired tip path" not in escaped and "ghost: desired" not in escaped


# ----------------------------------------------------------------------------- replay page


def test_replay_page_is_self_contained_and_holds_the_animation(arm, monkeypatch):
    """The arm's replay page starts no server, loads no external script, holds one object
    with both robots and one animation (last) moving every part of both, and ends at the
    last sample."""
    monkeypatch.setattr(viewer, "start_meshcat", lambda: pytest.fail("a server was started"))
    t, q, q_d = arm_motion(duration=1.0)
    html = viewer.replay_html(arm, t, q, q_d, fps=30)
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.IGNORECASE)
    assert not re.search(r"""(src|href)\s*=\s*["']?https?://""", html, re.IGNORECASE)
    assert "var viewer = new MeshCat.Viewer" in html
    assert len(html) < 1_500_000

    commands = scene_commands(html)
    assert commands[-1]["type"] == "set_animation"  # it starts once everything is loaded
    groups, _, _, tracks, clip = replay_parts(commands)
    geoms = arm.visual_model.geometryObjects
    moving = [i for i, g in enumerate(geoms) if g.parentJoint != 0]
    assert set(groups) == {f"r{i}" for i in range(len(geoms))} | {f"g{i}" for i in moving}
    assert clip["path"] == f"/meshcat/{viewer.REPLAY_ROOT}" and clip["clip"]["fps"] == 30
    assert set(tracks) == {f"{g}.{p}" for g in groups for p in ("position", "quaternion")}
    for times, _ in tracks.values():
        np.testing.assert_array_equal(times, np.arange(31))
    link2 = arm.visual_model.getGeometryId("link2_0")
    for prefix, q_end in (("r", q[-1]), ("g", q_d[-1])):
        expected = placement(arm, q_end, "link2_0")
        _, positions = tracks[f"{prefix}{link2}.position"]
        np.testing.assert_allclose(positions[-1], expected.translation, atol=1e-9)
        x, y, z, w = tracks[f"{prefix}{link2}.quaternion"][1][-1]
        quaternion = pin.Quaternion(float(w), float(x), float(y), float(z)).normalized()
        np.testing.assert_allclose(quaternion.toRotationMatrix(),
                                   expected.rotation, atol=1e-9)


def test_replay_frames_are_decimated_keeping_first_and_last(arm):
    """A run sampled at 1 kHz keeps one frame per 1/fps (sample and hold), the first sample
    and the last, the last at its own time when it falls between two frames."""
    t = np.arange(0.0, 2.013 + 5e-4, 1e-3)
    q_d = np.c_[np.sin(t), np.cos(t)]
    q = q_d + 0.01
    frames = viewer._frame_samples(t, 40.0)
    assert frames[0] == 0 and frames[-1] == len(t) - 1
    assert len(frames) == 2.0 * 40 + 2  # 0, 1/40 ... 2.0 s, and 2.013 s
    np.testing.assert_allclose(t[frames[:-1]], np.arange(81) / 40.0, atol=1e-9)
    _, _, _, tracks, _ = replay_parts(scene_commands(viewer.replay_html(arm, t, q, q_d,
                                                                        fps=40.0)))
    link1 = arm.visual_model.getGeometryId("link1_0")
    times, positions = tracks[f"r{link1}.position"]
    np.testing.assert_allclose(times, np.r_[np.arange(81), 2.013 * 40], rtol=1e-6)
    for key, sample in ((0, 0), (-1, len(t) - 1), (40, 1000)):
        np.testing.assert_allclose(positions[key],
                                   placement(arm, q[sample], "link1_0").translation, atol=1e-9)


@pytest.mark.slow  # the Panda's meshes
def test_replay_page_of_a_10s_panda_run_is_small_and_shares_meshes():
    """A 10 s Panda run at 1 kHz makes a page under 5 MB (18.5 MB when each robot carried its
    own COLLADA files and every sample's pose): the robot and its ghost draw the same
    geometry objects (one per colour of a file), each sent once as binary arrays."""
    panda, t, q, q_d = panda_run(duration=10.0)
    html = viewer.replay_html(panda, t, q, q_d, controller="sectorial fuzzy", payload=0.0)
    assert len(html.encode("utf-8")) < 5_000_000
    commands = scene_commands(html)
    groups, geometries, materials, tracks, _ = replay_parts(commands)
    geoms = panda.visual_model.geometryObjects
    assert {f"g{i}" for i, g in enumerate(geoms) if g.parentJoint != 0} <= set(groups)
    assert "g0" not in groups  # the fixed base has no ghost
    (obj,) = [c["object"] for c in commands
              if c["type"] == "set_object" and c["path"] == f"/meshcat/{viewer.REPLAY_ROOT}"]
    assert len(obj["geometries"]) == len(geometries)  # each geometry sent once
    drawn: set[str] = set()
    for i in range(len(geoms)):
        robot_shapes = {m["geometry"] for m in groups[f"r{i}"]["children"]}
        drawn |= robot_shapes
        if i == 0:
            continue
        ghost = groups[f"g{i}"]["children"]
        skins = [m for m in ghost if materials[m["material"]]["type"] == "MeshPhongMaterial"]
        outlines = [m for m in ghost if materials[m["material"]]["side"] == 1]
        assert {m["geometry"] for m in skins} == {m["geometry"] for m in outlines} \
            == robot_shapes
        assert all(materials[m["material"]]["opacity"] < 0.6 for m in skins)
        for uuid in robot_shapes:
            data = geometries[uuid]["data"]
            assert geometries[uuid]["type"] == "BufferGeometry"
            assert data["attributes"]["position"]["type"] == "Float32Array"
            assert data["index"]["type"] == "Uint16Array"
    assert drawn == set(geometries)  # no geometry sent that nothing draws
    colours = {m["color"] for m in materials.values() if m["type"] == "MeshPhongMaterial"}
    assert {0xFFFFFF, 0x404040} <= colours  # the Panda's white and its dark grey parts
    times, _ = next(iter(tracks.values()))
    assert len(times) == 301  # 30 frames per second, not 10 001 samples


def test_write_replay_html_is_atomic(arm, tmp_path, monkeypatch):
    """The page is written whole; a failure (bad input, a failing rename) leaves no file."""
    t, q, q_d = arm_motion(duration=0.5, n=51)
    out = viewer.write_replay_html(tmp_path / "sub" / "replay.html", arm, t, q, q_d,
                                   controller="ctc", payload=0.25)
    assert out == tmp_path / "sub" / "replay.html"
    text = out.read_text(encoding="utf-8")
    assert text.rstrip().endswith("</html>") and "cicese_arm2 · ctc · payload 0.25 kg" in text
    assert sorted(p.name for p in out.parent.iterdir()) == ["replay.html"]

    with pytest.raises(errors.SettingsError, match="t must be finite and non-decreasing"):
        viewer.write_replay_html(tmp_path / "bad.html", arm, t[::-1], q)
    assert not (tmp_path / "bad.html").exists()

    def failing_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(viewer.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        viewer.write_replay_html(tmp_path / "fail.html", arm, t, q)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def element_ids(obj: dict[str, Any]) -> list[str]:
    """The ids a lowered meshcat object names (its geometries, materials, textures, images
    and nodes), checking that each node's geometry and material are among them."""
    held = [e["uuid"] for field in ("geometries", "materials", "textures", "images")
            for e in obj.get(field, [])]
    nodes, ids = [obj["object"]], list(held)
    while nodes:
        node = nodes.pop()
        ids.append(node["uuid"])
        assert all(node[ref] in held for ref in ("geometry", "material") if ref in node)
        nodes += node.get("children", [])
    return ids


def test_replay_page_is_the_same_bytes_for_the_same_motion(arm, tmp_path):
    """Two pages of the same motion are byte-identical (meshcat's objects numbered in the
    order drawn, not by fresh uuids); a page of another motion differs. Each id names one
    element of the page, and every reference points to an element its command holds."""
    t, q, q_d = arm_motion(duration=0.5, n=51)
    body = viewer.PayloadBody("tool", (0.0, 0.0, 0.05), 0.04, np.where(t >= 0.2, 1.0, 0.0))

    def page(name: str, actual: np.ndarray) -> bytes:
        return viewer.write_replay_html(tmp_path / name, arm, t, actual, q_d,
                                        controller="ctc", payload=0.25,
                                        payload_body=body).read_bytes()

    first = page("a.html", q)
    assert page("b.html", q) == first
    assert page("c.html", q + 1e-3) != first

    named: list[str] = []
    for command in scene_commands(first.decode("utf-8")):
        if command["type"] == "set_object":
            named += element_ids(command["object"])
    assert named and len(named) == len(set(named))


def test_replay_html_rejects_bad_arguments(arm):
    """Shapes, non-finite values, a non-positive fps and an unknown frame raise SettingsError."""
    t, q, _ = arm_motion(n=11)
    with pytest.raises(errors.SettingsError, match="fps must be a positive"):
        viewer.replay_html(arm, t, q, fps=0)
    with pytest.raises(errors.SettingsError,
                       match=r"q must have shape \(11, 2\), one configuration per time; "
                             r"got \(11, 3\)"):
        viewer.replay_html(arm, t, np.zeros((11, 3)))
    with pytest.raises(errors.SettingsError, match="q holds non-finite values"):
        viewer.replay_html(arm, t, np.full((11, 2), np.nan))
    with pytest.raises(errors.SettingsError, match="non-empty 1-D array"):
        viewer.replay_html(arm, [], np.zeros((0, 2)))
    with pytest.raises(errors.FrameNotFound, match="frame 'hand' not found"):
        viewer.replay_html(arm, t, q, frame="hand")


def test_a_single_sample_gives_a_still_page(arm):
    """One sample is a valid motion: the page shows that configuration in one frame."""
    q = np.array([[0.3, -0.2]])
    _, _, _, tracks, _ = replay_parts(scene_commands(viewer.replay_html(arm, [0.0], q, q)))
    assert all(len(times) == 1 for times, _ in tracks.values())


def test_a_held_payload_is_drawn_at_its_frame_while_held(arm):
    """A payload body is a sphere of its radius [m] whose centre follows its frame's
    placement applied to its centre of mass (forward kinematics, to 1e-9 m), shown
    on exactly the frames where its mass is positive; without one, no payload is drawn."""
    t, q, q_d = arm_motion(duration=1.0, n=1001)
    mass = np.where((t >= 0.3) & (t < 0.7), 2.0, 0.0)
    com = (0.0, 0.0, 0.1)
    body = viewer.PayloadBody("tool", com, 0.04, mass)
    commands = scene_commands(viewer.replay_html(arm, t, q, q_d, payload_body=body))
    node = f"/meshcat/{viewer.PAYLOAD_ROOT}"
    (sphere,) = [c["object"] for c in commands if c["type"] == "set_object"
                 and c["path"] == node]
    assert sphere["geometries"][0]["type"] == "SphereGeometry"
    assert sphere["geometries"][0]["radius"] == pytest.approx(0.04)
    tracks = animation_tracks(commands)[node]
    times, centres = tracks[".position"]
    # 30 frames per second, each showing the last sample at or before its time
    samples = np.floor(times / 30.0 / (t[1] - t[0]) + 1e-6).astype(int)
    centres = np.array(centres)
    model, data = arm.model, arm.model.createData()
    fid = model.getFrameId("tool")
    for k, i in enumerate(samples):
        pin.framesForwardKinematics(model, data, q[i])
        np.testing.assert_allclose(centres[k], data.oMf[fid].act(np.array(com)), atol=1e-9)
    _, shown = tracks[".visible"]
    assert shown == (mass[samples] > 0).tolist() and any(shown) and not all(shown)
    start = {c["property"]: c["value"] for c in commands
             if c["type"] == "set_property" and c["path"] == f"{node}/<object>"}
    assert start["visible"] is False  # not held at the start
    np.testing.assert_allclose(start["position"], centres[0])
    # the centre stands 0.1 m from the frame's origin at every frame
    origins = tip_fk(arm, q[samples], "tool")
    np.testing.assert_allclose(np.linalg.norm(centres - origins, axis=1), 0.1, atol=1e-9)
    plain = scene_commands(viewer.replay_html(arm, t, q, q_d))
    assert not any(c["path"].startswith(node) for c in plain if c["type"] != "set_animation")
    assert set(animation_tracks(plain)) == {f"/meshcat/{viewer.REPLAY_ROOT}"}
    with pytest.raises(errors.SettingsError, match="one mass"):
        viewer.replay_html(arm, t, q, payload_body=viewer.PayloadBody("tool", com, 0.04,
                                                                      mass[:10]))
    with pytest.raises(errors.FrameNotFound, match="payload frame 'hand'"):
        viewer.replay_html(arm, t, q, payload_body=viewer.PayloadBody("hand", com, 0.04, mass))


def test_track_html_draws_the_scheduled_payload(tmp_path):
    """`track --payload-schedule ... --html` draws the payload, held only between its
    events; a run without a payload draws none."""
    from .conftest import sfc_pin_cli

    page = tmp_path / "run.html"
    done = sfc_pin_cli("track", "cicese_arm2", "--duration", "1", "--payload-schedule",
                       "0:0,0.3:1,0.6:0", "--payload-radius", "0.03", "--html", str(page),
                       "--quiet")
    assert done.returncode == 0, done.stderr
    node = f"/meshcat/{viewer.PAYLOAD_ROOT}"
    times, shown = animation_tracks(scene_commands(page.read_text()))[node][".visible"]
    times, shown = times / 30.0, np.array(shown)
    assert shown[(times > 0.32) & (times < 0.58)].all()
    assert not shown[(times < 0.28) | (times > 0.62)].any()
    bare = tmp_path / "bare.html"
    assert sfc_pin_cli("track", "cicese_arm2", "--duration", "0.5", "--html", str(bare),
                       "--quiet").returncode == 0
    assert node not in animation_tracks(scene_commands(bare.read_text()))
