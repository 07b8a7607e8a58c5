"""What a sensor leaves in the state a law is given (:mod:`sfc_pin.simulation.sensing`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SensorNoise"]


@dataclass(frozen=True)
class SensorNoise:
    """What a sensor's quantisation alone leaves in its estimates in steady state: its step
    ``resolution`` [rad] (or [m]), sample period ``dt`` [s], the standard deviations
    ``position_std`` [rad] and ``velocity_std`` [rad/s] of the estimates' errors and their
    covariance ``cross_covariance`` [rad^2/s]."""

    resolution: float
    dt: float
    position_std: float
    velocity_std: float
    cross_covariance: float = 0.0
