"""What the controller measures: ideal state, encoders with a filtered velocity, late.

A sensor sees the plant's joint positions [rad] or [m] once per control sample and returns
the measured joint positions and velocities [rad/s] or [m/s]. :class:`DelayedSensor` wraps
any sensor so that the controller sees its measurement a whole number of samples late.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass

import numpy as np

from sfc_pin.errors import SettingsError

__all__ = ["DEFAULT_VELOCITY_CUTOFF", "DelayedSensor", "EncoderSensor", "IdealSensor",
           "Sensor"]

#: Default cut-off of an encoder's velocity filter [Hz].
DEFAULT_VELOCITY_CUTOFF = 200.0


class Sensor(ABC):
    """A measurement model, stateful across the samples of one run."""

    @abstractmethod
    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Start a run at the given joint positions and velocities."""

    @abstractmethod
    def measure(self, positions: np.ndarray,
                velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Measured (positions, velocities) from the true ones."""

    @property
    def ideal(self) -> bool:
        """Whether the measurement is the true state."""
        return False


class IdealSensor(Sensor):
    """The true joint positions and velocities."""

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Nothing to reset."""

    def measure(self, positions: np.ndarray,
                velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The true (positions, velocities)."""
        return positions, velocities

    @property
    def ideal(self) -> bool:
        """True."""
        return True


@dataclass
class EncoderSensor(Sensor):
    """Quantised positions and a filtered backward-difference velocity.

    Args:
        counts_per_rev: Encoder counts per revolution, an integer >= 2; a prismatic joint's
            resolution is taken as ``2 pi / counts_per_rev`` [m] too.
        dt: Sample period [s].
        cutoff_hz: Cut-off of the first-order velocity filter [Hz]; None for no filter.
    """

    counts_per_rev: int
    dt: float
    cutoff_hz: float | None = DEFAULT_VELOCITY_CUTOFF

    def __post_init__(self) -> None:
        cpr = self.counts_per_rev
        if isinstance(cpr, bool) or not isinstance(cpr, (int, np.integer)) or cpr < 2:
            raise SettingsError(f"encoder counts per revolution: expected an integer >= 2, got "
                                f"{cpr!r}", field="encoder", value=cpr)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise SettingsError(f"dt: expected > 0 [s], got {self.dt}", field="dt",
                                value=self.dt)
        cut = self.cutoff_hz
        if cut is not None and (isinstance(cut, bool) or not (np.isfinite(cut) and cut > 0)):
            raise SettingsError(f"velocity cut-off: expected a finite number > 0 [Hz], got "
                                f"{cut!r}", field="velocity_cutoff", value=cut)
        self.resolution = 2.0 * np.pi / int(self.counts_per_rev)
        tau = 0.0 if self.cutoff_hz is None else 1.0 / (2.0 * np.pi * self.cutoff_hz)
        self._gain = self.dt / (tau + self.dt)
        self._last = np.zeros(0)
        self._vel = np.zeros(0)

    def quantise(self, positions: np.ndarray) -> np.ndarray:
        """Positions rounded to the encoder's resolution [rad]."""
        return np.round(positions / self.resolution) * self.resolution

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Start from the quantised positions, with the filter at the true velocity."""
        self._last = self.quantise(positions)
        self._vel = np.array(velocities, dtype=float)

    def measure(self, positions: np.ndarray,
                velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Quantised positions; velocity from their backward difference, filtered."""
        p = self.quantise(positions)
        raw = (p - self._last) / self.dt
        self._vel = self._vel + self._gain * (raw - self._vel)
        self._last = p
        return p, self._vel.copy()


class DelayedSensor(Sensor):
    """Another sensor's measurement, ``samples`` control samples late.

    Until ``samples`` measurements have been taken the controller sees the first one (the
    initial state as the inner sensor measured it). With ``samples = 0`` it is the inner
    sensor itself.

    Args:
        inner: The sensor whose measurements are delayed.
        samples: Delay in control samples, an integer >= 0.
    """

    def __init__(self, inner: Sensor, samples: int) -> None:
        if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or \
                samples < 0:
            raise SettingsError(f"delay: expected a whole number of samples >= 0, got "
                                f"{samples!r}", field="delay", value=samples)
        self.inner = inner
        self.samples = int(samples)
        self._queue: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.samples + 1)

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Reset the inner sensor and forget earlier measurements."""
        self.inner.reset(positions, velocities)
        self._queue.clear()

    def measure(self, positions: np.ndarray,
                velocities: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The inner sensor's measurement of ``samples`` samples ago (copies)."""
        p, v = self.inner.measure(positions, velocities)
        if self.samples == 0:
            return p, v
        self._queue.append((np.array(p, dtype=float), np.array(v, dtype=float)))
        return self._queue[0]

    @property
    def ideal(self) -> bool:
        """Whether no delay is added to an ideal sensor."""
        return self.samples == 0 and self.inner.ideal
