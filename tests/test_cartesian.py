"""Frame paths turned into joint trajectories by Pink's differential IK, checked against
forward kinematics."""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.model.cartesian import CartesianTrajectory, frame_errors
from sfc_pin.model.trajectory import check_limits, default_start

from .conftest import require

#: Accuracy asked of the IK on a reachable path [m] and [rad].
ACCURACY = 1e-4


@pytest.fixture(scope="module")
def panda():
    require("pink")
    require("daqp")
    return sfc_pin.load_robot("panda", geometry=False)


@pytest.fixture(scope="module")
def ur5():
    require("pink")
    require("daqp")
    return sfc_pin.load_robot("ur5", geometry=False)


def _pose(robot, frame, q=None):
    """Position [m] and quaternion (w, x, y, z) of a frame at joint positions q (default:
    the default start)."""
    q = default_start(robot) if q is None else q
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(q))
    placement = data.oMf[robot.model.getFrameId(frame)]
    quat = pin.Quaternion(placement.rotation)
    return placement.translation.copy(), np.array([quat.w, quat.x, quat.y, quat.z])


def _dense_errors(robot, traj, frame):
    """Frame errors of the joint trajectory against its targets at times between the IK
    samples (an odd step)."""
    t = np.arange(traj.t_start, traj.t_end, 7.3e-4)
    pos, quat = traj.target(t)
    return frame_errors(robot, frame, traj(t).q, pos, quat)


def test_panda_square_with_fixed_orientation(panda):
    """The Panda's hand traces a 20 cm square in a vertical plane, at rest at each corner,
    keeping its orientation: the IK residual (forward kinematics against the targets) is
    below 0.1 mm and 1e-4 rad at the IK samples and between them; the corners are reached
    at their times; the joint path is inside the URDF's limits over its whole span."""
    frame = "panda_hand_tcp"
    c, quat = _pose(panda, frame)
    corners = c + np.array([[0, 0, 0], [0, 0.2, 0], [0, 0.2, 0.2], [0, 0, 0.2], [0, 0, 0]])
    times = np.array([0.0, 1.5, 3.0, 4.5, 6.0])
    traj = CartesianTrajectory(panda, frame, times, corners, np.tile(quat, (5, 1)),
                               interpolation="rest")
    assert traj.ik_residual.position < ACCURACY and traj.ik_residual.orientation < ACCURACY
    pos_err, ori_err = _dense_errors(panda, traj, frame)
    assert pos_err.max() < ACCURACY and ori_err.max() < ACCURACY
    at = frame_errors(panda, frame, traj(times).q, corners, np.tile(quat, (5, 1)))
    assert at[0].max() < ACCURACY
    assert np.abs(traj(times).v).max() < 1e-3  # at rest at the corners
    assert np.diff(traj.t_ik).max() <= 1e-3 + 1e-12
    # the edges are straight: the hand stays in the plane x = c_x
    t = np.linspace(0, 6, 601)
    assert np.abs(traj.target(t)[0][:, 0] - c[0]).max() < 1e-12
    check_limits(traj, panda, 7.0)


def test_panda_line_position_only_spline(panda):
    """A 10 cm line through three points, position only (the orientation is free), with the
    default spline interpolation: residual below 0.1 mm; the orientation residual is not
    reported; the motion starts and ends at rest (clamped spline)."""
    frame = "panda_hand_tcp"
    c, _ = _pose(panda, frame)
    points = c + np.array([[0, 0, 0], [0.05, 0.02, -0.03], [0.1, 0.04, -0.06]])
    traj = CartesianTrajectory(panda, frame, [0.0, 1.0, 2.0], points)
    assert traj.ik_residual.position < ACCURACY and traj.ik_residual.orientation is None
    pos_err, ori_err = _dense_errors(panda, traj, frame)
    assert pos_err.max() < ACCURACY and ori_err is None
    ends = traj(np.array([0.0, 2.0]))
    assert np.abs(ends.v).max() < 1e-3


@pytest.mark.slow
def test_posture_task_brings_a_redundant_arm_back(panda):
    """On a closed 20 cm square (position only) the minimum-norm IK of the Panda ends away
    from its start posture in the null space; with a posture task it comes back (within
    1e-3 rad), the residual staying below 0.1 mm."""
    frame = "panda_hand_tcp"
    c, _ = _pose(panda, frame)
    corners = c + np.array([[0, 0, 0], [0, 0.2, 0], [0, 0.2, 0.2], [0, 0, 0.2], [0, 0, 0]])
    times = np.linspace(0.0, 6.0, 5)
    free = CartesianTrajectory(panda, frame, times, corners, interpolation="rest")
    held = CartesianTrajectory(panda, frame, times, corners, interpolation="rest",
                               posture_cost=1e-3)
    start = default_start(panda)
    assert np.abs(free.q_ik[-1] - start).max() > 1e-2
    assert np.abs(held.q_ik[-1] - start).max() < 1e-3
    assert held.ik_residual.position < ACCURACY


def test_ur5_tool_circle_with_rotation(ur5):
    """The UR5's tool0 follows a circle of 10 cm radius while turning by 0.5 rad about the
    vertical, from a given start posture: residual below 0.1 mm and 1e-4 rad; the path and
    its joint derivatives are finite and inside the limits."""
    from scipy.spatial.transform import Rotation

    frame = "tool0"
    q0 = np.array([0.0, -1.2, 1.5, -1.9, -1.57, 0.0])
    c, quat = _pose(ur5, frame, q0)
    times = np.linspace(0.0, 4.0, 41)
    angle = 2 * np.pi * times / 4.0
    positions = c + 0.1 * np.stack([np.cos(angle) - 1, np.sin(angle), 0 * angle], axis=1)
    start = Rotation.from_quat(quat[[1, 2, 3, 0]])
    turn = Rotation.from_rotvec(np.outer(0.5 * np.sin(angle / 2), [0, 0, 1]))
    xyzw = (turn * start).as_quat()
    traj = CartesianTrajectory(ur5, frame, times, positions, xyzw[:, [3, 0, 1, 2]], q0=q0)
    assert traj.ik_residual.position < ACCURACY and traj.ik_residual.orientation < ACCURACY
    pos_err, ori_err = _dense_errors(ur5, traj, frame)
    assert pos_err.max() < ACCURACY and ori_err.max() < ACCURACY
    assert np.abs(traj(0.0).q[0] - q0).max() < 1e-6  # it starts from q0 (on the path)
    check_limits(traj, ur5, 5.0)


@pytest.mark.slow
def test_unreachable_point_is_refused(panda, ur5):
    """A path to a point 1.5 m from the base is refused with the time, the error and the
    target; a path starting there is refused as out of reach from the start."""
    for robot, frame in ((panda, "panda_hand_tcp"), (ur5, "tool0")):
        c, _ = _pose(robot, frame)
        far = c / np.linalg.norm(c) * 1.5
        with pytest.raises(errors.SettingsError,
                           match=rf"frame '{frame}' cannot follow its path within the IK "
                                 r"tolerance 1 mm: at t = [\d.]+ s it is 1\.\d+ mm from its "
                                 r"target .* at worst, at t = [\d.]+ s, \d+\.?\d* mm from its "
                                 r"target"
                                 r" .*out of reach"):
            CartesianTrajectory(robot, frame, [0.0, 2.0], [c, far])
        with pytest.raises(errors.SettingsError,
                           match=rf"the first pose .* is out of reach of frame '{frame}'"):
            CartesianTrajectory(robot, frame, [0.0, 2.0], [far, c])


def test_too_fast_path_is_refused_and_tolerance_is_an_argument(panda):
    """A 20 cm line in 50 ms needs more than the joint velocity limits allow: refused
    naming the joints at their velocity limits; a large tolerance lets the IK result through
    with its residual reported."""
    frame = "panda_hand_tcp"
    c, _ = _pose(panda, frame)
    line = [c, c + np.array([0.0, 0.2, 0.0])]
    with pytest.raises(errors.SettingsError, match=r"at its velocity limit"):
        CartesianTrajectory(panda, frame, [0.0, 0.05], line)
    loose = CartesianTrajectory(panda, frame, [0.0, 0.05], line, tolerance=0.5)
    assert 1e-3 < loose.ik_residual.position < 0.2


def test_frame_errors_against_known_offsets(panda):
    """frame_errors gives zero along a joint path against its own forward kinematics, and
    the distance and angle of known offsets (quaternions or rotation matrices)."""
    from scipy.spatial.transform import Rotation

    frame = "panda_hand_tcp"
    q = default_start(panda) + np.linspace(0, 0.3, 5)[:, None] * np.ones(7)
    poses = [_pose(panda, frame, qk) for qk in q]
    p = np.array([x for x, _ in poses])
    quats = np.array([w for _, w in poses])
    pe, oe = frame_errors(panda, frame, q, p, quats)
    assert pe.max() < 1e-12 and oe.max() < 1e-7
    offset = np.array([0.003, -0.004, 0.0])  # 5 mm
    turn = Rotation.from_rotvec([0.0, 0.02, 0.0])
    rot = (Rotation.from_quat(quats[:, [1, 2, 3, 0]]) * turn).as_matrix()
    pe, oe = frame_errors(panda, frame, q, p + offset, rot)
    assert np.allclose(pe, 0.005, atol=1e-12) and np.allclose(oe, 0.02, atol=1e-9)
    assert frame_errors(panda, frame, q, p)[1] is None
    with pytest.raises(errors.UnknownNameError, match=r"frame 'hand' not found on robot"):
        frame_errors(panda, "hand", q, p)


@pytest.mark.parametrize("args,kwargs,match", [
    (([0.0, 1.0], np.zeros((3, 3))), {}, r"positions: expected shape \(2, 3\)"),
    (([0.0, 1.0, 1.0], np.zeros((3, 3))), {}, r"times: pose 2: time must increase strictly"),
    (([0.0, 1.0], [[0, 0, 0], [0, np.nan, 0]]), {}, r"positions: row 1, y: non-finite"),
    (([0.0, 1.0], np.zeros((2, 3)), [[1, 0, 0, 0], [0.5, 0, 0, 0]]), {},
     r"orientations: pose 1: the quaternion .* has norm 0\.5; expected a unit quaternion"),
    (([0.0, 1.0], np.zeros((2, 3)), np.zeros((2, 3))), {}, r"orientations: expected shape"),
    (([0.0], np.zeros((1, 3))), {}, r"times: expected a 1-D array of at least 2 times"),
    (([0.0, 1.0], np.zeros((2, 3))), {"interpolation": "cubic"}, r"interpolation: expected"),
    (([0.0, 1.0], np.zeros((2, 3))), {"q0": np.zeros(7)},
     r"q0: joint 'panda_joint4' at 0 rad, outside its limits"),
    (([0.0, 1.0], np.zeros((2, 3))), {"tolerance": 0.0},
     r"tolerance: expected a finite number > 0"),
])
def test_bad_inputs_are_refused(panda, args, kwargs, match):
    """Bad times, positions, quaternions, options and start postures give SettingsErrors
    naming the argument, the row and the coordinate."""
    with pytest.raises(errors.SettingsError, match=match):
        CartesianTrajectory(panda, "panda_hand_tcp", *args, **kwargs)


def test_too_many_ik_steps_are_refused(panda):
    """A path needing more than MAX_IK_STEPS IK steps is refused before any IK, naming
    ik_step."""
    with pytest.raises(errors.SettingsError, match=r"IK steps of 0\.001 s; at most 1,000,000"):
        CartesianTrajectory(panda, "panda_hand_tcp", [0.0, 2000.0], np.zeros((2, 3)))


def test_unknown_frame_is_refused(panda):
    """An unknown frame is refused with the robot's frames listed."""
    with pytest.raises(errors.UnknownNameError, match=r"frame 'gripper' not found on robot "
                                                       r"'panda'.*panda_hand_tcp"):
        CartesianTrajectory(panda, "gripper", [0.0, 1.0], np.zeros((2, 3)))


def _write(tmp_path, text, name="path.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_from_csv_matches_the_arrays(panda, tmp_path):
    """A CSV t,x,y,z,qw,qx,qy,qz (columns in any order) gives the same joint motion as the
    arrays; the residual is below 0.1 mm; the trajectory pickles."""
    frame = "panda_hand_tcp"
    c, quat = _pose(panda, frame)
    times = [0.0, 1.0, 2.0]
    points = c + np.array([[0, 0, 0], [0.0, 0.05, 0.0], [0.0, 0.1, 0.0]])
    rows = "\n".join(",".join(f"{v:.17g}" for v in (*quat, t, *p))
                     for t, p in zip(times, points, strict=True))
    traj = CartesianTrajectory.from_csv(_write(tmp_path, "qw,qx,qy,qz,t,x,y,z\n" + rows), panda,
                                        frame)
    direct = CartesianTrajectory(panda, frame, times, points, np.tile(quat, (3, 1)))
    t = np.linspace(0, 2, 57)
    assert np.abs(traj(t).q - direct(t).q).max() < 1e-12
    assert traj.ik_residual.position < ACCURACY and traj.path.endswith("path.csv")
    copy = pickle.loads(pickle.dumps(traj))
    assert np.array_equal(copy(t).q, traj(t).q)


@pytest.mark.parametrize("text,match", [
    ("t,x,y\n0,0,0\n1,0,0\n", r"missing columns z; expected the columns t,x,y,z"),
    ("t,x,y,z,w\n0,0,0,0,0\n1,0,0,0,0\n", r"unknown columns w"),
    ("t,x,y,z,qw\n0,0,0,0,1\n1,0,0,0,1\n", r"missing columns qx, qy, qz"),
    ("t,x,y,z\n0,0,0,0\n", r"at least 2 rows"),
    ("t,x,y,z\n0,0,0,0\n0,0,0,0\n", r"line 3: time must increase strictly"),
    ("t,x,y,z\n0,0,0,0\n1,0,inf,0\n", r"line 3, column 'y': non-finite value inf"),
    ("t,x,y,z,qw,qx,qy,qz\n0,0,0,0,1,0,0,0\n1,0,0,0,2,0,0,0\n",
     r"line 3: the quaternion \(qw, qx, qy, qz\) has norm 2"),
])
def test_from_csv_validation(panda, tmp_path, text, match):
    """Each kind of bad Cartesian CSV gives a SettingsError naming the line or column."""
    with pytest.raises(errors.SettingsError, match=match):
        CartesianTrajectory.from_csv(_write(tmp_path, text), panda, "panda_hand_tcp")


def test_missing_pink_names_the_extra(panda, monkeypatch):
    """Without pink the error names the package and the `motion` extra."""
    monkeypatch.setitem(sys.modules, "pink", None)
    with pytest.raises(errors.MissingDependencyError, match=r"pin-pink .*sfc_pin\[motion\]"):
        CartesianTrajectory(panda, "panda_hand_tcp", [0.0, 1.0], np.zeros((2, 3)))
