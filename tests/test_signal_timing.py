"""A stop signal is never lost, whenever it arrives: sweeps of SIGTERM (and SIGHUP, SIGINT)
over the first second and a half of `track`, `campaign` and `crosscheck`, while their heavy
imports run, and a stop held during an import whose guard catches BaseException."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.conftest import require
from tests.test_campaign_support import write_campaign

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
SFC_PIN = str(Path(sys.executable).parent / "sfc-pin")
#: Delays [s] after the start at which the signal is sent.
DELAYS = [round(0.2 * i - 0.1, 1) for i in range(1, 9)]
#: Longest a stopped command may take to end [s]: what these tests catch is a command that
#: does not end (a held stop, a worker left behind), which runs into the subprocess's own
#: timeout; a loaded machine takes several seconds to unwind a pool (5.3 s was seen at a
#: load of 8 on 2 cores), so the bound leaves room for load.
STOP_WITHIN = 30.0


def _shell_status(returncode: int) -> int:
    """The status a shell reports: 128 + N for a process that died of signal N (before the
    command installed its handlers, the signal's default action ends it)."""
    return 128 - returncode if returncode < 0 else returncode


def _stopped(argv: list[str], delay: float, signum: int, cwd: Path) -> tuple[int, float, str]:
    """Start ``argv``, send ``signum`` after ``delay`` s; (shell status, seconds from the
    signal to the end, stderr)."""
    process = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, start_new_session=True)
    try:
        time.sleep(delay)
        sent = time.monotonic()
        process.send_signal(signum)
        try:
            _, err = process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            err = "still running a minute after the signal"
        took = time.monotonic() - sent
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    return _shell_status(process.returncode), took, err


@pytest.mark.parametrize("delay", DELAYS)
def test_sigterm_sweep_on_track(tmp_path, delay):
    """SIGTERM 0.1, 0.3 .. 1.5 s after `sfc-pin track cicese_arm2 --duration 600 --quiet`
    starts: exit 143 within a few seconds, whatever was importing, and no file written."""
    status, took, err = _stopped([SFC_PIN, "track", "cicese_arm2", "--duration", "600",
                                  "--quiet"], delay, signal.SIGTERM, tmp_path)
    assert status == 143, (delay, err)
    assert took < STOP_WITHIN, (delay, took)
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("signum", [signal.SIGHUP, signal.SIGINT])
@pytest.mark.parametrize("delay", [0.3, 0.6, 0.9, 1.2])
def test_sighup_and_sigint_sweep_on_track(tmp_path, delay, signum):
    """SIGHUP and Ctrl-C likewise: 129 and 130. (Ctrl-C while the package itself is first
    imported, before the command runs, is Python's own KeyboardInterrupt: its traceback,
    and the status of a death by SIGINT; while the interpreter itself starts, Python's fatal
    error.)"""
    status, took, err = _stopped([SFC_PIN, "track", "cicese_arm2", "--duration", "600",
                                  "--quiet"], delay, signum, tmp_path)
    if "Fatal Python error: init_import_site" in err:
        # Ctrl-C on a loaded machine while the interpreter still imports its site module:
        # Python's own fatal error, before any of the package's code (or its handlers) ran
        assert signum == signal.SIGINT and status != 0, err
        assert "/sfc_pin/" not in err, err
        return
    assert status == 128 + signum, (delay, err)
    assert took < STOP_WITHIN
    if "Traceback" in err:
        assert signum == signal.SIGINT and "in <module>" in err, err
        assert err.strip().endswith("KeyboardInterrupt"), err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("delay", [0.3, 0.6, 0.9, 1.2, 1.5])
def test_sigterm_sweep_on_campaign(tmp_path, delay):
    """SIGTERM early in a campaign: exit 143 within a few seconds; a folder left behind, if
    any, is a resumable one (its runs.csv complete lines only)."""
    path = write_campaign(tmp_path, robots=["cicese_arm2"], runs=200, duration=2.0,
                          transient=1.0)
    out = tmp_path / "out"
    status, took, err = _stopped([SFC_PIN, "campaign", str(path), "--out", str(out),
                                  "--jobs", "2", "--quiet", "--no-plots"], delay, signal.SIGTERM,
                                      tmp_path)
    assert status == 143, (delay, err)
    assert took < STOP_WITHIN and "Traceback" not in err
    runs = out / "runs.csv"
    assert not runs.exists() or runs.read_bytes().endswith(b"\n")


@pytest.mark.parametrize("delay", [0.3, 0.6, 0.9, 1.2, 1.5])
def test_sigterm_sweep_on_crosscheck(tmp_path, delay):
    """SIGTERM early in `crosscheck` (a million states): exit 143, nothing written."""
    require("mujoco")
    status, took, err = _stopped([SFC_PIN, "crosscheck", "cicese_arm2", "--samples",
                                  "1000000", "--json", str(tmp_path / "c.json")], delay,
                                 signal.SIGTERM, tmp_path)
    assert status == 143, (delay, err)
    assert took < STOP_WITHIN and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


_SWALLOWING = """
import time
print("importing", flush=True)
try:  # an optional import's guard, as in trimesh
    time.sleep(1.0)
except BaseException:
    print("swallowed", flush=True)
"""

_PROGRAM = """
import sys, time
sys.path.insert(0, {folder!r})
from sfc_pin import stops
try:
    with stops.handled_stops():
        with stops.held_stops():
            import swallowing
        print("imported", flush=True)
        time.sleep(30)
        print("not stopped", flush=True)
except stops.Terminated as exc:
    sys.exit(128 + exc.signum)
except KeyboardInterrupt:
    sys.exit(130)
"""


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_stop_during_a_swallowing_import_is_raised_after_it(tmp_path, signum):
    """The signal arrives inside an import whose guard catches BaseException: it is held
    (the guard sees nothing), then raised once the import is over: status 128 + N, well
    before the program's own end."""
    (tmp_path / "swallowing.py").write_text(_SWALLOWING)
    program = textwrap.dedent(_PROGRAM.format(folder=str(tmp_path)))
    process = subprocess.Popen([sys.executable, "-c", program], cwd=ROOT,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert process.stdout is not None
        assert process.stdout.readline().strip() == "importing"
        sent = time.monotonic()
        process.send_signal(signum)
        out, err = process.communicate(timeout=60)
        took = time.monotonic() - sent
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 128 + signum, (out, err)
    assert "swallowed" not in out and "not stopped" not in out
    assert took < STOP_WITHIN
