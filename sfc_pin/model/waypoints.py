"""Jerk-limited motions through waypoints by Ruckig (extra ``motion``; docs/models.md#waypoints)."""

from __future__ import annotations

import functools
import os
import warnings
from typing import Any

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import MissingDependencyError, SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import (
    DEFAULT_VELOCITY_LIMIT,
    DesiredMotion,
    Trajectory,
    _as_float,
    _check_inside,
    _check_times,
    _finite,
    _read_columns,
)

__all__ = ["DEFAULT_MAX_ACCELERATION", "DEFAULT_MAX_JERK", "DURATION_TOLERANCE", "MAX_WAYPOINTS",
           "NegativeWaypointTimeWarning", "WaypointTrajectory", "import_ruckig"]

#: Acceleration limit used when none is given: [rad/s^2] for angles, [m/s^2] for sliders.
DEFAULT_MAX_ACCELERATION = {"rad": 2.0, "m": 1.0}
#: Jerk limit used when none is given: [rad/s^3] for angles, [m/s^3] for sliders.
DEFAULT_MAX_JERK = {"rad": 10.0, "m": 5.0}
#: Most waypoints (rows) a waypoint file may hold: each is a time-optimal segment to plan.
MAX_WAYPOINTS = 10_000
#: Slack [s] of a given segment below the time-optimal one, and of Ruckig's timed one.
DURATION_TOLERANCE = 1e-9


class NegativeWaypointTimeWarning(UserWarning):
    """A waypoint file whose ``t`` column starts below 0 s (never run: a run starts at 0 s)."""


def import_ruckig() -> Any:
    """The ``ruckig`` module, or MissingDependencyError naming the ``motion`` extra."""
    try:
        import ruckig
    except ImportError as exc:
        raise MissingDependencyError("ruckig", "motion") from exc
    return ruckig


def _per_joint(value: npt.ArrayLike | None, default: npt.ArrayLike, label: str, per: str,
               robot: Robot) -> np.ndarray:
    """A positive, finite limit per joint from ``value`` (a scalar or one per joint) in each
    joint's unit ``per`` time (``"/s^2"``: [rad/s^2] or [m/s^2]); ``default`` for None."""
    if value is None:
        return np.array(default, dtype=float)
    arr = np.broadcast_to(np.asarray(value, dtype=float), (robot.nv,)).copy() \
        if np.ndim(value) == 0 else np.asarray(value, dtype=float)
    if arr.shape != (robot.nv,):
        raise SettingsError(f"{label}: expected a scalar or {robot.nv} values (one per "
                            f"joint), got shape {arr.shape}")
    if (bad := np.flatnonzero(~np.isfinite(arr) | (arr <= 0))).size:
        i = int(bad[0])
        raise SettingsError(f"{label}: joint {robot.joint_names[i]!r}: expected a positive, "
                            f"finite limit [{robot.joints[i].unit}{per}], got {arr[i]}")
    return arr


class WaypointTrajectory(Trajectory):
    """A jerk-limited motion through ``waypoints``, joint positions [rad] or [m] of ``robot``
    (N, nv), N >= 2, within limits, at ``times`` [s] (N,), strictly increasing (None:
    time-optimal from 0), held at rest outside them; rest-to-rest (a straight line in joint
    space where Ruckig can) unless ``through`` passes the intermediate waypoints or
    ``velocities`` [rad/s] or [m/s] (N, nv), zero at the ends, within ``max_velocity``, are
    given (docs/models.md#waypoints). The limits ``max_velocity``, ``max_acceleration``,
    ``max_jerk`` [rad/s], [rad/s^2], [rad/s^3] (or [m/s]...), scalars or one per joint, default
    to the URDF's velocity limit (at most it; else DEFAULT_VELOCITY_LIMIT),
    DEFAULT_MAX_ACCELERATION, DEFAULT_MAX_JERK; they are kept, per joint, as attributes, with
    ``waypoint_times``, ``t_start``, ``t_end`` [s] and ``via_velocities`` [rad/s] or [m/s].
    Raises MissingDependencyError without ruckig (extra ``motion``), SettingsError for bad
    waypoints or times (named), a segment too short for the limits, a motion beyond limits.
    """

    #: The CSV file the waypoints came from (:meth:`from_csv`), else None.
    path: str | None = None
    _plan: list[tuple[np.ndarray, np.ndarray, float | None]]

    def __init__(self, robot: Robot, waypoints: npt.ArrayLike, *,
                 times: npt.ArrayLike | None = None, max_velocity: npt.ArrayLike | None = None,
                 max_acceleration: npt.ArrayLike | None = None,
                 max_jerk: npt.ArrayLike | None = None, through: bool = False,
                 velocities: npt.ArrayLike | None = None) -> None:
        ruckig = import_ruckig()
        self.nv = nv = robot.nv
        self.through = bool(through)
        names = robot.joint_names
        units = [j.unit for j in robot.joints]
        w = _as_float(waypoints, "waypoints")
        if w.ndim != 2 or w.shape[1] != nv or w.shape[0] < 2:
            raise SettingsError(f"waypoints: expected shape (N, {nv}) with N >= 2 (one row "
                                f"per waypoint, one column per joint of {robot.name!r}), "
                                f"got {w.shape}")
        _finite(w, lambda k, i: f"waypoint {k}: joint {names[i]!r}")
        _check_inside(robot, w, lambda k: f"waypoint {k}")
        urdf_v = np.array([j.velocity_limit or DEFAULT_VELOCITY_LIMIT[j.unit]
                           for j in robot.joints])
        vmax = _per_joint(max_velocity, urdf_v, "max_velocity", "/s", robot)
        if (above := np.flatnonzero(vmax > urdf_v * (1 + 1e-12))).size:
            i = int(above[0])
            raise SettingsError(f"max_velocity: joint {names[i]!r}: {vmax[i]:.6g} "
                                f"{units[i]}/s is beyond its velocity limit "
                                f"{urdf_v[i]:.6g} {units[i]}/s")
        amax = _per_joint(max_acceleration, [DEFAULT_MAX_ACCELERATION[u] for u in units],
                          "max_acceleration", "/s^2", robot)
        jmax = _per_joint(max_jerk, [DEFAULT_MAX_JERK[u] for u in units], "max_jerk", "/s^3", robot)
        given: np.ndarray | None = None
        if times is not None:
            given = _as_float(times, "times")
            if given.shape != (w.shape[0],):
                raise SettingsError(f"times: expected {w.shape[0]} times (one per "
                                    f"waypoint), got shape {given.shape}")
            _check_times(given, lambda k: f"times: waypoint {k}", "time")
        self.max_velocity, self.max_acceleration, self.max_jerk = vmax, amax, jmax
        self.waypoints = w
        segment = functools.partial(self._segment, ruckig, ruckig.Ruckig(nv))
        zero = np.zeros(nv)
        nseg = w.shape[0] - 1
        rest_segments = [segment(k, zero, zero, None) for k in range(nseg)]
        optimal = np.array([s.duration for s in rest_segments])
        via = np.zeros_like(w)
        if velocities is not None:
            via = _as_float(velocities, "velocities")
            if via.shape != w.shape:
                raise SettingsError(f"velocities: expected shape {w.shape} like the "
                                    f"waypoints, got {via.shape}")
            if (bad := np.argwhere(~np.isfinite(via) | (np.abs(via) > vmax))).size:
                k, i = (int(x) for x in bad[0])
                raise SettingsError(f"velocities: waypoint {k}: joint {names[i]!r}: expected "
                                    f"a finite velocity within +/- {vmax[i]:.6g} "
                                    f"{units[i]}/s, got {via[k, i]}")
            if via[0].any() or via[-1].any():
                raise SettingsError("velocities: the first and last waypoints must be at rest "
                                    "(zero velocity)")
            self.through = bool(via.any())
        elif self.through and nseg > 1:
            span = np.diff(given) if given is not None else optimal
            d = np.diff(w, axis=0)
            with np.errstate(divide="ignore", invalid="ignore"):
                mean = np.where(span[:, None] > 0, np.abs(d) / span[:, None], 0.0)
            same = d[:-1] * d[1:] > 0
            via[1:-1] = np.where(same, np.sign(d[1:]) * np.minimum(mean[:-1], mean[1:]), 0.0)
            via[1:-1] = np.clip(via[1:-1], -vmax, vmax)
        self.via_velocities = via
        segments = []
        plan: list[tuple[np.ndarray, np.ndarray, float | None]] = []  # segment inputs
        for k in range(nseg):
            minimum: float | None = None
            fastest = (rest_segments[k] if not (via[k].any() or via[k + 1].any())
                       else segment(k, via[k], via[k + 1], None))
            seg = fastest
            if given is not None:
                span_k = float(given[k + 1] - given[k])
                if span_k < fastest.duration - DURATION_TOLERANCE:
                    i = int(np.argmax(fastest.independent_min_durations))
                    raise SettingsError(
                        f"segment {k} (waypoint {k} to {k + 1}) is given {span_k:.6g} s, but "
                        f"the limits need at least {fastest.duration:.6g} s (joint "
                        f"{names[i]!r}: velocity {vmax[i]:.6g} {units[i]}/s, acceleration "
                        f"{amax[i]:.6g} {units[i]}/s^2, jerk {jmax[i]:.6g} {units[i]}/s^3)")
                minimum = max(span_k, fastest.duration)
                seg = segment(k, via[k], via[k + 1], minimum)
                if abs(seg.duration - span_k) > max(DURATION_TOLERANCE, fastest.duration - span_k):
                    raise SettingsError(
                        f"segment {k} (waypoint {k} to {k + 1}): Ruckig cannot make it last "
                        f"{span_k:.6g} s (it takes {seg.duration:.6g} s with the passing "
                        "velocities); change the times or use through=False")
            segments.append(seg)
            plan.append((via[k].copy(), via[k + 1].copy(), minimum))
        self._segments, self._plan = segments, plan
        durations = np.array([s.duration for s in segments])
        self.waypoint_times = (given.copy() if given is not None
                               else np.concatenate([[0.0], np.cumsum(durations)]))
        self._starts = self.waypoint_times[:-1]
        self.t_start, self.t_end = float(self.waypoint_times[0]), float(self.waypoint_times[-1])
        for k, seg in enumerate(segments):
            for j, ext in zip(robot.joints, seg.position_extrema, strict=True):
                for side, value, at, limit, inward in (
                        ("lower", ext.min, ext.t_min, j.lower, 1.0),
                        ("upper", ext.max, ext.t_max, j.upper, -1.0)):
                    if limit is not None and inward * (value - limit) < -1e-12:
                        raise SettingsError(
                            f"segment {k} (waypoint {k} to {k + 1}): joint {j.name!r} "
                            f"reaches {value:.6g} {j.unit} at t = {self._starts[k] + at:.6g} "
                            f"s, beyond its {side} limit {limit:.6g} {j.unit}; use "
                            "through=False or move the waypoint")

    # Ruckig's trajectories cannot be pickled: a copy recomputes them from their inputs.
    def __getstate__(self) -> dict[str, Any]:
        return {k: v for k, v in self.__dict__.items() if k != "_segments"}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        ruckig = import_ruckig()
        otg = ruckig.Ruckig(self.nv)
        self._segments = [self._segment(ruckig, otg, k, v0, v1, minimum)
                          for k, (v0, v1, minimum) in enumerate(self._plan)]

    def _segment(self, ruckig: Any, otg: Any, k: int, v0: np.ndarray, v1: np.ndarray,
                 minimum: float | None) -> Any:
        """Ruckig's segment k, velocity v0 to v1 [rad/s] or [m/s], fastest or ``minimum`` [s]."""
        nv, w = self.nv, self.waypoints
        inp = ruckig.InputParameter(nv)
        inp.current_position, inp.target_position = w[k].tolist(), w[k + 1].tolist()
        inp.current_velocity, inp.target_velocity = v0.tolist(), v1.tolist()
        inp.current_acceleration = inp.target_acceleration = [0.0] * nv
        inp.max_velocity = self.max_velocity.tolist()
        inp.max_acceleration = self.max_acceleration.tolist()
        inp.max_jerk = self.max_jerk.tolist()
        rest = not (v0.any() or v1.any())
        inp.synchronization = (ruckig.Synchronization.Phase if rest and minimum is None
                               else ruckig.Synchronization.Time)
        if minimum is not None:
            inp.minimum_duration = minimum
        traj = ruckig.Trajectory(nv)
        try:
            result = otg.calculate(inp, traj)
        except RuntimeError as exc:
            raise SettingsError(f"segment {k} (waypoint {k} to {k + 1}): Ruckig failed: "
                                f"{exc}") from exc
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise SettingsError(f"segment {k} (waypoint {k} to {k + 1}): Ruckig found no "
                                f"trajectory ({result})")
        return traj

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str], robot: Robot,
                 **options: Any) -> WaypointTrajectory:
        """Waypoints [rad] or [m] from a CSV file, a row each: a header of the robot's joints (any
        order), optionally ``t``, times [s] (else time-optimal from 0); ``options`` go to the
        constructor. SettingsError names the line (bad columns, fields, times, > MAX_WAYPOINTS)."""
        if "times" in options:
            raise SettingsError("from_csv: the times come from the file's 't' column")
        where = os.fspath(path)
        names = robot.joint_names
        columns = _read_columns(where, "waypoint file", names, f"the joints of {robot.name!r} "
                                f"are: {', '.join(names)}", optional=("t",))
        rows = columns[names[0]].size
        if rows > MAX_WAYPOINTS:
            raise SettingsError(f"{where}: {rows:,} waypoints; at most {MAX_WAYPOINTS:,} are "
                                "read (a motion sampled finer is a trajectory CSV, "
                                "t,<joint>,...)", field="waypoints", value=rows)
        if (times := columns.get("t")) is not None and times[0] < 0:
            warnings.warn(f"{where}: {np.count_nonzero(times < 0)} waypoint time(s) below 0 s "
                          f"(line 2 at {times[0]:.6g} s): a run starts at 0 s, so the motion "
                          "before it is never run (the robot starts where the motion is at "
                          "0 s)", NegativeWaypointTimeWarning, stacklevel=2)
        q = np.column_stack([columns[n] for n in names])
        _check_inside(robot, q, lambda k: f"{where}: line {k + 2}")
        trajectory = cls(robot, q, times=times, **options)
        trajectory.path = where
        return trajectory

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        q, v, a = (np.zeros((tt.size, self.nv)) for _ in range(3))
        before = tt <= self.t_start
        after = tt >= self.t_end
        q[before] = self.waypoints[0]
        q[after] = self.waypoints[-1]
        inside = np.flatnonzero(~(before | after))
        if inside.size:
            seg = np.clip(np.searchsorted(self._starts, tt[inside], side="right") - 1, 0,
                          len(self._segments) - 1)
            local = tt[inside] - self._starts[seg]
            for n, k, s in zip(inside.tolist(), seg.tolist(), local.tolist(), strict=True):
                q[n], v[n], a[n] = self._segments[k].at_time(s)
        return DesiredMotion(t=tt, q=q, v=v, a=a)
