"""Shared fixtures: the paper's arm and paths."""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import sfc_pin

ROOT = Path(__file__).resolve().parents[1]

# A shell starts a background job with Ctrl-C ignored (``.ci/run`` runs the slow tier beside
# the fast one); the command line rightly leaves an ignored signal alone, so the tests that
# send Ctrl-C to the processes they start give this session Python's own handler back, which
# its children then start with.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
ARM_URDF = ROOT / "urdf" / "cicese_arm2.urdf"


@pytest.fixture(scope="session")
def arm() -> sfc_pin.Robot:
    """The CICESE two-link arm loaded from the repository's URDF."""
    return sfc_pin.load_robot(ARM_URDF)


def require(module: str):
    """Import an optional test dependency: skip without it on a developer's machine, fail
    under CI (``CI=true``), where the test extra installs everything."""
    import importlib
    import os

    if os.environ.get("CI", "").lower() in ("1", "true", "yes"):
        return importlib.import_module(module)
    return pytest.importorskip(module)


def sfc_pin_cli(*args: str, cwd: Path | None = None, stdin: str | None = None,
                **_: object) -> subprocess.CompletedProcess[str]:
    """``sfc-pin ARGS`` run in this process (``main`` as the console script calls it), its
    output captured: the status, stdout and stderr a subprocess would give, without the
    second or two a new interpreter takes to import everything. Tests of what only a
    process shows (signals, closed pipes, servers left running) start one instead."""
    from sfc_pin.app.cli import main

    out, err = io.StringIO(), io.StringIO()
    here = os.getcwd()
    stdin_before = sys.stdin
    try:
        if cwd is not None:
            os.chdir(cwd)
        sys.stdin = io.StringIO(stdin or "")
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
                warnings.catch_warnings():
            # the filters of a new interpreter, not pytest's (which shows DeprecationWarning)
            for category in (DeprecationWarning, PendingDeprecationWarning, ImportWarning,
                             ResourceWarning):
                warnings.simplefilter("ignore", category)
            try:
                status = main(list(args))
            except SystemExit as exc:  # argparse's own exits (--help, usage errors)
                status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None
                                                                      else 1)
    finally:
        sys.stdin = stdin_before
        os.chdir(here)
    return subprocess.CompletedProcess(["sfc-pin", *args], status, out.getvalue(),
                                       err.getvalue())


@pytest.fixture(scope="session")
def finished_campaign(tmp_path_factory) -> tuple[Path, Path]:
    """The tiny campaign (``tests.test_campaign_support.TINY``) run to its end by
    ``sfc-pin campaign --jobs 1``, figures included: (campaign file, output folder). Read
    it only; a test that changes it works on a copy (:func:`copy_of`)."""
    from tests.test_campaign_support import campaign, write_campaign

    folder = tmp_path_factory.mktemp("finished")
    path = write_campaign(folder)
    out = folder / "out"
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet") == 0
    return path, out


def copy_of(folder: Path, where: Path) -> Path:
    """A copy of ``folder`` at ``where`` (a finished fixture a test may change)."""
    import shutil

    return Path(shutil.copytree(folder, where))


@pytest.fixture(scope="session")
def paper_outcome():
    """The paper's 10 s reference run of every law, gain search included (read only)."""
    from sfc_pin.runs.paper import run_paper_experiment

    return run_paper_experiment()
