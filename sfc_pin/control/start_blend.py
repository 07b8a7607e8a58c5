"""The reference ``sfc-adaptive`` tracks from a start error beyond the bank's innermost cell:
the desired motion with the start error faded out along a quintic (why and how:
docs/control.md#start-blend)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["QUINTIC_PEAK", "StartBlend"]

#: The largest ``|h''(x)|`` of ``h(x) = 1 - 10 x^3 + 15 x^4 - 6 x^5`` on [0, 1]:
#: ``10 sqrt(3) / 3`` at ``x = (3 -+ sqrt(3)) / 6``.
QUINTIC_PEAK = 10.0 * math.sqrt(3.0) / 3.0


@dataclass(frozen=True)
class StartBlend:
    """The start error ``error`` (size nv, [rad] or [m], ``q_d(0) - q(0)``) faded out over
    ``duration`` [s] (0: no blend): the reference is ``q_d - h(t / T) error``."""

    error: np.ndarray
    duration: float

    @classmethod
    def sized(cls, error: np.ndarray, cell_error: np.ndarray,
              cell_output: np.ndarray) -> StartBlend:
        """The blend of ``error`` [rad] whose acceleration keeps within ``cell_output``
        [rad/s^2]; none when every ``|error_j|`` is within ``cell_error`` [rad]."""
        size = np.abs(error)
        if not np.any(size > cell_error):
            return cls(np.zeros_like(size), 0.0)
        duration = float(np.max(np.sqrt(QUINTIC_PEAK * size / cell_output)))
        return cls(np.array(error, dtype=float), duration)

    def offsets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(h, h', h'') error`` [rad], [rad/s], [rad/s^2] at ``t`` [s]; None once it is over."""
        if not t < self.duration:
            return None
        x, T = t / self.duration, self.duration
        h = 1.0 - x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
        dh = -30.0 * x**2 * (1.0 - x) ** 2 / T
        ddh = -60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T**2
        return h * self.error, dh * self.error, ddh * self.error
