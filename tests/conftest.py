"""Shared fixtures: the paper's arm and paths."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

import sfc_pin

ROOT = Path(__file__).resolve().parents[1]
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
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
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
