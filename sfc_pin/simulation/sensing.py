"""What the controller measures: ideal state, or encoders with a filtered velocity.

A sensor sees the plant's joint positions [rad] or [m] once per control sample and returns
the measured joint positions and velocities [rad/s] or [m/s].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from sfc_pin.errors import SettingsError

__all__ = [
    "EncoderSensor", "IdealSensor", "Sensor"
]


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
        counts_per_rev: Encoder counts per revolution; a prismatic joint's resolution is
            taken as ``2 pi / counts_per_rev`` [m] too.
        dt: Sample period [s].
        cutoff_hz: Cut-off of the first-order velocity filter [Hz]; None for no filter.
    """

    counts_per_rev: int
    dt: float
    cutoff_hz: float | None = 200.0

    def __post_init__(self) -> None:
        if not int(self.counts_per_rev) > 0:
            raise SettingsError(f"counts_per_rev: expected a positive integer, got "
                                f"{self.counts_per_rev}")
        if not self.dt > 0:
            raise SettingsError(f"dt: expected > 0 [s], got {self.dt}")
        if self.cutoff_hz is not None and not self.cutoff_hz > 0:
            raise SettingsError(f"cutoff_hz: expected > 0 [Hz] or None, got {self.cutoff_hz}")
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
