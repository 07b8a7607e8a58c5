"""How each sample's torque reaches the robot: late (jitter), or not at all (drops).

Sample k's torque takes effect ``S w_k`` [s] after the sample (the torque before is held
until then), or with probability P it is missed (the torque before, zero at first, is kept);
``w_k`` and the drops' ``u_k`` come from ``default_rng((seed, 2))`` and ``((seed, 1))``, one
uniform number per sample each. See docs/simulation.md.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.simulation.plant import Plant
from sfc_pin.values import integer, is_number

__all__ = ["DRAW_BLOCK", "Actuator", "check_jitter"]

#: Uniform numbers drawn at a time per stream (the same sequence as one per sample).
DRAW_BLOCK = 1024


def _checked(label: str, field: str, value: Any, upper: float, bound: str) -> float:
    """``value`` as a float in ``[0, upper)``, else SettingsError naming ``field``."""
    if not is_number(value) or not 0.0 <= float(value) < upper:
        raise SettingsError(f"{label}: expected a number >= 0 and below {bound}, got "
                            f"{value!r}", field=field, value=value)
    return float(value)


def check_jitter(jitter: float, dt: float) -> None:
    """Refuse (SettingsError) a ``jitter`` [s] not below the sample period ``dt`` [s]."""
    if not jitter < dt:
        raise SettingsError(f"jitter [s]: expected below the sample period {dt:g} s, got "
                            f"{jitter:g} s", field="jitter", value=jitter)


class Actuator:
    """Applies each sample's torque to the plant, late by a random delay, or not at all.

    Args:
        jitter: Largest delay S [s] of a sample's torque, >= 0 and below the sample period.
        drop_rate: Probability P that a sample is missed, in [0, 1).
        seed: Seed of the two random streams, an integer >= 0.

    Attributes:
        dropped: Samples missed since the last :meth:`reset`.
    """

    def __init__(self, jitter: float = 0.0, drop_rate: float = 0.0, seed: int = 0) -> None:
        self.jitter = _checked("jitter [s]", "jitter", jitter, np.inf, "the sample period")
        self.drop_rate = _checked("drop rate", "drop_rate", drop_rate, 1.0, "1")
        self.seed = integer("seed", seed, low=0)
        self.dropped, self._dt, self._i = 0, 0.0, DRAW_BLOCK
        self._held = self._u = self._w = np.zeros(0)
        self._drops = self._delays = np.random.default_rng(0)

    def reset(self, nv: int, dt: float) -> None:
        """Start a run of ``nv`` joints sampled every ``dt`` [s], no torque applied yet, the
        streams from their seed; SettingsError when the jitter is not below ``dt``."""
        check_jitter(self.jitter, dt)
        self._dt, self._held, self._i, self.dropped = float(dt), np.zeros(nv), DRAW_BLOCK, 0
        self._drops = np.random.default_rng((self.seed, 1))
        self._delays = np.random.default_rng((self.seed, 2))

    def advance(self, plant: Plant, tau: np.ndarray) -> None:
        """Advance ``plant`` over one sample period under the sample's torque ``tau`` [N m]
        (float64, size nv), late or missed as drawn; ``tau`` is overwritten with the torque
        the sample ends with (the one held from before when the sample is missed)."""
        if self._i == DRAW_BLOCK:
            self._u = self._drops.random(DRAW_BLOCK)
            self._w = self._delays.random(DRAW_BLOCK)
            self._i = 0
        u, w = self._u[self._i], self._w[self._i]
        self._i += 1
        held, dt = self._held, self._dt
        if u < self.drop_rate:
            self.dropped += 1
            tau[:] = held
            plant.advance(tau, dt)
            return
        plant.advance_late(held, tau, self.jitter * w, dt)
        held[:] = tau
