"""The plant interface: a robot's state (``q`` of size nq, a continuous joint as (cos, sin), ``v``
of nv) advanced a sample at a time under a held torque (docs/simulation.md#the-plant-interface)."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot

__all__ = ["LinkInertiaChange", "Plant", "max_speed", "on_stop"]


@dataclass(frozen=True)
class LinkInertiaChange:
    """A body's spatial inertia from ``time`` on (the first sample at or after it)."""

    time: float  # [s]
    joint: int  # the Pinocchio joint whose body it is, 1 to ``model.njoints - 1``
    inertia: pin.Inertia  # in the joint's frame ([kg], [m], [kg m^2])


class Plant(ABC):
    """A simulated ``robot``: joint ``friction``, ``substeps`` >= 1 a sample, ``limits``: stops."""

    name: str = "plant"  #: Short name, recorded in results ("native", "mujoco").

    def __init__(self, robot: Robot, friction: Friction | None = None, *, substeps: int = 1,
                 limits: bool = False) -> None:
        if isinstance(substeps, bool) or int(substeps) != substeps or substeps < 1:
            raise SettingsError(f"substeps: expected an integer >= 1, got {substeps}",
                                field="substeps", value=substeps)
        if friction is not None and friction.n != robot.nv:
            raise SettingsError(f"friction has {friction.n} joints, the robot {robot.name!r} "
                                f"has {robot.nv}", field="friction", value=friction.n)
        self.robot, self.substeps, self.limits = robot, int(substeps), bool(limits)
        self._lower = np.array([j.lower for j in robot.joints], dtype=float)  # None: NaN, free
        self._upper = np.array([j.upper for j in robot.joints], dtype=float)
        free = ~(np.isfinite(self._lower) & np.isfinite(self._upper) & (self._lower < self._upper))
        self._lower[free], self._upper[free] = -np.inf, np.inf
        self._limit_hits = np.zeros(robot.nv, dtype=np.int64)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, in velocity order."""
        return self.robot.joint_names

    @property
    def effort_limit(self) -> np.ndarray:
        """Actuator limits [N m] or [N]; inf where there is none."""
        return self.robot.effort_limit

    @property
    def position_limits(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower, upper limits [rad] or [m] (copies): the URDF's if finite, ordered, else +-inf."""
        return self._lower.copy(), self._upper.copy()

    @property
    def limited(self) -> np.ndarray:
        """Boolean mask (size nv) of the joints with a stop (finite limits, enforced)."""
        return np.isfinite(self._lower) & self.limits

    def _stop_bounds(self, index: np.ndarray) -> tuple[tuple[int, float, float], ...]:
        """``(index, lower [rad] or [m], upper)`` per :attr:`limited` joint for :func:`on_stop`."""
        limited = self.limited
        return tuple(zip(index.astype(int).tolist(), self._lower[limited].tolist(),
                         self._upper[limited].tolist(), strict=True))

    @property
    def limit_hits(self) -> np.ndarray:
        """Per joint (a copy): the samples since :meth:`reset` that ended at or beyond a stop."""
        return self._limit_hits.copy()

    @property
    @abstractmethod
    def description(self) -> str:
        """One line saying what the plant models (engine, integrator, friction)."""

    @abstractmethod
    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """Start from ``q`` (size nq) and ``v`` [rad/s] (size nv); clears :attr:`limit_hits`."""

    @abstractmethod
    def advance(self, tau: np.ndarray, dt: float) -> None:
        """Integrate over ``dt`` [s] under the torque ``tau`` [N m] (size nv), held constant."""

    def advance_late(self, held: np.ndarray, tau: np.ndarray, delay: float, dt: float) -> None:
        """Integrate over ``dt`` [s]: under ``held`` [N m] for the first ``delay`` [s]
        (``0 <= delay < dt``), then under ``tau`` [N m]; one sample for :attr:`limit_hits`."""
        if not delay > 0:
            self.advance(tau, dt)
            return
        hits = self._limit_hits.copy()
        self.advance(held, delay)
        self._limit_hits[:] = hits  # the delay ends no sample
        self.advance(tau, dt - delay)

    def closed_loop(self, law: tuple[Any, ...], desired: tuple[np.ndarray, ...],
                    record: tuple[np.ndarray, ...], limit: np.ndarray, start: int, end: int,
                    dt: float, max_speed: float, stop: Callable[[int, np.ndarray], bool] | None
                    ) -> tuple[int, str | None] | None:
        """Samples ``start`` to ``end - 1`` in one compiled call (None: the plant has none),
        every ``dt`` [s], torques clipped to ``+-limit`` [N m]: the samples recorded and None,
        "refused", "stop" or "diverged" (speed >= ``max_speed`` [rad/s]; docs/simulation.md)."""
        return None

    def set_link_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """Joint ``joint``'s body has the spatial ``inertia`` from now on, or SettingsError."""
        raise SettingsError(f"the {self.name} plant cannot change a body's inertia during a "
                            "run (a payload schedule)", field="payload_schedule", value=self.name)

    def check_link(self, joint: int, inertia: pin.Inertia) -> None:
        """SettingsError unless ``joint`` moves and ``inertia`` has finite mass >= 0 [kg]."""
        model = self.robot.model
        if isinstance(joint, bool) or not isinstance(joint, (int, np.integer)) \
                or not 1 <= joint < model.njoints:
            raise SettingsError(f"link inertia: expected a joint index 1 to "
                                f"{model.njoints - 1}, got {joint!r}", field="joint", value=joint)
        if not isinstance(inertia, pin.Inertia) or not (np.isfinite(inertia.mass)
                                                        and inertia.mass >= 0):
            raise SettingsError(f"link inertia: expected a pinocchio.Inertia of finite mass "
                                f">= 0, got {inertia!r}", field="inertia", value=inertia)

    def checked_state(self, q: npt.ArrayLike, v: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``q``, ``v`` [rad/s] as new arrays, of sizes nq, nv and (with limits) within them."""
        qa, va = np.array(q, dtype=float), np.array(v, dtype=float)
        if qa.shape != (self.robot.nq,) or va.shape != (self.robot.nv,):
            raise SettingsError(f"initial state: expected q of {self.robot.nq} and v of "
                                f"{self.robot.nv} values, got shapes {qa.shape} and {va.shape}",
                                field="state", value=(qa.shape, va.shape))
        for info, lo, hi in zip(self.robot.joints, self._lower, self._upper, strict=True):
            x = float(qa[info.idx_q])
            if self.limits and np.isfinite(lo) and not lo <= x <= hi and not np.isnan(x):
                raise SettingsError(
                    f"initial state: joint {info.name!r} at {x:.6g} {info.unit} is outside "
                    f"its position limits [{lo:.6g}, {hi:.6g}] {info.unit} (the plant's "
                    "stops; a plant built with limits=False has none)", field="state",
                    value=(info.name, x, (float(lo), float(hi))))
        return qa, va

    @property
    @abstractmethod
    def q(self) -> np.ndarray:
        """Current configuration (size nq); may be the plant's own buffer: copy to keep it."""

    @property
    @abstractmethod
    def v(self) -> np.ndarray:
        """Current velocity [rad/s] (size nv); may be the plant's own buffer."""

    @property
    def speed(self) -> float:
        """Largest |v| [rad/s] or [m/s] of the current state; inf when it is not finite."""
        return max_speed(self.v)

    def stats(self) -> Mapping[str, int]:
        """Counters of the work done since the last :meth:`reset`."""
        return {}


def max_speed(v: np.ndarray) -> float:
    """Largest |v| [rad/s] (0 for none); inf when ``v`` is not finite."""
    return float(np.abs(v).max(initial=0.0)) if np.all(np.isfinite(v)) else np.inf


def on_stop(q: np.ndarray, bounds: tuple[tuple[int, float, float], ...]) -> bool:
    """Whether some ``q[i]`` (not NaN) is at or beyond its ``bounds``; plain Python: faster."""
    x = q.tolist()
    for i, lo, hi in bounds:
        xi = x[i]
        if xi >= hi or xi <= lo:
            return True
    return False

