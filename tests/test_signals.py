"""Signals: library code installs no handler; a meshcat server dies with its parent even
when the parent is killed by SIGKILL; the command line turns SIGTERM into a clean stop."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

PACKAGE_ROOT = Path(__file__).resolve().parents[1]
CATCHABLE = (signal.SIGTERM, signal.SIGHUP, signal.SIGINT)

pytest.importorskip("meshcat")


def _gone(pid: int) -> bool:
    """Whether no process (or only a zombie) has id ``pid``."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(") ", 1)[1].startswith("Z")
    except FileNotFoundError:
        return True


def _wait_gone(pid: int, deadline_s: float = 20.0) -> bool:
    """Poll until ``pid`` is gone or the deadline passes (a bound, not a measured time)."""
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if _gone(pid):
            return True
        time.sleep(0.05)
    return _gone(pid)


def test_meshcat_server_installs_no_signal_handler():
    """Starting and stopping a server leaves every signal disposition as it was."""
    from sfc_pin.viz.meshcat_server import start_meshcat

    before = {sig: signal.getsignal(sig) for sig in CATCHABLE}
    with start_meshcat() as srv:
        during = {sig: signal.getsignal(sig) for sig in CATCHABLE}
        pid = srv.pid
    assert during == before
    assert {sig: signal.getsignal(sig) for sig in CATCHABLE} == before
    assert _wait_gone(pid)


_PROGRAM = textwrap.dedent("""
    import time
    from sfc_pin.viz.meshcat_server import start_meshcat
    srv = start_meshcat()
    print(srv.pid, flush=True)
    while True:
        time.sleep(0.05)
""")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux")
def test_server_dies_with_a_parent_killed_by_sigkill():
    """SIGKILL runs no cleanup in the parent; the kernel still takes the server down."""
    env = {**os.environ, "PYTHONPATH": str(PACKAGE_ROOT)}
    prog = subprocess.Popen([sys.executable, "-c", _PROGRAM], stdout=subprocess.PIPE,
                            env=env, text=True)
    try:
        server = int(prog.stdout.readline())
        assert not _gone(server)
        prog.send_signal(signal.SIGKILL)
        assert prog.wait(timeout=30) == -signal.SIGKILL
    finally:
        if prog.poll() is None:
            prog.kill()
            prog.wait()
        prog.stdout.close()
    if not _wait_gone(server):
        os.kill(server, signal.SIGKILL)
        pytest.fail(f"meshcat server {server} outlived its parent killed by SIGKILL")


def test_server_start_failure_is_a_package_error(monkeypatch):
    """A server that exits before giving its address raises ViewerError, not RuntimeError."""
    from sfc_pin.errors import ViewerError
    from sfc_pin.viz import meshcat_server

    monkeypatch.setattr(meshcat_server.sys, "executable", "/bin/false")
    with pytest.raises(ViewerError, match="exited with status 1"):
        meshcat_server.start_meshcat()
