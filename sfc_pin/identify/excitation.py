"""Exciting trajectories: Fourier series tuned to the regressor (docs/identify.md#excitation)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import scipy.optimize

from sfc_pin.errors import SettingsError
from sfc_pin.identify.base import BaseParameters
from sfc_pin.identify.regressor import nominal_parameters, regressor
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import (
    DEFAULT_VELOCITY_LIMIT,
    DesiredMotion,
    Trajectory,
    check_limits,
    position_range,
)
from sfc_pin.values import integer, number

__all__ = ["DEFAULT_ACCELERATION_LIMIT", "Excitation", "ExcitationLimits",
           "FourierExcitation", "design_excitation", "write_excitation_csv"]

#: Acceleration limit assumed for a joint (URDFs give none) [rad/s^2] or [m/s^2].
DEFAULT_ACCELERATION_LIMIT = {"rad": 8.0, "m": 2.0}
GRID = 1024  #: Samples per period on which candidates are scaled to their limits.
GRID_SHARE = 0.99  #: Share of the scale that touches the limits on the grid that a candidate takes.
CHECK_STEP = 1e-3  #: Sample period of the final check [s].


@dataclass(frozen=True)
class ExcitationLimits:
    """What an excitation may use of each joint."""

    position_margin: float = 0.05  # share of each joint's range kept free at both ends, [0, 0.5)
    velocity_share: float = 0.8  # of the URDF's velocity limit (or DEFAULT_VELOCITY_LIMIT), (0, 1]
    acceleration: float = DEFAULT_ACCELERATION_LIMIT["rad"]  # [rad/s^2]; [m/s^2] scaled alike
    torque_share: float = 0.7  # share of the effort limits the nominal torques may reach, (0, 1]

    def __post_init__(self) -> None:
        checks = {"position_margin": 0 <= self.position_margin < 0.5,
                  "velocity_share": 0 < self.velocity_share <= 1,
                  "acceleration": 0 < self.acceleration < math.inf,
                  "torque_share": 0 < self.torque_share <= 1}
        for name, ok in checks.items():
            if not ok:
                raise SettingsError(f"excitation limits: {name} out of range, got "
                                    f"{getattr(self, name)!r}", field=name,
                                    value=getattr(self, name))

    def bounds(self, robot: Robot) -> dict[str, np.ndarray]:
        """Per joint limits: ``lower``, ``upper`` [rad] or [m], velocity, acceleration, torque."""
        lo, hi = position_range(robot)
        pad = self.position_margin * (hi - lo)
        vmax = np.array([j.velocity_limit or DEFAULT_VELOCITY_LIMIT[j.unit] for j in robot.joints])
        amax = np.array([self.acceleration * DEFAULT_ACCELERATION_LIMIT[j.unit]
                         / DEFAULT_ACCELERATION_LIMIT["rad"] for j in robot.joints])
        return {"lower": lo + pad, "upper": hi - pad, "velocity": self.velocity_share * vmax,
                "acceleration": amax, "torque": self.torque_share * robot.effort_limit}


class FourierExcitation(Trajectory):
    """Per joint ``q_i(t) = q0_i + sum_l (a_il / (l w)) sin(l w t) - (b_il / (l w)) cos(l w t)``,
    ``l = 1 .. L``, ``w = 2 pi / period`` (``period`` [s]): ``offset`` q0 of shape (nv,) [rad]
    or [m], sine and cosine coefficients ``a`` and ``b`` of shape (nv, L) [rad/s] or [m/s]."""

    def __init__(self, period: float, offset: npt.ArrayLike, a: npt.ArrayLike,
                 b: npt.ArrayLike) -> None:
        self.period = number("period", period, low=0, above=True, unit="[s]")
        self.offset = np.array(offset, dtype=float).reshape(-1)
        self.a, self.b = (np.array(x, dtype=float, ndmin=2) for x in (a, b))
        if self.a.shape != self.b.shape or self.a.shape[0] != self.offset.size:
            raise SettingsError(f"a, b: expected shapes ({self.offset.size}, L) each, got "
                                f"{self.a.shape} and {self.b.shape}", field="a",
                                value=(self.a.shape, self.b.shape))
        if not all(np.all(np.isfinite(x)) for x in (self.offset, self.a, self.b)):
            raise SettingsError("excitation: expected finite coefficients", field="excitation")
        self.nv = self.offset.size
        self.omega = 2.0 * math.pi / self.period
        self._l = np.arange(1, self.a.shape[1] + 1)

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        wl = self.omega * self._l
        phase = tt[:, None] * wl[None, :]  # (T, L)
        s, c = np.sin(phase), np.cos(phase)
        q = self.offset + s @ (self.a / wl).T - c @ (self.b / wl).T
        v = c @ self.a.T + s @ self.b.T
        acc = -s @ (self.a * wl).T + c @ (self.b * wl).T
        return DesiredMotion(t=tt, q=q, v=v, a=acc)

    def to_dict(self) -> dict[str, object]:
        """The series as plain data (period [s], offsets [rad], coefficients [rad/s])."""
        return {"period_s": self.period, "offset": self.offset.tolist(),
                "a": self.a.tolist(), "b": self.b.tolist()}


@dataclass(frozen=True)
class Excitation:
    """A designed excitation."""

    trajectory: FourierExcitation
    condition: float  # of the base regressor over one period (64 samples)
    peak_torque_share: np.ndarray  # largest nominal torque over its effort limit, per joint
    limits: ExcitationLimits = field(default_factory=ExcitationLimits)  # what it kept inside


class _Designer:
    """Turns a vector of free coefficients into a feasible series, and scores it."""

    def __init__(self, robot: Robot, base: BaseParameters, period: float, harmonics: int,
                 limits: ExcitationLimits, friction: Friction | None) -> None:
        self.robot, self.base, self.period, self.harmonics = robot, base, period, harmonics
        self.bounds = limits.bounds(robot)
        self.nominal = nominal_parameters(robot, friction)
        self.times = np.linspace(0.0, period, GRID, endpoint=False)
        self.score_times = self.times[::16]
        self.data = robot.model.createData()

    def series(self, x: np.ndarray) -> FourierExcitation:
        """The series of free vector ``x`` (per joint: offset in [-1, 1] of the free range,
        then sine and cosine coefficients of harmonics 2..L), scaled to touch its limits."""
        nv, L = self.robot.nv, self.harmonics
        x = x.reshape(nv, 2 * L - 1)
        lo, hi = self.bounds["lower"], self.bounds["upper"]
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        offset = mid + 0.9 * half * np.tanh(x[:, 0])
        a, b = np.zeros((2, nv, L))
        a[:, 1:], b[:, 1:] = x[:, 1:L], x[:, L:]
        a[:, 0] = -a[:, 1:].sum(axis=1)  # the first harmonic makes v(0) = a(0) = 0
        b[:, 0] = -(b[:, 1:] * np.arange(2, L + 1)).sum(axis=1)
        unit = FourierExcitation(self.period, np.zeros(nv), a, b)(self.times)  # on the grid
        q, v, acc = unit.q, unit.v, unit.a
        with np.errstate(divide="ignore", invalid="ignore"):
            room = np.minimum(np.where(q.max(0) > 0, (hi - offset) / q.max(0), np.inf),
                              np.where(q.min(0) < 0, (lo - offset) / q.min(0), np.inf))
            scale = np.minimum.reduce([room, self.bounds["velocity"] / np.abs(v).max(0),
                                       self.bounds["acceleration"] / np.abs(acc).max(0)])
        scale = GRID_SHARE * np.where(np.isfinite(scale), scale, 0.0)[:, None]
        return FourierExcitation(self.period, offset, a * scale, b * scale)

    def regressor(self, series: FourierExcitation, times: np.ndarray) -> np.ndarray:
        m = series(times)
        return regressor(self.robot, m.q, m.v, m.a, self.data)

    def torque_share(self, y: np.ndarray) -> np.ndarray:
        """Peak nominal torque over its allowed share, per joint."""
        tau = (y @ self.nominal).reshape(-1, self.robot.nv)
        return np.abs(tau).max(0) / self.bounds["torque"]

    def score(self, x: np.ndarray) -> float:
        y = self.regressor(self.series(x), self.score_times)
        yb = y[:, self.base.columns]
        # cond(Y) = sqrt(cond(Y^T Y)), from the Gram's eigenvalues (cheaper than an SVD)
        w = np.linalg.eigvalsh(yb.T @ yb)
        if w[0] <= 1e-14 * w[-1]:
            return 1e3
        over = np.maximum(self.torque_share(y) - 1.0, 0.0)
        return float(0.5 * np.log(w[-1] / w[0]) + 10.0 * over.sum())


def design_excitation(robot: Robot, base: BaseParameters, *, period: float = 10.0,
                      harmonics: int = 5, seed: int = 0, restarts: int = 2,
                      limits: ExcitationLimits | None = None, friction: Friction | None = None,
                      evaluations: int = 500) -> Excitation:
    """An excitation of ``harmonics`` (>= 2) per joint over ``period`` [s] conditioning ``base``'s
    columns for the nominal ``robot`` and ``friction`` (default the URDF's) inside ``limits``, by
    ``restarts`` Powell searches of ``evaluations`` (``seed``); SettingsError: no scaling fits."""
    integer("harmonics", harmonics, low=2)
    number("period", period, low=0, above=True, unit="[s]")
    lim = limits if limits is not None else ExcitationLimits()
    designer = _Designer(robot, base, period, harmonics, lim, friction)
    rng = np.random.default_rng(seed)
    size = robot.nv * (2 * harmonics - 1)
    found = []
    for _ in range(max(1, int(restarts))):
        x0 = min([rng.normal(0.0, 1.0, size) for _ in range(4)], key=designer.score)
        found.append(scipy.optimize.minimize(designer.score, x0, method="Powell",
                                             options={"maxfev": max(1, int(evaluations))}))
    best = min(found, key=lambda result: float(result.fun))
    series = _inside_torques(designer, designer.series(best.x))
    y = designer.regressor(series, designer.score_times)
    s = np.linalg.svd(y[:, base.columns], compute_uv=False)
    check_excitation(series, robot, lim, designer.nominal)
    return Excitation(trajectory=series, condition=float(s[0] / s[-1]),
                      peak_torque_share=designer.torque_share(y) * lim.torque_share, limits=lim)


def _inside_torques(designer: _Designer, series: FourierExcitation) -> FourierExcitation:
    """``series`` scaled about its offsets (bisection) until its nominal torques fit at 1 ms."""
    times = np.arange(0.0, series.period, CHECK_STEP)

    def scaled(factor: float) -> FourierExcitation:
        return FourierExcitation(series.period, series.offset, factor * series.a, factor * series.b)

    def fits(factor: float) -> bool:
        y = designer.regressor(scaled(factor), times)
        return bool(np.all(designer.torque_share(y) <= 1.0))

    if fits(1.0):
        return series
    lo, hi = 0.0, 1.0
    if not fits(lo):
        raise SettingsError("the nominal model's torques at rest at the excitation's offsets "
                            "exceed the allowed share of the effort limits", field="torque_share")
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return scaled(lo)


def check_excitation(series: FourierExcitation, robot: Robot, limits: ExcitationLimits,
                     nominal: np.ndarray) -> None:
    """SettingsError unless ``series`` keeps inside ``limits`` and the URDF's at 1 ms over a period:
    positions, velocities, accelerations and the torques of full parameters ``nominal``."""
    bounds = limits.bounds(robot)
    times = np.arange(0.0, series.period + CHECK_STEP / 2, CHECK_STEP)
    check_limits(series, robot, series.period, samples=times.size,
                 acceleration_limit=bounds["acceleration"])
    m = series(times)
    for name, value, bound in (("position", m.q, bounds["upper"]),
                               ("position", -m.q, -bounds["lower"]),
                               ("velocity", np.abs(m.v), bounds["velocity"]),
                               ("torque", np.abs((regressor(robot, m.q, m.v, m.a) @ nominal)
                                                 .reshape(-1, robot.nv)), bounds["torque"])):
        over = value > bound + 1e-9 * np.maximum(1.0, np.abs(bound))
        if over.any():
            k, i = (int(x) for x in np.argwhere(over)[0])
            raise SettingsError(f"excitation: joint {robot.joint_names[i]!r} beyond its "
                                f"{name} limit at t = {times[k]:.3f} s", field=name)


def write_excitation_csv(series: FourierExcitation, robot: Robot, duration: float,
                         path: str | os.PathLike[str], step: float = 0.002) -> None:
    """Write ``series`` over [0, ``duration``] [s] every ``step`` [s] as a ``track --trajectory``
    CSV ``t,<joint>,...`` at ``path`` (not atomic: give an OutputSet's staged path)."""
    times = np.arange(0.0, duration + step / 2, step)
    with open(path, "w", encoding="utf-8", newline="") as handle:
        np.savetxt(handle, np.column_stack([times, series(times).q]), delimiter=",",
                   fmt="%.17g", header=",".join(["t", *robot.joint_names]), comments="")
