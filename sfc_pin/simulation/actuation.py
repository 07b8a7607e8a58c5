"""How each sample's torque reaches the robot: late, or not at all.

The simulator holds each sample's torque over its period (zero-order hold). A real torque
interface applies a command some time after its sample and now and then misses one; an
:class:`Actuator` passed to :func:`sfc_pin.simulation.simulator.simulate` does both:

- **jitter** ``S`` [s], ``0 <= S < dt``: the torque of sample k takes effect ``d_k`` after
  the sample, ``d_k`` uniform in ``[0, S]``; over ``[t_k, t_k + d_k)`` the plant integrates
  the torque applied before, over ``[t_k + d_k, t_k + dt)`` the new one;
- **drop rate** ``P``, ``0 <= P < 1``: sample k is missed with probability P, and the robot
  keeps the torque it applied before (zero before the first applied sample) over the whole
  period; the controller does not know.

Both are seeded and drawn independently, one number per sample whether it is used or not:
``numpy.random.default_rng((seed, 1))`` draws the uniform ``u_k`` of the drops (sample k is
missed when ``u_k < P``) and ``numpy.random.default_rng((seed, 2))`` the uniform ``w_k`` of
the delays (``d_k = S w_k``). So the missed samples do not depend on the jitter, nor the
delays on the drop rate.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.simulation.plant import Plant

__all__ = ["DRAW_BLOCK", "Actuator", "check_jitter"]

#: Uniform numbers drawn at a time per stream (the sequence is that of one draw per sample).
DRAW_BLOCK = 1024


def _checked(label: str, field: str, value: Any, upper: float, bound: str) -> float:
    """``value`` as a float in ``[0, upper)``, else SettingsError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) \
            or not 0.0 <= float(value) < upper:
        raise SettingsError(f"{label}: expected a number >= 0 and below {bound}, got "
                            f"{value!r}", field=field, value=value)
    return float(value)


def check_jitter(jitter: float, dt: float) -> None:
    """Refuse (SettingsError) a ``jitter`` [s] that is not below the sample period ``dt``
    [s]: a torque may be late, never a whole sample late."""
    if not jitter < dt:
        raise SettingsError(f"jitter [s]: expected below the sample period {dt:g} s, got "
                            f"{jitter:g} s", field="jitter", value=jitter)


class Actuator:
    """Applies each sample's torque to the plant, late by a random delay, or not at all.

    Args:
        jitter: Largest delay S [s] of a sample's torque, >= 0 and below the sample period
            (checked by :meth:`reset`).
        drop_rate: Probability P that a sample is missed, in [0, 1).
        seed: Seed of the two random streams (the module docstring), an integer >= 0.

    Attributes:
        dropped: Samples missed since the last :meth:`reset`.
    """

    def __init__(self, jitter: float = 0.0, drop_rate: float = 0.0, seed: int = 0) -> None:
        self.jitter = _checked("jitter [s]", "jitter", jitter, np.inf, "the sample period")
        self.drop_rate = _checked("drop rate", "drop_rate", drop_rate, 1.0, "1")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise SettingsError(f"seed: expected an integer >= 0, got {seed!r}", field="seed",
                                value=seed)
        self.seed = int(seed)
        self.dropped = 0
        self._dt = 0.0
        self._held = np.zeros(0)
        self._drops = self._delays = np.random.default_rng(0)
        self._u = self._w = np.zeros(0)
        self._i = DRAW_BLOCK

    def reset(self, nv: int, dt: float) -> None:
        """Start a run of ``nv`` joints sampled every ``dt`` [s]: no torque applied yet, the
        random streams from their seed.

        Raises:
            SettingsError: the jitter is not below ``dt``.
        """
        check_jitter(self.jitter, dt)
        self._dt = float(dt)
        self._held = np.zeros(nv)
        self._drops = np.random.default_rng((self.seed, 1))
        self._delays = np.random.default_rng((self.seed, 2))
        self._i = DRAW_BLOCK
        self.dropped = 0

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
