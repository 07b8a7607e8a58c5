"""The encoder's state estimators against references that do not come from them: the
Kalman-Bucy filter's closed-form covariance, the quantisation step, a known motion."""

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.simulation.sensing import (
    KALMAN_JERK_DENSITY,
    DelayedSensor,
    EncoderSensor,
    kalman_bandwidth,
)

DT, CPR = 1e-3, 4096
Q = 2.0 * np.pi / CPR


def _track(sensor: EncoderSensor, t: np.ndarray, p: np.ndarray, v: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """The sensor's (position, velocity) estimates along the sampled motion (one joint)."""
    sensor.reset(p[:1], v[:1])
    out = [sensor.measure(p[k:k + 1], v[k:k + 1]) for k in range(1, t.size)]
    return (np.array([x[0][0] for x in out]), np.array([x[1][0] for x in out]))


def _sinusoid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """1 rad at 0.5 Hz, 6 s sampled at 1 ms: up to 2 counts per sample at 4096 CPR."""
    t = np.arange(6001) * DT
    w = np.pi
    return t, np.sin(w * t), w * np.cos(w * t)


def _continuous_covariance(resolution: float, dt: float) -> tuple[float, float]:
    """Steady-state (position [rad^2], velocity [rad^2/s^2]) variances of the Kalman-Bucy
    filter of a triple integrator driven by white jerk S_j and measured with white noise
    of density r = q^2 dt / 12: 2 r w and 3 r w^3, w = (S_j / r)^(1/6)."""
    r = resolution**2 * dt / 12.0
    w = (KALMAN_JERK_DENSITY / r) ** (1.0 / 6.0)
    return 2.0 * r * w, 3.0 * r * w**3


def test_kalman_bandwidth_follows_the_resolution_and_the_sample_period():
    """omega_c = (12 S_j / (q^2 dt))^(1/6): four times coarser is 4^(1/3) times slower."""
    w = kalman_bandwidth(Q, DT)
    assert w == pytest.approx((12.0 * KALMAN_JERK_DENSITY / (Q * Q * DT)) ** (1 / 6))
    assert kalman_bandwidth(4 * Q, DT) == pytest.approx(w / 4 ** (1 / 3))
    assert 150.0 < w < 250.0  # well above the laws' velocity loops (kd + lam = 60 1/s)


def test_kalman_noise_is_the_kalman_bucy_covariance():
    """The discrete filter's steady-state error variances tend to the continuous-time
    closed form (2 r w, 3 r w^3) as the sample period shrinks against 1 / w."""
    for dt in (1e-3, 1e-4):
        noise = EncoderSensor(CPR, dt).noise
        pos, vel = _continuous_covariance(Q, dt)
        tol = 0.25 if dt == 1e-3 else 0.05
        assert noise.position_std == pytest.approx(np.sqrt(pos), rel=tol)
        assert noise.velocity_std == pytest.approx(np.sqrt(vel), rel=tol)
        assert noise.resolution == Q and noise.dt == dt


def test_kalman_velocity_error_on_a_sinusoid_is_within_its_bound():
    """On a 0.5 Hz sinusoid quantised at 4096 CPR the Kalman velocity's RMS error is below
    the Kalman-Bucy bound sqrt(3 r w^3) (the lag on so slow a motion, of order A w^4 / wc^3,
    is 1e-4 rad/s) and below a third of the filtered difference's on the same samples."""
    t, p, v = _sinusoid()
    _, vk = _track(EncoderSensor(CPR, DT), t, p, v)
    _, vd = _track(EncoderSensor(CPR, DT, estimator="difference"), t, p, v)
    settled = t[1:] > 1.0
    rms_k = np.sqrt(np.mean((vk - v[1:])[settled] ** 2))
    rms_d = np.sqrt(np.mean((vd - v[1:])[settled] ** 2))
    _, bound = _continuous_covariance(Q, DT)
    assert rms_k < np.sqrt(bound)
    assert rms_k < rms_d / 3.0
    # the difference's error is what its own noise formula says (white quantisation error)
    assert rms_d == pytest.approx(EncoderSensor(CPR, DT, estimator="difference").noise
                                  .velocity_std, rel=0.2)


@pytest.mark.parametrize("counts", [4096, 1024])
@pytest.mark.parametrize("estimator, cutoff", [("kalman", 200.0), ("difference", 200.0),
                                               ("difference", None)])
def test_the_errors_covariance_on_a_sinusoid_is_the_noises(counts, estimator, cutoff):
    """On the 0.5 Hz sinusoid the position and velocity estimates' errors covary as the
    sensor's noise says (``cross_covariance`` [rad^2/s]: the Kalman covariance's, or
    ``g q^2 / (12 dt)`` for the filtered difference), within 30 % (measured 3 to 22 %)."""
    t, p, v = _sinusoid()
    sensor = EncoderSensor(counts, DT, cutoff_hz=cutoff, estimator=estimator)
    pe, ve = _track(sensor, t, p, v)
    settled = t[1:] > 1.0
    measured = np.mean(((pe - p[1:]) * (ve - v[1:]))[settled])
    assert sensor.noise.cross_covariance > 0
    assert measured == pytest.approx(sensor.noise.cross_covariance, rel=0.3)


def test_kalman_position_stays_within_the_quantisation_step():
    """The filtered position is never a whole count off, and its RMS error is below the
    rounding's q / sqrt 12."""
    t, p, v = _sinusoid()
    pk, _ = _track(EncoderSensor(CPR, DT), t, p, v)
    err = (pk - p[1:])[t[1:] > 1.0]
    assert np.max(np.abs(err)) < Q
    assert np.sqrt(np.mean(err**2)) < Q / np.sqrt(12.0)


def test_kalman_is_unbiased_on_a_ramp():
    """At a constant 0.37 rad/s (0.24 counts per sample) the mean velocity error over 4 s
    is below 0.1 % of the speed; the filtered difference's too (both follow a ramp)."""
    t = np.arange(6001) * DT
    speed = 0.37
    p, v = 0.1 + speed * t, np.full(t.size, speed)
    for estimator in ("kalman", "difference"):
        _, ve = _track(EncoderSensor(CPR, DT, estimator=estimator), t, p, v)
        assert abs(np.mean((ve - speed)[t[1:] > 2.0])) < 1e-3 * speed


def test_difference_keeps_its_cutoff_and_the_delay_passes_the_noise():
    """The difference's noise grows with its cut-off; a delayed sensor reports the inner
    sensor's noise."""
    low = EncoderSensor(CPR, DT, cutoff_hz=50.0, estimator="difference").noise
    high = EncoderSensor(CPR, DT, cutoff_hz=200.0, estimator="difference").noise
    assert low.velocity_std < high.velocity_std
    inner = EncoderSensor(CPR, DT)
    assert DelayedSensor(inner, 2).noise == inner.noise


def test_unknown_estimator_is_refused():
    """A name that is no estimator is refused with the valid ones listed."""
    with pytest.raises(SettingsError, match="estimators are: kalman, observer, difference"):
        EncoderSensor(CPR, DT, estimator="luenberger")
