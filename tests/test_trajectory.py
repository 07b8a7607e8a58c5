"""Desired trajectories: eq. (9), the default family and CSV files."""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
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
                                                     "panda_finger_joint2"], geometry=False)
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
    robot = sfc_pin.load_robot("double_pendulum_continuous", geometry=False)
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


def test_csv_starting_late_holds_its_first_row_before_it(arm, tmp_path):
    """A CSV whose first row is at t = 1 s: before it the desired motion is that row at rest,
    not the spline extrapolated (which runs off with the first segment's curvature)."""
    path = _write(tmp_path, "t,shoulder,elbow\n1,0.2,-0.1\n1.5,0.8,0.3\n2,0.1,0.9\n")
    early = CsvTrajectory(path, arm)(np.array([0.0, 0.5, 0.999]))
    assert np.allclose(early.q, [0.2, -0.1]) and np.allclose(early.v, 0)
    assert np.allclose(early.a, 0)


@pytest.mark.parametrize("text,match", [
    ("t,shoulder,elbow\n0,0,0\n1,nan,0\n", "line 3, column 'shoulder': non-finite"),
    ("t,shoulder,elbow\n0,0,0\n1,0,0\n1,0,0\n", "line 4: time must increase strictly"),
    ("t,shoulder,wrist\n0,0,0\n1,0,0\n", "unknown columns wrist; missing joints elbow"),
    ("time,shoulder,elbow\n0,0,0\n1,0,0\n", "first column must be 't'"),
    ("t,shoulder,elbow\n0,0,0\n1,0,7.0\n", "line 3: joint 'elbow' at 7 rad, outside its limits"),
    ("t,shoulder,elbow\n0,0,0\n", "at least 2 rows"),
    ("t,shoulder,elbow\n0,0,0\n1,zero,0\n",
     "line 3, column 'shoulder': expected a number, got 'zero'"),
])
def test_csv_validation(arm, tmp_path, text, match):
    """Each kind of bad CSV gives a SettingsError that says where and what."""
    with pytest.raises(errors.SettingsError, match=match):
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
    """A byte that is not UTF-8 is a SettingsError naming its line, not a decode error."""
    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0.1,0.2\n1,0.3\xff,0.4\n")
    with pytest.raises(errors.SettingsError, match=r"line 3: byte 0xff is not UTF-8"):
        CsvTrajectory(path, arm)


def test_csv_rows_too_close_in_time(arm, tmp_path):
    """t = 0, 1e-300, 1 is refused by the reader (minimum spacing), before any spline."""
    import warnings

    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0,0\n1e-300,0.1,0.1\n1,0.2,0.2\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warning on the way
        with pytest.raises(errors.SettingsError,
                           match=r"line 3: t = 1e-300 s .* at least 1e-06 s apart"):
            CsvTrajectory(path, arm)


def test_csv_time_beyond_range(arm, tmp_path):
    """Times far beyond any run are refused with the line."""
    path = _csv(tmp_path, b"t,shoulder,elbow\n0,0,0\n1e300,0.1,0.1\n")
    with pytest.raises(errors.SettingsError, match=r"line 3: t = 1e\+300 s; times must lie"):
        CsvTrajectory(path, arm)


# --- ArrayTrajectory ----------------------------------------------------------------------

from sfc_pin.model.trajectory import ArrayTrajectory, check_limits  # noqa: E402


def _samples(n=81, t_end=2.0):
    t = np.linspace(0.0, t_end, n)
    q = np.stack([0.5 * np.sin(2 * t), 0.3 * np.cos(t)], axis=1)
    v = np.stack([np.cos(2 * t), -0.3 * np.sin(t)], axis=1)
    a = np.stack([-2 * np.sin(2 * t), -0.3 * np.cos(t)], axis=1)
    return t, q, v, a


def test_array_trajectory_positions_only_spline():
    """From positions only, the not-a-knot cubic spline passes through the samples, its
    velocity and acceleration match central differences of itself, and they approximate the
    sampled motion's derivatives."""
    t, q, _, _ = _samples()
    traj = ArrayTrajectory(t, q)
    assert traj.kind == "cubic" and traj.nv == 2
    assert np.allclose(traj(t).q, q, atol=1e-14)
    tt = np.linspace(0.013, 1.987, 311)
    dv, da = _fd_check(traj, tt)
    assert dv < 1e-7 and da < 1e-5
    m = traj(tt)
    assert np.allclose(m.v, np.stack([np.cos(2 * tt), -0.3 * np.sin(tt)], 1), atol=1e-4)
    assert np.allclose(m.a, np.stack([-2 * np.sin(2 * tt), -0.3 * np.cos(tt)], 1), atol=2e-2)


@pytest.mark.parametrize("with_a", [False, True])
def test_array_trajectory_hermite_and_quintic(with_a):
    """With velocities (Hermite) and accelerations (quintic) the spline passes through the
    given positions and velocities (and accelerations); its derivatives match central
    differences."""
    t, q, v, a = _samples(n=21)
    traj = ArrayTrajectory(t, q, v, a if with_a else None)
    assert traj.kind == ("quintic" if with_a else "hermite")
    m = traj(t)
    assert np.allclose(m.q, q, atol=1e-13) and np.allclose(m.v, v, atol=1e-12)
    if with_a:
        assert np.allclose(m.a, a, atol=1e-10)
    tt = np.linspace(0.011, 1.99, 257) + 1e-3  # between the samples
    dv, da = _fd_check(traj, tt)
    assert dv < 1e-6 and da < 1e-4
    assert np.allclose(traj(tt).q, np.stack([0.5 * np.sin(2 * tt), 0.3 * np.cos(tt)], 1),
                       atol=1e-4)


def test_array_trajectory_holds_outside_its_times():
    """Before the first time the first position is held at rest, after the last the last."""
    t, q, v, _ = _samples()
    traj = ArrayTrajectory(t + 1.0, q, v)
    m = traj(np.array([-1.0, 0.5, 3.5, 10.0]))
    assert np.allclose(m.q[:2], q[0]) and np.allclose(m.q[2:], q[-1])
    assert np.all(m.v == 0) and np.all(m.a == 0)
    assert traj.t_start == 1.0 and traj.t_end == 3.0


_T = np.array([0.0, 1.0, 2.0])
_Q = np.zeros((3, 2))


@pytest.mark.parametrize("args,kwargs,match", [
    ((np.array([0.0, 1.0, 1.0]), _Q), {}, r"t: row 2: t must increase strictly"),
    ((np.array([0.0, 2.0, 1.0]), _Q), {}, r"row 2: t must increase strictly; t = 1 s"),
    ((np.array([0.0, np.nan, 2.0]), _Q), {}, r"t: row 1: non-finite time nan"),
    ((np.array([0.0]), np.zeros((1, 2))), {}, r"at least 2 samples, got 1"),
    ((_T, np.zeros((4, 2))), {}, r"q: expected shape \(T, nv\) with T = 3 rows"),
    ((_T, np.zeros(3)), {}, r"q: expected shape \(T, nv\)"),
    ((_T, np.array([[0, 0], [0, np.inf], [0, 0.0]])), {"names": ["shoulder", "elbow"]},
     r"q: row 1, joint 'elbow': non-finite value inf"),
    ((_T, _Q, np.array([[0, 0], [0, 0], [np.nan, 0.0]])), {},
     r"v: row 2, joint 'column 0': non-finite value nan"),
    ((_T, _Q, np.zeros((3, 3))), {}, r"v: expected shape \(3, 2\) like q, got \(3, 3\)"),
    ((_T, _Q, None, np.zeros((3, 2))), {}, r"accelerations given without velocities"),
    ((_T, _Q), {"names": ["one"]}, r"names: expected 2 joint names"),
    ((np.array([0.0, 1e-9, 1.0]), _Q), {}, r"only 1e-09 s after 0 s"),
    ((_T, [["a", "b"]] * 3), {}, r"q: expected numbers"),
])
def test_array_trajectory_refuses_bad_arrays(args, kwargs, match):
    """Each kind of bad array gives a SettingsError that names the array, the row and the
    joint."""
    with pytest.raises(errors.SettingsError, match=match):
        ArrayTrajectory(*args, **kwargs)


# --- check_limits -------------------------------------------------------------------------


def test_check_limits_catches_a_spline_overshoot_between_rows(arm, tmp_path):
    """Every row of a coarse CSV is inside the shoulder's limits (+/- 3.1416 rad), and the
    reader accepts it, but its spline overshoots the upper limit between rows 1 s apart:
    check_limits finds it, naming the joint, the time and the limit."""
    path = _write(tmp_path, "t,shoulder,elbow\n0,0,0\n1,2.9,0\n2,3.1,0\n3,3.0,0\n4,0,0\n")
    traj = CsvTrajectory(path, arm)
    rows = traj(np.arange(5.0)).q[:, 0]
    assert rows.max() <= 3.1416  # the samples themselves are fine
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'shoulder' reaches 3\.17\d* rad at t = 2\.55\d* s, beyond "
                             r"its upper limit 3\.1416 rad \(first beyond it at t = 2\.27\d* "
                             r"s\)"):
        check_limits(traj, arm, 5.0)


def test_check_limits_sees_a_narrow_excursion():
    """A violation lasting about 30 ms around one sample of an ArrayTrajectory (Hermite, at
    rest at its 0.1 s samples) is missed by 1 s steps and found by the default 1 ms
    sampling, at its peak."""
    robot = sfc_pin.load_robot("ur5", geometry=False)
    t = np.linspace(0.0, 10.0, 101)
    q = np.zeros((t.size, 6))
    q[:, 2] = 3.0
    q[55, 2] = 3.15  # t = 5.5 s; the elbow's limit is pi
    traj = ArrayTrajectory(t, q, np.zeros_like(q), names=robot.joint_names)
    check_limits(traj, robot, 10.0, samples=11)  # 1 s steps miss it
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'elbow_joint' reaches 3\.15 rad at t = 5\.5 s, beyond its "
                             r"upper limit 3\.14159 rad \(first beyond it at t = 5\.48\d* s\)"):
        check_limits(traj, robot, 10.0)


def test_check_limits_velocity_and_acceleration(arm):
    """Velocities are checked against the URDF's limits, accelerations against the one
    given; a motion within both passes; units are named."""
    t = np.linspace(0, 2, 201)
    q = np.stack([0.5 * np.sin(2 * t), 0.3 * np.cos(t)], axis=1)
    traj = ArrayTrajectory(t, q)
    check_limits(traj, arm, 3.0)
    check_limits(traj, arm, 3.0, acceleration_limit=[3.0, 1.0])
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'shoulder' reaches an acceleration of -?\d\.\d+ rad/s\^2 at "
                             r"t = [\d.]+ s, beyond the acceleration limit 1 rad/s\^2"):
        check_limits(traj, arm, 3.0, acceleration_limit=1.0)
    fast = ArrayTrajectory(t, 4.0 * q)  # shoulder: 4 rad/s peak, limit 6.2832; elbow fine
    check_limits(fast, arm, 3.0)
    faster = ArrayTrajectory(t, 14.0 * q)  # 14 rad/s > 6.2832
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'shoulder' reaches a velocity of 1[34](\.\d+)? rad/s at t = "
                             r"0 s, beyond its velocity limit 6\.2832 rad/s"):
        check_limits(faster, arm, 3.0)


def test_check_limits_accepts_the_default_family_and_refuses_bad_arguments(arm):
    """The default trajectory passes over 20 s; a wrong number of joints, a bad duration or
    a bad acceleration limit are refused."""
    check_limits(default_trajectory(arm), arm, 20.0)
    with pytest.raises(errors.SettingsError, match="the trajectory has 7 joints"):
        check_limits(default_trajectory(sfc_pin.load_robot("panda", geometry=False)), arm, 1.0)
    with pytest.raises(errors.SettingsError, match="duration: expected a positive"):
        check_limits(default_trajectory(arm), arm, float("nan"))
    with pytest.raises(errors.SettingsError, match="acceleration_limit: expected positive"):
        check_limits(default_trajectory(arm), arm, 1.0, acceleration_limit=[1.0, -1.0])
