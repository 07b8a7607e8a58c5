"""Shared fixtures: the paper's arm and paths."""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import sfc_pin

ROOT = Path(__file__).resolve().parents[1]

# A shell starts a background job with Ctrl-C ignored, and nohup starts a command with
# SIGHUP ignored; the command line rightly leaves an ignored signal alone, so the tests that
# send these signals to the processes they start give this session Python's own handlers
# back, which its children then start with.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)
for _stop in (signal.SIGHUP, signal.SIGTERM):
    if signal.getsignal(_stop) is signal.SIG_IGN:
        signal.signal(_stop, signal.SIG_DFL)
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


#: Runs each script given (a JSON list of [SCRIPT, ARG...]) as ``python SCRIPT ARG...``
#: would (as ``__main__``, its folder first on sys.path, its own argv), one after the other
#: in one interpreter, and prints one JSON line per script: its exit status, stdout, stderr.
_SCRIPT_RUNNER = """
import contextlib, io, json, os, runpy, sys
for path, *args in json.loads(sys.argv[1]):
    out, err, status = io.StringIO(), io.StringIO(), 0
    sys.argv, sys.path[0] = [path, *args], os.path.dirname(path)
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            runpy.run_path(path, run_name="__main__")
        except SystemExit as exc:
            status = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    print(json.dumps([status, out.getvalue(), err.getvalue()]), flush=True)
"""


def run_scripts(*argvs: list[str]) -> list[tuple[int, str, str]]:
    """Each script of scripts/ run with its arguments (``[name, arg, ...]``), the scripts
    run in one process: (exit status, stdout, stderr) of each."""
    runs = [[str(ROOT / "scripts" / name), *args] for name, *args in argvs]
    proc = subprocess.run([sys.executable, "-c", _SCRIPT_RUNNER, json.dumps(runs)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert len(lines) == len(argvs), proc.stdout
    return [(int(status), out, err) for status, out, err in map(json.loads, lines)]


@pytest.fixture(scope="session")
def finished_campaign(tmp_path_factory) -> tuple[Path, Path]:
    """The tiny campaign (``tests.test_campaign_support.TINY``, two of its factors varied:
    the payload and the encoder, so three figures) run to its end by ``sfc-pin campaign
    --jobs 1``, figures included: (campaign file, output folder). Read it only; a test that
    changes it works on a copy (:func:`copy_of`)."""
    from tests.test_campaign_support import campaign, write_campaign

    folder = tmp_path_factory.mktemp("finished")
    path = write_campaign(folder, vary={"payload": [0.0, 1.0], "encoder": [4096, 16384, 65536]})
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


# --- running both tiers on several workers (pytest-xdist, as .ci/run does) ---------------

#: Session and module fixtures cheap enough to be built again in each worker (they would
#: otherwise tie hundreds of tests to one worker).
CHEAP_SHARED = {"arm"}
#: Tests that must not overlap each other, by marker or module: one worker runs each set in
#: turn (Chromium's renders; stop signals timed from a process's start).
SERIAL = {"browser": "browser", "test_signal_timing": "signal_timing"}
#: The slow tier's longest tests and sets first (by module), so that no long test is left
#: for the end while the other worker has finished: the order of `--durations`, longest
#: first. Every other slow test follows, then the signal sweeps (timed from a process's
#: start, they run once the campaigns on a pool or on Dask, which load both cores, have
#: been handed out), then the fast tier.
LONGEST_FIRST = ["test_packaging", "test_browser", "test_paper_experiment",
                 "test_loading_side_effects", "test_bench", "test_campaign_reliability",
                 "test_campaign_engines", "test_readme", "test_cli", "test_campaign_cli",
                 "test_all_robots", "test_crosscheck"]
SLOW_LAST = ["test_signal_timing"]


def _shared_keys(item: pytest.Item) -> set[str]:
    """What ties ``item`` to other tests on one worker: each session or module fixture of
    the test suite it uses (a module's own by module), and its serial set."""
    keys = set()
    for name, defs in item._fixtureinfo.name2fixturedefs.items():
        fixture = defs[-1]
        if name in CHEAP_SHARED or fixture.scope not in ("session", "module"):
            continue
        if not Path(fixture.func.__code__.co_filename).is_relative_to(ROOT / "tests"):
            continue  # pytest's own (tmp_path_factory ...)
        keys.add(f"{name}" if fixture.scope == "session" else f"{item.module.__name__}.{name}")
    for marker, group in SERIAL.items():
        if item.get_closest_marker(marker) or item.module.__name__.endswith(marker):
            keys.add(group)
    return keys


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``-n``, with ``--dist loadgroup``): the tests that share an
    expensive fixture, or must not overlap, get one ``xdist_group`` (so that the fixture is
    built once and the serial sets run in turn), and the slow tier's longest sets come
    first. Without ``-n`` nothing changes."""
    if not hasattr(config, "workerinput"):
        return
    parent: dict[str, str] = {}

    def find(key: str) -> str:
        while parent.setdefault(key, key) != key:
            key = parent[key]
        return key

    keyed = [(item, sorted(_shared_keys(item))) for item in items]
    for _, keys in keyed:
        for key in keys[1:]:
            parent[find(key)] = find(keys[0])
    for item, keys in keyed:
        if keys:
            item.add_marker(pytest.mark.xdist_group(find(keys[0])))

    order = [*LONGEST_FIRST, "", *SLOW_LAST]  # "": any other slow test

    def rank(item: pytest.Item) -> int:
        if item.get_closest_marker("slow") is None:
            return len(order)
        module = item.module.__name__.rsplit(".", 1)[-1]
        return order.index(module if module in order else "")

    items.sort(key=rank)
