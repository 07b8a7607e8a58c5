"""The input files of a run: their roles, paths and SHA-256 (sfc_pin.runs.inputs)."""

from __future__ import annotations

import hashlib

import pytest

from sfc_pin.errors import RobotFileNotFoundError
from sfc_pin.runs.inputs import changed_inputs, input_files, record_inputs
from sfc_pin.runs.spec import RobotSpec, RunSpec

from .conftest import ARM_URDF


def test_inputs_by_role_and_their_changes(tmp_path):
    """A URDF path, its friction sidecar, a motion CSV and a bank TOML are the run's inputs
    (names and words are not); a changed or unrecorded file is listed, a missing one
    raises naming its role."""
    assert input_files(RunSpec(robot=RobotSpec("cicese_arm2"))) == {}
    motion, bank = tmp_path / "m.csv", tmp_path / "b.toml"
    motion.write_text("t,shoulder,elbow\n0,0,0\n1,0,0\n")
    bank.write_text("")
    spec = RunSpec(robot=RobotSpec(str(ARM_URDF)), trajectory=str(motion), bank=str(bank))
    assert sorted(input_files(spec)) == ["bank", "robot", "robot friction", "trajectory"]
    recorded = record_inputs(spec)
    assert recorded["trajectory"]["sha256"] == hashlib.sha256(motion.read_bytes()).hexdigest()
    assert changed_inputs(spec, recorded, record="r.json") == []
    motion.write_text("t,shoulder,elbow\n0,0,0\n1,0,1\n")
    assert changed_inputs(spec, recorded, record="r.json") == [
        f"the trajectory file {motion}"]
    assert len(changed_inputs(spec, None, record="r.json")) == 4
    bank.unlink()
    with pytest.raises(RobotFileNotFoundError, match=r"bank file named by r.json not found"):
        changed_inputs(spec, recorded, record="r.json")
