"""The reference ``sfc-adaptive`` tracks from a start error beyond the bank's innermost cell:
the desired motion with the start error faded out along a quintic, slow enough that its
acceleration keeps within the innermost cell's output (docs/control.md#start-blend).

Why: from such a start error the bank's outer cells and the payload still unknown ask for
torque the motors do not have, and the estimate, driven by an error the payload does not
cause, overshoots while the torque is clipped. Along the blend the error stays in the cell
where ``Phi`` is a PD and the estimate learns only the payload.
"""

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
    """The start error ``error`` (size nv, [rad] or [m], ``q_d(0) - q(0)`` in the tangent
    space) faded out over ``duration`` [s] (0: no blend): the reference is ``q_d - h(t / T)
    error`` with ``h`` the quintic from 1 to 0 whose first two derivatives vanish at both
    ends."""

    error: np.ndarray
    duration: float

    @classmethod
    def sized(cls, error: np.ndarray, cell_error: np.ndarray,
              cell_output: np.ndarray) -> StartBlend:
        """The blend of ``error`` [rad] whose acceleration ``|h''| |error_j|`` stays within
        each joint's ``cell_output`` [rad/s^2] (the innermost cell's output singleton), or no
        blend when every ``|error_j|`` is within ``cell_error`` [rad] (the innermost cell's
        error node)."""
        size = np.abs(error)
        if not np.any(size > cell_error):
            return cls(np.zeros_like(size), 0.0)
        duration = float(np.max(np.sqrt(QUINTIC_PEAK * size / cell_output)))
        return cls(np.array(error, dtype=float), duration)

    def offsets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(h, h', h'') error`` at time ``t`` [s] after the start ([rad], [rad/s],
        [rad/s^2]), to subtract from the desired motion; None once the blend is over."""
        if not t < self.duration:
            return None
        x, T = t / self.duration, self.duration
        h = 1.0 - x**3 * (10.0 - 15.0 * x + 6.0 * x**2)
        dh = -30.0 * x**2 * (1.0 - x) ** 2 / T
        ddh = -60.0 * x * (1.0 - x) * (1.0 - 2.0 * x) / T**2
        return h * self.error, dh * self.error, ddh * self.error
