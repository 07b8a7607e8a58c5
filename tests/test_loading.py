"""Loading robots: URDF files, example-robot-data names, locking, and every bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin

from .conftest import ARM_URDF

_LINK = ('<link name="{n}"><inertial><mass value="1"/><inertia ixx="0.1" iyy="0.1" '
         'izz="0.1" ixy="0" ixz="0" iyz="0"/></inertial>{extra}</link>')


def _urdf(tmp_path, joints: str, links=("a", "b"), extra: str = "", name="t.urdf"):
    body = "".join(_LINK.format(n=n, extra=extra if n == links[-1] else "") for n in links)
    path = tmp_path / name
    path.write_text(f'<robot name="toy">{body}{joints}</robot>')
    return path


_REVOLUTE = ('<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
             '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="{effort}" velocity="2"/>'
             '</joint>')


def test_loads_the_paper_arm_with_visuals():
    """The arm's URDF gives 2 revolute joints and primitive visuals (no mesh files)."""
    robot = sfc_pin.load_robot(ARM_URDF)
    assert (robot.nq, robot.nv, robot.name) == (2, 2, "cicese_arm2")
    assert robot.visual_model is not None and len(robot.visual_model.geometryObjects) >= 4
    kinds = {type(g.geometry).__name__ for g in robot.visual_model.geometryObjects}
    assert kinds <= {"Box", "Cylinder", "Sphere"}


def test_missing_file():
    """A URDF path that does not exist raises RobotFileNotFoundError (a FileNotFoundError)."""
    with pytest.raises(FileNotFoundError, match=r"URDF file not found: .*nope.urdf"):
        sfc_pin.load_robot("/tmp/does/not/exist/nope.urdf")


def test_malformed_xml(tmp_path):
    """Malformed XML raises UrdfError with the parser's position."""
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"></robot')
    with pytest.raises(sfc_pin.UrdfError, match=r"malformed XML: .*line 1"):
        sfc_pin.load_robot(bad)


def test_joint_with_missing_link(tmp_path):
    """A joint whose child link does not exist is named in the error."""
    path = _urdf(tmp_path, _REVOLUTE.format(effort=1).replace('child link="b"',
                                                              'child link="zz"'))
    with pytest.raises(sfc_pin.UrdfError, match="joint 'j' names child link 'zz'"):
        sfc_pin.load_robot(path)


def test_unknown_robot_lists_close_matches():
    """An unknown name is a LookupError that suggests close example-robot-data names."""
    with pytest.raises(sfc_pin.UnknownRobotError, match=r"unknown robot 'pandda'.*panda"):
        sfc_pin.load_robot("pandda")


def test_floating_base_refused_then_welded():
    """A floating-base robot is refused with the remedy; fixed_base=True welds the root."""
    with pytest.raises(sfc_pin.FloatingBaseError, match=r"floating base.*fixed_base=True"):
        sfc_pin.load_robot("solo8")
    robot = sfc_pin.load_robot("solo8", fixed_base=True)
    assert robot.nv == 8 and robot.nq == 8


def test_urdf_floating_joint_welded(tmp_path):
    """A URDF floating joint is refused, and welded with fixed_base=True."""
    joints = ('<joint name="root" type="floating"><parent link="a"/><child link="b"/></joint>'
              '<joint name="j" type="revolute"><parent link="b"/><child link="c"/>'
              '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="3" velocity="2"/></joint>')
    path = _urdf(tmp_path, joints, links=("a", "b", "c"))
    with pytest.raises(sfc_pin.FloatingBaseError, match=r"'root'.*floating"):
        sfc_pin.load_robot(path)
    assert sfc_pin.load_robot(path, fixed_base=True).joint_names == ("j",)


def test_lock_joints_reduces_the_model():
    """Locking the Panda's fingers leaves its 7 arm joints."""
    robot = sfc_pin.load_robot("panda", lock_joints=["panda_finger_joint1",
                                                     "panda_finger_joint2"])
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert robot.visual_model is not None and len(robot.visual_model.geometryObjects) > 7


def test_lock_joints_at_a_position_changes_gravity():
    """A joint locked at a mapping's value is held there (gravity torque changes)."""
    bent = sfc_pin.load_robot(ARM_URDF, lock_joints={"elbow": np.pi / 2})
    straight = sfc_pin.load_robot(ARM_URDF, lock_joints=["elbow"])
    q = np.array([0.3])
    assert not np.isclose(bent.gravity(q)[0], straight.gravity(q)[0])


def test_lock_unknown_joint_lists_joints():
    """Locking a joint the robot lacks names the valid joints."""
    with pytest.raises(sfc_pin.UnknownJointError,
                       match=r"joint 'wrist' not found.*joints are: shoulder, elbow"):
        sfc_pin.load_robot(ARM_URDF, lock_joints=["wrist"])


def test_effort_zero_means_not_given(tmp_path):
    """A URDF effort of 0 is exposed as no limit (None), not as a limit of zero."""
    robot = sfc_pin.load_robot(_urdf(tmp_path, _REVOLUTE.format(effort=0)))
    assert robot.joints[0].effort_limit is None
    assert np.isinf(robot.effort_limit[0])


def test_no_limit_element_means_not_given(tmp_path):
    """A continuous joint without <limit> has no effort, velocity or position limit."""
    joint = ('<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
             '<axis xyz="0 1 0"/></joint>')
    info = sfc_pin.load_robot(_urdf(tmp_path, joint)).joints[0]
    assert (info.effort_limit, info.velocity_limit, info.lower, info.upper) == (None,) * 4


def test_invalid_limit_is_a_urdf_error(tmp_path):
    """A limit Pinocchio cannot parse (effort="inf") is a UrdfError, not a crash."""
    with pytest.raises(sfc_pin.UrdfError, match="Pinocchio cannot build the model"):
        sfc_pin.load_robot(_urdf(tmp_path, _REVOLUTE.format(effort="inf")))


def test_missing_mesh_warns_and_loads(tmp_path):
    """A visual whose mesh file is missing is left out with a warning; the model loads."""
    extra = ('<visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual>'
             '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>')
    path = _urdf(tmp_path, _REVOLUTE.format(effort=1), extra=extra)
    with pytest.warns(sfc_pin.MissingMeshWarning, match="gone.stl"):
        robot = sfc_pin.load_robot(path)
    assert robot.visual_model is not None and len(robot.visual_model.geometryObjects) == 1


def test_tree_and_continuous_joints():
    """A tree (allegro hand) and continuous joints (nq != nv) load with one dof per joint."""
    hand = sfc_pin.load_robot("allegro_right_hand")
    parents = list(hand.model.parents)[1:]
    assert len(set(parents)) < len(parents)  # some joint has two children: a tree
    pend = sfc_pin.load_robot("double_pendulum_continuous")
    assert (pend.nq, pend.nv) == (4, 2)
    assert [j.kind for j in pend.joints] == ["continuous", "continuous"]
    assert pend.joints[0].lower is None


def test_configuration_round_trip_for_continuous_joints():
    """Joint angles -> configuration -> angles is the identity (modulo 2 pi)."""
    pend = sfc_pin.load_robot("double_pendulum_continuous")
    theta = np.array([[3.0, -2.5], [0.1, 1.0]])
    q = pend.configuration(theta)
    assert q.shape == (2, 4)
    assert np.allclose(pend.joint_positions(q), theta)


def test_continuous_error_goes_through_difference():
    """The error of a continuous joint wraps: from 3.1 to -3.1 rad it is +0.083, not -6.2."""
    pend = sfc_pin.load_robot("double_pendulum_continuous")
    q = pend.configuration([3.1, 0.0])
    q_d = pend.configuration([-3.1, 0.0])
    e = pend.difference(q, q_d)
    assert np.isclose(e[0], 2 * np.pi - 6.2)
    assert np.allclose(e, pin.difference(pend.model, q, q_d))


def test_no_warnings_loading_example_robot():
    """Loading an example-robot-data robot with meshes raises no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sfc_pin.load_robot("ur5")
