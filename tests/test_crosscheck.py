"""``crosscheck``: Pinocchio against MuJoCo on every robot ``track`` supports, and the
command's table, JSON and exit statuses."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.app import crosscheck as cc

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
    cc.add_parser(parser.add_subparsers(dest="command"))
    return parser


def _run(argv):
    args = _parser().parse_args(argv)
    return args.func(args)


@pytest.mark.slow
@pytest.mark.parametrize("name", sfc_pin.example_robot_names())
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
        with pytest.raises(sfc_pin.SingularInertiaError) as info:
            load_for_tracking(name)
        lock = tuple(info.value.joints)
    robot, _ = load_for_tracking(name, lock)
    if name in MUJOCO_REFUSED:
        with pytest.raises(errors.UrdfError, match=MUJOCO_REFUSED[name]):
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
    robot = sfc_pin.load_robot("panda")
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
    pendulum = sfc_pin.load_robot("double_pendulum_continuous")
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
    robot = sfc_pin.load_robot("human", fixed_base=True)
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
    with pytest.raises(sfc_pin.UnknownRobotError, match="unknown robot 'pandaa'"):
        _run(["crosscheck", "pandaa"])
    with pytest.raises(sfc_pin.FloatingBaseError, match="--fixed-base"):
        _run(["crosscheck", "solo12"])
    with pytest.raises(sfc_pin.UnknownJointError, match="joint 'wrist' not found"):
        _run(["crosscheck", "cicese_arm2", "--lock", "wrist"])
    with pytest.raises(errors.InputError, match="seed: expected an integer >= 0, got -1"):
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
