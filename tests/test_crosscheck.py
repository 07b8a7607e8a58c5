"""``crosscheck``: Pinocchio against MuJoCo on every robot ``track`` supports, and the
command's table, JSON and exit statuses."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

import sfc_pin
import sfc_pin.model.loading
from sfc_pin import errors
from sfc_pin.app.commands import crosscheck as command
from sfc_pin.simulation import crosscheck as cc

from .conftest import require
from .test_all_robots import MASSLESS, UNTRACKABLE, load_for_tracking

mujoco = require("mujoco")

#: Robots that ``track`` supports but MuJoCo refuses, and why (a fragment of the error).
#: None of example-robot-data's: MuJoCo compiles every model Pinocchio loads (massless
#: intermediate bodies get the model's inertia floor); a URDF whose inertia breaks the
#: triangle inequality is refused (tests/test_mujoco_plant.py).
MUJOCO_REFUSED: dict[str, str] = {}
#: Robots whose M(q) is so ill-conditioned at some states inside the limits that the
#: accelerations of the two engines differ beyond 1e-8 (within CONDITION_FACTOR cond(M) eps),
#: and why.
ILL_CONDITIONED = {"human": "Euler-angle joint triples (hips, shoulders, spine) pass near "
                            "gimbal lock, where cond(M) reaches 1e7-1e8"}
SAMPLES = 20


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sfc-pin")
    command.add_parser(parser.add_subparsers(dest="command"))
    return parser


def _run(argv):
    args = _parser().parse_args(argv)
    return args.func(args)


@pytest.mark.slow
@pytest.mark.parametrize("name", sfc_pin.model.loading.example_robot_names())
def test_engines_agree_on_every_trackable_robot(name):
    """On each robot ``track`` supports, M(q), C v + g and the forward dynamics of the two
    engines agree within 1e-8 relative at 20 random states (the accelerations of the
    ILL_CONDITIONED robots within their cond(M) allowance); robots ``track`` cannot load
    fail with the all-robots test's reason, those MuJoCo refuses with theirs."""
    if name in UNTRACKABLE:
        kind, reason = UNTRACKABLE[name]
        with pytest.raises(kind, match=reason):
            load_for_tracking(name)
        return
    lock: tuple[str, ...] = ()
    if name in MASSLESS:  # locked as the all-robots test locks them
        with pytest.raises(errors.RobotError) as info:
            load_for_tracking(name)
        lock = tuple(info.value.joints)
    robot, _ = load_for_tracking(name, lock)
    if name in MUJOCO_REFUSED:
        with pytest.raises(errors.RobotError, match=MUJOCO_REFUSED[name]):
            cc.crosscheck(robot, SAMPLES)
        return
    report = cc.crosscheck(robot, SAMPLES)
    assert report.ok, report.format()
    assert max(report.mass_matrix, report.bias) <= cc.TOLERANCE
    if report.forward_dynamics > cc.TOLERANCE:
        assert name in ILL_CONDITIONED, report.format()
        assert report.condition > 1e6 and "cond(M) eps" in report.format()


def test_random_states_are_seeded_and_inside_the_limits():
    """The same seed gives the same states; positions, speeds and torques lie within the
    joint limits (and a continuous joint within +-pi)."""
    robot = sfc_pin.load_robot("panda", geometry=False)
    a, b = cc.random_states(robot, 50, seed=4), cc.random_states(robot, 50, seed=4)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], cc.random_states(robot, 50, seed=5)[0])
    positions, v, tau = a
    lower = [j.lower for j in robot.joints]
    upper = [j.upper for j in robot.joints]
    assert np.all(positions >= lower) and np.all(positions <= upper)
    assert np.all(np.abs(v) <= [j.velocity_limit for j in robot.joints])
    assert np.all(np.abs(tau) <= robot.effort_limit)
    pendulum = sfc_pin.load_robot("double_pendulum_continuous", geometry=False)
    assert np.all(np.abs(cc.random_states(pendulum, 50)[0]) <= np.pi)


def test_command_prints_the_table_and_writes_json(tmp_path, capsys):
    """``crosscheck cicese_arm2``: exit 0, a table with the three errors, JSON with the
    documented fields."""
    path = tmp_path / "cc.json"
    assert _run(["crosscheck", "cicese_arm2", "--samples", "30", "--seed", "2",
                 "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "mass matrix M(q)" in out and "the engines agree" in out
    data = json.loads(path.read_text())
    assert {"robot", "samples", "mass_matrix", "bias", "forward_dynamics", "tolerance",
            "ok"} <= set(data)
    assert data["robot"] == "cicese_arm2" and data["samples"] == 30 and data["ok"] is True
    assert data["tolerance"] == 1e-8 and data["forward_dynamics_tolerance"] == 1e-8
    assert max(data["mass_matrix"], data["bias"], data["forward_dynamics"]) < 1e-12


def test_ill_conditioned_states_get_a_stated_allowance():
    """On ``human`` (gimbal lock within the limits) the forward-dynamics tolerance is raised
    to CONDITION_FACTOR cond(M) eps and the table says why; M and the bias still meet 1e-8."""
    robot = sfc_pin.load_robot("human", fixed_base=True, geometry=False)
    report = cc.crosscheck(robot, 100)
    assert report.ok and report.condition > 1e6
    assert report.forward_dynamics_tolerance == pytest.approx(
        cc.CONDITION_FACTOR * report.condition * np.finfo(float).eps)
    assert report.forward_dynamics > cc.TOLERANCE
    assert max(report.mass_matrix, report.bias) <= cc.TOLERANCE
    assert "the forward-dynamics tolerance of such states is 1000 cond(M) eps" in \
        report.format()


def test_a_disagreement_is_a_finding(monkeypatch, capsys):
    """A MuJoCo model whose masses are off by 1 % makes the engines disagree: exit 1 and the
    finding printed, no error."""
    from sfc_pin.model import mujoco_model as mm

    original = mm.mujoco_model

    def heavier(*args, **kwargs):
        model = original(*args, **kwargs)
        model.body_mass[:] *= 1.01
        model.body_inertia[:] *= 1.01
        return model

    monkeypatch.setattr(mm, "mujoco_model", heavier)
    assert _run(["crosscheck", "cicese_arm2", "--samples", "5"]) == 1
    out = capsys.readouterr().out
    assert "finding: the engines disagree" in out and "DISAGREE" in out


def test_bad_input_raises_package_errors():
    """Unknown robot, floating base without --fixed-base, unknown locked joint, negative
    seed: package errors (the command line prints them and exits with 2); --samples 0 is
    refused by the parser (status 2)."""
    with pytest.raises(errors.UnknownNameError, match="unknown robot 'pandaa'"):
        _run(["crosscheck", "pandaa"])
    with pytest.raises(errors.RobotError, match="--fixed-base"):
        _run(["crosscheck", "solo12"])
    with pytest.raises(errors.UnknownNameError, match="joint 'wrist' not found"):
        _run(["crosscheck", "cicese_arm2", "--lock", "wrist"])
    with pytest.raises(errors.SettingsError, match="seed: expected an integer >= 0, got -1"):
        _run(["crosscheck", "cicese_arm2", "--seed", "-1"])
    with pytest.raises(SystemExit) as info:
        _parser().parse_args(["crosscheck", "cicese_arm2", "--samples", "0"])
    assert info.value.code == 2


def test_a_json_target_that_cannot_be_written_is_refused_before_the_run(tmp_path):
    """`crosscheck --json DIR` (a folder) is a one-line error, exit 2, before any state is
    sampled; nothing is written."""
    import subprocess
    import sys

    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "crosscheck", "cicese_arm2",
                           "--json", str(tmp_path)], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("error:") and len(proc.stderr.strip().splitlines()) == 1
    assert "Pinocchio vs MuJoCo" not in proc.stdout and list(tmp_path.iterdir()) == []


# --- robots too ill-conditioned to compare, and the MuJoCo model's inertia floor ----------

_ELBOW_INERTIA = 'ixx="0.093" ixy="0" ixz="0" iyy="0.093" iyz="0" izz="0.0093"'


def _arm(tmp_path, name: str, mass: str | None = None, inertia: str | None = None):
    """The arm's URDF with its last link's mass [kg] and inertia replaced."""
    from .conftest import ARM_URDF

    text = ARM_URDF.read_text()
    if mass is not None:
        text = text.replace('<mass value="3.880"/>', f'<mass value="{mass}"/>')
    if inertia is not None:
        text = text.replace(_ELBOW_INERTIA, inertia)
    path = tmp_path / f"{name}.urdf"
    path.write_text(text)
    return path


def _main(argv, capsys) -> tuple[int, str, str]:
    from sfc_pin.app.cli import main

    status = main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_a_robot_track_refuses_is_refused(tmp_path, capsys):
    """The last link at 1e-12 kg (M(q) singular, cond ~1e14): not "the engines agree" with a
    tolerance of 26, but the one-line refusal `track` gives, exit 2."""
    path = _arm(tmp_path, "light", "1e-12",
                'ixx="1e-14" ixy="0" ixz="0" iyy="1e-14" iyz="0" izz="1e-15"')
    with pytest.raises(errors.RobotError, match="joints elbow"):
        cc.crosscheck(sfc_pin.load_robot(path), 5)
    status, out, err = _main(["crosscheck", str(path), "--samples", "5"], capsys)
    assert status == 2 and out == ""
    assert err.startswith("error: the inertia matrix of robot") and err.count("\n") == 1


def test_a_robot_too_ill_conditioned_to_compare_is_refused(tmp_path, capsys):
    """A last link of 1e-8 kg: M(q) is not singular (track runs it) but reaches
    cond(M) ~ 6e10 > MAX_CONDITION, where cond(M) eps allows any error: refused with one
    line naming the joint, exit 2, no JSON."""
    path = _arm(tmp_path, "feather", "1e-8",
                'ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-13"')
    robot = sfc_pin.load_robot(path)
    robot.check_inertia()  # what track checks: it passes
    with pytest.raises(errors.RobotError, match="too ill-conditioned") as info:
        cc.crosscheck(robot, 20)
    assert info.value.joints == ["elbow"]
    status, out, err = _main(["crosscheck", str(path), "--samples", "20", "--json",
                              str(tmp_path / "r.json")], capsys)
    assert status == 2 and out == "" and not (tmp_path / "r.json").exists()
    assert err.count("\n") == 1 and f"above {cc.MAX_CONDITION:.0e}" in err
    assert "joints elbow move almost no mass" in err


def test_the_inertia_floor_is_reported_and_the_plant_warns_once(tmp_path, capsys):
    """A link with a zero principal moment: MuJoCo's model raises it to the floor; the
    crosscheck table and JSON say so, and the MuJoCo plant warns once per robot that it
    simulates a changed robot."""
    import warnings

    from sfc_pin.model import mujoco_model as mm
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    path = _arm(tmp_path, "flat", inertia='ixx="0.093" ixy="0" ixz="0" iyy="0.093" iyz="0" '
                                         'izz="0"')
    robot = sfc_pin.load_robot(path)
    [change] = mm.inertia_changes(robot)
    assert (change.body, change.quantity, change.given) == ("elbow", "principal moments", 0.0)
    assert change.used == mm.MINIMUM_INERTIA
    status, out, _ = _main(["crosscheck", str(path), "--samples", "5", "--json",
                            str(tmp_path / "r.json")], capsys)
    assert status == 0
    assert "the MuJoCo model differs from the robot (inertia floor): body 'elbow' " \
           "principal moments 0 -> 1e-14 kg m^2" in out
    assert json.loads((tmp_path / "r.json").read_text())["mujoco_model_changes"] == \
        "body 'elbow' principal moments 0 -> 1e-14 kg m^2"
    mm._WARNED.clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        MujocoPlant(robot)
        MujocoPlant(robot)
    floors = [w for w in caught if issubclass(w.category, mm.InertiaFloorWarning)]
    assert len(floors) == 1
    assert "MuJoCo simulates a changed robot" in str(floors[0].message)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        MujocoPlant(sfc_pin.load_robot("cicese_arm2", geometry=False))
    assert not [w for w in caught if issubclass(w.category, mm.InertiaFloorWarning)]
