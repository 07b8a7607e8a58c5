"""A controller's model apart from the simulated robot (RunSpec.model, track --model): the
laws compute with the model, the plant simulates the robot."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.errors import SettingsError
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec

from .conftest import ARM_URDF, sfc_pin_cli
from .test_cli import assert_bad_input

HOLD = (0.4, -0.3)  # the pose the held motion keeps [rad]


def _heavier_arm(folder: Path, factor: float = 1.3) -> Path:
    """A copy of the arm's URDF with every link's mass times ``factor``."""
    text = ARM_URDF.read_text()
    text = re.sub(r'<mass value="([0-9.]+)"/>',
                  lambda m: f'<mass value="{float(m.group(1)) * factor!r}"/>', text)
    path = folder / "heavier_arm.urdf"
    path.write_text(text)
    return path


def _hold(folder: Path) -> Path:
    """A motion CSV that holds the arm at :data:`HOLD` (zero desired velocity and
    acceleration)."""
    path = folder / "hold.csv"
    rows = "".join(f"{t},{HOLD[0]},{HOLD[1]}\n" for t in (0.0, 0.5, 1.0))
    path.write_text("t,shoulder,elbow\n" + rows)
    return path


def test_own_urdf_as_model_is_bit_identical():
    """The arm run with its own URDF as the model gives the very numbers of the run without
    a model (the same loads, the same laws)."""
    base = RunSpec(robot=RobotSpec("cicese_arm2"), duration=0.4)
    plain = execute(base).result
    modelled = execute(base.with_changes(model=str(ARM_URDF))).result
    for name in ("q", "v", "tau_cmd", "tau", "error"):
        assert np.array_equal(getattr(plain, name), getattr(modelled, name)), name


def test_controller_torque_is_the_models_rnea(tmp_path):
    """With a model 30 % heavier than the plant, computed torque's command at every sample
    is RNEA of the model's Pinocchio model at the measured state and the law's acceleration
    ``kp e - kv v`` (a held pose), and not that of the robot: the law uses the model."""
    heavy = _heavier_arm(tmp_path)
    kp, kv = 100.0, 20.0
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), model=str(heavy), controller="ctc",
                   trajectory=str(_hold(tmp_path)), kp=(kp,), kv=(kv,), duration=0.3,
                   friction=False, initial_error=(0.05,))
    result = execute(spec).result
    model = pin.buildModelFromUrdf(str(heavy))
    data = model.createData()
    plant = sfc_pin.load_robot(ARM_URDF).model
    expected = np.array([pin.rnea(model, data, q, v, kp * (np.array(HOLD) - q) - kv * v)
                         for q, v in zip(result.q, result.v, strict=True)])
    assert np.allclose(result.tau_cmd, expected, rtol=1e-12, atol=1e-9)
    q, v = result.q[0], result.v[0]
    of_plant = pin.rnea(plant, plant.createData(), q, v, kp * (np.array(HOLD) - q) - kv * v)
    assert not np.allclose(result.tau_cmd[0], of_plant, rtol=1e-3)


def test_model_with_other_joints_is_refused(tmp_path):
    """A model whose joints are not the robot's (a joint renamed, other joint counts) is
    refused naming the joint, from Python and as one error line from the command line."""
    renamed = tmp_path / "renamed.urdf"
    renamed.write_text(ARM_URDF.read_text().replace('"elbow"', '"knee"'))
    with pytest.raises(SettingsError, match=r"joint 2 is knee \(revolute\), robot "
                                            r"'cicese_arm2' has elbow") as info:
        execute(RunSpec(robot=RobotSpec("cicese_arm2"), model=str(renamed), duration=0.1))
    assert info.value.field == "model"
    assert_bad_input(sfc_pin_cli("track", "cicese_arm2", "--model", "ur5", "--duration",
                                 "0.1"), r"has 6 joints, robot 'cicese_arm2' has 2")


def test_rerun_refuses_a_changed_model_file(tmp_path):
    """The JSON records the model's path and SHA-256 beside the robot; a rerun after the
    model file changed is refused naming it, and runs with --rerun-changed."""
    heavy = _heavier_arm(tmp_path)
    record = tmp_path / "run.json"
    proc = sfc_pin_cli("track", "cicese_arm2", "--model", str(heavy), "--duration", "0.2",
                       "--quiet", "--json", str(record))
    assert proc.returncode == 0, proc.stderr
    data = json.loads(record.read_text())
    assert data["run"]["model"] == str(heavy) and data["run"]["robot"]["source"] == \
        "cicese_arm2"
    assert data["inputs"]["model"]["path"] == str(heavy)
    assert sfc_pin_cli("track", "--rerun", str(record), "--quiet").returncode == 0
    heavy.write_text(heavy.read_text() + "<!-- changed -->\n")
    assert_bad_input(sfc_pin_cli("track", "--rerun", str(record), "--quiet"),
                     r"the model file .*heavier_arm.urdf is not the one")
    proc = sfc_pin_cli("track", "--rerun", str(record), "--rerun-changed", "--quiet")
    assert proc.returncode == 0 and "warning: --rerun-changed" in proc.stderr


def test_campaign_model_key_reaches_every_run(tmp_path):
    """A campaign's ``[run]`` ``model`` is every robot's model unless the robot's table gives
    its own; a relative path is taken from the campaign file's folder, and the run of each
    robot carries it."""
    from sfc_pin.campaign.run import base_spec
    from sfc_pin.campaign.spec import parse_campaign

    heavy = _heavier_arm(tmp_path)
    spec = parse_campaign({"runs": 1, "controllers": ["sfc"], "run": {"model": heavy.name},
                           "robots": {"cicese_arm2": {}, "ur5": {"model": "ur5"}}},
                          base=tmp_path)
    arm, ur5 = spec.robots
    assert arm.model == str(heavy.resolve()) and ur5.model == "ur5"
    assert base_spec(spec, arm).model == str(heavy.resolve())
    with pytest.raises(sfc_pin.errors.SettingsError, match=r"robots.ur5.model: expected a "
                                                           r"URDF path or a robot name"):
        parse_campaign({"runs": 1, "controllers": ["sfc"], "robots": {"ur5": {"model": 3}}})


def test_campaign_varies_the_model(tmp_path):
    """A campaign's ``model`` factor draws the controllers' model per sample ('robot' the
    robot itself): rows carry the level, and the runs use it (a model of half the masses
    gives another error than the robot's own, the error of the run with that model);
    campaign.json records each model file, and a model with other joints is refused before
    anything runs."""
    from sfc_pin.campaign.folder import campaign_record
    from sfc_pin.campaign.run import RunKey, check_campaign, run_one
    from sfc_pin.campaign.spec import parse_campaign

    heavy = _heavier_arm(tmp_path, 0.5)
    document = {"runs": 4, "robots": ["cicese_arm2"], "controllers": ["ctc"],
                "run": {"duration": 0.4}, "vary": {"model": ["robot", heavy.name]}}
    spec = parse_campaign(document, base=tmp_path)
    assert spec.factor("model").levels == (None, str(heavy.resolve()))
    check_campaign(spec)
    rows = [run_one(spec, RunKey("cicese_arm2", "ctc", i)) for i in range(spec.runs)]
    errors = {r.model: r.rms_error for r in rows}
    assert set(errors) == {"robot", str(heavy.resolve())}
    assert abs(errors[str(heavy.resolve())] / errors["robot"] - 1.0) > 0.03
    alone = execute(RunSpec(robot=RobotSpec("cicese_arm2"), model=str(heavy.resolve()),
                            controller="ctc", duration=0.4, transient=0.2))
    assert float(np.max(alone.metrics.rms_error)) == errors[str(heavy.resolve())]
    inputs = campaign_record(spec)["inputs"]
    assert inputs["model level 2 of cicese_arm2"]["path"] == str(heavy.resolve())
    wrong = parse_campaign({**document, "vary": {"model": ["robot", "ur5"]}}, base=tmp_path)
    with pytest.raises(SettingsError, match="has 6 joints"):
        check_campaign(wrong)
