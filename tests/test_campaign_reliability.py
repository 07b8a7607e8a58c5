"""Campaign reliability, one test (or a few) per red-team finding: one writer per folder,
dead pool workers, the --jobs cap, upfront size checks, resume integrity (input hashes,
every kept cell), the Dask scheduler's handshake and loss, and the one-line errors."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest

from sfc_pin.campaign import engines, load_campaign, run_campaign_folder
from sfc_pin.campaign.run import plan, run_batch
from sfc_pin.campaign.store import LOCK_FILE, lock_folder, read_rows
from sfc_pin.errors import SettingsError
from tests.conftest import ARM_URDF, require
from tests.test_campaign_support import LONG, NotDaskServer, campaign, toml_text, write_campaign

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
#: Longest wait for a process to start, write or stop [s] (a bound, not a timing).
PATIENCE = 120.0
#: The arm alone, 2 controllers x 3 samples of 0.5 s: a few seconds on one job.
SMALL = {"robots": ["cicese_arm2"], "runs": 3}


def _one_line_error(err: str, fragment: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert fragment in lines[0], err
    assert "Traceback" not in err


def _start(path: Path, out: Path, *extra: str, stderr=subprocess.PIPE) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sfc_pin", "campaign", str(path), "--out", str(out), "--quiet",
         "--no-plots",
         *extra], cwd=ROOT, start_new_session=True, stdout=subprocess.DEVNULL, stderr=stderr,
        text=True)


def _rows(out: Path) -> int:
    runs = out / "runs.csv"
    return len(read_rows(runs)) if runs.exists() else 0


def _wait_for(condition, what: str) -> None:
    end = time.monotonic() + PATIENCE
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"gave up waiting for {what}")
        time.sleep(0.02)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)


# --- 1. one campaign process per folder ---------------------------------------------------

def test_a_held_folder_refuses_a_second_writer(tmp_path, capsys):
    """While a process holds the folder, a campaign into it (fresh or --resume) is a
    one-line error with status 2 naming the holder, and writes nothing; once released, the
    campaign runs, and leaves no lock file behind."""
    path = write_campaign(tmp_path, **SMALL)
    out = tmp_path / "out"
    lock = lock_folder(out)
    try:
        for extra in ((), ("--resume",)):
            assert campaign(str(path), "--out", str(out), "--jobs", "1", *extra) == 2
            _one_line_error(capsys.readouterr().err,
                            f"is in use by another campaign (process {os.getpid()})")
            assert [p.name for p in out.iterdir()] == [LOCK_FILE]
        with pytest.raises(SettingsError, match="in use by another campaign"):
            run_campaign_folder(load_campaign(path), out, jobs=1, plots=False)
    finally:
        lock.release()
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet", "--no-plots") == 0
    assert not (out / LOCK_FILE).exists() and _rows(out) == 6


def _lock_holder(out: Path, pids: set[int]) -> int:
    """The pid in ``pids`` that the folder's lock file names, once it names one."""
    end = time.monotonic() + PATIENCE
    while time.monotonic() < end:
        with contextlib.suppress(OSError):
            text = (out / LOCK_FILE).read_text().strip()
            if text.isdigit() and int(text) in pids:
                return int(text)
        time.sleep(0.005)
    raise AssertionError("gave up waiting for a campaign to take the folder")


@pytest.mark.parametrize("resume", [False, True])
def test_two_campaigns_at_once_on_one_folder(tmp_path, resume):
    """Two processes started together on one empty folder (both fresh, or both --resume):
    one completes (status 0), the other is refused with one line (status 2), and the file
    holds each run once. The winner is paused (SIGSTOP) as soon as the lock file names it,
    until the other has ended: the two runs overlap however fast either one is."""
    path = write_campaign(tmp_path, **LONG)
    out = tmp_path / "out"
    extra = ("--resume",) if resume else ()
    first, second = (_start(path, out, "--jobs", "1", *extra) for _ in range(2))
    processes = {p.pid: p for p in (first, second)}
    try:
        holder = _lock_holder(out, set(processes))
        os.killpg(holder, signal.SIGSTOP)
        try:
            loser = next(p for pid, p in processes.items() if pid != holder)
            _, loser_err = loser.communicate(timeout=PATIENCE)
        finally:
            os.killpg(holder, signal.SIGCONT)
        processes[holder].communicate(timeout=PATIENCE)
    finally:
        _stop(first)
        _stop(second)
    assert (processes[holder].returncode, loser.returncode) == (0, 2), loser_err
    _one_line_error(loser_err, "is in use by another campaign")
    ids = [r.run_id for r in read_rows(out / "runs.csv")]
    assert len(ids) == len(set(ids)) == 80


# --- 2. a dead pool worker ------------------------------------------------------------------

def _killing_batch(spec, batch, contexts=None):
    """run_batch, but the worker dies (SIGKILL, as the out-of-memory killer does) on the ctc
    run of sample 1."""
    if any(k.controller == "ctc" and k.sample == 1 for k in batch):
        os.kill(os.getpid(), signal.SIGKILL)
    return run_batch(spec, batch, contexts)


def test_a_run_that_kills_its_worker_becomes_a_failed_row(tmp_path, monkeypatch):
    """A run whose worker dies every time: the pool breaks, the runs in flight are redone
    one by one, that run is a `failed` row naming SIGKILL (with its factors as planned),
    every other run is there once, nothing hangs, and a resume keeps every row."""
    monkeypatch.setattr(engines, "run_batch", _killing_batch)
    path = write_campaign(tmp_path, **SMALL)
    spec = load_campaign(path)
    began = time.monotonic()
    outcome = run_campaign_folder(spec, tmp_path / "o", jobs=2, plots=False)
    assert time.monotonic() - began < PATIENCE
    rows = {r.run_id: r for r in outcome.rows}
    assert sorted(rows) == sorted(k.run_id for k in plan(spec))
    dead = rows["cicese_arm2/ctc/000001"]
    assert dead.status == "failed"
    assert "signal 9 SIGKILL" in dead.message and "retried once" in dead.message
    assert dead.payload == rows["cicese_arm2/sfc/000001"].payload is not None
    assert all(r.status != "failed" for i, r in rows.items() if i != dead.run_id)
    before = (tmp_path / "o" / "runs.csv").read_bytes()
    again = run_campaign_folder(spec, tmp_path / "o", jobs=2, resume=True, plots=False)
    assert again.resumed_runs == 6 and (tmp_path / "o" / "runs.csv").read_bytes() == before


def _dying_batch(spec, batch, contexts=None):
    """A batch whose worker dies by SIGKILL at once."""
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_dead_workers_signal_is_read_every_time(monkeypatch):
    """Forty workers killed by SIGKILL, each named by its signal: the exit code is read once
    the executor's own thread has joined the worker (two readers of the fork server's pipe
    at once leave one with EOF, status 255: about 1 in 60 on a busy machine before)."""
    monkeypatch.setattr(engines, "run_batch", _dying_batch)
    causes = []
    for _ in range(40):
        lane = engines._Lane(None, {})
        future = lane.submit([])
        with pytest.raises(BrokenProcessPool):
            future.result(timeout=PATIENCE)
        causes.append(lane.cause())
        lane.stop()
    assert all("signal 9 SIGKILL" in c for c in causes), sorted(set(causes))


def _children(pid: int) -> list[int]:
    """The child processes of ``pid``."""
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _workers(pid: int) -> list[int]:
    """The pool workers of campaign process ``pid``: the children of its fork server."""
    servers = [c for c in _children(pid)
               if b"forkserver" in Path(f"/proc/{c}/cmdline").read_bytes()]
    return [w for server in servers for w in _children(server)]


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs /proc")
def test_sigkill_of_a_pool_worker_mid_campaign(tmp_path):
    """SIGKILL of one worker of a running `--jobs 2` campaign: the campaign goes on and
    ends with status 0, every run once and none failed (the runs in flight were redone)."""
    path = write_campaign(tmp_path, **LONG)
    out = tmp_path / "out"
    process = _start(path, out, "--jobs", "2")
    try:
        _wait_for(lambda: _rows(out) >= 4 or process.poll() is not None, "the first rows")
        workers = _workers(process.pid)
        assert workers, "no worker process found"
        os.kill(workers[0], signal.SIGKILL)
        _, err = process.communicate(timeout=PATIENCE)
    finally:
        _stop(process)
    assert process.returncode == 0, err
    rows = read_rows(out / "runs.csv")
    assert len(rows) == len({r.run_id for r in rows}) == 80
    assert all(r.status != "failed" for r in rows)


# --- 3. the --jobs cap ----------------------------------------------------------------------

def test_jobs_are_capped(tmp_path, capsys):
    """--jobs beyond JOBS_PER_CPU x cores is a one-line error before anything is written;
    the cap is in --help and the command's constant is the engines'."""
    from sfc_pin.app.commands import campaign as command

    path = write_campaign(tmp_path, **SMALL)
    cap = engines.max_jobs()
    assert cap == engines.JOBS_PER_CPU * (os.cpu_count() or 1)
    assert command.JOBS_PER_CPU == engines.JOBS_PER_CPU
    assert campaign(str(path), "--out", str(tmp_path / "o"), "--jobs", str(cap + 1)) == 2
    _one_line_error(capsys.readouterr().err, f"--jobs: at most {cap}")
    assert not (tmp_path / "o").exists()
    with pytest.raises(SystemExit):
        campaign("--help")
    assert f"at most {engines.JOBS_PER_CPU} per core" in " ".join(capsys.readouterr().out.split())


# --- 6. sizes checked upfront ---------------------------------------------------------------

@pytest.mark.parametrize(("change", "fragment"), [
    ({"runs": 10**12}, "rows; at most 1,000,000 rows"),
    ({"runs": 300_000, "controllers": ["sfc", "ctc"], "robots": ["cicese_arm2", "ur5"]},
     "1,200,000 rows"),
    ({"substeps": 10**8}, "substeps: at most 10,000"),
    ({"substeps": 5000, "duration": 100.0, "transient": 1.0}, "integration steps per run"),
    ({"duration": 1e6, "transient": 1.0}, "at most 20,000,000 are allowed"),
    ({"dt": 1e-300}, "5e+299 samples"),
    ({"vary": {"encoder": 1}}, "vary.encoder: 1 is not a level"),
    ({"vary": {"encoder": [1, 4096, 65536]}}, "vary.encoder: 1 is not a level"),
])
def test_campaigns_every_run_of_which_would_fail_are_refused(tmp_path, capsys, change,
                                                             fragment):
    """Sizes every run would fail on (or never finish) are one-line errors with status 2,
    at once, before any folder exists."""
    path = write_campaign(tmp_path, **change)
    began = time.monotonic()
    assert campaign(str(path), "--out", str(tmp_path / "o")) == 2
    assert time.monotonic() - began < 30
    _one_line_error(capsys.readouterr().err, fragment)
    assert not (tmp_path / "o").exists()


def test_a_run_larger_than_the_memory_is_refused_before_it_starts(tmp_path, monkeypatch):
    """A run within the sample limit that needs more memory than is available: refused
    upfront (the simulator's own estimate), no folder made."""
    from sfc_pin.simulation import budget

    monkeypatch.setattr(budget, "available_memory", lambda: 10_000)
    spec = load_campaign(write_campaign(tmp_path, **SMALL))
    with pytest.raises(SettingsError, match="every run would fail"):
        run_campaign_folder(spec, tmp_path / "o", jobs=1)
    assert not (tmp_path / "o").exists()


# --- 7. resume integrity --------------------------------------------------------------------

@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """The small campaign on a copy of the arm's URDF, run to the end: (file, folder)."""
    folder = tmp_path_factory.mktemp("finished")
    (folder / "arm.urdf").write_bytes(ARM_URDF.read_bytes())
    path = write_campaign(folder, robots=["arm.urdf"], runs=3)
    out = folder / "out"
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet", "--no-plots") == 0
    return path, out


def _copy(out: Path, into: Path) -> Path:
    into.mkdir()
    for name in ("campaign.json", "runs.csv"):
        (into / name).write_bytes((out / name).read_bytes())
    return into


def test_the_record_holds_the_spec_and_the_input_hashes(finished):
    """campaign.json: the spec, and the SHA-256 of the robot's URDF."""
    import hashlib

    path, out = finished
    record = json.loads((out / "campaign.json").read_text())
    assert record["campaign"] == json.loads(json.dumps(load_campaign(path).to_dict()))
    urdf = path.parent / "arm.urdf"
    assert record["inputs"]["robot arm.urdf"] == {
        "path": str(urdf.resolve()), "sha256": hashlib.sha256(urdf.read_bytes()).hexdigest()}


def test_resume_with_a_changed_robot_file_is_refused(finished, tmp_path, capsys):
    """The URDF edited after the campaign started: --resume is refused naming the file."""
    path, out = finished
    folder = tmp_path / "c"
    folder.mkdir()
    (folder / "arm.urdf").write_bytes((path.parent / "arm.urdf").read_bytes())
    moved = write_campaign(folder, robots=["arm.urdf"], runs=3)
    copy = _copy(out, tmp_path / "o")
    record = json.loads((copy / "campaign.json").read_text())
    record["campaign"] = json.loads(json.dumps(load_campaign(moved).to_dict()))
    record["inputs"]["robot arm.urdf"]["path"] = str((folder / "arm.urdf").resolve())
    (copy / "campaign.json").write_text(json.dumps(record, indent=2,
                                                   sort_keys=True) + "\n")
    assert campaign(str(moved), "--out", str(copy), "--resume", "--quiet",
                    "--no-plots") == 0  # unchanged
    urdf = folder / "arm.urdf"
    urdf.write_text(urdf.read_text().replace('<mass value="3.880"/>', '<mass value="3.9"/>'))
    assert campaign(str(moved), "--out", str(copy), "--resume") == 2
    _one_line_error(capsys.readouterr().err,
                    f"the robot arm.urdf file {urdf.resolve()} changed since the campaign")


def test_resume_of_an_old_record_is_refused(finished, tmp_path, capsys):
    """A campaign.json without input hashes (an older sfc-pin): refused, saying why."""
    path, out = finished
    copy = _copy(out, tmp_path / "o")
    record = json.loads((copy / "campaign.json").read_text())
    (copy / "campaign.json").write_text(json.dumps(record["campaign"]))
    assert campaign(str(path), "--out", str(copy), "--resume") == 2
    _one_line_error(capsys.readouterr().err, "records no input hashes")


def test_a_changed_bank_or_trajectory_file_is_named(tmp_path):
    """The record names each input file by role: a bank or trajectory whose hash changed is
    refused naming that role and path; the same inputs resume."""
    from sfc_pin.campaign.store import open_store

    def record(bank: str, trajectory: str) -> dict:
        return {"campaign": {"name": "x"},
                "inputs": {"bank": {"path": "/data/bank.toml", "sha256": bank},
                           "trajectory": {"path": "/data/motion.csv", "sha256": trajectory}}}

    open_store(tmp_path, record("aa", "bb"), set(), resume=False).close()
    open_store(tmp_path, record("aa", "bb"), set(), resume=True).close()
    with pytest.raises(SettingsError, match=r"the bank file /data/bank.toml changed"):
        open_store(tmp_path, record("ab", "bb"), set(), resume=True)
    with pytest.raises(SettingsError, match=r"the trajectory file /data/motion.csv changed"):
        open_store(tmp_path, record("aa", "bc"), set(), resume=True)
    other = {**record("aa", "bb"), "campaign": {"name": "y"}}
    with pytest.raises(SettingsError, match=r"holds another campaign"):
        open_store(tmp_path, other, set(), resume=True)


@pytest.mark.parametrize(("column", "value", "fragment"), [
    ("payload", "0.123", "payload is '0.123', the plan's is"),
    ("mass_scale", "", "mass_scale is '', the plan's is"),
    ("robot", "ur5", "robot is 'ur5', the run's is 'arm.urdf'"),
    ("controller", "ctc", "controller is 'ctc', the run's is 'sfc'"),
    ("sample", "2", "sample is '2', the run's is '0'"),
    ("status", "great", "status 'great' is none of"),
    ("rms_error", "abc", "rms_error is 'abc', not a number"),
    ("wall_s", "1,5", "wall_s is '1,5', not a number"),
])
def test_a_tampered_kept_row_is_refused_with_its_line(finished, tmp_path, capsys, column,
                                                      value, fragment):
    """Each kept row must be its run's: a changed key, factor, status or number stops the
    resume before anything runs, naming the line; the file is left as it was."""
    import csv
    import io

    path, out = finished
    copy = _copy(out, tmp_path / "o")
    lines = (copy / "runs.csv").read_text().splitlines(keepends=True)
    header = lines[0].strip().split(",")
    row = next(csv.reader([lines[1]]))
    assert row[0] == "arm.urdf/sfc/000000"
    row[header.index(column)] = value
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(row)
    lines[1] = buffer.getvalue()
    (copy / "runs.csv").write_text("".join(lines))
    before = (copy / "runs.csv").read_bytes()
    assert campaign(str(path), "--out", str(copy), "--resume") == 2
    err = capsys.readouterr().err
    _one_line_error(err, "line 2 is not the row of run 'arm.urdf/sfc/000000': ")
    assert fragment in err, err
    assert (copy / "runs.csv").read_bytes() == before


def test_tampered_row_message_names_the_cell(finished, tmp_path):
    """The refusal says which cell differs from the plan (through the API)."""
    path, out = finished
    copy = _copy(out, tmp_path / "o")
    text = (copy / "runs.csv").read_text()
    lines = text.splitlines(keepends=True)
    lines[2] = lines[2].replace(",ok,", ",great,", 1)
    (copy / "runs.csv").write_text("".join(lines))
    with pytest.raises(SettingsError, match=r"line 3 is not the row of run .*status 'great'"):
        run_campaign_folder(load_campaign(path), copy, jobs=1, resume=True)


@pytest.mark.parametrize("where", ["runs.csv", "campaign.json"])
def test_resume_over_bytes_that_are_not_utf8(finished, tmp_path, capsys, where):
    """A non-UTF-8 line in runs.csv or a binary campaign.json: one-line errors, status 2."""
    path, out = finished
    copy = _copy(out, tmp_path / "o")
    if where == "runs.csv":
        with (copy / "runs.csv").open("ab") as handle:
            handle.write(b"arm.urdf/sfc/000002,\xff\xfe\x00garbage\n")
        fragment = "line 8 is not UTF-8 text"
    else:
        (copy / "campaign.json").write_bytes(bytes(range(256)) * 4)
        fragment = "campaign.json is not a UTF-8 text file"
    assert campaign(str(path), "--out", str(copy), "--resume") == 2
    _one_line_error(capsys.readouterr().err, fragment)


# --- 5. the Dask scheduler ------------------------------------------------------------------

@pytest.mark.parametrize(("kind", "fragment"), [
    ("silent", "no Dask handshake within 1 s"),
    ("http", "does not speak Dask's protocol"),
])
def test_a_scheduler_that_is_not_dask_is_refused_in_time(tmp_path, capsys, monkeypatch,
                                                         kind, fragment):
    """--scheduler at a server that accepts and never answers, or answers as HTTP does: a
    one-line error within the handshake timeout, and no file or folder left behind."""
    require("distributed")
    monkeypatch.setattr(engines, "CONNECT_TIMEOUT", 1.0)
    server = NotDaskServer(kind)
    try:
        path = write_campaign(tmp_path, **SMALL)
        began = time.monotonic()
        status = campaign(str(path), "--out", str(tmp_path / "o" / "deeper"), "--scheduler",
                          server.address)
        took = time.monotonic() - began
    finally:
        server.close()
    assert status == 2
    _one_line_error(capsys.readouterr().err, fragment)
    assert took < 30
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("address", ["ucx://127.0.0.1:8786", "ws://127.0.0.1:8786",
                                     "inproc://x", "tls://127.0.0.1:8786", "tcp://host",
                                     "tcp://host:99999"])
def test_only_tcp_scheduler_addresses(tmp_path, capsys, address):
    """Schemes other than tcp:// and addresses without a port: one-line errors, before any
    file."""
    path = write_campaign(tmp_path, **SMALL)
    assert campaign(str(path), "--out", str(tmp_path / "o"), "--scheduler", address) == 2
    _one_line_error(capsys.readouterr().err, "--scheduler:")
    assert not (tmp_path / "o").exists()


def test_a_scheduler_that_goes_away_stops_the_campaign_resumably(tmp_path):
    """The running Dask scheduler killed mid-campaign: the campaign ends with one line and
    status 2, its rows are kept, and --resume (on the process engine) completes it."""
    require("distributed")
    dask = str(Path(sys.executable).parent / "dask")
    info = tmp_path / "scheduler.json"
    log = (tmp_path / "dask.log").open("w")
    scheduler = subprocess.Popen(
        [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
         "--scheduler-file", str(info)], stdout=log, stderr=log, start_new_session=True)
    worker = process = None
    path = write_campaign(tmp_path, **LONG)
    out = tmp_path / "out"
    try:
        _wait_for(lambda: info.exists() and info.stat().st_size > 0, "the scheduler file")
        address = json.loads(info.read_text())["address"]
        worker = subprocess.Popen(
            [dask, "worker", address, "--nworkers", "1", "--nthreads", "1", "--host",
             "127.0.0.1", "--no-dashboard", "--death-timeout", "10"],
            stdout=log, stderr=log, start_new_session=True, cwd=tmp_path)
        process = _start(path, out, "--scheduler", address)
        _wait_for(lambda: _rows(out) >= 3 or process.poll() is not None, "the first rows")
        os.killpg(scheduler.pid, signal.SIGKILL)
        _, err = process.communicate(timeout=PATIENCE)
    finally:
        for p in (process, worker, scheduler):
            if p is not None:
                _stop(p)
        log.close()
    assert process.returncode == 2, err
    _one_line_error(err, "went away")
    assert "--resume completes the campaign" in err
    kept = _rows(out)
    assert 3 <= kept < 80
    assert campaign(str(path), "--out", str(out), "--resume", "--jobs", "2", "--quiet",
                    "--no-plots") == 0
    ids = [r.run_id for r in read_rows(out / "runs.csv")]
    assert len(ids) == len(set(ids)) == 80


# --- one-line errors ------------------------------------------------------------------------

@pytest.mark.parametrize(("text", "fragment"), [
    ('name = "a\\u0000b"\n', "name: expected printable characters"),
    ('name = "../../x"\n', "name: expected a plain name"),
    ('name = "/tmp/abs"\n', "name: expected a plain name"),
    ('name = ".."\n', "name: expected a plain name"),
    ("x = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
])
def test_names_and_deep_files_are_one_line_errors(tmp_path, capsys, monkeypatch, text,
                                                  fragment):
    """A NUL byte, a path or '..' as the name, a TOML nested 5000 deep: status 2 and one
    line, and nothing is written anywhere (the default folder out/<name> included)."""
    monkeypatch.chdir(tmp_path)
    body = toml_text({k: v for k, v in {**SMALL, "seed": 1, "controllers": ["sfc"],
                                        "run": {"duration": 0.5}}.items()})
    (tmp_path / "c.toml").write_text(text + body)
    before = sorted(p.name for p in tmp_path.parent.iterdir())
    assert campaign(str(tmp_path / "c.toml")) == 2
    _one_line_error(capsys.readouterr().err, fragment)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.toml"]
    assert sorted(p.name for p in tmp_path.parent.iterdir()) == before


#: SIGHUP on both engines; SIGTERM (and Ctrl-C), which stop a campaign through the same
#: handler, on both engines in tests/test_campaign_engines.py
#: (test_interrupt_stops_the_workers_and_leaves_a_valid_file).
@pytest.mark.parametrize(("engine", "signum"), [
    ("process", signal.SIGHUP), ("dask", signal.SIGHUP)])
def test_sighup_during_a_campaign(tmp_path, engine, signum):
    """SIGHUP to the campaign's process group half-way: status 129, a message naming the
    signal and no traceback or warning (on Dask, neither from the fork server nor
    multiprocessing's resource tracker), complete lines, no process of the group left."""
    if engine == "dask":
        require("distributed")
    path = write_campaign(tmp_path, **LONG)
    out = tmp_path / "out"
    process = _start(path, out, "--jobs", "2", "--engine", engine)
    try:
        _wait_for(lambda: _rows(out) >= 4 or process.poll() is not None, "the first rows")
        os.killpg(process.pid, signum)
        _, err = process.communicate(timeout=PATIENCE)
    finally:
        _stop(process)
    assert process.returncode == 128 + signum, err
    name = signal.Signals(signum).name
    assert f"terminated ({name}): {_rows(out)} of 80 runs are in" in err, err
    assert "Traceback" not in err and "Warning" not in err, err
    assert (out / "runs.csv").read_bytes().endswith(b"\n")
    _wait_for(lambda: _group_gone(process.pid), "every process of the group to end")


def _group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


_UNGUARDED = """
from sfc_pin.campaign import load_campaign, run_campaign_folder
run_campaign_folder(load_campaign({path!r}), {out!r}, engine="dask", jobs=2)
print("finished")
"""


def test_a_local_dask_cluster_from_an_unguarded_script(tmp_path):
    """A script that starts a local Dask cluster at its top level, without a __main__
    guard: a SettingsError saying where to put the guard, before any worker or file."""
    require("distributed")
    path = write_campaign(tmp_path, **SMALL)
    script = tmp_path / "unguarded.py"
    script.write_text(_UNGUARDED.format(path=str(path), out=str(tmp_path / "o")))
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          timeout=PATIENCE, cwd=ROOT)
    assert proc.returncode == 1 and "finished" not in proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("sfc_pin.errors.SettingsError: engine='dask'"), proc.stderr
    assert 'if __name__ == "__main__":' in last and "line 3" in last
    assert not (tmp_path / "o").exists()


def test_the_main_guard_is_recognised():
    """The guard check reads the script: a call under `if __name__ == "__main__":` (or in a
    function called there) is guarded, one at the top level is not."""
    from sfc_pin.campaign.folder import _guarded

    script = Path(__file__)
    source = script.read_text().splitlines()
    top = next(i for i, line in enumerate(source, 1) if line.startswith("ROOT = "))
    assert not _guarded(script, top)
    guarded = ROOT / "scripts" / "campaign.py"
    last = len(guarded.read_text().splitlines())
    assert _guarded(guarded, last)


def test_a_run_that_kills_its_dask_worker_becomes_failed_rows(tmp_path, monkeypatch):
    """On a local Dask cluster, a batch whose worker dies each time Dask runs it (Dask
    retries it, then gives up: KilledWorker) becomes `failed` rows saying so; the other runs
    are there and the campaign ends."""
    require("distributed")
    import dask

    monkeypatch.setattr(engines, "run_batch", _killing_batch)
    spec = load_campaign(write_campaign(tmp_path, **SMALL))
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        outcome = run_campaign_folder(spec, tmp_path / "o", engine="dask", jobs=2,
                                      plots=False)
    rows = {r.run_id: r for r in outcome.rows}
    assert sorted(rows) == sorted(k.run_id for k in plan(spec))
    dead = [r for r in rows.values() if r.status == "failed"]
    assert "cicese_arm2/ctc/000001" in {r.run_id for r in dead}
    assert all("Dask worker died" in r.message for r in dead)
    assert all(r.payload is not None for r in dead)
