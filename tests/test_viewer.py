"""The meshcat viewer: server lifetime, the live view and the self-contained replay page.

Every test that starts a server stops it, and checks that its process is gone.
"""

from __future__ import annotations

import base64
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


def without_robots(html: str) -> str:
    """The page with every object under ``/meshcat`` (robot and ghost) deleted."""
    def blank(match: re.Match[str]) -> str:
        cmd = umsgpack.unpackb(base64.b64decode(match.group(1)))
        if cmd.get("type") != "set_object" or not cmd["path"].startswith("/meshcat/"):
            return match.group(0)
        delete = umsgpack.packb({"type": "delete", "path": cmd["path"]})
        return match.group(0).replace(match.group(1), base64.b64encode(delete).decode())
    return _DATA.sub(blank, html)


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


def test_two_servers_get_different_ports():
    """Servers started together do not collide; each with block stops its own."""
    with viewer.start_meshcat() as a, viewer.start_meshcat() as b:
        assert a.url != b.url
        pids = (a.pid, b.pid)
    assert all(process_gone(pid) for pid in pids)


@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_exception_inside_the_context_still_stops_the_server(error):
    """An exception (or Ctrl-C) raised inside ``with start_meshcat()`` stops the server."""
    with pytest.raises(error), viewer.start_meshcat() as srv:
        proc = srv.proc
        raise error("boom")
    assert proc.poll() is not None and process_gone(proc.pid)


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
    deadline = time.monotonic() + 5.0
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
    with pytest.raises(sfc_pin.MissingDependencyError, match=r"sfc_pin\[viz\]"):
        viewer.start_meshcat()
    with pytest.raises(ImportError, match="meshcat"):
        viewer.replay_html(arm, *arm_motion()[:2])


# ----------------------------------------------------------------------------- live view


def test_show_motion_draws_robot_and_ghost(server, arm):
    """show_motion loads both robots (the ghost translucent, the robot in the URDF colours)
    and leaves them at the last sample; fast playback shows only the frames its short wall
    time holds (2 s at speed 40 is 0.05 s: a few LIVE_FPS ticks)."""
    t, q, q_d = arm_motion(duration=2.0)
    frames = viewer.show_motion(server, arm, t, q, q_d, speed=40.0)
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
        ghost = material(objs[f"/meshcat/ghost/visuals/{name}"])
        assert ghost["transparent"] is True and 0.1 < ghost["opacity"] < 0.6
    poses = last_transforms(commands)
    for root, q_end in (("robot", q[-1]), ("ghost", q_d[-1])):
        expected = placement(arm, q_end, "link2_0")
        got = poses[f"/meshcat/{root}/visuals/link2_0"]
        np.testing.assert_allclose(got[:3, 3], expected.translation, atol=1e-6)
        rot = got[:3, :3] / np.linalg.norm(got[:3, 0])
        np.testing.assert_allclose(rot, expected.rotation, atol=1e-6)


def test_show_motion_keeps_wall_clock_pace(server, arm):
    """At speed 2 a 0.8 s motion lasts at least 0.4 s of wall-clock time (never faster than
    asked) and shows at most one frame per LIVE_FPS tick over it (a busy machine may drop
    frames, never add them or speed up)."""
    t, q, _ = arm_motion(duration=0.8, n=801)
    start = time.perf_counter()
    frames = viewer.show_motion(server, arm, t, q, speed=2.0)
    elapsed = time.perf_counter() - start
    assert elapsed >= 0.4
    assert 2 <= frames <= 0.4 * viewer.LIVE_FPS + 3
    assert not any(c["path"].startswith("/meshcat/ghost/visuals/")
                   for c in scene_commands(server.vis.static_html())
                   if c["type"] == "set_object")


def test_show_motion_rejects_bad_arguments(server, arm):
    """Bad speed or shapes raise InputError naming the argument; a closed server
    ViewerError."""
    t, q, q_d = arm_motion()
    with pytest.raises(sfc_pin.InputError, match="speed must be a positive"):
        viewer.show_motion(server, arm, t, q, speed=0.0)
    with pytest.raises(sfc_pin.InputError, match=r"q_ghost must have shape \(1001, 2\)"):
        viewer.show_motion(server, arm, t, q, q_d[:, :1])
    closed = viewer.start_meshcat()
    closed.close()
    with pytest.raises(sfc_pin.ViewerError, match="running MeshcatServer"):
        viewer.show_motion(closed, arm, t, q)


# ----------------------------------------------------------------------------- replay page


def test_replay_page_is_self_contained_and_holds_the_animation(arm, monkeypatch):
    """The arm's replay page loads no external script, bakes one keyframe per frame for
    every moving part of both robots, ends at the last sample, and its server is stopped."""
    started = []
    start = viewer.start_meshcat
    monkeypatch.setattr(viewer, "start_meshcat", lambda: started.append(start()) or started[-1])
    t, q, q_d = arm_motion(duration=1.0)
    html = viewer.replay_html(arm, t, q, q_d, fps=30)
    assert len(started) == 1 and started[0].proc.poll() is not None
    assert process_gone(started[0].pid)

    assert not re.search(r"<script[^>]*\bsrc\s*=", html, re.IGNORECASE)
    assert not re.search(r"""(src|href)\s*=\s*["']?https?://""", html, re.IGNORECASE)
    assert "var viewer = new MeshCat.Viewer" in html
    assert len(html) < 3_000_000

    commands = scene_commands(html)
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is anim  # it starts once everything else is loaded
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    moving = [g.name for g in arm.visual_model.geometryObjects if g.parentJoint != 0]
    assert set(clips) == {f"/meshcat/{root}/visuals/{name}"
                          for root in ("robot", "ghost") for name in moving}
    for clip in clips.values():
        assert clip["fps"] == 30
        for track in clip["tracks"]:
            assert [k["time"] for k in track["keys"]] == list(range(31))
    for root, q_end in (("robot", q[-1]), ("ghost", q_d[-1])):
        tracks = {tr["name"]: tr for tr in clips[f"/meshcat/{root}/visuals/link2_0"]["tracks"]}
        expected = placement(arm, q_end, "link2_0")
        np.testing.assert_allclose(tracks[".position"]["keys"][-1]["value"],
                                   expected.translation, atol=1e-6)
        x, y, z, w = tracks[".quaternion"]["keys"][-1]["value"]
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(),
                                   expected.rotation, atol=1e-6)


def test_replay_page_of_a_mesh_robot_has_a_translucent_mesh_ghost():
    """The Panda's robot keeps its COLLADA meshes; its ghost is drawn from triangles with a
    translucent material (COLLADA files would keep their own opaque materials)."""
    panda = sfc_pin.load_robot("panda", lock_joints=PANDA_FINGERS)
    t = np.linspace(0.0, 0.5, 51)
    q_d = panda.neutral() + np.outer(t, np.linspace(-0.5, 0.5, panda.nq))
    html = viewer.replay_html(panda, t, q_d + 0.1, q_d)
    objs = objects(scene_commands(html))
    robot = {p: o for p, o in objs.items() if p.startswith("/meshcat/robot/visuals/")}
    ghost = {p: o for p, o in objs.items() if p.startswith("/meshcat/ghost/visuals/")}
    assert len(robot) == panda.visual_model.ngeoms
    assert len(ghost) == panda.visual_model.ngeoms - 1  # the fixed base has no ghost
    assert all(o["object"]["type"] == "_meshfile_object" for o in robot.values())
    for o in ghost.values():
        assert o["geometries"][0]["type"] == "BufferGeometry"
        assert material(o)["transparent"] is True and material(o)["opacity"] < 0.6
    assert 5e6 < len(html) < 40e6


def test_write_replay_html_is_atomic(arm, tmp_path, monkeypatch):
    """The page is written whole; a failure (bad input, a failing rename) leaves no file."""
    t, q, q_d = arm_motion(duration=0.5, n=51)
    out = viewer.write_replay_html(tmp_path / "sub" / "replay.html", arm, t, q, q_d)
    assert out == tmp_path / "sub" / "replay.html"
    assert out.read_text(encoding="utf-8").rstrip().endswith("</html>")
    assert sorted(p.name for p in out.parent.iterdir()) == ["replay.html"]

    with pytest.raises(sfc_pin.InputError, match="t must be finite and non-decreasing"):
        viewer.write_replay_html(tmp_path / "bad.html", arm, t[::-1], q)
    assert not (tmp_path / "bad.html").exists()

    def failing_replace(src: str, dst: str) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(viewer.os, "replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        viewer.write_replay_html(tmp_path / "fail.html", arm, t, q)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sub"]


def test_replay_html_rejects_bad_arguments(arm):
    """Shapes, non-finite values and a non-positive fps raise InputError."""
    t, q, _ = arm_motion(n=11)
    with pytest.raises(sfc_pin.InputError, match="fps must be a positive"):
        viewer.replay_html(arm, t, q, fps=0)
    with pytest.raises(sfc_pin.InputError,
                       match=r"q must have shape \(11, 2\), one configuration per time; "
                             r"got \(11, 3\)"):
        viewer.replay_html(arm, t, np.zeros((11, 3)))
    with pytest.raises(sfc_pin.InputError, match="q holds non-finite values"):
        viewer.replay_html(arm, t, np.full((11, 2), np.nan))
    with pytest.raises(sfc_pin.InputError, match="non-empty 1-D array"):
        viewer.replay_html(arm, [], np.zeros((0, 2)))


def test_a_single_sample_gives_a_still_page(arm):
    """One sample is a valid motion: the page shows that configuration in one frame."""
    q = np.array([[0.3, -0.2]])
    commands = scene_commands(viewer.replay_html(arm, [0.0], q))
    (anim,) = [c for c in commands if c["type"] == "set_animation"]
    for a in anim["animations"]:
        assert all(len(tr["keys"]) == 1 for tr in a["clip"]["tracks"])
