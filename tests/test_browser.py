"""Replay pages rendered by headless Chromium: the robot is drawn, framed, in its colours.

Each page is compared with the same page whose robot and ghost objects are deleted (same
camera, background and animation): the pixels that differ are the robots.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest

import sfc_pin

from .conftest import require
from .test_viewer import PANDA_FINGERS, arm_motion, without_robots

pytestmark = pytest.mark.browser
viewer = require("sfc_pin.viz.viewer")
Image = require("PIL.Image")

WIDTH, HEIGHT = 1024, 768  # window [px]
ATTEMPT_TIMEOUT = 45.0  # one screenshot run [s]
ATTEMPTS = 3  # headless Chromium now and then never ends its virtual-time budget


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


def screenshot(chromium: str, page: Path, png: Path) -> np.ndarray:
    """Render ``page`` offline (every host name unresolvable) and return its RGB pixels."""
    for attempt in range(ATTEMPTS):
        profile = png.parent / f"{png.stem}-profile-{attempt}"
        cmd = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
               "--no-first-run", "--disable-background-networking",
               "--disable-component-update", "--disable-sync", "--enable-unsafe-swiftshader",
               "--run-all-compositor-stages-before-draw",
               "--host-resolver-rules=MAP * ~NOTFOUND", f"--user-data-dir={profile}",
               f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=5000",
               f"--screenshot={png}", page.as_uri()]
        png.unlink(missing_ok=True)
        with open(png.with_suffix(".log"), "wb") as log:
            proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            try:
                proc.wait(timeout=ATTEMPT_TIMEOUT)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                continue
            finally:
                with_children_gone(proc.pid)
        if png.is_file() and png.stat().st_size > 0:
            with Image.open(png) as im:
                return np.asarray(im.convert("RGB"), dtype=np.int16)
    pytest.fail(f"chromium made no screenshot of {page} in {ATTEMPTS} attempts "
                f"(log: {png.with_suffix('.log')})")


def with_children_gone(pgid: int) -> None:
    """Kill what is left of the process group ``pgid`` that a Chromium run started."""
    try:
        os.killpg(pgid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def robot_pixels(drawn: np.ndarray, empty: np.ndarray) -> np.ndarray:
    """Mask of the pixels that differ substantially between the two screenshots."""
    return np.abs(drawn - empty).max(axis=2) > 40


def colour_mask(img: np.ndarray, colour: str) -> np.ndarray:
    """Pixels of a saturated hue (shaded versions included)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    if colour == "blue":
        return (b > r + 60) & (b > g + 40)
    if colour == "orange":
        return (r > 150) & (r > g + 50) & (g > b + 40)
    if colour == "green":
        return (g > r + 30) & (g > b + 25)
    raise ValueError(colour)


def check_framed(mask: np.ndarray, min_height: float) -> None:
    """The drawn region stays inside the picture and fills a good part of its height."""
    rows, cols = np.nonzero(mask)
    top, bottom, left, right = rows.min(), rows.max(), cols.min(), cols.max()
    assert top > 2 and bottom < HEIGHT - 3 and left > 2 and right < WIDTH - 3, \
        f"robot touches the border: rows {top}-{bottom}, columns {left}-{right}"
    assert bottom - top > min_height * HEIGHT, f"robot too small: rows {top}-{bottom}"


def render_pair(chromium: str, tmp_path: Path, name: str, html: str) -> tuple[np.ndarray, ...]:
    """Screenshots of the replay page and of the same page without the robots."""
    page, empty = tmp_path / f"{name}.html", tmp_path / f"{name}-empty.html"
    page.write_text(html, encoding="utf-8")
    empty.write_text(without_robots(html), encoding="utf-8")
    return (screenshot(chromium, page, tmp_path / f"{name}.png"),
            screenshot(chromium, empty, tmp_path / f"{name}-empty.png"))


def test_arm_replay_is_drawn_in_its_colours(chromium, tmp_path, arm):
    """The paper's arm (primitive shapes) shows its blue and orange links and the green
    ghost, well inside the picture; the empty page shows none of them."""
    t, q, q_d = arm_motion(duration=1.5, n=1501)
    drawn, empty = render_pair(chromium, tmp_path, "arm", viewer.replay_html(arm, t, q, q_d))
    mask = robot_pixels(drawn, empty)
    assert mask.mean() > 0.03, f"only {mask.mean():.2%} of the pixels show the robot"
    check_framed(mask, min_height=0.4)
    for colour in ("blue", "orange", "green"):
        assert colour_mask(drawn, colour).sum() > 800, f"no {colour} link drawn"
        assert colour_mask(empty, colour).sum() == 0


def test_panda_replay_is_drawn(chromium, tmp_path):
    """The Panda (COLLADA meshes, fingers locked) and its ghost are drawn and framed."""
    panda = sfc_pin.load_robot("panda", lock_joints=PANDA_FINGERS)
    t = np.linspace(0.0, 1.5, 301)
    s = np.sin(np.pi * t / 3.0)[:, None]
    q_d = panda.neutral() + s * np.array([0.8, -0.3, 0.0, -1.6, 0.0, 1.4, 0.6])
    q = q_d - s * np.array([0.0, 0.5, 0.0, 0.6, 0.0, 0.0, 0.0])
    html = viewer.replay_html(panda, t, q, q_d)
    drawn, empty = render_pair(chromium, tmp_path, "panda", html)
    mask = robot_pixels(drawn, empty)
    assert mask.mean() > 0.02, f"only {mask.mean():.2%} of the pixels show the robot"
    check_framed(mask, min_height=0.4)
    assert colour_mask(drawn, "green").sum() > 800, "no ghost drawn"
    assert colour_mask(empty, "green").sum() == 0
