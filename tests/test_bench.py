"""`sfc-pin bench --quick`: every documented key with a sane value; no timing goals here.

The performance goals belong to the benchmark itself (it prints them beside its
measurements); a test on a shared machine only checks that it runs and what it reports.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

from sfc_pin import kernels
from sfc_pin.app.bench import CHAIN_SIZES, GOALS, chain_urdf

TIMES = ["cicese_step_us", "cicese_rnea_us", "panda_step_us", "panda_rnea_us", "sim_wall_s",
         "sim_floor_s", "phi_us", "simpful_us"]
RATIOS = ["cicese_step_ratio_vs_rnea", "panda_step_ratio_vs_rnea", "sim_realtime_factor",
          "sim_floor_ratio", "speedup_vs_simpful"]


def test_bench_quick_reports_every_key(tmp_path):
    """The quick benchmark writes every key: positive finite times, ratios consistent with the
    times they divide, the plant's counters, the scaling rows, and which hot path ran (also
    printed, with every goal)."""
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "bench", "--quick", "--json",
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    r = json.loads(out.read_text())
    for key in TIMES + RATIOS:
        assert math.isfinite(r[key]) and r[key] > 0, key
    assert math.isclose(r["cicese_step_ratio_vs_rnea"], r["cicese_step_us"] / r["cicese_rnea_us"])
    assert math.isclose(r["panda_step_ratio_vs_rnea"], r["panda_step_us"] / r["panda_rnea_us"])
    assert math.isclose(r["sim_realtime_factor"], 2.0 / r["sim_wall_s"])
    assert math.isclose(r["sim_floor_ratio"], r["sim_wall_s"] / r["sim_floor_s"])
    assert math.isclose(r["speedup_vs_simpful"], r["simpful_us"] / r["phi_us"])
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
    assert math.isclose(r["campaign_parallel_efficiency"], one / (jobs * pool))
    assert math.isclose(r["dask_vs_process_wall_ratio"], r["campaign_dask_s"] / pool)
    assert 0 < r["machine_parallel_efficiency"] <= 1.5
    assert math.isclose(r["mujoco_vs_native_wall_ratio"], r["mujoco_wall_s"] / r["native_wall_s"])
    assert math.isclose(r["mujoco_sim_realtime_factor"], 2.0 / r["mujoco_wall_s"])


def test_generated_chain_is_a_serial_chain(tmp_path):
    """The scaling benchmark's chains have n revolute joints, each the child of the last."""
    import sfc_pin

    path = tmp_path / "c.urdf"
    path.write_text(chain_urdf(8))
    robot = sfc_pin.load_robot(path)
    assert robot.nv == 8 and list(robot.model.parents)[1:] == list(range(8))
