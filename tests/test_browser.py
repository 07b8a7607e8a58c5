"""What a person sees, rendered by a real headless Chromium: the replay pages and a live
meshcat session.

A replay page is compared with the same page whose robots (or paths) are deleted (same
camera, background and animation), each screenshot taken once the page's clock reads the
motion's end: the pixels that differ are the robots (or the paths), and their colours are the
robots' and the two paths'. The caption, legend and clock of a replay page are HTML, read
from its DOM; those of the live view are drawn on the camera, read from the scene and seen in
its screenshots. One Chromium, driven through the DevTools protocol, shows every replay page
of the module (a tab each), and one more each live view.
"""

from __future__ import annotations

import base64
import json
import os
import re
import select
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from .conftest import require
from .test_viewer import arm_motion, panda_with_meshes, process_gone, without, without_robots

pytestmark = [pytest.mark.browser, pytest.mark.slow]
viewer = require("sfc_pin.viz.viewer")
Image = require("PIL.Image")

WIDTH, HEIGHT = 1024, 768  # window [px]
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader"]


def _chromium_path() -> str | None:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    return "/usr/bin/chromium" if os.access("/usr/bin/chromium", os.X_OK) else None


@pytest.fixture(scope="module")
def chromium() -> str:
    """The Chromium binary; a failure in CI, a skip elsewhere when it is missing."""
    path = _chromium_path()
    if path is None:
        message = "chromium is not installed (apt-get install -y chromium)"
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)
    return path


def with_children_gone(pgid: int) -> None:
    """Kill what is left of the process group ``pgid`` that a Chromium run started."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def changed(drawn: np.ndarray, other: np.ndarray) -> np.ndarray:
    """Mask of the pixels that differ substantially between the two screenshots."""
    return np.abs(drawn - other).max(axis=2) > 40


def colour_mask(img: np.ndarray, colour: str) -> np.ndarray:
    """Pixels of a saturated hue (shaded versions included)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    if colour == "blue":
        return (b > r + 60) & (b > g + 40)
    if colour == "orange":
        return (r > 150) & (r > g + 50) & (g > b + 40)
    if colour == "green":
        return (g > r + 30) & (g > b + 25)
    if colour == "magenta":
        return (r > 150) & (b > 90) & (r > g + 90) & (b > g + 50)
    raise ValueError(colour)


def check_framed(mask: np.ndarray, min_height: float) -> None:
    """The drawn region stays inside the picture and fills a good part of its height."""
    rows, cols = np.nonzero(mask)
    top, bottom, left, right = rows.min(), rows.max(), cols.min(), cols.max()
    assert top > 2 and bottom < HEIGHT - 3 and left > 2 and right < WIDTH - 3, \
        f"robot touches the border: rows {top}-{bottom}, columns {left}-{right}"
    assert bottom - top > min_height * HEIGHT, f"robot too small: rows {top}-{bottom}"


def render(pages: DevTools, tmp_path: Path, html: dict[str, str],
           end: float) -> dict[str, np.ndarray]:
    """Screenshots of each page (name: HTML) in the one browser, each taken once its clock
    reads the motion's end ``end`` [s] (the animation plays once and holds its last frame)
    and two more frames have been drawn."""
    shots = {}
    for name, text in html.items():
        page = tmp_path / f"{name}.html"
        page.write_text(text, encoding="utf-8")
        pages.open(page.as_uri())
        done = f"t = {end:.2f} s"
        assert pages.wait_for(f"{clock_text()} === {json.dumps(done)}", 60.0), \
            f"{name}: the clock never read {done!r}: {pages.evaluate(clock_text())!r}"
        shots[name] = pages.settled_screenshot(tmp_path / f"{name}.png")
        pages.close_tab()  # a shown page keeps drawing frames (in software): close it
    return shots


def clock_text() -> str:
    """A JavaScript expression: the replay page's clock text, or null before it exists."""
    return "(document.getElementById('sfc-time') || {}).textContent || null"


# ----------------------------------------------------------------------------- replay pages


def test_arm_replay_shows_robot_ghost_and_both_paths(pages, tmp_path, arm):
    """The paper's arm (primitive shapes) shows its blue and orange links and the green
    ghost, well inside the picture; the tip's actual path is drawn in magenta and its
    desired path in green; the page without the robots (or the paths) shows none of them."""
    t, q, q_d = arm_motion(duration=1.5, n=1501)
    html = viewer.replay_html(arm, t, q, q_d, controller="sectorial fuzzy", payload=0.0)
    shots = render(pages, tmp_path, {
        "arm": html, "arm-no-robots": without_robots(html),
        "arm-no-paths": without(html, f"/meshcat/{viewer.PATHS_ROOT}/")}, t[-1])
    drawn = shots["arm"]
    robots = changed(drawn, shots["arm-no-robots"])
    assert robots.mean() > 0.03, f"only {robots.mean():.2%} of the pixels show the robot"
    check_framed(robots, min_height=0.35)
    for colour in ("blue", "orange", "green"):
        assert (colour_mask(drawn, colour) & robots).sum() > 800, f"no {colour} link drawn"
    for colour in ("blue", "orange"):
        assert colour_mask(shots["arm-no-robots"], colour).sum() == 0
    paths = changed(drawn, shots["arm-no-paths"])
    for colour in ("magenta", "green"):
        assert (colour_mask(drawn, colour) & paths).sum() > 300, f"no {colour} path drawn"
    magenta = colour_mask(drawn, "magenta").sum() - colour_mask(shots["arm-no-paths"],
                                                                "magenta").sum()
    assert magenta > 300  # (the legend's swatch is in both)


def test_ghost_stays_visible_when_the_robot_tracks_exactly(pages, tmp_path, arm):
    """With the robot exactly on its desired motion, the ghost still shows as a green
    outline around the robot, the robot keeps its own colours, and the actual path shows
    inside the desired one's green edges."""
    t, _, q_d = arm_motion(duration=1.5, n=1501)
    html = viewer.replay_html(arm, t, q_d, q_d)
    shots = render(pages, tmp_path, {
        "exact": html, "exact-no-ghost": without(html, f"/meshcat/{viewer.REPLAY_ROOT}"),
        "exact-no-paths": without(html, f"/meshcat/{viewer.PATHS_ROOT}/")}, t[-1])
    drawn = shots["exact"]
    robots = changed(drawn, shots["exact-no-ghost"])
    green = colour_mask(drawn, "green") & robots
    assert green.sum() > 400, f"the ghost is hidden: {green.sum()} green pixels"
    for colour in ("blue", "orange"):
        assert (colour_mask(drawn, colour) & robots).sum() > 800, f"the {colour} link is hidden"
    paths = changed(drawn, shots["exact-no-paths"])
    for colour in ("magenta", "green"):
        assert (colour_mask(drawn, colour) & paths).sum() > 200, f"no {colour} in the paths"


def test_held_payload_is_drawn(pages, tmp_path, arm):
    """A payload held for the whole motion shows as an amber sphere at the tool: the page
    with it differs from the page without it by amber pixels only."""
    t, q, q_d = arm_motion(duration=1.5, n=1501)
    body = viewer.PayloadBody("tool", (0.0, 0.0, 0.0), 0.06, np.full(t.size, 1.0))
    shots = render(pages, tmp_path, {
        "held": viewer.replay_html(arm, t, q, q_d, payload_body=body),
        "none": viewer.replay_html(arm, t, q, q_d)}, t[-1])
    sphere = changed(shots["held"], shots["none"])
    assert sphere.sum() > 300, f"only {sphere.sum()} pixels show the payload"
    r, g, b = (shots["held"][..., i] for i in range(3))
    amber = (r > 150) & (r > b + 90) & (g > b + 40)
    assert (amber & sphere).sum() > 0.8 * sphere.sum(), "the payload is not amber"


def test_panda_replay_is_drawn(pages, tmp_path):
    """The Panda (its meshes, fingers locked) and its ghost are drawn and framed; the page
    is under 5 MB."""
    panda = panda_with_meshes()
    t = np.linspace(0.0, 1.5, 301)
    s = np.sin(np.pi * t / 3.0)[:, None]
    q_d = panda.neutral() + s * np.array([0.8, -0.3, 0.0, -1.6, 0.0, 1.4, 0.6])
    q = q_d - s * np.array([0.0, 0.5, 0.0, 0.6, 0.0, 0.0, 0.0])
    html = viewer.replay_html(panda, t, q, q_d)
    assert len(html) < 5_000_000
    shots = render(pages, tmp_path, {"panda": html, "panda-empty": without_robots(html)}, t[-1])
    robots = changed(shots["panda"], shots["panda-empty"])
    assert robots.mean() > 0.02, f"only {robots.mean():.2%} of the pixels show the robot"
    check_framed(robots, min_height=0.3)
    assert (colour_mask(shots["panda"], "green") & robots).sum() > 800, "no ghost drawn"
    grey = (np.ptp(shots["panda"], axis=2) < 20) & robots  # the Panda's own colours
    assert (grey & (shots["panda"].min(axis=2) > 140)).sum() > 2000, "no white link drawn"
    assert (grey & (shots["panda"].max(axis=2) < 90)).sum() > 200, "no dark grey part drawn"


def test_replay_page_shows_caption_legend_and_a_running_clock(pages, tmp_path, arm):
    """The page's caption names the robot, the controller and the payload; its legend names
    both paths and the ghost; its clock reads ``t = x.xx s`` and advances while playing."""
    t = np.linspace(0.0, 60.0, 601)
    q_d = 0.5 * np.c_[np.sin(t / 10), np.cos(t / 10)]
    page = tmp_path / "long.html"
    page.write_text(viewer.replay_html(arm, t, q_d + 0.05, q_d, controller="ctc-adaptive",
                                       payload=1.25), encoding="utf-8")
    pages.open(page.as_uri())
    clock = re.compile(r"t = (\d+\.\d\d) s")
    first = pages.wait_for(clock_text(), 60.0)
    assert first and clock.fullmatch(first), f"no clock on the page: {first!r}"
    later = pages.wait_for(f"(() => {{ const c = {clock_text()}; "
                           f"return c !== {json.dumps(first)} && c; }})()", 60.0)
    assert later and clock.fullmatch(later), f"the clock does not run: {first!r}"
    assert 0.0 <= float(clock.fullmatch(first).group(1)) \
        < float(clock.fullmatch(later).group(1)) <= 60.0
    dom = pages.evaluate("document.documentElement.outerHTML")
    pages.close_tab()
    caption = re.search(r'<div id="sfc-caption">([^<]*)</div>', dom)
    assert caption, "no caption in the DOM"
    assert caption.group(1) == "cicese_arm2 · ctc-adaptive · payload 1.25 kg"
    legend = re.search(r'<ul id="sfc-legend">(.*?)</ul>', dom, re.DOTALL)
    assert legend is not None
    items = re.sub(r"<[^>]+>", "", legend.group(1)).split("\n")
    assert [i.strip() for i in items if i.strip()] == [
        "desired tip path (tool)", "actual tip path (tool)", "ghost: desired configuration"]


# ----------------------------------------------------------------------------- live view


class DevTools:
    """Headless Chromium driven through the DevTools protocol on a pipe (no extra package):
    its commands on file descriptor 3, its replies on 4, each a JSON text ending in NUL."""

    def __init__(self, chromium: str, profile: Path, log: Path,
                 flags: tuple[str, ...] | list[str] = ()) -> None:
        self.log = open(log, "wb")
        # the shell puts the pipes where Chromium expects them
        cmd = ["sh", "-c", 'exec "$@" 3<&0 4>&1 0</dev/null 1>&2', "sh", chromium, *FLAGS,
               "--remote-debugging-pipe", f"--user-data-dir={profile}",
               f"--window-size={WIDTH},{HEIGHT}", *flags, "about:blank"]
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self.log, start_new_session=True)
        self.buffer = b""
        self.last_id = 0
        self.session: str | None = None
        self.target: str | None = None

    def send(self, method: str, params: dict[str, Any] | None = None, *, browser: bool = False,
             timeout: float = 30.0) -> dict[str, Any]:
        """Run one command (on the page, or on the browser) and return its result."""
        assert self.proc.stdin is not None
        self.last_id += 1
        message: dict[str, Any] = {"id": self.last_id, "method": method, "params": params or {}}
        if self.session and not browser:
            message["sessionId"] = self.session
        self.proc.stdin.write(json.dumps(message).encode() + b"\0")
        self.proc.stdin.flush()
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read(deadline)
            if reply.get("id") == self.last_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))

    def _read(self, deadline: float) -> dict[str, Any]:
        assert self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("chromium did not answer")
            if select.select([fd], [], [], left)[0]:
                chunk = os.read(fd, 1 << 20)
                if not chunk:
                    raise RuntimeError("chromium closed its pipe")
                self.buffer += chunk
        raw, self.buffer = self.buffer.split(b"\0", 1)
        return dict(json.loads(raw))

    def open(self, url: str) -> None:
        """Show ``url`` in a new tab, the previous one (if any) closed."""
        self.close_tab()
        target = self.send("Target.createTarget", {"url": "about:blank"}, browser=True)
        self.target = target["targetId"]
        self.session = self.send("Target.attachToTarget",
                                 {"targetId": target["targetId"], "flatten": True},
                                 browser=True)["sessionId"]
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
        self.send("Page.bringToFront")  # a background tab draws no new frames
        self.send("Page.navigate", {"url": url})

    def close_tab(self) -> None:
        """Close the tab :meth:`open` made, if any."""
        if self.target is not None:
            self.send("Target.closeTarget", {"targetId": self.target}, browser=True)
            self.target = self.session = None

    def evaluate(self, expression: str, *, await_promise: bool = False) -> Any:
        result = self.send("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True,
                                                "awaitPromise": await_promise})
        if "exceptionDetails" in result:
            raise RuntimeError(result["exceptionDetails"].get("text", "exception"))
        return result["result"].get("value")

    def wait_for(self, expression: str, timeout: float) -> Any:
        """The value of ``expression`` once truthy; None after ``timeout`` [s]."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            try:
                value = self.evaluate(expression)
            except RuntimeError:
                value = None
            if value:
                return value
            time.sleep(0.1)
        return None

    def screenshot(self, png: Path) -> np.ndarray:
        png.write_bytes(base64.b64decode(self.send("Page.captureScreenshot",
                                                   {"format": "png"})["data"]))
        with Image.open(png) as im:
            return np.asarray(im.convert("RGB"), dtype=np.int16)

    def settled_screenshot(self, png: Path, tries: int = 20) -> np.ndarray:
        """A screenshot of a page that no longer changes: taken, after two more frames, until
        two in a row are the same (a compositor may hand out a frame a little old)."""
        last = None
        for _ in range(tries):
            self.evaluate("new Promise(r => requestAnimationFrame(() => "
                          "requestAnimationFrame(r)))", await_promise=True)
            shot = self.screenshot(png)
            if last is not None and np.array_equal(shot, last):
                return shot
            last = shot
        pytest.fail(f"the page of {png.name} kept changing over {tries} screenshots")

    def close(self) -> None:
        try:
            try:
                self.send("Browser.close", browser=True, timeout=5.0)
                self.proc.wait(5.0)
            except (RuntimeError, TimeoutError, OSError, subprocess.TimeoutExpired):
                pass
        finally:
            with_children_gone(self.proc.pid)
            self.proc.wait()
            for pipe in (self.proc.stdin, self.proc.stdout):
                if pipe is not None:
                    pipe.close()
            self.log.close()


@pytest.fixture(scope="module")
def pages(chromium, tmp_path_factory):
    """One headless Chromium for every replay page of this module (a new tab per page),
    offline (every host name unresolvable), ended after the module's last test."""
    folder = tmp_path_factory.mktemp("pages")
    tools = DevTools(chromium, folder / "profile", folder / "devtools.log",
                     ["--host-resolver-rules=MAP * ~NOTFOUND"])
    pid = tools.proc.pid
    yield tools
    tools.close()
    assert process_gone(pid)


@pytest.fixture
def browser(chromium, tmp_path):
    """A headless Chromium with a fresh profile, ended after the test."""
    tools = DevTools(chromium, tmp_path / "profile", tmp_path / "devtools.log")
    pid = tools.proc.pid
    yield tools
    tools.close()
    assert process_gone(pid)


def hud_text(name: str) -> str:
    """A JavaScript expression: the text of the live view's panel ``name`` (its node's
    ``text`` property), or '' while the panel's image is not loaded."""
    path = json.dumps([*viewer.HUD_ROOT.strip("/").split("/"), name])
    return (f"(() => {{ try {{ const node = viewer.scene_tree.find({path});"
            " const panel = node.find(['<object>']).object;"
            " return (panel.material.map.image && node.object.text) || '';"
            " } catch (e) { return ''; } })()")


def robot_pose_and_clock() -> str:
    """A JavaScript expression: the live view's clock and every robot node's local matrix,
    read in one go, as a JSON string (``{"clock": ..., "matrices": [...]}``)."""
    root = json.dumps(["meshcat", viewer.ROBOT_ROOT])
    return (f"(() => {{ const out = [];"
            f" viewer.scene_tree.find({root}).object"
            f".traverse(c => out.push(Array.from(c.matrix.elements)));"
            f" return JSON.stringify({{clock: {hud_text('clock')}, matrices: out}}); }})()")


def test_live_view_shows_robot_paths_caption_and_a_running_clock(browser, tmp_path, arm):
    """A browser watching ``show_motion`` sees the robot, the ghost, both paths, the floor,
    the caption and the legend, and a clock that runs with the motion and stops at its end;
    the server is stopped afterwards."""
    t, q, q_d = arm_motion(duration=5.0, n=5001)
    with viewer.start_meshcat() as server:
        pid = server.pid
        browser.open(server.url)
        assert browser.wait_for("typeof viewer !== 'undefined' && viewer.connection"
                                " && viewer.connection.readyState === 1", 30.0)
        player = threading.Thread(target=viewer.show_motion, args=(server, arm, t, q, q_d),
                                  kwargs={"controller": "sectorial fuzzy", "payload": 0.5})
        player.start()
        try:
            first = browser.wait_for(hud_text("clock"), 20.0)
            # The poses and clocks the browser holds while the motion plays, read until one
            # is at least 1 s before the end (a loaded browser may work through the frames in
            # a burst after the scene, so one read a fixed time later can be the last frame).
            samples = [json.loads(browser.evaluate(robot_pose_and_clock()))]
            while player.is_alive() and not any(_before(x["clock"], 4.0) for x in samples):
                samples.append(json.loads(browser.evaluate(robot_pose_and_clock())))
            mid = browser.screenshot(tmp_path / "live-mid.png")
        finally:
            player.join(60.0)
        assert not player.is_alive()
        end_clock = browser.wait_for(f"{hud_text('clock')} === 't = 5.00 s'", 20.0)
        time.sleep(0.5)  # the last frame's render
        ended = json.loads(browser.evaluate(robot_pose_and_clock()))
        end = browser.screenshot(tmp_path / "live-end.png")
        caption = browser.evaluate(hud_text("caption"))
        legend = browser.evaluate(hud_text("legend"))
    assert server.proc.poll() is not None and process_gone(pid)
    clock = re.compile(r"t = (\d+\.\d\d) s")
    assert first and clock.fullmatch(first)
    assert 0.0 <= float(clock.fullmatch(first).group(1)) < 5.0
    assert end_clock, "the clock did not stop at the motion's end"
    assert caption == "cicese_arm2 · sectorial fuzzy · payload 0.5 kg"
    assert legend.split("\n") == ["desired tip path (tool)", "actual tip path (tool)",
                                  "ghost: desired configuration"]
    for shot in (mid, end):
        for colour, least in (("blue", 800), ("orange", 300), ("green", 800), ("magenta", 300)):
            assert colour_mask(shot, colour).sum() > least, f"no {colour} in the live view"
        top = shot[: HEIGHT // 8, WIDTH // 3: 2 * WIDTH // 3]
        assert (top.max(axis=2) < 90).sum() > 200, "no caption text at the top of the view"
    # The pose the browser holds at least 1 s before the end differs from the last one (read
    # from its scene, not from a screenshot, which under load may be taken after the end).
    moving = next((x for x in samples if _before(x["clock"], 4.0)), None)
    assert moving is not None, f"no frame before 4 s was seen: {[x['clock'] for x in samples]}"
    assert len(moving["matrices"]) == len(ended["matrices"]) > 1
    assert np.abs(np.subtract(moving["matrices"], ended["matrices"])).max() > 1e-3, \
        "the robot did not move"


def _before(text: str | None, seconds: float) -> bool:
    """Whether the live view's clock ``text`` ("t = 1.23 s") reads at most ``seconds``."""
    found = re.fullmatch(r"t = (\d+\.\d\d) s", text or "")
    return found is not None and float(found.group(1)) <= seconds
