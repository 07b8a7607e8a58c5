"""Friction feed-forward: any law plus ``fv v_d + fc tanh(v_d / vs)``, ``fv`` [N m s/rad],
``fc`` [N m], ``vs`` [rad/s] (docs/control.md#friction-compensation)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sfc_pin.control.laws import TrackingController
from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction

__all__ = ["FrictionCompensated"]


class FrictionCompensated(TrackingController):
    """``law`` plus the ``friction`` model's feed-forward; other attributes are the law's."""

    def __init__(self, law: TrackingController, friction: Friction) -> None:
        if friction.n != law.robot.nv:
            raise SettingsError(f"friction: expected {law.robot.nv} joints, got {friction.n}",
                                field="friction", value=friction.n)
        self.law = law
        self.friction = friction
        self._viscous = np.asarray(friction.viscous, dtype=float)
        self._coulomb = np.asarray(friction.coulomb, dtype=float)
        self._speed = float(friction.stribeck_velocity)

    def __getattr__(self, name: str) -> Any:
        if name in ("law", "friction") or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.law, name)

    def reset(self, dt: float) -> None:
        """Start a run sampled every ``dt`` [s] (the wrapped law's reset)."""
        self.law.reset(dt)

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """The wrapped law's outer-loop acceleration [rad/s^2]."""
        return self.law.feedback(e, de)

    def compensation(self, v_d: np.ndarray) -> np.ndarray:
        """The feed-forward [N m] or [N] at the desired velocity ``v_d`` [rad/s] or [m/s]."""
        v = np.asarray(v_d, dtype=float)
        return self._viscous * v + self._coulomb * np.tanh(v / self._speed)

    def torque(self, q: np.ndarray, v: np.ndarray, q_d: np.ndarray, v_d: np.ndarray,
               a_d: np.ndarray) -> np.ndarray:
        """The wrapped law's torque [N m] plus :meth:`compensation` of ``v_d`` [rad/s]."""
        tau = self.law.torque(q, v, q_d, v_d, a_d)  # a new array: added to in place
        tau += self.compensation(v_d)
        return tau
