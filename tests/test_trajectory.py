"""Desired trajectories: eq. (9), the default family and CSV files."""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin.model.trajectory import CsvTrajectory, default_trajectory, paper_trajectory


def _fd_check(traj, t, h=1e-5):
    """Central finite differences of positions and velocities against the analytic ones."""
    mid = traj(t)
    plus, minus = traj(t + h), traj(t - h)
    v_fd = (plus.q - minus.q) / (2 * h)
    a_fd = (plus.v - minus.v) / (2 * h)
    return np.abs(v_fd - mid.v).max(), np.abs(a_fd - mid.a).max()


def test_paper_trajectory_values():
    """Eq. (9) at t = 0 is (1.57, 1.57); for large t the step has fully risen."""
    traj = paper_trajectory()
    assert np.allclose(traj(0.0).q, [[1.57, 1.57]])
    assert np.allclose(traj(0.0).v, 0.0) and np.allclose(traj(0.0).a, 0.0)
    t = 10.0
    expected = [1.57 + 0.78 + 0.17 * np.sin(15 * t), 1.57 + 1.04 + 2.18 * np.sin(3.5 * t)]
    assert np.allclose(traj(t).q[0], expected, atol=1e-12)


def test_paper_trajectory_derivatives_match_finite_differences():
    """The analytic velocity and acceleration of eq. (9) match central differences."""
    t = np.linspace(0.01, 10.0, 777)
    dv, da = _fd_check(paper_trajectory(), t)
    assert dv < 1e-6 and da < 1e-4


def test_default_family_inside_limits():
    """The default trajectory of the Panda stays inside position and velocity limits."""
    robot = sfc_pin.load_robot("panda", lock_joints=["panda_finger_joint1",
                                                     "panda_finger_joint2"])
    traj = default_trajectory(robot)
    t = np.linspace(0, 20, 4001)
    m = traj(t)
    lo = np.array([j.lower for j in robot.joints])
    hi = np.array([j.upper for j in robot.joints])
    vmax = np.array([j.velocity_limit for j in robot.joints])
    assert np.all(m.q >= lo) and np.all(m.q <= hi)
    assert np.all(np.abs(m.v) <= vmax)
    assert np.all(np.ptp(m.q[t > 5], axis=0) > 0.05)  # every joint actually moves
    dv, da = _fd_check(traj, np.linspace(0.01, 10, 300))
    assert dv < 1e-6 and da < 1e-4


def test_default_family_for_continuous_and_unlimited_joints():
    """Joints without limits get the documented default range (+/- pi rad)."""
    robot = sfc_pin.load_robot("double_pendulum_continuous")
    m = default_trajectory(robot)(np.linspace(0, 20, 2001))
    assert np.all(np.abs(m.q) <= np.pi)


def _write(tmp_path, text, name="traj.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_csv_trajectory_interpolates_and_differentiates(arm, tmp_path):
    """A CSV of samples of a smooth motion gives positions and derivatives of that motion."""
    t = np.linspace(0, 2, 201)
    q1, q2 = 0.5 * np.sin(2 * t), 0.3 * np.cos(t)
    rows = "\n".join(f"{a},{c},{b}" for a, b, c in zip(t, q1, q2, strict=True))
    path = _write(tmp_path, "t,elbow,shoulder\n" + rows + "\n")  # columns in any order
    traj = CsvTrajectory(path, arm)
    tt = np.linspace(0.2, 1.8, 50)
    m = traj(tt)
    assert np.allclose(m.q[:, 0], 0.5 * np.sin(2 * tt), atol=1e-6)
    assert np.allclose(m.v[:, 0], np.cos(2 * tt), atol=1e-4)
    assert np.allclose(m.a[:, 1], -0.3 * np.cos(tt), atol=1e-2)
    end = traj(np.array([5.0]))
    assert np.allclose(end.q[0], [q1[-1], q2[-1]]) and np.allclose(end.v, 0)


@pytest.mark.parametrize("text,match", [
    ("t,shoulder,elbow\n0,0,0\n1,nan,0\n", "line 3, column 'shoulder': non-finite"),
    ("t,shoulder,elbow\n0,0,0\n1,0,0\n1,0,0\n", "time must increase strictly; line 4"),
    ("t,shoulder,wrist\n0,0,0\n1,0,0\n", "unknown columns wrist; missing joints elbow"),
    ("time,shoulder,elbow\n0,0,0\n1,0,0\n", "first column must be 't'"),
    ("t,shoulder,elbow\n0,0,0\n1,0,7.0\n", "joint 'elbow' at line 3 is at 7 rad, outside"),
    ("t,shoulder,elbow\n0,0,0\n", "at least 2 rows"),
    ("t,shoulder,elbow\n0,0,0\n1,zero,0\n", "line 3: could not convert"),
])
def test_csv_validation(arm, tmp_path, text, match):
    """Each kind of bad CSV gives a TrajectoryError that says where and what."""
    with pytest.raises(sfc_pin.TrajectoryError, match=match):
        CsvTrajectory(_write(tmp_path, text), arm)


def test_csv_missing_file(arm, tmp_path):
    """A missing CSV is a FileNotFoundError naming the file."""
    with pytest.raises(FileNotFoundError, match="trajectory file not found"):
        CsvTrajectory(tmp_path / "none.csv", arm)


def _csv(tmp_path, body: bytes, name: str = "traj.csv"):
    path = tmp_path / name
    path.write_bytes(body)
    return path


def test_csv_with_byte_order_mark_accepted(arm, tmp_path):
    """A CSV starting with a UTF-8 byte-order mark (as spreadsheets write) reads as without;
    the spline passes through the given positions."""
    body = b"t,shoulder,elbow\n0,0.1,0.2\n1,0.3,0.4\n2,0.5,0.1\n"
    plain = CsvTrajectory(_csv(tmp_path, body, "plain.csv"), arm)
    bom = CsvTrajectory(_csv(tmp_path, b"\xef\xbb\xbf" + body, "bom.csv"), arm)
    t = np.array([0.0, 1.0, 2.0])
    assert np.allclose(bom(t).q, [[0.1, 0.2], [0.3, 0.4], [0.5, 0.1]])
    assert np.array_equal(bom(np.linspace(0, 2, 9)).q, plain(np.linspace(0, 2, 9)).q)


def test_csv_with_a_byte_that_is_not_utf8(arm, tmp_path):
    """A byte that is not UTF-8 is a TrajectoryError naming its line, not a decode error."""
    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0.1,0.2\n1,0.3\xff,0.4\n")
    with pytest.raises(sfc_pin.TrajectoryError, match=r"line 3: byte 0xff is not UTF-8"):
        CsvTrajectory(path, arm)


def test_csv_rows_too_close_in_time(arm, tmp_path):
    """t = 0, 1e-300, 1 is refused by the reader (minimum spacing), before any spline."""
    import warnings

    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0,0\n1e-300,0.1,0.1\n1,0.2,0.2\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way
        with pytest.raises(sfc_pin.TrajectoryError,
                           match=r"line 3 has t = 1e-300 s .* at least 1e-06 s apart"):
            CsvTrajectory(path, arm)


def test_csv_time_beyond_range(arm, tmp_path):
    """Times far beyond any run are refused with the line."""
    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0,0\n1e300,0.1,0.1\n")
    with pytest.raises(sfc_pin.TrajectoryError, match=r"line 3 has t = 1e\+300 s"):
        CsvTrajectory(path, arm)
