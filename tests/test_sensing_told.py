"""The observer, the Kalman estimator told the commanded torque through the robot's model,
against references that do not come from it: the steady-state error the rounding alone
leaves in a filter of its gain (a discrete Lyapunov equation solved here), the Kalman filter
on the same samples, the torques the simulator records, and the saturation it spares."""

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import sfc_pin
from sfc_pin.errors import SettingsError
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.sensing import KALMAN_JERK_DENSITY, DelayedSensor, EncoderSensor
from sfc_pin.simulation.simulator import SimulationSettings, simulate

DT, CPR = 1e-3, 4096
Q = 2.0 * np.pi / CPR


def _rounding_only_velocity_std(resolution: float, dt: float) -> float:
    """The velocity error's standard deviation [rad/s] that white rounding noise (variance
    q^2/12) alone leaves in the steady-state Kalman filter of a triple integrator driven by
    white jerk KALMAN_JERK_DENSITY: its gain from the Riccati equation, then the error's
    covariance from ``P = A P A' + K r K'``, ``A = (I - K H) F``."""
    f = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    w = KALMAN_JERK_DENSITY * np.array([[dt**5 / 20, dt**4 / 8, dt**3 / 6],
                                        [dt**4 / 8, dt**3 / 3, dt**2 / 2],
                                        [dt**3 / 6, dt**2 / 2, dt]])
    h, r = np.array([[1.0, 0.0, 0.0]]), resolution**2 / 12.0
    predicted = scipy.linalg.solve_discrete_are(f.T, h.T, w, np.array([[r]]))
    k = predicted @ h.T / (predicted[0, 0] + r)
    a = (np.eye(3) - k @ h) @ f
    p = scipy.linalg.solve_discrete_lyapunov(a, r * (k @ k.T), method="bilinear")
    return float(np.sqrt(p[1, 1]))


def _forced_motion(arm: sfc_pin.Robot, seconds: float = 4.0):
    """The paper's arm without friction tracking 1 rad at 0.5 Hz on each joint (up to two
    counts per sample at 4096 CPR) by computed torque, plus a torque that switches every 20 ms
    between +-(40, 5) N m (a jerky motion): times [s], positions [rad], velocities [rad/s]
    and the torques [N m] applied after each sample."""
    plant = PinocchioPlant(arm, None)
    plant.reset(np.zeros(2), np.full(2, np.pi))
    rng = np.random.default_rng(3)
    data = arm.model.createData()
    rows, push = [], np.zeros(2)
    for k in range(round(seconds / DT)):
        q, v = plant.q.copy(), plant.v.copy()
        w, t = np.pi, k * DT
        a = -w * w * np.sin(w * t) + 400.0 * (np.sin(w * t) - q) + 40.0 * (w * np.cos(w * t) - v)
        if k % 20 == 0:
            push = rng.choice([-1.0, 1.0], 2) * (40.0, 5.0)
        tau = pin.rnea(arm.model, data, q, v, a) + push
        rows.append((q, v, tau))
        plant.advance(tau, DT)
    q, v, tau = (np.array(x) for x in zip(*rows, strict=True))
    return np.arange(len(rows)) * DT, q, v, tau


def _estimates(sensor, q, v, tau):
    """The sensor's velocity estimates along the motion, told each torque after its sample."""
    sensor.reset(q[0], v[0])
    out = []
    for k in range(1, len(q)):
        out.append(sensor.measure(q[k], v[k])[1])
        sensor.command(tau[k])
    return np.array(out)


def test_the_observer_errs_as_the_rounding_alone(arm):
    """With the exact model, the observer's velocity error is what the rounding alone
    leaves (within 25 % on each joint), while the Kalman filter on the same samples errs
    at least 1.5 times as much: the torque's jumps are the jerk it cannot follow."""
    t, q, v, tau = _forced_motion(arm)
    told = _estimates(EncoderSensor(CPR, DT, estimator="observer", robot=arm), q, v, tau)
    kinematic = _estimates(EncoderSensor(CPR, DT, estimator="kalman", robot=arm), q, v, tau)
    settled = t[1:] > 0.5
    rms_told = np.sqrt(np.mean((told - v[1:])[settled] ** 2, axis=0))  # per joint
    rms_kinematic = np.sqrt(np.mean((kinematic - v[1:])[settled] ** 2, axis=0))
    bound = _rounding_only_velocity_std(Q, DT)
    assert rms_told == pytest.approx(np.full(2, bound), rel=0.25)  # measured +7 %, -2 %
    assert np.all(rms_kinematic > 1.5 * rms_told)  # measured 1.8 and 5.7 times
    # the observer reports the Kalman filter's noise (its tuning is the same)
    assert EncoderSensor(CPR, DT, estimator="observer", robot=arm).noise == \
        EncoderSensor(CPR, DT).noise


def test_only_the_observer_takes_the_torque(arm):
    """The Kalman filter ignores the torque, given a robot or not: their estimates are equal,
    and the observer's differ; without an estimator named the sensor is the observer given a
    robot and the Kalman filter without one; the observer without a robot is refused when a
    run starts."""
    _, q, v, tau = _forced_motion(arm, 0.5)
    untold = _estimates(EncoderSensor(CPR, DT), q, v, tau)
    kalman = _estimates(EncoderSensor(CPR, DT, estimator="kalman", robot=arm), q, v, tau)
    told = _estimates(EncoderSensor(CPR, DT, estimator="observer", robot=arm), q, v, tau)
    assert np.array_equal(untold, kalman)
    assert not np.allclose(told, untold, atol=1e-3)
    assert np.array_equal(_estimates(EncoderSensor(CPR, DT, robot=arm), q, v, tau), told)
    assert EncoderSensor(CPR, DT).estimator == "kalman"
    alone = EncoderSensor(CPR, DT, estimator="observer")
    assert alone.noise == EncoderSensor(CPR, DT).noise  # its noise needs no model
    with pytest.raises(SettingsError, match="needs the robot's model"):
        alone.reset(q[0], v[0])


class _Recording(EncoderSensor):
    """An encoder that keeps each torque it is told."""

    def reset(self, positions, velocities):
        super().reset(positions, velocities)
        self.told = []

    def command(self, torque):
        self.told.append(np.array(torque))
        super().command(torque)


@pytest.mark.parametrize("delay", [0, 2])
def test_the_simulator_tells_the_sensor_the_clipped_torque(arm, delay):
    """Each sample's torque the sensor is told is the clipped one the plant was given (the
    run saturates: the clipped differ from the asked), through a delay too."""
    inner = _Recording(CPR, DT, estimator="observer", robot=arm)
    sensor = inner if delay == 0 else DelayedSensor(inner, delay)
    law = sfc_pin.ComputedTorqueController(arm, kp=2500.0, kv=100.0)  # stiff: it saturates
    res = simulate(PinocchioPlant(arm, None), law, paper_trajectory(),
                   SimulationSettings(duration=0.5), sensor=sensor, q0=np.array([0.5, -0.5]))
    told = np.array(inner.told)
    assert told.shape == res.tau.shape
    assert np.array_equal(told, res.tau)
    assert not np.array_equal(res.tau, res.tau_cmd)


@pytest.mark.slow
def test_the_observer_spares_the_start_s_saturation():
    """The UR5 carrying 5 kg at tool0 it is not told, ctc-adaptive, a 1024-count encoder,
    10 s: through the observer at most 1 % of the samples saturate (measured 0.77 %), fewer
    than through the Kalman filter (1.22 %, mostly in the first second), and the run is ok."""
    def run(estimator):
        return execute(RunSpec(robot=RobotSpec("ur5"), controller="ctc-adaptive",
                               imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                                           encoder=1024,
                                                           velocity_estimator=estimator)))
    observer, kalman = run("observer"), run("kalman")
    assert observer.judgement.verdict.value == "ok"
    assert observer.metrics.saturated_any <= 0.01
    assert observer.metrics.saturated_any < kalman.metrics.saturated_any
