"""`sfc-pin bench --quick`: every documented key with a sane value; no timing goals here.

The performance goals belong to the benchmark itself (it prints them beside its
measurements); a test on a shared machine only checks that it runs and what it reports.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from sfc_pin import kernels
from sfc_pin.app.bench import CHAIN_SIZES, GOALS, chain_urdf

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow

TIMES = ["cicese_step_us", "cicese_rnea_us", "panda_step_us", "panda_rnea_us", "sim_wall_s",
         "sim_floor_s", "phi_us", "simpful_us"]
RATIOS = ["cicese_step_ratio_vs_rnea", "panda_step_ratio_vs_rnea", "sim_realtime_factor",
          "sim_floor_ratio", "speedup_vs_simpful", "panda_sfc_adaptive_step_ratio_vs_rnea",
          "panda_ctc_adaptive_step_ratio_vs_rnea", "panda_sfc_adaptive_encoder_step_ratio_vs_rnea",
          "panda_ctc_adaptive_encoder_step_ratio_vs_rnea", "panda_design_s"]
#: Upper bounds no sane machine passes (a step is a few RNEA; a design takes seconds at
#: most), as (low, high). The lows are 0: a ratio of two timings taken under load can fall
#: below its physical floor (a step timed at 0.99 RNEA while the RNEA's timing was slowed).
RANGES = {"cicese_step_ratio_vs_rnea": (0.0, 100.0), "panda_step_ratio_vs_rnea": (0.0, 100.0),
          "panda_sfc_adaptive_step_ratio_vs_rnea": (0.0, 200.0),
          "panda_ctc_adaptive_step_ratio_vs_rnea": (0.0, 200.0),
          "panda_sfc_adaptive_encoder_step_ratio_vs_rnea": (0.0, 200.0),
          "panda_ctc_adaptive_encoder_step_ratio_vs_rnea": (0.0, 200.0),
          "panda_design_s": (0.0, 60.0),
          "sim_floor_ratio": (0.0, 100.0)}
#: Parallel efficiencies, checked finite and positive only: a ratio of timings taken at
#: different moments under load passes 1 (1.54 with a second process keeping a core busy).
EFFICIENCIES = ["campaign_parallel_efficiency", "machine_parallel_efficiency"]


def test_bench_quick_reports_every_key(tmp_path):
    """The quick benchmark writes every key: positive finite times and ratios under bounds
    no sane machine passes, the plant's counters, the scaling rows, and which hot path ran
    (also printed, with every goal)."""
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "bench", "--quick", "--json",
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr, proc.stderr
    r = json.loads(out.read_text())
    for key in TIMES + RATIOS + EFFICIENCIES:
        assert math.isfinite(r[key]) and r[key] > 0, key
    for key, (low, high) in RANGES.items():
        assert low < r[key] <= high, (key, r[key])
    assert r["sim_impulse_steps"] >= r["sim_redone_steps"] >= 0
    assert [row["dof"] for row in r["scaling"]] == list(CHAIN_SIZES)
    assert all(row["step_us"] > 0 and row["rnea_us"] > 0 for row in r["scaling"])
    assert math.isfinite(r["scaling_exponent"])
    assert r["compiled_kernels"] is kernels.COMPILED and r["kernels"] == kernels.describe()
    assert f"hot path: {kernels.describe()}" in proc.stdout
    for key, goal in GOALS.items():
        assert key in proc.stdout and goal in proc.stdout
    assert "Detected" not in proc.stdout
    assert r["quick"] is True and "the goals are for the full benchmark" in proc.stdout
    one, pool, jobs = r["campaign_jobs1_s"], r["campaign_process_s"], r["campaign_jobs"]
    assert one > 0 and pool > 0 and r["campaign_runs"] >= 40 and r["campaign_repeat"] == 1
    assert jobs >= 1 and r["campaign_dask_s"] > 0
    for key in ("dask_vs_process_wall_ratio", "mujoco_vs_native_wall_ratio",
                "mujoco_sim_realtime_factor"):
        assert math.isfinite(r[key]) and r[key] > 0, key


def test_machine_probe_stops_its_workers_quietly():
    """The probe's pool, ended by SIGTERM at the end of its block, runs workers that die at
    once instead of raising the command line's stop (a traceback on stderr per worker)."""
    script = ("from sfc_pin.stops import handled_stops\n"
              "from sfc_pin.campaign.bench import machine_parallel_efficiency\n"
              "with handled_stops():\n"
              "    for _ in range(20):\n"
              "        machine_parallel_efficiency(2, 1000)\n")
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr and "Terminated" not in proc.stderr, proc.stderr


def test_generated_chain_is_a_serial_chain(tmp_path):
    """The scaling benchmark's chains have n revolute joints, each the child of the last."""
    import sfc_pin

    path = tmp_path / "c.urdf"
    path.write_text(chain_urdf(8))
    robot = sfc_pin.load_robot(path)
    assert robot.nv == 8 and list(robot.model.parents)[1:] == list(range(8))
