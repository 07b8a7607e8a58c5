"""Jerk-limited waypoint trajectories (Ruckig): limits, rest, timing, CSV files."""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.model.trajectory import check_limits

from .conftest import require

require("ruckig")

from sfc_pin.model.waypoints import (  # noqa: E402
    DEFAULT_MAX_ACCELERATION,
    DEFAULT_MAX_JERK,
    WaypointTrajectory,
)

#: Relative slack on the limits for rounding in Ruckig's profiles and in differences.
SLACK = 1e-6
STEP = 1e-4  # [s], sampling of the profile checks

UR5_WAYPOINTS = np.array([[0.0, -1.0, 1.0, 0.0, 0.5, 0.0],
                          [0.5, -1.2, 1.5, 0.2, 0.2, 1.0],
                          [1.0, -1.5, 2.0, 0.3, -0.2, 2.0],
                          [1.0, -1.5, 2.0, 0.3, -0.2, 2.0],  # a repeated waypoint: a pause
                          [0.0, -1.0, 1.0, 0.0, 0.5, 0.0]])


@pytest.fixture(scope="module")
def ur5():
    return sfc_pin.load_robot("ur5", geometry=False)


@pytest.fixture(scope="module")
def panda():
    return sfc_pin.load_robot("panda", geometry=False)


def _profile(traj):
    """Samples every STEP from 0.2 s before the start to 0.2 s after the end, with the jerk
    by differences of the acceleration."""
    t = np.arange(traj.t_start - 0.2, traj.t_end + 0.2, STEP)
    m = traj(t)
    return t, m, np.diff(m.a, axis=0) / STEP


def _assert_within_limits(traj):
    t, m, jerk = _profile(traj)
    assert np.all(np.abs(m.v) <= traj.max_velocity * (1 + SLACK))
    assert np.all(np.abs(m.a) <= traj.max_acceleration * (1 + SLACK))
    assert np.all(np.abs(jerk) <= traj.max_jerk * (1 + SLACK))
    # the samples are one consistent motion: v and a are the derivatives of q and v
    v_fd = (m.q[2:] - m.q[:-2]) / (2 * STEP)
    a_fd = (m.v[2:] - m.v[:-2]) / (2 * STEP)
    assert np.abs(v_fd - m.v[1:-1]).max() < 1e-6
    assert np.abs(a_fd - m.a[1:-1]).max() < 2 * STEP * traj.max_jerk.max()
    return t, m


@pytest.mark.parametrize("through", [False, True])
def test_ur5_profiles_within_limits_and_at_rest(ur5, through):
    """The UR5's time-optimal motion through five waypoints keeps |v| <= the URDF's velocity
    limits, |a| <= 2 rad/s^2 and |jerk| <= 10 rad/s^3 (by differences) at every 0.1 ms
    sample; it reaches every waypoint exactly, at rest (v = a = 0) at each one (rest-to-rest)
    or at the first and last (through); before the start and after the end it holds the
    first and last waypoints at rest."""
    traj = WaypointTrajectory(ur5, UR5_WAYPOINTS, through=through)
    assert np.allclose(traj.max_velocity, [3.15, 3.15, 3.15, 3.2, 3.2, 3.2])
    assert np.all(traj.max_acceleration == DEFAULT_MAX_ACCELERATION["rad"])
    assert np.all(traj.max_jerk == DEFAULT_MAX_JERK["rad"])
    t, m = _assert_within_limits(traj)
    at = traj(traj.waypoint_times)
    assert np.abs(at.q - UR5_WAYPOINTS).max() < 1e-12
    ends = [0, -1] if through else slice(None)
    assert np.all(at.v[ends] == 0) and np.all(at.a[ends] == 0)
    if through:
        assert np.abs(at.v[1:-1]).max() > 0.05  # it does not stop everywhere
        assert np.allclose(at.v, traj.via_velocities, atol=1e-12)
    outside = (t < traj.t_start) | (t > traj.t_end)
    assert np.all(m.v[outside] == 0) and np.all(m.a[outside] == 0)
    assert np.all(m.q[t < traj.t_start] == UR5_WAYPOINTS[0])
    assert np.all(m.q[t > traj.t_end] == UR5_WAYPOINTS[-1])
    check_limits(traj, ur5, traj.t_end + 1.0)
    # some joint reaches a limit in every moving segment: time-optimal
    moving = np.diff(traj.waypoint_times) > 0
    assert moving.sum() == 3 and traj.waypoint_times[3] == traj.waypoint_times[2]
    assert np.abs(m.a).max() > 0.999 * DEFAULT_MAX_ACCELERATION["rad"]


def test_rest_to_rest_segments_are_straight_in_joint_space(panda):
    """Without times the rest-to-rest segments are phase-synchronised: every joint covers the
    same fraction of its segment at the same time (a straight line in joint space)."""
    w = np.array([[0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5], [0.8, 0.3, -0.5, -1.0, 0.6, 2.5, -0.5]])
    traj = WaypointTrajectory(panda, w)
    m = traj(np.linspace(0.0, traj.t_end, 501))
    fraction = (m.q - w[0]) / (w[1] - w[0])
    assert np.abs(fraction - fraction[:, :1]).max() < 1e-9
    _assert_within_limits(traj)


def test_given_limits_and_times_are_respected(panda):
    """With times, each segment lasts exactly its given duration and reaches its waypoint at
    its time, at rest; lower velocity, acceleration and jerk limits given per joint or as a
    scalar hold at every sample."""
    w = np.array([[0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5], [0.8, 0.3, -0.5, -1.0, 0.6, 2.5, -0.5],
                  [-0.4, 0.0, 0.5, -1.8, -0.5, 2.0, 0.0]])
    times = [1.0, 5.0, 7.5]
    traj = WaypointTrajectory(panda, w, times=times, max_velocity=1.0, max_acceleration=1.5,
                              max_jerk=np.full(7, 6.0))
    assert np.array_equal(traj.waypoint_times, times)
    assert traj.t_start == 1.0 and traj.t_end == 7.5
    assert np.allclose([s.duration for s in traj._segments], [4.0, 2.5], atol=1e-12)
    at = traj(np.array(times))
    assert np.abs(at.q - w).max() < 1e-12 and np.all(at.v == 0) and np.all(at.a == 0)
    assert np.all(traj.max_velocity == 1.0) and np.all(traj.max_jerk == 6.0)
    _assert_within_limits(traj)
    through = WaypointTrajectory(panda, w, times=times, through=True)
    assert np.array_equal(through.waypoint_times, times)
    assert np.abs(through(np.array(times)).q - w).max() < 1e-12
    _assert_within_limits(through)


def test_too_short_times_are_refused(panda):
    """A segment given less time than its time-optimal duration is refused, naming the
    segment, the time given, the time needed and the limiting joint's limits; just enough
    time is accepted."""
    w = np.array([[0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.5], [0.8, 0.3, -0.5, -1.0, 0.6, 2.5, -0.5]])
    fastest = WaypointTrajectory(panda, w).t_end
    with pytest.raises(errors.SettingsError,
                       match=r"segment 0 \(waypoint 0 to 1\) is given 1 s, but the limits need "
                             r"at least 1\.\d+ s \(joint 'panda_joint\d': velocity 2\.\d+ rad/s, "
                             r"acceleration 2 rad/s\^2, jerk 10 rad/s\^3\)"):
        WaypointTrajectory(panda, w, times=[0.0, 1.0])
    with pytest.raises(errors.SettingsError, match=r"is given"):
        WaypointTrajectory(panda, w, times=[0.0, 0.99 * fastest])
    exact = WaypointTrajectory(panda, w, times=[0.0, fastest])
    assert abs(exact.t_end - fastest) < 1e-12


def test_joints_without_velocity_limit_use_the_default():
    """Continuous joints without a URDF velocity limit move within the documented default
    (DEFAULT_VELOCITY_LIMIT: 2 rad/s), and may go beyond +/- pi."""
    from sfc_pin.model.trajectory import DEFAULT_VELOCITY_LIMIT

    robot = sfc_pin.load_robot("double_pendulum_continuous", geometry=False)
    traj = WaypointTrajectory(robot, [[0.0, 0.0], [6.0, -4.0]])
    assert DEFAULT_VELOCITY_LIMIT["rad"] == 2.0
    assert np.all(traj.max_velocity == 2.0)
    _, m = _assert_within_limits(traj)
    assert np.abs(m.v).max() > 1.99


@pytest.mark.parametrize("args,kwargs,match", [
    ([[0.0, 0.0]], {}, r"waypoints: expected shape \(N, 2\) with N >= 2"),
    ([[0.0, 0.0], [0.0, 0.0, 0.0]], {}, r"waypoints: expected numbers"),
    ([[0.0, 0.0], [0.5, np.nan]], {}, r"waypoint 1: joint 'elbow': non-finite value nan"),
    ([[0.0, 0.0], [4.0, 0.0]], {},
     r"waypoint 1: joint 'shoulder' at 4 rad, outside its limits \[-3\.1416, 3\.1416\] rad"),
    ([[0.0, 0.0], [1.0, 1.0]], {"times": [0.0]}, r"times: expected 2 times"),
    ([[0.0, 0.0], [1.0, 1.0]], {"times": [1.0, 1.0]},
     r"times: waypoint 1: time must increase strictly"),
    ([[0.0, 0.0], [1.0, 1.0]], {"max_acceleration": 0.0},
     r"max_acceleration: joint 'shoulder': expected a positive, finite limit \[rad/s\^2\]"),
    ([[0.0, 0.0], [1.0, 1.0]], {"max_jerk": [1.0, np.inf]},
     r"max_jerk: joint 'elbow': expected a positive, finite limit"),
    ([[0.0, 0.0], [1.0, 1.0]], {"max_velocity": [1.0, 20.0]},
     r"max_velocity: joint 'elbow': 20 rad/s is beyond its velocity limit 12\.5664 rad/s"),
    ([[0.0, 0.0], [1.0, 1.0]], {"velocities": [[0.0, 0.0], [0.0, 1.0]]},
     r"velocities: the first and last waypoints must be at rest"),
    ([[0.0, 0.0], [1.0, 1.0], [0.0, 0.0]], {"velocities": [[0, 0], [0, 20.0], [0, 0]]},
     r"velocities: waypoint 1: joint 'elbow': expected a finite velocity within \+/- 12\.5664"),
    ([[0.0, 0.0], [1.0, 1.0]], {"velocities": np.zeros((3, 2))},
     r"velocities: expected shape \(2, 2\)"),
])
def test_bad_waypoints_are_refused(arm, args, kwargs, match):
    """Bad waypoints, times and limits give SettingsErrors naming the waypoint and the
    joint."""
    with pytest.raises(errors.SettingsError, match=match):
        WaypointTrajectory(arm, args, **kwargs)


def test_overshoot_beyond_a_position_limit_is_refused(arm):
    """Passing a waypoint close to a position limit at speed carries the joint beyond it:
    refused by Ruckig's exact position extrema, naming the segment, the joint and the limit;
    rest-to-rest it is fine."""
    w = [[0.0, 0.0], [3.1, 0.0], [0.0, 0.0]]
    with pytest.raises(errors.SettingsError,
                       match=r"segment 0 \(waypoint 0 to 1\): joint 'shoulder' reaches "
                             r"3\.[2-9]\d* rad at t = [\d.]+ s, beyond its upper limit 3\.1416 "
                             r"rad; use through=False"):
        WaypointTrajectory(arm, w, velocities=[[0.0, 0.0], [-1.5, 0.0], [0.0, 0.0]])
    WaypointTrajectory(arm, w)


def test_pickle_round_trip(ur5):
    """A waypoint trajectory survives pickling (rebuilt from its arguments), sampling the
    same motion."""
    traj = WaypointTrajectory(ur5, UR5_WAYPOINTS, through=True)
    copy = pickle.loads(pickle.dumps(traj))
    t = np.linspace(-1, traj.t_end + 1, 777)
    assert np.array_equal(copy(t).q, traj(t).q) and np.array_equal(copy(t).a, traj(t).a)


def test_missing_ruckig_names_the_extra(arm, monkeypatch):
    """Without ruckig the error names the package and the `motion` extra."""
    monkeypatch.setitem(sys.modules, "ruckig", None)
    with pytest.raises(errors.MissingDependencyError, match=r"ruckig .*sfc_pin\[motion\]"):
        WaypointTrajectory(arm, [[0.0, 0.0], [1.0, 1.0]])


def _write(tmp_path, text, name="waypoints.csv"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_from_csv_with_and_without_times(arm, tmp_path):
    """A CSV of waypoints (joint columns in any order, optional t column anywhere) gives the
    same motion as the arrays; without t it is time-optimal from t = 0."""
    timed = WaypointTrajectory.from_csv(
        _write(tmp_path, "elbow,t,shoulder\n0,0,0\n1.0,2,0.5\n-0.5,5,0.2\n"), arm)
    assert timed.path.endswith("waypoints.csv")
    assert np.array_equal(timed.waypoint_times, [0.0, 2.0, 5.0])
    assert np.allclose(timed(np.array([2.0])).q, [[0.5, 1.0]], atol=1e-12)
    free = WaypointTrajectory.from_csv(
        _write(tmp_path, "shoulder,elbow\n0,0\n0.5,1.0\n0.2,-0.5\n", "free.csv"), arm,
        max_jerk=20.0)
    direct = WaypointTrajectory(arm, [[0, 0], [0.5, 1.0], [0.2, -0.5]], max_jerk=20.0)
    assert np.array_equal(free.waypoint_times, direct.waypoint_times)
    assert free.t_start == 0.0 and free.t_end < 5.0


@pytest.mark.parametrize("text,match", [
    ("shoulder,wrist\n0,0\n1,0\n", r"unknown columns wrist; missing joints elbow"),
    ("shoulder,elbow\n0,0\n1,nan\n", r"line 3, column 'elbow': non-finite value nan"),
    ("t,shoulder,elbow\n0,0,0\n2,1,0\n1,0,0\n",
     r"line 4: time must increase strictly; t = 1 s follows t = 2 s"),
    ("t,shoulder,elbow\n0,0,0\n", r"at least 2 rows of data"),
    ("shoulder,elbow\n0,0\n5,0\n", r"line 3: joint 'shoulder' at 5 rad, outside its limits"),
    ("shoulder,elbow,elbow\n0,0,0\n1,0,0\n", r"duplicate columns 'elbow'"),
    ("shoulder,elbow\n0,0\n1,x\n", r"line 3, column 'elbow': expected a number, got 'x'"),
])
def test_from_csv_validation(arm, tmp_path, text, match):
    """Each kind of bad waypoint CSV gives a SettingsError naming the line or column."""
    with pytest.raises(errors.SettingsError, match=match):
        WaypointTrajectory.from_csv(_write(tmp_path, text), arm)


def test_from_csv_missing_file(arm, tmp_path):
    """A missing waypoint file is a FileNotFoundError naming it."""
    with pytest.raises(FileNotFoundError, match="waypoint file not found"):
        WaypointTrajectory.from_csv(tmp_path / "none.csv", arm)
