"""What a sensor leaves in the state a law is given, as every sensor of
:mod:`sfc_pin.simulation.sensing` reports it: the adaptive laws size their dead zone and
gain from it."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["SensorNoise"]


@dataclass(frozen=True)
class SensorNoise:
    """What a sensor's quantisation alone leaves in its estimates, in steady state.

    Attributes:
        resolution: Quantisation step q [rad] (or [m]).
        dt: Sample period [s].
        position_std: Standard deviation of the position estimate's error [rad].
        velocity_std: Standard deviation of the velocity estimate's error [rad/s].
    """

    resolution: float
    dt: float
    position_std: float
    velocity_std: float
