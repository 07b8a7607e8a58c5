"""The campaign's fork server ends as soon as the process that started it is gone, even in
the middle of importing the run code, so that it never keeps a stopped command's output
pipe open (``sfc-pin campaign ... | tee log`` ends with the command)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

#: A starter that launches a child importing the fork server's first module as the pool
#: does (its process id in the environment), with the child's output on our pipe, and
#: exits at once.
STARTER = textwrap.dedent("""
    import os, subprocess, sys
    from sfc_pin.fork_server import STARTER_VARIABLE
    subprocess.Popen([sys.executable, "-c",
                      "import sfc_pin.fork_server; print('imported', flush=True)"],
                     env={**os.environ, STARTER_VARIABLE: str(os.getpid())})
""")


@pytest.mark.slow
def test_the_fork_server_ends_with_its_starter_before_importing_the_run_code():
    """The starter exits right after starting the child: the child ends without finishing
    the run code's import (it never prints), and the pipe it shared closes."""
    proc = subprocess.run([sys.executable, "-c", STARTER], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "imported" not in proc.stdout and proc.stderr == ""


def test_the_run_code_is_what_the_workers_run():
    """The fork server's module imports the module the pool workers run their batches from,
    and the pool starts its fork server with that module first."""
    from sfc_pin import fork_server
    from sfc_pin.campaign import engines, run

    assert run.__name__ in fork_server.RUN_CODE
    assert engines.run_batch.__module__ in fork_server.RUN_CODE
    assert engines.FORK_SERVER_PRELOAD[0] == fork_server.__name__
    assert not fork_server._watcher.is_alive()  # imported here without a starter: no watch


#: A child that registers an exit handler, then imports the fork server's first module.
TEAR_DOWN = ("import atexit; atexit.register(print, 'torn down', flush=True); "
             "import sfc_pin.fork_server; print('imported', flush=True)")


@pytest.mark.parametrize("started", [True, False])
def test_the_fork_server_skips_the_tear_down_only_when_a_starter_started_it(started):
    """A server whose starter is alive (this test) imports the run code, then exits without
    the interpreter's tear-down: exit handlers registered before it never run. Imported by
    another program, the module leaves the exit as it is."""
    import os

    from sfc_pin.fork_server import STARTER_VARIABLE

    env = {k: v for k, v in os.environ.items() if k != STARTER_VARIABLE}
    if started:
        env[STARTER_VARIABLE] = str(os.getpid())
    proc = subprocess.run([sys.executable, "-c", TEAR_DOWN], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "imported" in proc.stdout
    assert ("torn down" in proc.stdout) is not started
