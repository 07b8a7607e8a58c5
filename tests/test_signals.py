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
    """A server that exits before giving its address raises OutputError (field "meshcat"),
    not a bare RuntimeError."""
    from sfc_pin.errors import OutputError
    from sfc_pin.viz import meshcat_server

    monkeypatch.setattr(meshcat_server.sys, "executable", "/bin/false")
    with pytest.raises(OutputError, match="exited with status 1") as raised:
        meshcat_server.start_meshcat()
    assert raised.value.field == "meshcat"


_DRAW_AFTER_THE_DRAWING_IMPORTS = textwrap.dedent("""
    import sys
    from sfc_pin.app.needs import DRAWING
    from sfc_pin.stops import import_quietly

    import_quietly(DRAWING)
    def compiled():
        return {n for n, m in list(sys.modules.items())
                if str(getattr(m, "__file__", "")).endswith((".so", ".pyd"))}
    before = compiled()
    from sfc_pin.viz.plots import pyplot
    plt = pyplot()
    fig, (ax, low) = plt.subplots(2, 1, layout="constrained")
    ax.plot([0.0, 1.0], [0.0, 1.0], label="a")
    ax.legend()
    ax.set_title("x [deg]")
    low.semilogy([1.0, 2.0], [1.0, 10.0])
    fig.savefig(sys.argv[1])
    plt.close(fig)
    print(sorted(compiled() - before))
""")

#: The commands that draw, each by its own path to the drawing imports: its module's NEEDS
#: (reproduce, campaign, identify) or the --plot option (track, check).
DRAWING_COMMANDS = [["reproduce"], ["campaign", "--example", "arm-payload"],
                    ["identify", "cicese_arm2"], ["track", "cicese_arm2", "--plot", "t.png"],
                    ["check", "paper", "--plot", "b.png"]]


@pytest.mark.parametrize("command", DRAWING_COMMANDS)
def test_commands_that_draw_hold_the_drawing_imports(command):
    """Every command that draws imports all of DRAWING with stops held (its held imports,
    sfc_pin.app.needs, include the whole tuple)."""
    from sfc_pin.app.cli import build_parser
    from sfc_pin.app.needs import DRAWING, needs

    held = needs(build_parser().parse_args(command))
    assert set(DRAWING) <= set(held), sorted(set(DRAWING) - set(held))


def test_drawing_starts_no_compiled_module_after_the_drawing_imports(tmp_path):
    """Once DRAWING is imported, drawing a figure starts no compiled module; a command's
    held imports include DRAWING (the test above) and importing more only leaves less to
    start, so no command that draws starts one either. (A SIGTERM that arrived while the Agg
    backend's started at the first figure came out as its ImportError "initialization
    failed", a traceback and status 1, from `reproduce`.)"""
    proc = subprocess.run([sys.executable, "-c", _DRAW_AFTER_THE_DRAWING_IMPORTS,
                           str(tmp_path / "f.png")],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]", proc.stdout
    assert (tmp_path / "f.png").stat().st_size > 0
