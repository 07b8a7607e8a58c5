"""Desired joint trajectories: time [s] -> positions, velocities, accelerations.

Every trajectory is vectorised over time and returns joint positions in each joint's own
unit ([rad] or [m], size nv, so that a continuous joint is one angle); the simulator turns
them into configurations with :meth:`sfc_pin.Robot.configuration`.

- :class:`StepSineTrajectory`: ``q = c + s(t) (step + B sin(w t))`` with
  ``s(t) = 1 - exp(-alpha t^3)``, the structure of the paper's eq. (9);
  :func:`paper_trajectory` is eq. (9) itself and :func:`default_trajectory` a family that fits
  any robot's limits.
- :class:`CsvTrajectory`: positions from a CSV file, derivatives from a cubic spline.
"""

from __future__ import annotations

import csv
import math
import os
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import RobotFileNotFoundError, TrajectoryError
from sfc_pin.model.robot import Robot

__all__ = [
    "DEFAULT_VELOCITY_LIMIT",
    "STEP_RATE",
    "STEP_SHARE",
    "UNLIMITED_RANGE",
    "VELOCITY_SHARE",
    "CsvTrajectory",
    "DesiredMotion",
    "StepSineTrajectory",
    "Trajectory",
    "default_start",
    "default_trajectory",
    "paper_trajectory",
    "position_range"
]


@dataclass(frozen=True)
class DesiredMotion:
    """Desired motion sampled at times ``t``.

    Attributes:
        t: Times [s], shape (T,).
        q: Joint positions [rad] or [m], shape (T, nv).
        v: Joint velocities [rad/s] or [m/s], shape (T, nv).
        a: Joint accelerations [rad/s^2] or [m/s^2], shape (T, nv).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        arrays = {name: np.array(getattr(self, name), dtype=float) for name in "qva"}
        shape = arrays["q"].shape
        if len(shape) != 2 or shape[0] != t.size:
            raise TrajectoryError(f"desired motion: expected q of shape ({t.size}, nv), got "
                                  f"{shape}")
        for name, value in arrays.items():
            if value.shape != shape:
                raise TrajectoryError(f"desired motion: {name} has shape {value.shape}, q "
                                      f"{shape}")
            if not np.all(np.isfinite(value)):
                raise TrajectoryError(f"desired motion: {name} has non-finite values")
        for name, value in (("t", t), *arrays.items()):
            value.flags.writeable = False
            object.__setattr__(self, name, value)


class Trajectory(ABC):
    """A desired joint trajectory of ``nv`` joints."""

    nv: int

    @abstractmethod
    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        """Positions, velocities and accelerations at times ``t`` [s] (scalar or (T,))."""


class StepSineTrajectory(Trajectory):
    """``q = c + s(t) (step + B sin(w t))``, ``s = 1 - exp(-alpha t^3)``, per joint.

    Args:
        center: Positions c at t = 0 [rad] or [m].
        step: Step added as s(t) rises to one [rad] or [m].
        amplitude: Sinusoid amplitude B [rad] or [m].
        omega: Sinusoid frequency w [rad/s].
        alpha: Rise rate of s(t) [1/s^3], positive.
    """

    def __init__(self, center: npt.ArrayLike, step: npt.ArrayLike, amplitude: npt.ArrayLike,
                 omega: npt.ArrayLike, alpha: npt.ArrayLike) -> None:
        arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                       for x in (center, step, amplitude, omega, alpha)))
        self.center, self.step, self.amplitude, self.omega, self.alpha = (
            a.copy() for a in arrays)
        names = ("center", "step", "amplitude", "omega", "alpha")
        for name, value in zip(names, arrays, strict=True):
            if not np.all(np.isfinite(value)):
                raise TrajectoryError(f"{name}: expected finite values, got {value.tolist()}")
        if np.any(self.alpha <= 0):
            raise TrajectoryError(f"alpha: expected positive values, got {self.alpha.tolist()}")
        self.nv = self.center.size

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        tt = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        ex = np.exp(-self.alpha * tt**3)
        s = 1.0 - ex
        ds = 3.0 * self.alpha * tt**2 * ex
        dds = (6.0 * self.alpha * tt - 9.0 * self.alpha**2 * tt**4) * ex
        sn, cs = np.sin(self.omega * tt), np.cos(self.omega * tt)
        w = self.step + self.amplitude * sn
        dw = self.amplitude * self.omega * cs
        ddw = -self.amplitude * self.omega**2 * sn
        return DesiredMotion(t=tt[:, 0], q=self.center + s * w, v=ds * w + s * dw,
                             a=dds * w + 2.0 * ds * dw + s * ddw)


def paper_trajectory(omega: tuple[float, float] = (15.0, 3.5)) -> StepSineTrajectory:
    """The paper's eq. (9) for its two-link arm [rad]; ``omega`` [rad/s] per joint."""
    return StepSineTrajectory(center=(1.57, 1.57), step=(0.78, 1.04), amplitude=(0.17, 2.18),
                              omega=omega, alpha=(2.0, 1.8))


#: Range assumed for a joint without position limits: [rad] for angles, [m] for sliders.
UNLIMITED_RANGE = {"rad": math.pi, "m": 0.5}
#: Fraction of the velocity limit the default sinusoid may use at its peak.
VELOCITY_SHARE = 0.5
#: Fraction of the velocity limit the rising step may use (with the sinusoid's offset).
STEP_SHARE = 0.4
#: Peak of d/dt (1 - exp(-alpha t^3)) over alpha^(1/3): 3 (2/3)^(2/3) exp(-2/3).
STEP_RATE = 3.0 * (2.0 / 3.0) ** (2.0 / 3.0) * np.exp(-2.0 / 3.0)
#: Velocity limit assumed when the URDF gives none [rad/s] or [m/s].
DEFAULT_VELOCITY_LIMIT = {"rad": 2.0, "m": 0.5}


def position_range(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper joint positions [rad] or [m] the default family stays in: the URDF
    limits, or +/- UNLIMITED_RANGE for a joint without them."""
    lo = np.array([-UNLIMITED_RANGE[j.unit] if j.lower is None else j.lower
                   for j in robot.joints])
    hi = np.array([UNLIMITED_RANGE[j.unit] if j.upper is None else j.upper
                   for j in robot.joints])
    return lo, hi


def default_start(robot: Robot) -> np.ndarray:
    """Start of the default trajectory [rad] or [m]: the robot's reference posture when it
    has one inside its limits, else zero moved inside the limits (by 10 % of the range)."""
    if robot.reference is not None and _inside(robot, robot.reference):
        return robot.reference.copy()
    q0 = np.zeros(robot.nv)
    for i, j in enumerate(robot.joints):
        if j.lower is not None and j.upper is not None:
            pad = 0.1 * (j.upper - j.lower)
            q0[i] = min(max(0.0, j.lower + pad), j.upper - pad)
    return q0


def _inside(robot: Robot, q: np.ndarray) -> bool:
    return all(j.lower is None or j.upper is None or j.lower <= x <= j.upper
               for j, x in zip(robot.joints, q, strict=True))


def default_trajectory(robot: Robot, start: npt.ArrayLike | None = None, *,
                       period: float = 4.0, alpha: float = 2.0,
                       scale: float = 1.0) -> StepSineTrajectory:
    """A step plus a sinusoid per joint, inside the robot's position and velocity limits.

    From ``start`` (joint positions [rad] or [m]; default :func:`default_start`) each joint
    steps by ``scale`` times a quarter of its range towards the side with more room, then
    oscillates with ``scale`` times an eighth of the range at a frequency [rad/s] near
    ``2 pi / period`` [s], lowered where the sinusoid's peak velocity would exceed half the
    limit; the step's rise rate ``alpha`` [1/s^3] is lowered so that the step and the
    sinusoid together stay within 90 % of the velocity limit.
    Joints get slightly different frequencies so that the motion is not periodic in phase.
    """
    n = robot.nv
    lo, hi = position_range(robot)
    vmax = np.array([j.velocity_limit or DEFAULT_VELOCITY_LIMIT[j.unit] for j in robot.joints])
    if not 0 < scale <= 1:
        raise TrajectoryError(f"scale: expected 0 < scale <= 1, got {scale}")
    q0 = default_start(robot) if start is None else np.asarray(start, dtype=float)
    if q0.shape != (n,):
        raise TrajectoryError(f"start: expected {n} joint positions, got shape {q0.shape}")
    if np.any(q0 < lo) or np.any(q0 > hi):
        bad = [robot.joint_names[i] for i in np.flatnonzero((q0 < lo) | (q0 > hi))]
        raise TrajectoryError(f"start: outside the position limits of {', '.join(bad)}")
    span = hi - lo
    room_up, room_down = hi - q0, q0 - lo
    step = np.where(room_up >= room_down, 1.0, -1.0) * 0.25 * scale * span
    step = np.clip(step, -0.45 * room_down, 0.45 * room_up)
    amplitude = np.minimum(scale * span / 8.0,
                           0.9 * np.minimum(hi - (q0 + step), (q0 + step) - lo))
    amplitude = np.maximum(amplitude, 0.0)
    omega = 2.0 * np.pi / period * (1.0 + 0.1 * np.arange(n) / max(n, 1))
    with np.errstate(divide="ignore"):
        omega = np.minimum(omega, np.where(amplitude > 0, VELOCITY_SHARE * vmax / amplitude,
                                           np.inf))
        # max of s'(t) is STEP_RATE alpha^(1/3); keep s' (|step| + B) within STEP_SHARE vmax
        reach = np.abs(step) + amplitude
        rate = np.where(reach > 0, (STEP_SHARE * vmax / (STEP_RATE * reach)) ** 3, np.inf)
    return StepSineTrajectory(center=q0, step=step, amplitude=amplitude, omega=omega,
                              alpha=np.minimum(alpha, rate))


class CsvTrajectory(Trajectory):
    """Joint positions from a CSV file ``t,<joint>,...``; derivatives from a cubic spline.

    Columns may come in any order; all the robot's joints must be present. Beyond the last
    time the last position is held at rest.

    Args:
        path: CSV file with a header row; times [s], positions [rad] or [m].
        robot: The robot whose joints the columns name; positions are checked against its
            limits.
    """

    def __init__(self, path: str | os.PathLike[str], robot: Robot) -> None:
        from scipy.interpolate import CubicSpline

        self.path = os.fspath(path)
        self.nv = robot.nv
        t, q = _read_csv(self.path, robot)
        self.t_end = float(t[-1])
        self._spline = CubicSpline(t, q, axis=0)
        self._end = q[-1].copy()

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        inside = (tt <= self.t_end)[:, None]
        tc = np.minimum(tt, self.t_end)
        q = np.where(inside, self._spline(tc), self._end)
        v = np.where(inside, self._spline(tc, 1), 0.0)
        a = np.where(inside, self._spline(tc, 2), 0.0)
        return DesiredMotion(t=tt, q=q, v=v, a=a)


def _read_csv(path: str, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Validated (t, q) from a trajectory CSV, columns in the robot's joint order."""
    if not os.path.isfile(path):
        raise RobotFileNotFoundError(path, "trajectory file")
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    if not rows:
        raise TrajectoryError(f"{path}: empty file; expected a header t,<joint>,...")
    header = [h.strip() for h in rows[0]]
    names = list(robot.joint_names)
    if not header or header[0] != "t":
        raise TrajectoryError(f"{path}: the first column must be 't', got {header[0]!r}")
    cols = header[1:]
    unknown = [c for c in cols if c not in names]
    missing = [n for n in names if n not in cols]
    if unknown or missing or len(set(cols)) != len(cols):
        parts = []
        if unknown:
            parts.append(f"unknown columns {', '.join(unknown)}")
        if missing:
            parts.append(f"missing joints {', '.join(missing)}")
        if len(set(cols)) != len(cols):
            parts.append("duplicate columns")
        raise TrajectoryError(f"{path}: {'; '.join(parts)}; joints are: {', '.join(names)}")
    if len(rows) < 3:
        raise TrajectoryError(f"{path}: expected at least 2 rows of data, got {len(rows) - 1}")
    data = np.empty((len(rows) - 1, len(header)))
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise TrajectoryError(f"{path}: line {k + 2} has {len(row)} fields, expected "
                                  f"{len(header)}")
        try:
            data[k] = [float(c) for c in row]
        except ValueError as exc:
            raise TrajectoryError(f"{path}: line {k + 2}: {exc}") from exc
    bad = ~np.isfinite(data)
    if bad.any():
        k, c = np.argwhere(bad)[0]
        raise TrajectoryError(f"{path}: line {k + 2}, column {header[c]!r}: non-finite value "
                              f"{data[k, c]}")
    t = data[:, 0]
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise TrajectoryError(f"{path}: time must increase strictly; line {k + 3} has t = "
                              f"{t[k + 1]} after {t[k]}")
    q = data[:, [1 + cols.index(n) for n in names]]
    _check_limits(path, q, robot)
    return t, q


def _check_limits(path: str, q: np.ndarray, robot: Robot) -> None:
    """Raise TrajectoryError naming the first joint whose positions leave its limits."""
    for i, j in enumerate(robot.joints):
        if j.lower is None or j.upper is None:
            continue
        out = (q[:, i] < j.lower) | (q[:, i] > j.upper)
        if out.any():
            k = int(np.flatnonzero(out)[0])
            raise TrajectoryError(f"{path}: joint {j.name!r} at line {k + 2} is at "
                                  f"{q[k, i]:.6g} {j.unit}, outside its limits "
                                  f"[{j.lower:.6g}, {j.upper:.6g}]")
