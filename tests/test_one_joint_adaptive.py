"""The adaptive laws on a robot of one joint (Pinocchio gives it a flat Jacobian): both run,
hold a pendulum carrying a payload they are not told, and record a finite estimate."""

from __future__ import annotations

import json
import math

import pytest

from .conftest import sfc_pin_cli

PENDULUM = """<robot name="pendulum">
  <link name="base"/>
  <link name="arm"><inertial><origin xyz="0 0 -0.3"/><mass value="1.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="swing" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="50" velocity="5"/></joint>
  <link name="tip"/>
  <joint name="tip_joint" type="fixed"><parent link="arm"/><child link="tip"/>
    <origin xyz="0 0 -0.6"/></joint>
</robot>
"""


@pytest.mark.parametrize("law", ["sfc-adaptive", "ctc-adaptive"])
def test_an_adaptive_law_holds_a_one_joint_pendulum(tmp_path, law):
    """One revolute joint, 0.2 kg at its tip untold: exit 0, verdict ok, and a finite,
    non-negative mass estimate [kg] in the JSON."""
    urdf = tmp_path / "pendulum.urdf"
    urdf.write_text(PENDULUM)
    out = tmp_path / "run.json"
    proc = sfc_pin_cli("track", str(urdf), "--controller", law, "--payload", "0.2",
                       "--duration", "1", "--json", str(out), "--quiet")
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr
    data = json.loads(out.read_text())
    assert data["verdict"] == "ok"
    estimate = data["adaptive"]["final_kg"]
    assert math.isfinite(estimate) and estimate >= 0.0
