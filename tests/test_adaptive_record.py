"""What ``track --json`` and ``--npz`` keep of an adaptive law's estimates: under
``adaptive`` the final payload mass, the centre of mass when estimated and each joint's
friction, within the law's stated bounds (0 to half the joint's effort limit, per 1 rad/s for
the viscous term), equal to the controller's own; the NPZ holds their history."""

from __future__ import annotations

import json
import math

import numpy as np

from sfc_pin.control.parameter_estimate import FRICTION_BOUND_SHARE
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections

from .conftest import sfc_pin_cli


def _check_friction(record: dict, joints: list[str], effort: np.ndarray) -> None:
    """Every joint's friction estimate is finite and within [0, share x effort limit]
    (N m s/rad and N m alike, the viscous bound taken per 1 rad/s)."""
    assert list(record["friction"]) == joints
    for name, limit in zip(joints, effort, strict=True):
        bound = FRICTION_BOUND_SHARE * limit
        for kind in ("viscous", "coulomb"):
            value = record["friction"][name][kind]
            assert math.isfinite(value) and 0.0 <= value <= bound, (name, kind, value)


def test_the_record_is_the_controllers_estimate():
    """On the arm (payload 0.5 kg, extra friction), the record's final mass and per-joint
    friction are the controller's ``estimates`` after the run, and within the bounds."""
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), controller="sfc-adaptive", duration=0.5,
                   imperfections=Imperfections(payload=0.5, extra_friction=(0.5, 0.2)))
    outcome = execute(spec)
    record = outcome.to_dict()["adaptive"]
    law = outcome.controller
    assert record["final_kg"] == law.estimate
    named = law.estimates
    joints = list(outcome.result.joint_names)
    assert [record["friction"][j]["viscous"] for j in joints] == list(named.viscous)
    assert [record["friction"][j]["coulomb"] for j in joints] == list(named.coulomb)
    assert "final_com_m" not in record  # the centre of mass is not estimated by default
    _check_friction(record, joints, outcome.context.robot.effort_limit)
    histories = outcome.estimate_histories()
    n = outcome.result.t.size
    assert histories["payload_estimate_kg"].shape == (n,)
    assert histories["friction_estimate"].shape == (n, 2, len(joints))
    assert "com_estimate_m" not in histories


def test_ur5_sfc_adaptive_with_extra_friction_writes_its_estimates(tmp_path):
    """``track ur5 --controller sfc-adaptive --payload 5 --payload-frame tool0
    --extra-friction 1,0.5``: the JSON's per-joint friction estimates are finite and inside
    the bounds, its final_kg is the estimate of the controller of the recorded run (run
    again from the JSON's ``run``), and the NPZ's friction history ends near the record."""
    out, npz = tmp_path / "ur5.json", tmp_path / "ur5.npz"
    proc = sfc_pin_cli("track", "ur5", "--controller", "sfc-adaptive", "--payload", "5",
                       "--payload-frame", "tool0", "--extra-friction", "1,0.5",
                       "--duration", "2", "--json", str(out), "--npz", str(npz), "--quiet")
    assert proc.returncode == 0, proc.stderr
    data = json.loads(out.read_text())
    record = data["adaptive"]
    outcome = execute(RunSpec.from_dict(data["run"]))
    assert record["final_kg"] == outcome.controller.estimate
    assert 0.0 < record["final_kg"] <= sum(i.mass for i in outcome.context.robot.model.inertias)
    _check_friction(record, data["joints"], outcome.context.robot.effort_limit)
    with np.load(npz) as arrays:
        friction = arrays["friction_estimate"]
        mass = arrays["payload_estimate_kg"]
    assert friction.shape == (mass.size, 2, len(data["joints"])) and np.isfinite(friction).all()
    assert mass[0] == record["initial_kg"] == 0.0
    last = np.array([[record["friction"][j][k] for j in data["joints"]]
                     for k in ("viscous", "coulomb")])
    np.testing.assert_allclose(friction[-1], last, atol=1e-2 * max(1.0, np.abs(last).max()))
