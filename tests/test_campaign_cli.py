"""The command's edges: progress only on a terminal, the Dask extra missing, the bench."""

from __future__ import annotations

import fcntl
import os
import select
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

from sfc_pin.campaign.bench import engine_wall, machine_parallel_efficiency
from sfc_pin.campaign.run import check_campaign
from tests.conftest import sfc_pin_cli
from tests.test_campaign_support import CHEAP_VARY, campaign, write_campaign

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]


def _stderr_on_a_terminal(args: list[str]) -> str:
    """Run the command with stderr on a pseudo-terminal; what it wrote there."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    try:
        process = subprocess.Popen([sys.executable, "-m", "sfc_pin", "campaign", *args],
                                   cwd=ROOT, stdout=subprocess.DEVNULL, stderr=slave)
        os.close(slave)
        chunks = []
        while True:
            ready, _, _ = select.select([master], [], [], 120)
            if not ready:
                break
            try:
                chunk = os.read(master, 4096)
            except OSError:  # the terminal closed with the process
                break
            if not chunk:
                break
            chunks.append(chunk)
        assert process.wait(timeout=120) == 0
    finally:
        os.close(master)
    return b"".join(chunks).decode(errors="replace")


def test_progress_bar_on_a_terminal_and_quiet(tmp_path):
    """On a terminal the bar counts runs up to all 8; --quiet leaves the terminal silent;
    stderr that is not a terminal (here the command run in this process, its stderr
    captured) gets no bar."""
    path = write_campaign(tmp_path, robots=["cicese_arm2"], runs=4, vary=CHEAP_VARY)
    shown = _stderr_on_a_terminal([str(path), "--out", str(tmp_path / "a"), "--jobs", "1",
                                   "--no-plots"])
    assert "8/8" in shown and "run/s" in shown
    quiet = _stderr_on_a_terminal([str(path), "--out", str(tmp_path / "b"), "--jobs", "1",
                                   "--quiet", "--no-plots"])
    assert quiet == ""
    piped = sfc_pin_cli("campaign", str(path), "--out", str(tmp_path / "c"), "--jobs", "1",
                        "--no-plots")
    assert piped.returncode == 0, piped.stderr
    assert "run/s" not in piped.stderr and "8/8" not in piped.stderr


def test_dask_engine_without_dask_names_the_extra(tmp_path, monkeypatch, capsys):
    """Without dask.distributed, --engine dask is a one-line error naming the `cluster`
    extra, before any run (no output folder)."""
    monkeypatch.setitem(sys.modules, "distributed", None)  # not found, import fails
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    path = write_campaign(tmp_path)
    assert campaign(str(path), "--out", str(tmp_path / "o"), "--engine", "dask") == 2
    err = capsys.readouterr().err
    assert err == ("error: dask[distributed] is required for this feature; install it with "
                   "`pip install 'sfc_pin[cluster]'`\n")
    assert not (tmp_path / "o").exists()


def test_engine_wall_runs_the_whole_campaign(tmp_path, monkeypatch):
    """The benchmark's timing runs every run of its campaign, and raises when a row is
    missing. (On the benchmark's own campaign, on the pool and on Dask, ``bench --quick``
    runs it: tests/test_bench.py; here the arm's 2 x 3 short runs on one job.)"""
    from sfc_pin.campaign import bench, load_campaign
    from sfc_pin.errors import SettingsError

    spec = load_campaign(write_campaign(tmp_path, robots=["cicese_arm2"], runs=3))
    check_campaign(spec)
    assert engine_wall(spec, "process", 1) > 0.0
    real = bench.run_campaign

    def one_row_lost(spec, keys, sink, **options):
        return real(spec, keys[1:], sink, **options)

    monkeypatch.setattr(bench, "run_campaign", one_row_lost)
    with pytest.raises(SettingsError, match="process: 5 of 6 rows"):
        engine_wall(spec, "process", 1)


def test_machine_baseline_is_a_ratio_of_two_timings():
    """The machine's own parallel efficiency is a positive ratio (at most about jobs)."""
    value = machine_parallel_efficiency(2, count=200_000)
    assert 0.0 < value < 2.5
