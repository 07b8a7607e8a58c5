"""Frames by name on a robot whose URDF gives one name to a fixed joint and its link (the
Z1's ``gripperStator``): every surface that takes a frame name resolves it to the link."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.control.adaptive import AdaptiveComputedTorqueController, payload_regressor
from sfc_pin.model.frames import frame_id, with_unique_frame_names
from sfc_pin.model.mismatch import with_payload

from .conftest import require

NAME = "gripperStator"


@pytest.fixture(scope="module")
def z1():
    return sfc_pin.load_robot("z1", geometry=False)


def test_a_shared_name_resolves_to_the_link(z1):
    """The Z1 has two frames named gripperStator (Pinocchio's own look-up refuses the name);
    frame_id gives the BODY one, -1 for a name no frame has; frame_names lists it once."""
    model = z1.model
    shared = [i for i, f in enumerate(model.frames) if f.name == NAME]
    assert len(shared) == 2
    with pytest.raises(ValueError, match="Several frames"):
        model.getFrameId(NAME)
    fid = frame_id(model, NAME)
    assert fid in shared and model.frames[fid].type == pin.FrameType.BODY
    assert frame_id(model, "no such frame") == -1
    assert frame_id(model, "link06") == model.getFrameId("link06")
    assert z1.frame_names().count(NAME) == 1 and z1.frame_names(moving=True).count(NAME) == 1


def test_unique_names_keep_every_frame_in_place(z1):
    """The copy's names are unique, the shared name is the link's, every placement and
    parent is the original's, and the original model is left as it was."""
    model = z1.model
    unique = with_unique_frame_names(model)
    names = [f.name for f in unique.frames]
    assert len(names) == len(set(names))
    assert unique.getFrameId(NAME) == frame_id(model, NAME)
    assert f"{NAME} (FIXED_JOINT)" in names
    for a, b in zip(model.frames, unique.frames, strict=True):
        assert a.parentJoint == b.parentJoint and a.type == b.type
        assert a.placement.isApprox(b.placement, 0.0)
    assert [f.name for f in model.frames].count(NAME) == 2


def test_payload_at_a_shared_name(z1):
    """A payload at gripperStator adds m J' g0 of that frame to the gravity torque (the
    regressor at rest), and the adaptive law accepts the frame."""
    q = z1.configuration(np.full(z1.nv, 0.3))
    zero = np.zeros(z1.nv)
    heavy = with_payload(z1, 1.5, NAME)
    added = pin.rnea(heavy.model, heavy.model.createData(), q, zero, zero) \
        - pin.rnea(z1.model, z1.model.createData(), q, zero, zero)
    np.testing.assert_allclose(added, 1.5 * payload_regressor(z1, NAME, q, zero, zero, zero),
                               atol=1e-12)
    assert np.abs(added).max() > 1.0  # the payload weighs on the joints
    law = AdaptiveComputedTorqueController(z1, frame=NAME)
    assert law.frame == NAME


@pytest.mark.slow
def test_track_with_a_payload_at_a_shared_name(tmp_path):
    """The command line runs a payload at gripperStator under sfc-adaptive (no traceback),
    recording the frame."""
    out = tmp_path / "z1.json"
    proc = subprocess.run([sys.executable, "-m", "sfc_pin", "track", "z1", "--payload", "1",
                           "--payload-frame", NAME, "--controller", "sfc-adaptive",
                           "--duration", "0.3", "--quiet", "--json", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert json.loads(out.read_text())["imperfections"]["payload_frame"] == NAME


def test_cartesian_path_of_a_shared_name(z1):
    """Pink's IK follows a 2 cm line of gripperStator (it finds frames by name)."""
    require("pink")
    require("daqp")
    from sfc_pin.model.cartesian import CartesianTrajectory, frame_errors
    from sfc_pin.model.trajectory import default_start

    data = z1.model.createData()
    pin.framesForwardKinematics(z1.model, data, z1.configuration(default_start(z1)))
    c = data.oMf[frame_id(z1.model, NAME)].translation.copy()
    points = c + np.array([[0.0, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.02, 0.0]])
    traj = CartesianTrajectory(z1, NAME, [0.0, 1.0, 2.0], points)
    t = np.linspace(0.0, 2.0, 41)
    pos, quat = traj.target(t)
    position_error, _ = frame_errors(z1, NAME, traj(t).q, pos, quat)
    assert position_error.max() < 1e-4
