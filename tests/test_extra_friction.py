"""Friction the model does not know, per joint: read from a TOML file, checked, carried by
the run's spec, and the plant's alone (sfc_pin.simulation.extra_friction)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sfc_pin.errors import RobotFileNotFoundError, SettingsError, UnknownNameError
from sfc_pin.model.friction import Friction
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.extra_friction import check_joint_friction, read_extra_friction
from sfc_pin.simulation.imperfections import Imperfections

from .conftest import ARM_URDF, require, sfc_pin_cli

#: The paper's arm's joints (tests/conftest.ARM_URDF).
ARM_JOINTS = ("shoulder", "elbow")
FILE = """# friction the model does not know
coulomb = 0.5      # N m, every joint not named below
viscous = 0.2      # N m s/rad
[joints.elbow]
coulomb = 2.0
viscous = 1.0
"""


def test_a_file_gives_every_joint_its_value_and_a_named_joint_its_own(tmp_path, arm):
    """The file's top-level pair is every joint's, a [joints.NAME] table replaces it for that
    joint; the plant's friction torque at 1 rad/s (20 Stribeck speeds: the Coulomb value) and
    -0.5 rad/s is the model's plus ``fc sign(v) + fv v`` per joint, worked by hand."""
    path = tmp_path / "extra.toml"
    path.write_text(FILE)
    every, joints = read_extra_friction(path)
    assert every == (0.5, 0.2) and joints == (("elbow", 2.0, 1.0),)
    imp = Imperfections(extra_friction=every, extra_friction_joints=joints)
    coulomb, viscous = imp.extra_friction_of(arm)
    np.testing.assert_array_equal(coulomb, [0.5, 2.0])
    np.testing.assert_array_equal(viscous, [0.2, 1.0])
    base = Friction.of(arm)
    for v in (np.array([1.0, 1.0]), np.array([-0.5, -0.5])):
        extra = np.array([0.5 + 0.2 * abs(v[0]), 2.0 + 1.0 * abs(v[1])]) * np.sign(v)
        np.testing.assert_allclose(imp.friction(arm).torque(v), base.torque(v) + extra,
                                   rtol=0, atol=1e-12)


def test_the_forms_of_the_table_read_alike():
    """A mapping joint -> [C, V], a mapping joint -> {coulomb, viscous} (one left out: 0) and
    rows (joint, C[, V]) give the same rows; a lone number is the Coulomb friction."""
    rows = (("elbow", 2.0, 0.0), ("shoulder", 0.0, 1.0))
    assert check_joint_friction({"elbow": [2.0], "shoulder": [0.0, 1.0]}) == rows
    assert check_joint_friction({"elbow": {"coulomb": 2}, "shoulder": {"viscous": 1}}) == rows
    assert check_joint_friction([("elbow", 2.0), ["shoulder", 0, 1.0]]) == rows
    assert check_joint_friction({"elbow": 2.0, "shoulder": [0, 1]}) == rows


@pytest.mark.parametrize("value,pattern", [
    ({"elbow": [-1.0]}, r"joint 'elbow': Coulomb \[N m\]: expected a finite number >= 0"),
    ({"elbow": [1.0, float("nan")]}, r"joint 'elbow': viscous \[N m s/rad\]: expected a finite"),
    ({"elbow": [1, 2, 3]}, r"joint 'elbow': expected \[COULOMB, VISCOUS\] or a table"),
    ({"elbow": {"static": 1}}, r"joint 'elbow': unknown key\(s\) 'static'"),
    ([("elbow", 1.0), ("elbow", 2.0)], r"joint 'elbow' given twice"),
    ([("elbow",)], r"expected rows \(joint, COULOMB\[, VISCOUS\]\)"),
    ({"": 1.0}, r"expected a joint name, got ''"),
    (3.0, r"expected a table of joint -> \[COULOMB, VISCOUS\]"),
])
def test_a_bad_table_is_refused_in_one_line(value, pattern):
    """Negative or NaN values, three values, an unknown key, a joint twice, a row without a
    value, an empty name, not a table: a SettingsError naming the field."""
    with pytest.raises(SettingsError, match=pattern) as info:
        Imperfections(extra_friction_joints=value)
    assert info.value.field == "extra_friction_joints" and "\n" not in str(info.value)


@pytest.mark.parametrize("text,pattern", [
    ("coulomb = [\n", r"invalid TOML"),
    ("friction = 1\n", r"unknown key\(s\) 'friction'; expected coulomb, viscous and "
                       r"\[joints.NAME\] tables"),
    ("coulomb = -1\n", r"Coulomb \[N m\]: expected a finite number >= 0, got -1"),
    ("joints = 1\n", r"joints: expected tables \[joints.NAME\]"),
    ("[joints.elbow]\nstatic = 2\n", r"joint 'elbow': unknown key\(s\) 'static'"),
])
def test_a_bad_file_is_refused_naming_it(tmp_path, text, pattern):
    """Broken TOML, an unknown key, a negative value, joints not tables, a joint's unknown
    key: a SettingsError whose message starts with the file's path."""
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(SettingsError, match=pattern) as info:
        read_extra_friction(path)
    assert str(info.value).startswith(str(path))


def test_a_missing_file_a_folder_or_a_fifo_is_refused(tmp_path):
    """No such file: RobotFileNotFoundError; a folder or a FIFO (made here, never read, so
    nothing waits for a writer): a SettingsError saying what it is."""
    import os

    with pytest.raises(RobotFileNotFoundError, match="TOML file of extra friction not found"):
        read_extra_friction(tmp_path / "none.toml")
    folder = tmp_path / "folder.toml"
    folder.mkdir()
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for path, kind in ((folder, "a directory"), (fifo, "a FIFO")):
        with pytest.raises(SettingsError, match=f"is {kind}, not a regular file; expected a "
                                                "TOML file of extra friction"):
            read_extra_friction(path)


def test_a_joint_the_robot_does_not_have_is_refused_with_the_joints(arm):
    """A row for a joint ``arm`` does not have: UnknownNameError listing its joints."""
    imp = Imperfections(extra_friction_joints={"wrist": [1.0, 0.0]})
    with pytest.raises(UnknownNameError, match="joint 'wrist' not found; joints are: "
                                               "shoulder, elbow") as info:
        imp.friction(arm)
    assert info.value.known == list(ARM_JOINTS)


@pytest.mark.parametrize("plant", ["native", "mujoco"])
def test_every_joint_named_alike_is_the_every_joint_option_and_reaches_the_plant(plant):
    """On either plant, naming every joint with (1 N m, 0.5 N m s/rad) runs exactly as
    ``extra_friction = (1, 0.5)`` (the same torques, bit for bit); the elbow's own friction
    alone gives other torques; a spec with the table reads back from its JSON as itself."""
    if plant == "mujoco":
        require("mujoco")

    def run(**imperfections: object) -> np.ndarray:
        spec = RunSpec(robot=RobotSpec(str(ARM_URDF)), controller="sfc-adaptive", plant=plant,
                       duration=0.3, imperfections=Imperfections(**imperfections))
        assert RunSpec.from_dict(json.loads(json.dumps(spec.to_dict()))) == spec
        return execute(spec).result.tau

    every = run(extra_friction=(1.0, 0.5))
    named = run(extra_friction_joints={name: [1.0, 0.5] for name in ARM_JOINTS})
    np.testing.assert_array_equal(named, every)
    elbow = run(extra_friction_joints={"elbow": [1.0, 0.5]})
    assert not np.array_equal(elbow, every) and not np.array_equal(elbow, run())


def test_track_reads_the_file_records_it_and_refuses_a_bad_one(tmp_path):
    """``--extra-friction FILE.toml``: the JSON records the every-joint pair and the joint's
    own (in the run's spec and in its record); an unknown joint or a missing file: exit
    status 2, one ``error:`` line, no output."""
    path = tmp_path / "extra.toml"
    path.write_text(FILE)
    out = tmp_path / "run.json"
    proc = sfc_pin_cli("track", str(ARM_URDF), "--extra-friction", str(path), "--duration",
                       "0.2", "--json", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    record = json.loads(out.read_text())
    assert record["run"]["imperfections"]["extra_friction"] == [0.5, 0.2]
    assert record["run"]["imperfections"]["extra_friction_joints"] == [["elbow", 2.0, 1.0]]
    assert record["imperfections"]["extra_friction_joints"] == \
        {"elbow": {"coulomb_nm": 2.0, "viscous_nms": 1.0}}
    bad = tmp_path / "bad.toml"
    bad.write_text("[joints.wrist]\ncoulomb = 1.0\n")
    for given, pattern in ((bad, "joint 'wrist' not found; joints are: shoulder, elbow"),
                           (tmp_path / "none.toml", "not found")):
        target = tmp_path / "bad.json"
        proc = sfc_pin_cli("track", str(ARM_URDF), "--extra-friction", str(given),
                           "--duration", "0.2", "--json", str(target))
        lines = proc.stderr.splitlines()
        assert proc.returncode == 2 and len(lines) == 1 and lines[0].startswith("error: "), lines
        assert pattern in lines[0] and not target.exists()
