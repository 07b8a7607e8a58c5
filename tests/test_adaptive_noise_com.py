"""The adaptive laws' centre-of-mass estimate under a 12-bit encoder: the moments' noise rule
(its value from the encoder's step and the period), and closed loops with a payload whose
centre of mass is off its frame (docs/control.md#noise-rules)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfc_pin.control.adaptive import (
    DEFAULT_ADAPTATION_RATE,
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
    noise_gain_factor,
)
from sfc_pin.control.parameter_estimate import (
    DEFAULT_COM_RADIUS,
    INERTIA_RATE_FACTOR,
    MOMENT_NOISE_HALF,
    MOMENT_RATE_FACTOR,
    SFC_MOMENT_NOISE_HALF,
    SFC_NOISE_GAIN_POWER,
    SFC_NOISE_HALF_GAIN,
    inertia_gain,
    moment_gain,
    moment_noise_factor,
)
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.model.loading import load_robot
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.sensing import EncoderSensor

COM = (0.05, -0.03, 0.1)


def test_the_moments_factor_is_its_formula_from_the_step_and_the_period():
    """The backward difference without a filter leaves ``sigma_p = q / sqrt 12`` and
    ``sigma_v = q / (sqrt 6 dt)`` (two independent roundings over one period), so on n
    joints ``sigma_s^2 = sum_j q^2 / (6 dt^2) + Lambda_j^2 q^2 / 12``, and the moments' and
    the inertia's gains are the noiseless ones times the gain factor times
    ``max(1 / (1 + (sigma_s / 0.035)^2), 1 / 25)``; without noise exactly the noiseless
    ones. The Kalman estimator's noise at 4096 counts (the same formula with its
    ``sigma_p``, ``sigma_v``) lies above the floor, 1024 counts below it. sfc-adaptive's
    curve halves at 0.1 rad/s instead (its moments' columns run along the desired motion),
    on top of its own gain factor: at 4096 counts over 5 times ctc-adaptive's."""
    robot = load_robot("ur5")
    counts, dt = 4096, 1e-3
    noise = EncoderSensor(counts, dt, cutoff_hz=None, estimator="difference").noise
    q = 2.0 * math.pi / counts
    lam = np.full(robot.nv, 20.0)
    sigma = math.sqrt(sum(q**2 / (6.0 * dt**2) + x**2 * q**2 / 12.0 for x in lam))
    expected = max(1.0 / (1.0 + (sigma / 0.035) ** 2), 1.0 / 25.0)
    assert MOMENT_NOISE_HALF == 0.035 and MOMENT_RATE_FACTOR == 5.0
    assert moment_noise_factor(noise, lam) == pytest.approx(expected, rel=1e-12)
    assert moment_noise_factor(None, lam) == 1.0
    # 4096 counts at 1 ms through the unfiltered difference, 6 joints: sigma_s = 1.53 rad/s,
    # far beyond the floor's 0.17 rad/s
    assert 1.5 < sigma < 1.56 and expected == 1.0 / 25.0
    for counts, above in ((4096, True), (1024, False)):
        kalman = EncoderSensor(counts, dt).noise
        s2 = sum(kalman.velocity_std**2 + x**2 * kalman.position_std**2 for x in lam)
        curve = 1.0 / (1.0 + s2 / 0.035**2)
        assert (curve > 1.0 / 25.0) == above
        assert moment_noise_factor(kalman, lam) == pytest.approx(max(curve, 0.04), rel=1e-12)
    told = AdaptiveComputedTorqueController(robot, lam=20.0, kd=20.0, noise=noise,
                                            estimate_inertia=True)
    exact = AdaptiveComputedTorqueController(robot, lam=20.0, kd=20.0, estimate_inertia=True)
    frame, kd = told.frame, np.full(robot.nv, 20.0)
    factor = noise_gain_factor(noise, lam)
    moment = moment_gain(robot, frame, kd, MOMENT_RATE_FACTOR * DEFAULT_ADAPTATION_RATE)
    inertia = inertia_gain(robot, frame, kd, INERTIA_RATE_FACTOR * DEFAULT_ADAPTATION_RATE)
    np.testing.assert_allclose(told.gains[1:4], moment * factor * expected, rtol=1e-12)
    np.testing.assert_allclose(told.gains[4:10], inertia * factor * expected, rtol=1e-12)
    assert told.gains[0] == pytest.approx(exact.gains[0] * factor, rel=1e-12)
    assert np.all(exact.gains[1:4] == moment) and np.all(exact.gains[4:10] == inertia)
    # sfc-adaptive: the same curve halving at SFC_MOMENT_NOISE_HALF, its own gain factor
    bank = SectorialFuzzyBank([JointPartition(error=(0.05, 1.0), error_rate=(0.5, 3.0),
                                              output=(20.0, 50.0), name=j)
                               for j in robot.joint_names])
    kalman = EncoderSensor(4096, dt).noise
    sfc, sfc_exact = (AdaptiveSFCController(robot, bank, noise=x, estimate_inertia=True)
                      for x in (kalman, None))
    s2 = sum(kalman.velocity_std**2 + x**2 * kalman.position_std**2 for x in sfc.lam)
    curve = max(1.0 / (1.0 + s2 / 0.1**2), 1.0 / 25.0)
    assert SFC_MOMENT_NOISE_HALF == 0.1 and curve > 5 * moment_noise_factor(kalman, sfc.lam)
    gain = noise_gain_factor(kalman, sfc.lam, SFC_NOISE_HALF_GAIN, SFC_NOISE_GAIN_POWER)
    np.testing.assert_allclose(sfc.gains[1:10], sfc_exact.gains[1:10] * gain * curve,
                               rtol=1e-12)


def _offset_payload(robot: str, law: str, duration: float):
    """A run of ``law`` on ``robot`` with 3 kg at (5, -3, 10) cm in the tip frame, nothing
    told to the law, a 4096-count encoder (Kalman estimator), the centre of mass estimated."""
    imp = Imperfections(payload=3.0, payload_com=COM, encoder=4096)
    return execute(RunSpec(robot=RobotSpec(robot), controller=law, imperfections=imp,
                           duration=duration, estimate_com=True))


def _check_estimate(result, low: float, high: float, share: float = 1.0) -> None:
    """Every recorded mass within [0, the robot's mass] [kg] and centre of mass within the
    radius [m]; over the second half at least ``share`` of the masses within [low, high]."""
    ctrl = result.controller
    mass, com = ctrl.history, ctrl.com_history
    assert np.all(mass >= 0.0) and np.all(mass <= ctrl.mass_bounds[1])
    assert np.all(np.linalg.norm(com, axis=1) <= DEFAULT_COM_RADIUS * (1 + 1e-12))
    half = mass[mass.size // 2:]
    assert np.mean((half > low) & (half < high)) >= share


def test_the_ur5_holds_its_offset_payload_at_4096_counts():
    """UR5, sfc-adaptive, 4 s: ok, the worst joint's RMS error below 0.5 deg (measured
    0.088; 9.6 deg before the moments' rule, the mass estimate ending at 0 and the centre
    of mass at the 0.3 m bound), the mass 2.5 to 4.5 kg over the second half (measured 2.95
    to 3.39) and the centre of mass never beyond 0.6 of its bound (measured at most 15.2 cm
    from the frame's origin, the truth 12.2 cm)."""
    result = _offset_payload("ur5", "sfc-adaptive", 4.0)
    assert result.metrics.rms_error.max() < math.radians(0.5)
    _check_estimate(result, 2.5, 4.5)
    com = result.controller.com_history
    assert np.linalg.norm(com, axis=1).max() < 0.6 * DEFAULT_COM_RADIUS


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur5", "panda"])
@pytest.mark.parametrize("law", ["sfc-adaptive", "ctc-adaptive"])
def test_both_laws_hold_the_offset_payload_for_10_s(robot, law):
    """10 s, the default motion: the worst joint's RMS error below half the tolerance (2.5
    deg; measured sfc-adaptive 0.059 and 0.147 deg, ctc-adaptive 0.23 and 0.85 deg on the
    UR5 and the Panda; sfc-adaptive's Panda was degraded at 6.7 deg with its moments' noise
    factor halving at 0.035 rad/s, as ctc-adaptive's), the mass 2 to 4.5 kg at 95 % of the
    second half's samples (measured 100 %)."""
    result = _offset_payload(robot, law, 10.0)
    assert result.metrics.rms_error.max() < math.radians(2.5)
    _check_estimate(result, 2.0, 4.5, share=0.95)
