"""Desired joint motions over time [s], in [rad] or [m] (docs/models.md#trajectories)."""

from __future__ import annotations

import csv
import io
import math
import os
import re
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SettingsError
from sfc_pin.files import read_input
from sfc_pin.model.robot import Robot

__all__ = ["CHECK_MAX_SAMPLES", "CHECK_MIN_SAMPLES", "CHECK_STEP", "DEFAULT_VELOCITY_LIMIT",
           "MAX_CSV_BYTES", "MAX_TIME", "MIN_TIME_STEP", "STEP_RATE", "STEP_SHARE",
           "UNLIMITED_RANGE", "VELOCITY_SHARE", "ArrayTrajectory", "CsvTrajectory",
           "DesiredMotion", "StepSineTrajectory", "Trajectory", "check_limits",
           "default_start", "default_trajectory", "paper_trajectory", "position_range"]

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
#: Smallest time between two rows of a trajectory CSV [s] (closer: the spline overflows).
MIN_TIME_STEP = 1e-6
#: Largest time a trajectory CSV may give [s] (about 30 years).
MAX_TIME = 1e9
#: Largest trajectory CSV read [bytes].
MAX_CSV_BYTES = 512 * 1024 * 1024
#: A field a message may show, a short name or number (docs/models.md#trajectories).
_SHOWN = re.compile(r"[A-Za-z0-9_.+-]{1,64}")
#: Largest step between the samples :func:`check_limits` takes [s].
CHECK_STEP = 1e-3
#: Fewest samples :func:`check_limits` takes over a run.
CHECK_MIN_SAMPLES = 2001
#: Most samples :func:`check_limits` takes by default (beyond 5.5 h the step grows).
CHECK_MAX_SAMPLES = 20_000_001
_CHECK_CHUNK = 100_000


@dataclass(frozen=True)
class DesiredMotion:
    """Desired motion at times ``t`` [s] (T,): joint positions ``q`` [rad] or [m], velocities
    ``v`` [rad/s] or [m/s], accelerations ``a`` [rad/s^2] or [m/s^2], each (T, nv)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=float).reshape(-1)
        arrays = {name: np.array(getattr(self, name), dtype=float) for name in "qva"}
        shape = arrays["q"].shape
        if len(shape) != 2 or shape[0] != t.size:
            raise SettingsError(f"desired motion: expected q of shape ({t.size}, nv), got {shape}")
        for name, value in arrays.items():
            if value.shape != shape:
                raise SettingsError(f"desired motion: {name} has shape {value.shape}, q {shape}")
            if not np.all(np.isfinite(value)):
                raise SettingsError(f"desired motion: {name} has non-finite values")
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
    """``q = c + s(t) (step + B sin(w t))``, ``s = 1 - exp(-alpha t^3)``, per joint: the
    positions ``center`` c at t = 0, ``step`` and ``amplitude`` B [rad] or [m], the frequency
    ``omega`` w [rad/s] and the rise rate ``alpha`` [1/s^3], positive."""

    def __init__(self, center: npt.ArrayLike, step: npt.ArrayLike, amplitude: npt.ArrayLike,
                 omega: npt.ArrayLike, alpha: npt.ArrayLike) -> None:
        arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float))
                                       for x in (center, step, amplitude, omega, alpha)))
        for name, value in zip(("center", "step", "amplitude", "omega", "alpha"), arrays,
                               strict=True):
            if not np.all(np.isfinite(value)):
                raise SettingsError(f"{name}: expected finite values, got {value.tolist()}")
        self.center, self.step, self.amplitude, self.omega, self.alpha = (a.copy() for a in arrays)
        if np.any(self.alpha <= 0):
            raise SettingsError(f"alpha: expected positive values, got {self.alpha.tolist()}")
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


def position_range(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper positions [rad] or [m] of the default family: limits or UNLIMITED_RANGE."""
    lo = np.array([-UNLIMITED_RANGE[j.unit] if j.lower is None else j.lower for j in robot.joints])
    hi = np.array([UNLIMITED_RANGE[j.unit] if j.upper is None else j.upper for j in robot.joints])
    return lo, hi


def default_start(robot: Robot) -> np.ndarray:
    """Start of the default trajectory [rad] or [m]: the robot's reference posture when it
    has one inside its limits, else zero moved inside the limits (by 10 % of the range)."""
    if robot.reference is not None and _outside(robot, robot.reference[None]) is None:
        return robot.reference.copy()
    q0 = np.zeros(robot.nv)
    for i, j in enumerate(robot.joints):
        if j.lower is not None and j.upper is not None:
            pad = 0.1 * (j.upper - j.lower)
            q0[i] = min(max(0.0, j.lower + pad), j.upper - pad)
    return q0


def default_trajectory(robot: Robot, start: npt.ArrayLike | None = None, *, period: float = 4.0,
                       alpha: float = 2.0, scale: float = 1.0) -> StepSineTrajectory:
    """A step plus a sinusoid per joint inside the robot's limits (docs/models.md#trajectories)
    from ``start`` [rad] or [m] (default :func:`default_start`): sizes ``0 < scale <= 1`` times
    a quarter and an eighth of the range, about ``2 pi / period`` [rad/s] (``period`` [s]),
    the rise rate ``alpha`` [1/s^3] lowered to keep within the velocity limit."""
    n = robot.nv
    lo, hi = position_range(robot)
    vmax = np.array([j.velocity_limit or DEFAULT_VELOCITY_LIMIT[j.unit] for j in robot.joints])
    if not 0 < scale <= 1:
        raise SettingsError(f"scale: expected 0 < scale <= 1, got {scale}")
    q0 = default_start(robot) if start is None else np.asarray(start, dtype=float)
    if q0.shape != (n,):
        raise SettingsError(f"start: expected {n} joint positions, got shape {q0.shape}")
    if np.any(q0 < lo) or np.any(q0 > hi):
        bad = [robot.joint_names[i] for i in np.flatnonzero((q0 < lo) | (q0 > hi))]
        raise SettingsError(f"start: outside the position limits of {', '.join(bad)}")
    span = hi - lo
    room_up, room_down = hi - q0, q0 - lo
    step = np.where(room_up >= room_down, 1.0, -1.0) * 0.25 * scale * span
    step = np.clip(step, -0.45 * room_down, 0.45 * room_up)
    amplitude = np.maximum(np.minimum(scale * span / 8.0,
                                      0.9 * np.minimum(hi - (q0 + step), (q0 + step) - lo)), 0.0)
    omega = 2.0 * np.pi / period * (1.0 + 0.1 * np.arange(n) / max(n, 1))
    with np.errstate(divide="ignore"):
        omega = np.minimum(omega, np.where(amplitude > 0, VELOCITY_SHARE * vmax / amplitude,
                                           np.inf))
        reach = np.abs(step) + amplitude
        rate = np.where(reach > 0, (STEP_SHARE * vmax / (STEP_RATE * reach)) ** 3, np.inf)
    return StepSineTrajectory(center=q0, step=step, amplitude=amplitude, omega=omega,
                              alpha=np.minimum(alpha, rate))


def _outside(robot: Robot, q: np.ndarray) -> tuple[int, int] | None:
    """(row, joint) of the first position of ``q`` (T, nv) [rad] or [m] off its limits, or None."""
    for i, j in enumerate(robot.joints):
        if j.lower is not None and j.upper is not None:
            if (out := np.flatnonzero((q[:, i] < j.lower) | (q[:, i] > j.upper))).size:
                return int(out[0]), i
    return None


def _check_inside(robot: Robot, q: np.ndarray, where: Callable[[int], str]) -> None:
    """SettingsError at a position of ``q`` (T, nv) [rad] or [m] off its limits (``where(k)``)."""
    if (found := _outside(robot, q)) is not None:
        k, i = found
        j = robot.joints[i]
        raise SettingsError(f"{where(k)}: joint {j.name!r} at {q[k, i]:.6g} {j.unit}, outside "
                            f"its limits [{j.lower:.6g}, {j.upper:.6g}] {j.unit}")


class ArrayTrajectory(Trajectory):
    """A joint motion sampled at times ``t`` [s] (T,), T >= 2, strictly increasing (at least
    MIN_TIME_STEP apart, within +/- MAX_TIME): positions ``q`` [rad] or [m], velocities ``v``
    [rad/s] or [m/s] (or None), accelerations ``a`` [rad/s^2] or [m/s^2] (or None; only with
    v), each (T, nv), interpolated by ``kind`` "cubic" (positions only, not-a-knot), "hermite"
    (with v) or "quintic" (with v and a), the end positions held at rest outside ``t``
    (docs/models.md#trajectories). ``names``: the columns' joints for the error messages
    (default "column i"). SettingsError for a wrong shape, a non-finite value, bad times."""

    def __init__(self, t: npt.ArrayLike, q: npt.ArrayLike, v: npt.ArrayLike | None = None,
                 a: npt.ArrayLike | None = None, *,
                 names: list[str] | tuple[str, ...] | None = None) -> None:
        from scipy.interpolate import BPoly, CubicHermiteSpline, CubicSpline

        tt = _as_float(t, "t")
        if tt.ndim != 1:
            raise SettingsError(f"t: expected a 1-D array of times, got shape {tt.shape}")
        if tt.size < 2:
            raise SettingsError(f"t: expected at least 2 samples, got {tt.size}")
        _check_times(tt, lambda k: f"t: row {k}", "t")
        qq = _as_float(q, "q")
        if qq.ndim != 2 or qq.shape[0] != tt.size or qq.shape[1] < 1:
            raise SettingsError(f"q: expected shape (T, nv) with T = {tt.size} rows (one per "
                                f"time) and nv >= 1 joints, got {qq.shape}")
        self.nv = qq.shape[1]
        if names is not None and len(names) != self.nv:
            raise SettingsError(f"names: expected {self.nv} joint names (one per column of "
                                f"q), got {len(names)}")
        self.names = (tuple(str(n) for n in names) if names is not None
                      else tuple(f"column {i}" for i in range(self.nv)))
        if a is not None and v is None:
            raise SettingsError("a: accelerations given without velocities; give v too "
                                "(or neither)")
        arrays = {"q": qq}
        for label, value in (("v", v), ("a", a)):
            if value is not None:
                arr = _as_float(value, label)
                if arr.shape != qq.shape:
                    raise SettingsError(f"{label}: expected shape {qq.shape} like q, got "
                                        f"{arr.shape}")
                arrays[label] = arr
        def cell(label: str) -> Callable[[int, int], str]:
            return lambda k, c: f"{label}: row {k}, joint {self.names[c]!r}"

        for label, arr in arrays.items():
            _finite(arr, cell(label))
        self.t = tt
        self.t_start, self.t_end = float(tt[0]), float(tt[-1])
        self._start, self._end = qq[0].copy(), qq[-1].copy()
        if "a" in arrays:
            self.kind = "quintic"
            self._spline = BPoly.from_derivatives(
                tt, np.stack([qq, arrays["v"], arrays["a"]], axis=1))
        elif "v" in arrays:
            self.kind = "hermite"
            self._spline = CubicHermiteSpline(tt, qq, arrays["v"], axis=0)
        else:
            self.kind = "cubic"
            self._spline = CubicSpline(tt, qq, axis=0)

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        before = (tt < self.t_start)[:, None]
        after = (tt > self.t_end)[:, None]
        tc = np.clip(tt, self.t_start, self.t_end)
        q = np.where(before, self._start, np.where(after, self._end, self._spline(tc)))
        moving = ~(before | after)
        v, a = (np.where(moving, self._spline(tc, order), 0.0) for order in (1, 2))
        return DesiredMotion(t=tt, q=q, v=v, a=a)


class CsvTrajectory(ArrayTrajectory):
    """Joint positions [rad] or [m] inside the limits from the CSV file ``path``, columns ``t`` [s]
    first, then every joint of ``robot`` in any order: an :class:`ArrayTrajectory`."""

    def __init__(self, path: str | os.PathLike[str], robot: Robot) -> None:
        self.path = os.fspath(path)
        names = robot.joint_names
        columns = _read_columns(self.path, "trajectory file", ["t", *names],
                                f"joints are: {', '.join(names)}", first="t")
        q = np.column_stack([columns[n] for n in names])
        _check_inside(robot, q, lambda k: f"{self.path}: line {k + 2}")
        super().__init__(columns["t"], q, names=names)


def _as_float(value: npt.ArrayLike, label: str) -> np.ndarray:
    try:
        return np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise SettingsError(f"{label}: expected numbers: {exc}") from exc


def _finite(values: np.ndarray, where: Callable[[int, int], str]) -> None:
    """Raise SettingsError at the first non-finite value, ``where(row, column)`` naming it."""
    if (bad := np.argwhere(~np.isfinite(values))).size:
        k, c = (int(x) for x in bad[0])
        raise SettingsError(f"{where(k, c)}: non-finite value {values[k, c]}")


def _check_times(t: np.ndarray, where: Callable[[int], str], label: str = "time") -> None:
    """Raise SettingsError unless the times ``t`` are finite and increase strictly, at
    least MIN_TIME_STEP apart, within +/- MAX_TIME; ``where(k)`` names sample k ("line 3")."""
    if (bad := np.flatnonzero(~np.isfinite(t))).size:
        raise SettingsError(f"{where(int(bad[0]))}: non-finite time {t[bad[0]]}")
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        raise SettingsError(f"{where(k)}: {label} must increase strictly; t = {t[k]:.6g} s "
                            f"follows t = {t[k - 1]:.6g} s")
    if np.any(dt < MIN_TIME_STEP):
        k = int(np.flatnonzero(dt < MIN_TIME_STEP)[0]) + 1
        raise SettingsError(f"{where(k)}: t = {t[k]:.6g} s is only {dt[k - 1]:.3g} s after "
                            f"{t[k - 1]:.6g} s; samples must be at least "
                            f"{MIN_TIME_STEP:g} s apart")
    if np.abs(t).max() > MAX_TIME:
        k = int(np.argmax(np.abs(t)))
        raise SettingsError(f"{where(k)}: t = {t[k]:.6g} s; times must lie within "
                            f"+/- {MAX_TIME:g} s")


def _shown(field: str, quote: bool = True) -> str:
    """``field`` (quoted) when it is a short name or number, else a description of it."""
    if not _SHOWN.fullmatch(field):
        return "a field that is not a name"
    return repr(field) if quote else field


def _read_table(path: str | os.PathLike[str], what: str) -> tuple[list[str], np.ndarray]:
    """The header (stripped names) and the finite numeric rows of a CSV file (row k is line
    k + 2); RobotFileNotFoundError, or SettingsError for a bad file or field (named)."""
    path = os.fspath(path)
    raw = read_input(path, what=what, limit=MAX_CSV_BYTES, error=SettingsError)
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark, as spreadsheets write, is dropped
        rows = [r for r in csv.reader(io.StringIO(text, newline=""))
                if r and any(c.strip() for c in r)]
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise SettingsError(f"{path}: line {line}: byte 0x{raw[exc.start]:02x} is not "
                            "UTF-8 text") from exc
    except (OSError, csv.Error) as exc:
        raise SettingsError(f"{path}: cannot read the file: {exc}") from exc
    if not rows:
        raise SettingsError(f"{path}: empty file; expected a header row")
    header = [h.strip() for h in rows[0]]
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise SettingsError(f"{path}: duplicate columns {', '.join(map(_shown, dup))}")
    data = np.empty((len(rows) - 1, len(header)))
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise SettingsError(f"{path}: line {k + 2} has {len(row)} fields, expected "
                                f"{len(header)}")
        for c, cell in enumerate(row):
            try:
                data[k, c] = float(cell)
            except ValueError:
                raise SettingsError(f"{path}: line {k + 2}, column {_shown(header[c])}: "
                                    f"expected a number, got {_shown(cell.strip())}") from None
    _finite(data, lambda k, c: f"{path}: line {k + 2}, column {header[c]!r}")
    return header, data


def _read_columns(path: str, what: str, expected: Sequence[str], known: str, *,
                  optional: Sequence[str] = (), first: str | None = None,
                  noun: str = "joints") -> dict[str, np.ndarray]:
    """The columns of a CSV file (:func:`_read_table`) by name: exactly ``expected`` and all
    of ``optional`` if any (else "missing ``noun`` ...; ``known``"), ``first`` first, at
    least 2 rows; a column ``t`` [s] checked by :func:`_check_times`."""
    header, data = _read_table(path, what)
    if first is not None and header[0] != first:  # a header has a field: no blank rows
        raise SettingsError(f"{path}: the first column must be {first!r}, got {_shown(header[0])}")
    expected = [*expected, *(optional if set(optional) & set(header) else ())]
    unknown = [_shown(c, quote=False) for c in header if c not in expected]
    missing = [n for n in expected if n not in header]
    problems = ([f"unknown columns {', '.join(unknown)}"] if unknown else []) + (
        [f"missing {noun} {', '.join(missing)}"] if missing else [])
    if problems:
        raise SettingsError(f"{path}: {'; '.join(problems)}; {known}")
    if data.shape[0] < 2:
        raise SettingsError(f"{path}: expected at least 2 rows of data, got {data.shape[0]}")
    columns = dict(zip(header, data.T, strict=True))
    if "t" in columns:
        _check_times(columns["t"], lambda k: f"{path}: line {k + 2}")
    return columns


def check_limits(trajectory: Trajectory, robot: Robot, duration: float, *,
                 samples: int | None = None, acceleration_limit: npt.ArrayLike | None = None,
                 tolerance: float = 1e-9) -> None:
    """Check ``trajectory`` (nv joints like ``robot``) over ``0 <= t <= duration`` [s] against
    the URDF's position and velocity limits (where given) and ``acceleration_limit`` ([rad/s^2]
    or [m/s^2], a scalar or one per joint; inf: none) at ``samples`` evenly spaced times, >= 2
    (None: a step of at most CHECK_STEP [s], CHECK_MIN_SAMPLES to CHECK_MAX_SAMPLES of them);
    beyond a limit is beyond it by more than ``tolerance`` max(1, |limit|). SettingsError at
    the first violation in time, naming the joint, the excursion's peak, the limit, the times.
    """
    if trajectory.nv != robot.nv:
        raise SettingsError(f"the trajectory has {trajectory.nv} joints, robot "
                            f"{robot.name!r} {robot.nv}")
    if not (math.isfinite(duration) and duration > 0):
        raise SettingsError(f"duration: expected a positive, finite time [s], got {duration}")
    if samples is None:
        n = min(max(CHECK_MIN_SAMPLES, math.ceil(duration / CHECK_STEP) + 1), CHECK_MAX_SAMPLES)
    else:
        n = int(samples)
        if n < 2:
            raise SettingsError(f"samples: expected at least 2, got {samples}")
    joints = robot.joints
    amax = np.full(robot.nv, np.inf)
    if acceleration_limit is not None:
        amax = np.broadcast_to(np.asarray(acceleration_limit, dtype=float), (robot.nv,)).copy()
        if np.any(np.isnan(amax)) or np.any(amax <= 0):
            raise SettingsError(f"acceleration_limit: expected positive values, got "
                                f"{amax.tolist()}")
    kinds = ("upper", "lower", "velocity", "acceleration")
    limits = np.array([[np.inf if j.upper is None else j.upper for j in joints],
                       [-np.inf if j.lower is None else j.lower for j in joints],
                       [np.inf if j.velocity_limit is None else j.velocity_limit
                        for j in joints], amax])
    # each check is values > bound, the lower limit's as -q > -lower + slack
    with np.errstate(invalid="ignore"):
        slack = np.where(np.isfinite(limits), tolerance * np.maximum(1.0, np.abs(limits)), 0.0)
    bounds = np.array([1.0, -1.0, 1.0, 1.0])[:, None] * limits + slack
    times = np.linspace(0.0, float(duration), n)
    for start in range(0, n, _CHECK_CHUNK):
        tc = times[start:start + _CHECK_CHUNK]
        m = trajectory(tc)
        values = np.stack([m.q, -m.q, np.abs(m.v), np.abs(m.a)], axis=1)  # (T, check, joint)
        beyond = values > bounds
        if not beyond.any():
            continue
        # the earliest sample, then the first check, then the first joint
        k, c, i = (int(x) for x in np.argwhere(beyond)[0])
        kind, j, outside = kinds[c], joints[i], beyond[:, c, i]
        end = outside.size if outside[k:].all() else k + int(np.argmin(outside[k:]))
        peak = k + int(np.argmax(values[k:end, c, i]))  # worst of the first excursion
        noun, unit = {"velocity": ("a velocity of ", f"{j.unit}/s"),
                      "acceleration": ("an acceleration of ", f"{j.unit}/s^2")
                      }.get(kind, ("", j.unit))
        owner = "the" if kind == "acceleration" else "its"
        since = "" if peak == k else f" (first beyond it at t = {tc[k]:.6g} s)"
        value = (m.q, m.q, m.v, m.a)[c][peak, i]
        raise SettingsError(f"joint {j.name!r} reaches {noun}{value:.6g} {unit} at "
                            f"t = {tc[peak]:.6g} s, beyond {owner} {kind} limit "
                            f"{limits[c, i]:.6g} {unit}{since}")
