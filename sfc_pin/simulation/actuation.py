"""How each sample's torque reaches the robot: late (jitter) or not at all (docs/simulation.md)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.simulation.plant import Plant
from sfc_pin.values import integer, is_number

__all__ = ["DRAW_BLOCK", "Actuator", "check_jitter"]

DRAW_BLOCK = 1024  #: Uniform numbers drawn at a time per stream (the same sequence).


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
    """Applies each sample's torque to the plant up to ``jitter`` [s] late (>= 0, below dt)
    or, with probability ``drop_rate`` in [0, 1), not at all (the torque before, zero at first,
    kept); ``seed`` (an integer >= 0) seeds both streams; :attr:`dropped` counts the misses."""

    def __init__(self, jitter: float = 0.0, drop_rate: float = 0.0, seed: int = 0) -> None:
        self.jitter = _checked("jitter [s]", "jitter", jitter, np.inf, "the sample period")
        self.drop_rate = _checked("drop rate", "drop_rate", drop_rate, 1.0, "1")
        self.seed = integer("seed", seed, low=0)
        self.dropped, self._dt, self._i = 0, 0.0, DRAW_BLOCK
        self._held = self._u = self._w = np.zeros(0)
        self._drops = self._delays = np.random.default_rng(0)

    def reset(self, nv: int, dt: float) -> None:
        """Start a run of ``nv`` joints, no torque yet, every ``dt`` [s] (> jitter, else error)."""
        check_jitter(self.jitter, dt)
        self._dt, self._held, self._i, self.dropped = float(dt), np.zeros(nv), DRAW_BLOCK, 0
        self._drops = np.random.default_rng((self.seed, 1))
        self._delays = np.random.default_rng((self.seed, 2))

    def advance(self, plant: Plant, tau: np.ndarray) -> None:
        """Advance ``plant`` one sample under ``tau`` [N m] (float64, size nv), late or missed as
        drawn; ``tau`` becomes the torque the sample ends with (the held one when missed)."""
        if self._i == DRAW_BLOCK:
            self._u, self._w = self._drops.random(DRAW_BLOCK), self._delays.random(DRAW_BLOCK)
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
