"""What the controller measures, once per control sample: the true joint positions [rad] or
[m] and velocities [rad/s] or [m/s], an encoder's estimate of them, or either late."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from sfc_pin.control.noise import SensorNoise
from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.values import integer, number

__all__ = ["DEFAULT_VELOCITY_CUTOFF", "DEFAULT_VELOCITY_ESTIMATOR", "KALMAN_JERK_DENSITY",
           "VELOCITY_ESTIMATORS", "DelayedSensor", "EncoderSensor", "IdealSensor", "Sensor",
           "check_delay", "check_velocity_estimator", "kalman_bandwidth",
           "velocity_estimator_names"]

DEFAULT_VELOCITY_CUTOFF = 200.0  #: Default cut-off of the difference's velocity filter [Hz].
#: The encoder's estimators (Kalman per joint; the same filter told the robot model's response
#: to the commanded torque; filtered backward difference); a run's default.
VELOCITY_ESTIMATORS = ("kalman", "observer", "difference")
DEFAULT_VELOCITY_ESTIMATOR = "observer"
KALMAN_JERK_DENSITY = 1.25e4  #: The Kalman estimator's white-jerk density [rad^2/s^5].
_Measurement = tuple[np.ndarray, np.ndarray]  # (positions [rad], velocities [rad/s])


class Sensor(ABC):
    """A measurement model, stateful across the samples of one run."""

    ideal = False  #: Whether the measurement is the true state.

    @abstractmethod
    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Start a run at the given joint positions [rad] and velocities [rad/s]."""

    @abstractmethod
    def measure(self, positions: np.ndarray, velocities: np.ndarray) -> _Measurement:
        """Measured (positions, velocities) from the true ones."""

    def command(self, torque: np.ndarray) -> None:
        """The torque [N m] or [N] commanded after this sample's measurement (unused here)."""
        del torque  # only a sensor that predicts the motion takes it

    @property
    def noise(self) -> SensorNoise | None:
        """The error the measurement's resolution leaves in it (None: exact)."""
        return None


class IdealSensor(Sensor):
    """The true joint positions and velocities."""

    ideal = True

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Nothing to reset."""

    def measure(self, positions: np.ndarray, velocities: np.ndarray) -> _Measurement:
        return positions, velocities


def velocity_estimator_names() -> tuple[str, ...]:
    """The names ``EncoderSensor(estimator=...)`` accepts (:data:`VELOCITY_ESTIMATORS`)."""
    return VELOCITY_ESTIMATORS


def kalman_bandwidth(resolution: float, dt: float) -> float:
    """The Kalman estimator's bandwidth ``(S_j / r)^(1/6)`` [rad/s], ``S_j`` KALMAN_JERK_DENSITY,
    ``r = resolution^2 dt / 12`` [rad^2 s], for a ``resolution`` [rad] sampled every ``dt`` [s]."""
    return float((KALMAN_JERK_DENSITY / (resolution**2 * dt / 12.0)) ** (1.0 / 6.0))


def _kalman(resolution: float, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(transition F, steady-state gain K, filtered covariance P) of the per-joint Kalman filter
    on (position [rad], velocity [rad/s], acceleration [rad/s^2]), positions' variance q^2/12."""
    f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    q = KALMAN_JERK_DENSITY * np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6],
                                        [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                                        [dt**3 / 6, dt**2 / 2, dt]])
    h, r = np.array([[1.0, 0.0, 0.0]]), np.array([[resolution**2 / 12.0]])
    predicted = scipy.linalg.solve_discrete_are(f.T, h.T, q, r)
    gain = predicted @ h.T / float((h @ predicted @ h.T + r)[0, 0])
    return f, gain[:, 0], (np.eye(3) - gain @ h) @ predicted


@dataclass
class EncoderSensor(Sensor):
    """An encoder's positions and an estimator's velocities (docs/method.md#imperfections).
    The "observer" is the Kalman filter whose acceleration is ``robot``'s forward dynamics of
    the commanded torque (:meth:`command`) plus its third state, the acceleration the model
    does not explain; the "kalman" filter's third state is the whole acceleration."""

    counts_per_rev: int  # an integer >= 2: positions rounded to q = 2 pi / it [rad] or [m]
    dt: float  # sample period [s]
    cutoff_hz: float | None = DEFAULT_VELOCITY_CUTOFF  # the difference's filter [Hz] (None: none)
    #: "kalman", "observer" or "difference" (None: the observer given a robot, else kalman).
    estimator: str | None = None
    robot: Robot | None = None  # the observer's model of the commanded torque (others: unused)

    def __post_init__(self) -> None:
        integer("encoder counts per revolution", self.counts_per_rev, low=2, field="encoder")
        number("dt", self.dt, low=0, above=True, unit="[s]")
        if self.cutoff_hz is not None:
            number("velocity cut-off", self.cutoff_hz, low=0, above=True, unit="[Hz]",
                   field="velocity_cutoff")
        if self.estimator is None:
            self.estimator = DEFAULT_VELOCITY_ESTIMATOR if self.robot is not None else "kalman"
        check_velocity_estimator(self.estimator)
        self.resolution = 2.0 * np.pi / int(self.counts_per_rev)
        tau = 0.0 if self.cutoff_hz is None else 1.0 / (2.0 * np.pi * self.cutoff_hz)
        self._gain = self.dt / (tau + self.dt)
        self._kalman = self.estimator != "difference"
        if self._kalman:
            self._f, self._k, self._covariance = _kalman(self.resolution, self.dt)
        #: The model the commanded torque goes through (None: not the observer).
        self._model = self.robot if self.estimator == "observer" else None
        if self._model is not None:
            self._data = self._model.model.createData()
        self._last = self._vel = self._input = np.zeros(0)
        self._state = np.zeros((3, 0))

    def quantise(self, positions: np.ndarray) -> np.ndarray:
        """Positions rounded to the encoder's resolution [rad]."""
        return np.round(positions / self.resolution) * self.resolution

    @property
    def noise(self) -> SensorNoise:
        """Quantisation error [rad], [rad/s], [rad^2/s]: the Kalman covariance's or, g the gain,
        ``sigma = q / sqrt 12``, ``sigma (g / dt) sqrt(2 / (2 - g))`` and ``g sigma^2 / dt``."""
        q, dt = self.resolution, self.dt
        if self._kalman:
            p = self._covariance
            return SensorNoise(q, dt, float(np.sqrt(p[0, 0])), float(np.sqrt(p[1, 1])),
                               float(p[0, 1]))
        g, sigma = self._gain, q / np.sqrt(12.0)
        return SensorNoise(q, dt, float(sigma), float(sigma * g / dt * np.sqrt(2.0 / (2.0 - g))),
                           float(g * sigma**2 / dt))

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Start at the quantised positions [rad], true velocities [rad/s], zero acceleration;
        SettingsError for the observer without a robot (its noise alone needs none)."""
        if self.estimator == "observer" and self._model is None:
            raise SettingsError("velocity estimator 'observer': it needs the robot's model "
                                "(robot=...)", field="velocity_estimator", value=self.estimator)
        self._last = self.quantise(positions)
        self._vel = np.array(velocities, dtype=float)
        self._state = np.stack([self._last, self._vel, np.zeros_like(self._vel)])
        self._input = np.zeros_like(self._vel)  # the model's acceleration [rad/s^2]

    def command(self, torque: np.ndarray) -> None:
        """Take the ``torque`` [N m] commanded after the last measurement: the model's forward
        dynamics at the estimate is the next prediction's acceleration [rad/s^2]."""
        robot = self._model
        if robot is None:
            return
        x = self._state
        q = x[0] if robot.nq == robot.nv else robot.configuration(x[0])
        self._input = pin.aba(robot.model, self._data, q, x[1], torque)

    def measure(self, positions: np.ndarray, velocities: np.ndarray) -> _Measurement:
        """The estimated positions [rad] and velocities [rad/s] (new arrays)."""
        p = self.quantise(positions)
        if self._kalman:
            self._state = x = self._f @ self._state
            if self._model is not None:
                x[0] += 0.5 * self.dt * self.dt * self._input
                x[1] += self.dt * self._input
            x += self._k[:, None] * (p - x[0])
            return x[0].copy(), x[1].copy()
        raw = (p - self._last) / self.dt
        self._vel = self._vel + self._gain * (raw - self._vel)
        self._last = p
        return p, self._vel.copy()


def check_velocity_estimator(name: object) -> str:
    """``name`` if one of :data:`VELOCITY_ESTIMATORS`, else a SettingsError listing them."""
    if not isinstance(name, str) or name not in VELOCITY_ESTIMATORS:
        raise SettingsError(f"velocity estimator {name!r} unknown; estimators are: "
                            f"{', '.join(VELOCITY_ESTIMATORS)}", field="velocity_estimator",
                            value=name)
    return name


def check_delay(samples: object) -> int:
    """``samples`` as an int, refused (SettingsError) unless a whole number >= 0."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 0:
        raise SettingsError(f"delay: expected a whole number of samples >= 0, got "
                            f"{samples!r}", field="delay", value=samples)
    return int(samples)


class DelayedSensor(Sensor):
    """The ``inner`` sensor's measurement ``samples`` (>= 0) samples late (the first until then)."""

    def __init__(self, inner: Sensor, samples: int) -> None:
        self.inner, self.samples = inner, check_delay(samples)
        self.ideal = self.samples == 0 and inner.ideal
        self._queue: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.samples + 1)

    def reset(self, positions: np.ndarray, velocities: np.ndarray) -> None:
        """Reset the inner sensor and forget earlier measurements."""
        self.inner.reset(positions, velocities)
        self._queue.clear()

    def measure(self, positions: np.ndarray, velocities: np.ndarray) -> _Measurement:
        """The inner sensor's measurement of ``samples`` samples ago (copies)."""
        p, v = self.inner.measure(positions, velocities)
        if self.samples == 0:
            return p, v
        self._queue.append((np.array(p, dtype=float), np.array(v, dtype=float)))
        return self._queue[0]

    def command(self, torque: np.ndarray) -> None:
        """Pass the commanded ``torque`` [N m] on to the inner sensor, which measures now."""
        self.inner.command(torque)

    @property
    def noise(self) -> SensorNoise | None:
        """The inner sensor's noise (the delay adds none)."""
        return self.inner.noise
