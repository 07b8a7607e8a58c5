"""`sfc-pin bench --quick`: every documented key, and no gross (10x) regression."""

from __future__ import annotations

import json
import subprocess
import sys

from sfc_pin.app.bench import CHAIN_SIZES, chain_urdf


def test_bench_quick_reports_every_key(tmp_path):
    """The quick benchmark writes all keys; each ratio is within 10x of its goal."""
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "bench", "--quick", "--json",
                           str(out)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "speedup_vs_simpful" in proc.stdout and "Detected" not in proc.stdout
    r = json.loads(out.read_text())
    assert r["speedup_vs_simpful"] > 1000 / 10
    assert r["cicese_step_ratio_vs_rnea"] < 3 * 10
    assert r["panda_step_ratio_vs_rnea"] < 2.5 * 10
    assert r["sim_realtime_factor"] > 50 / 10
    assert r["sim_floor_ratio"] < 3 * 10
    assert [row["dof"] for row in r["scaling"]] == list(CHAIN_SIZES)
    assert all(row["step_us"] > 0 for row in r["scaling"])


def test_generated_chain_is_a_serial_chain(tmp_path):
    """The scaling benchmark's chains have n revolute joints, each the child of the last."""
    import sfc_pin

    path = tmp_path / "c.urdf"
    path.write_text(chain_urdf(8))
    robot = sfc_pin.load_robot(path)
    assert robot.nv == 8 and list(robot.model.parents)[1:] == list(range(8))
