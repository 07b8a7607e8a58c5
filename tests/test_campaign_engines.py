"""Engines: the same rows from one job, a process pool, a local Dask cluster and a running
Dask cluster; resume after SIGKILL of the process group; Ctrl-C stops the workers."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sfc_pin.campaign import engines
from sfc_pin.campaign.engines import LOCAL_CLUSTER_CONFIG, MAX_BATCH, batches, check_engine
from sfc_pin.campaign.run import RunKey
from sfc_pin.campaign.store import read_rows
from sfc_pin.errors import SettingsError
from tests.conftest import require
from tests.test_campaign_support import (
    LONG,
    NotDaskServer,
    campaign,
    rows_without_wall,
    write_campaign,
)

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: Longest wait for a process to start, write or stop [s] (a bound, not a timing).
PATIENCE = 120.0


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny campaign with --jobs 1: (campaign file, its runs.csv)."""
    folder = tmp_path_factory.mktemp("reference")
    path = write_campaign(folder)
    assert campaign(str(path), "--out", str(folder / "out"), "--jobs", "1", "--quiet",
                    "--no-plots") == 0
    return path, folder / "out" / "runs.csv"


def test_process_pool_gives_the_rows_of_one_job(reference, tmp_path):
    """--jobs 2: the same rows (all but wall_s), sorted by run id."""
    path, rows = reference
    assert campaign(str(path), "--out", str(tmp_path / "o"), "--jobs", "2", "--quiet",
                    "--no-plots") == 0
    assert rows_without_wall(tmp_path / "o" / "runs.csv") == rows_without_wall(rows)
    assert len(rows_without_wall(rows)) == 8


def test_local_dask_cluster_gives_the_rows_of_one_job(reference, tmp_path, capfd):
    """--engine dask (a local cluster of 2 workers, shut down afterwards): the same rows,
    and no word from Dask on stderr while another program holds Dask's default HTTP port
    (8787, where a second cluster's scheduler would warn that it moved)."""
    path, rows = reference
    with socket.socket() as held:
        try:
            held.bind(("127.0.0.1", 8787))
            held.listen(1)
        except OSError:  # held already: the same condition
            pass
        capfd.readouterr()
        assert campaign(str(path), "--out", str(tmp_path / "o"), "--engine", "dask", "--jobs",
                        "2", "--quiet", "--no-plots") == 0
        err = capfd.readouterr().err
    assert "8787" not in err and "HTTP" not in err, err
    assert rows_without_wall(tmp_path / "o" / "runs.csv") == rows_without_wall(rows)


def _stop(process: subprocess.Popen) -> None:
    """Stop a process started in its own session, and its children."""
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGTERM)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def _wait_for(condition, what: str) -> None:
    end = time.monotonic() + PATIENCE
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.05)


def test_running_dask_scheduler_and_worker(reference, tmp_path):
    """A `dask scheduler` and a `dask worker` started here on 127.0.0.1; the campaign runs
    on them through --scheduler and gives the rows of one job; both are stopped after."""
    path, rows = reference
    dask = str(Path(sys.executable).parent / "dask")
    info = tmp_path / "scheduler.json"
    log = (tmp_path / "dask.log").open("w")
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(info)], stdout=log, stderr=log, start_new_session=True)
    worker = None
    try:
        # started at once, the worker reads the address from the scheduler's file when the
        # scheduler has written it (waiting up to its death timeout): both start together
        worker = subprocess.Popen(
            [dask, "worker", "--scheduler-file", str(info), "--nworkers", "1", "--nthreads",
             "1", "--host", "127.0.0.1", "--no-dashboard", "--death-timeout",
             f"{PATIENCE:g}"], stdout=log, stderr=log, start_new_session=True, cwd=tmp_path)
        _wait_for(lambda: info.exists() and info.stat().st_size > 0, "the scheduler file")
        address = json.loads(info.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        assert campaign(str(path), "--out", str(tmp_path / "o"), "--scheduler", address,
                        "--quiet", "--no-plots") == 0
        assert rows_without_wall(tmp_path / "o" / "runs.csv") == rows_without_wall(rows)
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)
        log.close()
    assert scheduler.returncode is not None
    assert worker is not None and worker.returncode is not None


def _closed_port() -> str:
    """The address of a loopback port nothing listens on (bound, then closed again)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{s.getsockname()[1]}"


@pytest.mark.parametrize(("kind", "fragment"), [
    ("silent", "no Dask handshake within 1 s (is it a Dask scheduler?)"),
    ("http", "the server does not speak Dask's protocol"),
    ("close", "the server closed the connection without a Dask handshake"),
    ("none", "nothing accepted a connection within 1 s"),
    ("name", ""),  # the resolver's words
])
def test_a_scheduler_that_is_not_dask_is_one_line(tmp_path, capfd, monkeypatch, kind,
                                                   fragment):
    """--scheduler at a server that says nothing, answers HTTP, closes the connection at once,
    at a port nothing listens on, or at a name that does not resolve: status 2 and one line
    on stderr, from the file descriptor (no log line or traceback of asyncio or Dask),
    naming the address and why; within a bound of the connection timeout, before any
    file."""
    require("distributed")
    monkeypatch.setattr(engines, "CONNECT_TIMEOUT", 1.0)
    server = NotDaskServer(kind) if kind in ("silent", "http", "close") else None
    address = server.address if server is not None else \
        _closed_port() if kind == "none" else "tcp://no-such-host.invalid:8786"
    path = write_campaign(tmp_path, robots=["cicese_arm2"])  # no warning of its own
    began = time.monotonic()
    try:
        status = campaign(str(path), "--out", str(tmp_path / "o"), "--scheduler", address,
                          "--quiet")
    finally:
        if server is not None:
            server.close()
    took = time.monotonic() - began
    err = capfd.readouterr().err
    assert status == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith(f"error: --scheduler: cannot reach a Dask scheduler at {address}: "
                          f"{fragment}"), err
    assert kind != "name" or "within" not in err, err  # at once, not after the retries
    assert took < PATIENCE  # a bound (the waits are 1 s and 2 s), not a timing
    assert not (tmp_path / "o").exists()


def test_the_scheduler_probe_runs_beside_a_running_event_loop():
    """Called from a coroutine (a notebook's cell runs in an event loop), the probe of a
    server that answers HTTP still refuses it with the one-line error."""
    require("distributed")
    server = NotDaskServer("http")

    async def cell() -> None:
        engines._probe_scheduler(server.address, 1.0)

    try:
        with pytest.raises(SettingsError, match="does not speak Dask's protocol"):
            asyncio.run(cell())
    finally:
        server.close()


def test_the_scheduler_address_is_checked_into_the_clients_form():
    """check_engine gives the address the client takes (a bare HOST:PORT as tcp://), None
    without a scheduler, and refuses a scheduler without the Dask engine."""
    assert check_engine("dask", 1, "127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert check_engine("dask", 1, " tcp://[::1]:8786 ") == "tcp://[::1]:8786"
    assert check_engine("dask", 1) is None and check_engine("process", 2) is None
    with pytest.raises(SettingsError, match=r"^--scheduler: only with --engine dask$"):
        check_engine("process", 1, "tcp://127.0.0.1:8786")


def _longer_campaign(folder: Path) -> Path:
    """80 short runs on the arm (LONG): long enough to be interrupted half-way."""
    return write_campaign(folder, **LONG)


def _start(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sfc_pin", "campaign", str(path), "--out", str(out), "--jobs",
         "2", "--quiet", "--no-plots", *extra], cwd=ROOT, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _rows(out: Path) -> int:
    runs = out / "runs.csv"
    return len(read_rows(runs)) if runs.exists() else 0


def _interrupted(path: Path, out: Path, signum: int, *extra: str) -> tuple[int, bytes]:
    """Start the campaign on 2 workers, send ``signum`` to its whole process group once 10
    rows are written, wait until no process of the group is left; (status, stderr)."""
    process = _start(path, out, *extra)
    try:
        _wait_for(lambda: _rows(out) >= 10 or process.poll() is not None, "the first rows")
        os.killpg(process.pid, signum)
        _, err = process.communicate(timeout=PATIENCE)
    finally:
        _stop(process)
    _wait_for(lambda: _group_gone(process.pid), "every process of the group to end")
    return process.returncode, err


def test_resume_after_sigkill_of_the_process_group(tmp_path):
    """SIGKILL to the campaign and its workers half-way: --resume completes it, the rows
    written before are kept byte for byte, and no run is missing or duplicated."""
    path = _longer_campaign(tmp_path)
    out = tmp_path / "out"
    _interrupted(path, out, signal.SIGKILL)
    before = (out / "runs.csv").read_bytes()
    written = before[:before.rfind(b"\n") + 1]
    assert 10 <= _rows(out) < 80, "the campaign was not interrupted half-way"
    assert campaign(str(path), "--out", str(out), "--resume", "--jobs", "2", "--quiet",
                    "--no-plots") == 0
    after = (out / "runs.csv").read_bytes()
    assert after.startswith(written)
    ids = [r.run_id for r in read_rows(out / "runs.csv")]
    assert len(ids) == len(set(ids)) == 80
    straight = tmp_path / "straight"  # in this process: no pool to start for the reference
    assert campaign(str(path), "--out", str(straight), "--jobs", "1", "--quiet", "--no-plots") == 0
    assert rows_without_wall(out / "runs.csv") == rows_without_wall(straight / "runs.csv")


#: SIGTERM on the pool is swept over five moments in test_signal_timing.py; both engines
#: take the one stop handler, so the pool's SIGINT and Dask's two signals cover the rest.
@pytest.mark.parametrize(("engine", "signum"), [
    ("process", signal.SIGINT), ("dask", signal.SIGINT), ("dask", signal.SIGTERM)])
def test_interrupt_stops_the_workers_and_leaves_a_valid_file(tmp_path, engine, signum):
    """Ctrl-C (SIGINT to the process group) or SIGTERM half-way: exit status 128 + the
    signal (130, 143), no process of the group left (on Dask: nor its workers or the fork
    server they come from), every line of runs.csv complete, no traceback, error or warning
    of a worker, and the message says how to resume."""
    if engine == "dask":
        require("distributed")
    path = _longer_campaign(tmp_path)
    out = tmp_path / "out"
    status, err = _interrupted(path, out, signum, "--engine", engine)
    assert status == 128 + signum, err
    assert b"--resume completes the campaign" in err
    assert b"Traceback" not in err and b"ERROR" not in err, err  # workers end quietly
    assert b"Warning" not in err, err
    data = (out / "runs.csv").read_bytes()
    assert data.endswith(b"\n")
    assert 10 <= _rows(out) < 80
    said = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    assert f"{said}: {_rows(out)} of 80 runs are in".encode() in err, err


def _group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def test_batches_cover_the_runs_in_order():
    """Batches are consecutive, cover every run once, start large and shrink to single runs
    at the end (no worker idles long behind another's large batch)."""
    keys = [RunKey("r", "c", i) for i in range(400)]
    parts = batches(keys, 2)
    assert [k for part in parts for k in part] == keys
    sizes = [len(p) for p in parts]
    assert sizes[0] == MAX_BATCH and max(sizes) <= MAX_BATCH
    assert sizes == sorted(sizes, reverse=True), sizes
    assert sizes[-2 * 2:] == [1] * 4  # the last runs go out one by one to both workers
    assert len(parts) < 40  # but the per-task overhead is paid for few of them
    assert batches(keys[:3], 8) == [[k] for k in keys[:3]]
    assert batches([], 2) == []


def test_local_cluster_settings_are_dask_settings():
    """Every setting the local cluster changes is one Dask knows (a renamed key would be
    ignored silently)."""
    require("distributed")
    dask = require("dask")
    for key, value in LOCAL_CLUSTER_CONFIG.items():
        default = dask.config.get(key)  # raises KeyError for an unknown key
        assert type(default) is type(value), key
