"""Loading robots: URDF files, example-robot-data names, locking, and every bad input."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.model.loading import ARM_URDF as PACKAGED_ARM
from sfc_pin.model.loading import (
    MimicJointWarning,
    NoEffortLimitWarning,
    NonPhysicalInertiaWarning,
)

from .conftest import ARM_URDF, ROOT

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
    """Malformed XML raises RobotError with the parser's position."""
    bad = tmp_path / "bad.urdf"
    bad.write_text('<robot name="x"><link name="a"></robot')
    with pytest.raises(errors.RobotError, match=r"malformed XML: .*line 1"):
        sfc_pin.load_robot(bad)


def test_joint_with_missing_link(tmp_path):
    """A joint whose child link does not exist is named in the error."""
    path = _urdf(tmp_path, _REVOLUTE.format(effort=1).replace('child link="b"',
                                                              'child link="zz"'))
    with pytest.raises(errors.RobotError, match="joint 'j' names child link 'zz'"):
        sfc_pin.load_robot(path)


def test_unknown_robot_lists_close_matches():
    """An unknown name is a LookupError that suggests close example-robot-data names."""
    with pytest.raises(errors.UnknownNameError, match=r"unknown robot 'pandda'.*panda"):
        sfc_pin.load_robot("pandda")


def test_floating_base_refused_then_welded():
    """A floating-base robot is refused with the remedy; fixed_base=True welds the root."""
    with pytest.raises(errors.RobotError, match=r"floating base.*fixed_base=True"):
        sfc_pin.load_robot("solo8")
    robot = sfc_pin.load_robot("solo8", fixed_base=True)
    assert robot.nv == 8 and robot.nq == 8


def test_urdf_floating_joint_welded(tmp_path):
    """A URDF floating joint is refused, and welded with fixed_base=True."""
    joints = ('<joint name="root" type="floating"><parent link="a"/><child link="b"/></joint>'
              '<joint name="j" type="revolute"><parent link="b"/><child link="c"/>'
              '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="3" velocity="2"/></joint>')
    path = _urdf(tmp_path, joints, links=("a", "b", "c"))
    with pytest.raises(errors.RobotError, match=r"'root'.*floating"):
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


def test_lock_joints_read_once_from_an_iterator():
    """A generator of joint names locks the same joints as a list (it was used up by the
    mimic-joint check and locked nothing)."""
    listed = sfc_pin.load_robot(ARM_URDF, lock_joints=["elbow"], geometry=False)
    generated = sfc_pin.load_robot(ARM_URDF, lock_joints=(j for j in ["elbow"]),
                                   geometry=False)
    assert listed.joint_names == generated.joint_names == ("shoulder",)


def test_lock_unknown_joint_lists_joints():
    """Locking a joint the robot lacks names the valid joints."""
    with pytest.raises(errors.UnknownNameError,
                       match=r"joint 'wrist' not found.*joints are: shoulder, elbow"):
        sfc_pin.load_robot(ARM_URDF, lock_joints=["wrist"])


def test_effort_zero_means_not_given(tmp_path):
    """A URDF effort of 0 is exposed as no limit (None), not as a limit of zero, and a
    warning names the joint whose torque will never be clipped."""
    with pytest.warns(NoEffortLimitWarning, match=r"joint\(s\) j have no effort limit"):
        robot = sfc_pin.load_robot(_urdf(tmp_path, _REVOLUTE.format(effort=0)))
    assert robot.joints[0].effort_limit is None
    assert np.isinf(robot.effort_limit[0])


def test_no_limit_element_means_not_given(tmp_path):
    """A continuous joint without <limit> has no effort, velocity or position limit."""
    joint = ('<joint name="j" type="continuous"><parent link="a"/><child link="b"/>'
             '<axis xyz="0 1 0"/></joint>')
    with pytest.warns(NoEffortLimitWarning, match="never clipped"):
        info = sfc_pin.load_robot(_urdf(tmp_path, joint)).joints[0]
    assert (info.effort_limit, info.velocity_limit, info.lower, info.upper) == (None,) * 4


def test_invalid_limit_is_a_urdf_error(tmp_path):
    """A limit that is not a finite number (effort="inf") is a RobotError naming the joint,
    the element and the attribute."""
    with pytest.raises(errors.RobotError,
                       match=r"joint 'j' <limit> effort='inf': expected 1 finite number"):
        sfc_pin.load_robot(_urdf(tmp_path, _REVOLUTE.format(effort="inf")))


def test_missing_mesh_warns_and_loads(tmp_path):
    """A visual whose mesh file is missing is left out with a warning; the model loads."""
    extra = ('<visual><geometry><mesh filename="meshes/gone.stl"/></geometry></visual>'
             '<visual><geometry><box size="0.1 0.1 0.1"/></geometry></visual>')
    path = _urdf(tmp_path, _REVOLUTE.format(effort=1), extra=extra)
    with pytest.warns(sfc_pin.model.loading.MissingMeshWarning, match="gone.stl"):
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


def test_packaged_arm_is_the_repository_arm():
    """The arm the package ships (package data) is the top-level urdf/ file, with its
    friction sidecar beside it."""
    assert PACKAGED_ARM.read_bytes() == (ROOT / "urdf" / "cicese_arm2.urdf").read_bytes()
    sidecar = PACKAGED_ARM.with_name("cicese_arm2.friction.toml")
    assert sidecar.read_bytes() == (ROOT / "urdf" / "cicese_arm2.friction.toml").read_bytes()


def _arm_text() -> str:
    return ARM_URDF.read_text()


def _refused_in_one_line(tmp_path, capfd, text: str, old: str, new: str, message: str):
    """Loading ``text`` with ``old`` replaced by ``new`` raises one RobotError line that
    names the file and matches ``message``, and nothing reaches standard error (fd 2)."""
    assert old in text
    path = tmp_path / "arm.urdf"
    path.write_text(text.replace(old, new, 1))
    capfd.readouterr()
    with pytest.raises(errors.RobotError,
                       match=rf"^{re.escape(str(path))}: (.* )?{message}") as info:
        sfc_pin.load_robot(path)
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""


@pytest.mark.parametrize(("old", "new", "message"), [
    ('value="23.902"', 'value="nan"', r"link 'link1' <mass> value='nan': expected 1 finite"),
    ('value="23.902"', 'value="-1"', r"link 'link1' has mass -1 kg: expected a mass >= 0"),
    ('ixx="1.266"', 'ixx="-1.266"',
     r"link 'link1' has a negative principal moment of inertia -1.266 kg m\^2"),
    ('lower="-3.1416" upper="3.1416"', 'lower="2" upper="1"',
     r"joint 'shoulder' has its lower limit 2 above its upper limit 1"),
    ('damping="2.288"', 'damping="-2"', r"joint 'shoulder' has damping -2: expected a value >= 0"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>', r"joint 'shoulder' has a zero <axis>"),
    # urdfdom reads an <axis> without xyz as a zero axis, not as the default 1 0 0
    ('<axis xyz="0 1 0"/>', '<axis/>', r"joint 'shoulder' has a zero <axis>"),
    ('<limit lower="-3.1416" upper="3.1416" effort="150" velocity="6.2832"/>', '',
     r"joint 'shoulder' of type revolute has no <limit>"),
])
def test_non_physical_urdf_values_refused(tmp_path, capfd, old, new, message):
    """Each non-physical or malformed number is one RobotError line naming the file, the
    link or joint and what is wrong (a malformed one, refused before Pinocchio sees it, with
    the element and the attribute); nothing on standard error."""
    _refused_in_one_line(tmp_path, capfd, _arm_text(), old, new, message)


@pytest.mark.parametrize(("old", "new", "message"), [
    ('effort="150"', 'effort="-3"', "min_effort are greater than max_effort"),
    ('velocity="6.2832"', 'velocity="-1"', "min_velocity are greater than max_velocity"),
    ('friction="7.17"', 'friction="-1"', "min_dry_friction are greater than max_dry_friction"),
])
def test_what_pinocchio_refuses_is_its_message_in_one_line(tmp_path, capfd, old, new,
                                                           message):
    """A negative effort, velocity or friction, which Pinocchio refuses itself (urdfdom
    prints nothing), is one RobotError line naming the file with Pinocchio's message, and
    nothing on standard error."""
    _refused_in_one_line(tmp_path, capfd, _arm_text(), old, new,
                         f"Pinocchio cannot build the model: .*{message}")


@pytest.mark.parametrize(("link", "value", "joint"), [
    ("tool", "-2", None), ("base", "-7", None), ("tool", "2", "tool_mount")])
def test_links_fixed_to_others_are_checked_on_their_own(tmp_path, link, value, joint):
    """A link fixed to its parent (the tool) or the root link, whose inertia Pinocchio keeps
    in a frame rather than in a joint's body, is checked too: a negative mass is refused
    naming that link; a positive one loads and adds to the body of the joint it is fixed
    to."""
    inertial = (f'<inertial><mass value="{value}"/><inertia ixx="0.01" ixy="0" ixz="0" '
                'iyy="0.01" iyz="0" izz="0.01"/></inertial>')
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_text().replace(f'<link name="{link}">',
                                        f'<link name="{link}">{inertial}', 1))
    if joint is None:
        with pytest.raises(errors.RobotError, match=rf"link '{link}' has mass {value} kg"):
            sfc_pin.load_robot(path)
        return
    robot = sfc_pin.load_robot(path)
    reference = sfc_pin.load_robot(ARM_URDF)
    body = robot.model.frames[robot.model.getFrameId(joint)].parentJoint
    assert np.isclose(robot.model.inertias[body].mass,
                      reference.model.inertias[body].mass + float(value))


def test_triangle_inequality_warns(tmp_path):
    """An inertia breaking the triangle inequality (as some shipped CAD exports do) loads
    with a warning naming the link."""
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_text().replace('izz="0.1266"', 'izz="5"', 1))
    with pytest.warns(NonPhysicalInertiaWarning, match=r"link\(s\) link1 have an inertia"):
        sfc_pin.load_robot(path)


def test_deep_nesting_refused_without_recursion(tmp_path):
    """A small file with 1000 nested elements is a RobotError, not a RecursionError."""
    path = tmp_path / "deep.urdf"
    path.write_text('<robot name="x"><link name="a">' + "<visual>" * 1000 + "</visual>" * 1000
                    + "</link></robot>")
    assert path.stat().st_size < 20_000
    with pytest.raises(errors.RobotError, match="nested more than"):
        sfc_pin.load_robot(path)


#: Files urdfdom (Pinocchio's URDF parser) reports on standard error, some of which it then
#: loads without the element (a link's inertia, its visuals): each is refused here first.
_URDFDOM_ERRORS = [
    ('<robot name="cicese_arm2">', "<robot>",
     r"a required attribute 'name' is missing from <robot>"),
    ('<robot name="cicese_arm2">', '<robot name="cicese_arm2" version="2.0">',
     r"<robot> version='2.0': expected one of 1.0, 1.1, 1.2"),
    ('<mass value="23.902"/>', "", r"link 'link1' <inertial> has no <mass>"),
    ('<mass value="23.902"/>', '<mass value="23.902 "/>',
     r"link 'link1' <mass> value='23.902 ': expected 1 finite number"),
    ('ixy="0" ixz="0" iyy="1.266"', 'ixz="0" iyy="1.266"',
     r"link 'link1' <inertia> has no ixy attribute"),
    ('<inertia ixx="1.266" ixy="0" ixz="0" iyy="1.266" iyz="0" izz="0.1266"/>', "",
     r"link 'link1' <inertial> has no <inertia>"),
    ('<origin xyz="0 0 -0.091" rpy="0 0 0"/>', '<origin xyz="0,0,-0.091"/>',
     r"link 'link1' <origin> xyz='0,0,-0.091': expected 3 finite numbers"),
    ('<box size="0.16 0.06 0.80"/>', '<box size="0.16 0.06"/>',
     r"link 'base' <box> size='0.16 0.06': expected 3 finite numbers"),
    ('<box size="0.16 0.06 0.80"/>', '<cone radius="1"/>',
     r"link 'base' <visual> has an unknown shape <cone>"),
    ('<sphere radius="0.03"/>', "<sphere/>", r"link 'tool' <sphere> has no radius attribute"),
    ('<material name="pedestal_grey"/>', "<material/>",
     r"link 'base' <material> has no name attribute"),
    ('rgba="0.35 0.35 0.38 1"', 'rgba="89 89 97 255"',
     r"material 'pedestal_grey' <color> rgba='89 89 97 255': expected 4 numbers in \[0, 1\]"),
    ('<material name="link1_blue">', '<material name="pedestal_grey">',
     r"duplicate material names: pedestal_grey"),
    ('<joint name="tool_mount" type="fixed">', '<joint name="elbow" type="fixed">',
     r"duplicate joint names: elbow"),
    ('<parent link="link2"/>', "", r"joint 'tool_mount' has no <parent link=...>"),
    ('<dynamics damping="2.288" friction="7.17"/>', "<dynamics/>",
     r"joint 'shoulder' <dynamics> has neither damping nor friction"),
    ('<origin xyz="0 0.06 -0.45" rpy="0 0 0"/>\n  </joint>',
     '<origin xyz="0 0.06 -0.45" rpy="0 0 0"/><limit lower="0" upper="1"/></joint>',
     r"joint 'tool_mount' <limit> has no effort and no velocity attribute"),
    ('<limit lower="-6.2832"', '<mimic/><limit lower="-6.2832"',
     r"joint 'elbow' <mimic> has no joint attribute"),
    ('<parent link="base"/>', '<parent link="tool"/>',
     r"link\(s\) link1, link2, tool are not below the root link 'base'"),
    ('<axis xyz="0 1 0"/>', '<axis xyz="0 nan 0"/>',
     r"joint 'shoulder' <axis> xyz='0 nan 0': expected 3 finite numbers"),
    ('effort="150"', 'effort="1e400"', r"joint 'shoulder' <limit> effort='1e400': expected 1"),
    ('<limit lower="-3.1416"', '<calibration rising="x"/><limit lower="-3.1416"',
     r"joint 'shoulder' <calibration> rising='x': expected 1 finite number"),
    ('<limit lower="-3.1416"', '<safety_controller soft_lower_limit="-1"/><limit lower="-3.1416"',
     r"joint 'shoulder' <safety_controller> has no k_velocity attribute"),
    ('rgba="0.35 0.35 0.38 1"', 'rgba="-0.1 0.35 0.38 1"',
     r"material 'pedestal_grey' <color> rgba='-0.1 0.35 0.38 1': expected 4 numbers in \[0, 1\]"),
    ('<box size="0.16 0.06 0.80"/>', '<capsule radius="0.05" length="0.4"/>',
     r"link 'base' <visual> has an unknown shape <capsule>; URDF 1.0 shapes are"),
    ('<link name="tool">', '<link name="tool"><collision><geometry/></collision>',
     r"link 'tool' <collision> <geometry> is empty"),
]

#: The same, for rules of later URDF versions.
_URDFDOM_VERSION_ERRORS = [
    ("1.2", 'lower="-3.1416" upper="3.1416"', 'lower="2" upper="1"',
     r"joint 'shoulder' <limit> lower='2' is above upper='1'"),
    ("1.2", 'lower="-3.1416" ', '',
     r"joint 'shoulder' <limit> has no lower attribute; URDF 1.2 requires lower and upper"),
    ("1.2", 'velocity="6.2832"', 'velocity="6.2832" jerk="-1"',
     r"joint 'shoulder' <limit> jerk='-1': expected a value >= 0"),
    ("1.2", '<box size="0.16 0.06 0.80"/>', '<box size="0.16 -0.06 0.80"/>',
     r"link 'base' <box> size='0.16 -0.06 0.80': expected dimensions > 0"),
    ("1.1", '<origin xyz="0 0 -0.091" rpy="0 0 0"/>',
     '<origin xyz="0 0 -0.091" rpy="0 0 0" quat_xyzw="0 0 0 1"/>',
     r"link 'link1' <origin> has both rpy and quat_xyzw"),
    # urdfdom reads a zero quaternion silently as no rotation
    ("1.1", '<origin xyz="0 0 -0.45" rpy="0 0 0"/>',
     '<origin xyz="0 0 -0.45" quat_xyzw="0 0 0 0"/>',
     r"joint 'elbow' <origin> quat_xyzw='0 0 0 0': expected a non-zero quaternion"),
]


@pytest.mark.parametrize(("old", "new", "message"), _URDFDOM_ERRORS)
def test_what_urdfdom_would_report_is_one_clear_error(tmp_path, capfd, old, new, message):
    """A file urdfdom would complain about on standard error (and for some of them load
    without the element) is refused before Pinocchio sees it: one RobotError line naming the
    link or joint, the element and the attribute, and nothing on standard error."""
    _refused_in_one_line(tmp_path, capfd, _arm_text(), old, new, message)


@pytest.mark.parametrize(("version", "old", "new", "message"), _URDFDOM_VERSION_ERRORS)
def test_what_urdfdom_would_report_in_later_versions(tmp_path, capfd, version, old, new,
                                                     message):
    """URDF 1.1's and 1.2's rules that urdfdom reports on standard error, and the zero
    quaternion it reads silently as no rotation: one RobotError line, nothing on standard
    error."""
    text = _arm_text().replace('<robot name="cicese_arm2">',
                               f'<robot name="cicese_arm2" version="{version}">')
    _refused_in_one_line(tmp_path, capfd, text, old, new, message)


def test_unreadable_mesh_is_one_clear_error(tmp_path, capfd):
    """A mesh file that exists but is not a mesh is a one-line RobotError saying what the
    mesh loader said (not the loader's source file), and nothing on standard error."""
    (tmp_path / "broken.stl").write_text("not a mesh")
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_text().replace('<box size="0.16 0.06 0.80"/>',
                                        '<mesh filename="broken.stl"/>', 1))
    capfd.readouterr()
    with pytest.raises(errors.RobotError, match=r"Pinocchio cannot build the model: Could "
                                                r"not load resource .*broken.stl") as info:
        sfc_pin.load_robot(path)
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""


def test_urdfdom_versions_and_spacing_accepted(tmp_path, capfd):
    """What urdfdom reads silently still loads: versions 1.0 to 1.2, a 1.1 quaternion
    origin, a capsule, spaces around vector components, a leading '+' or '.'."""
    text = _arm_text().replace('<robot name="cicese_arm2">',
                               '<robot name="cicese_arm2" version="1.1">')
    text = text.replace('<origin xyz="0 0 -0.091" rpy="0 0 0"/>',
                        '<origin xyz=" 0  0 -0.091 " quat_xyzw="0 0 0 1"/>')
    text = text.replace('<box size="0.16 0.06 0.80"/>', '<capsule radius=".05" length="+0.4"/>')
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    capfd.readouterr()
    robot = sfc_pin.load_robot(path)
    reference = sfc_pin.load_robot(ARM_URDF)
    q = np.array([0.3, -0.2])
    assert np.allclose(robot.mass_matrix(q), reference.mass_matrix(q))
    assert capfd.readouterr().err == ""


def test_elements_outside_the_urdf_are_ignored(tmp_path):
    """Joints and links nested in other elements (a <gazebo> block) are not the robot's:
    neither checked nor counted, as urdfdom ignores them."""
    extra = ('<gazebo><joint name="g" type="revolute"><axis><xyz>0 0 1</xyz></axis></joint>'
             '<link name="ghost"/></gazebo></robot>')
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_text().replace("</robot>", extra))
    assert sfc_pin.load_robot(path).joint_names == ("shoulder", "elbow")


@pytest.mark.parametrize("attribute", ["velocity", "effort"])
def test_limit_without_effort_or_velocity(tmp_path, capfd, attribute):
    """A <limit> without effort or velocity is one clear RobotError; nothing else on
    stderr."""
    path = tmp_path / "arm.urdf"
    text = _arm_text()
    path.write_text(text.replace({"velocity": 'velocity="6.2832"',
                                  "effort": 'effort="150"'}[attribute], "", 1))
    capfd.readouterr()
    with pytest.raises(errors.RobotError,
                       match=rf"joint 'shoulder' <limit> has no {attribute} attribute"):
        sfc_pin.load_robot(path)
    assert capfd.readouterr().err == ""


def test_mimic_joints_locked_with_a_warning():
    """The Panda's second finger mimics the first: left free it is locked (it would be
    actuated on its own) with a warning naming it; locked by the caller, no warning."""
    with pytest.warns(MimicJointWarning, match=r"mimic joint\(s\) panda_finger_joint2 "
                                               r"\(follows panda_finger_joint1\) locked"):
        robot = sfc_pin.load_robot("panda", lock_joints=["panda_finger_joint1"])
    assert robot.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    with warnings.catch_warnings():
        warnings.simplefilter("error", MimicJointWarning)
        assert sfc_pin.load_robot("panda").nv == 7


def test_mimic_joint_in_a_urdf_file_is_not_actuated(tmp_path):
    """The arm with its elbow made a mimic of the shoulder loads with one actuated joint."""
    path = tmp_path / "arm.urdf"
    path.write_text(_arm_text().replace('<limit lower="-6.2832"',
                                        '<mimic joint="shoulder"/><limit lower="-6.2832"'))
    with pytest.warns(MimicJointWarning, match=r"elbow \(follows shoulder\)"):
        robot = sfc_pin.load_robot(path)
    assert robot.joint_names == ("shoulder",)


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_only_the_root_may_be_welded(tmp_path, kind):
    """A floating or planar joint inside the chain is refused even with fixed_base, and
    named by its own type."""
    joints = ('<joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
              '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="3" velocity="2"/>'
              f'</joint><joint name="mid" type="{kind}"><parent link="b"/><child link="c"/>'
              '</joint>')
    path = _urdf(tmp_path, joints, links=("a", "b", "c"))
    with pytest.raises(errors.RobotError,
                       match=rf"'mid' .* is a {kind} joint inside the chain"):
        sfc_pin.load_robot(path, fixed_base=True)


def test_without_geometry_the_dynamics_are_the_same():
    """geometry=False loads no meshes (no visual or collision model) and the same dynamics:
    equal mass matrices and gravity at a random configuration, the same joints and limits."""
    full = sfc_pin.load_robot("panda")
    bare = sfc_pin.load_robot("panda", geometry=False)
    assert bare.visual_model is None and bare.collision_model is None
    assert full.visual_model is not None and full.visual_model.ngeoms > 0
    q = full.configuration(np.random.default_rng(3).uniform(-1, 1, full.nv))
    np.testing.assert_array_equal(full.mass_matrix(q), bare.mass_matrix(q))
    np.testing.assert_array_equal(full.gravity(q), bare.gravity(q))
    assert full.joints == bare.joints
