"""The mass update under an encoder: ``a = a_d + Phi(e, e')`` and ``s = e' + Lambda e`` take
the same estimates' noise, so an update along ``Y(a)`` gains a mean that drove the mass up
(on a robot without a payload, to a loop the phantom mass made unstable). Under noise the
update takes the mass's column along the desired acceleration; the torque still applies the
feedback through the estimated mass (docs/control.md#noise-rules)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfc_pin.control.adaptive import (
    DEFAULT_SFC_ADAPTATION_RATE,
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
)
from sfc_pin.control.design import default_motion
from sfc_pin.control.parameter_estimate import START_GAIN_FACTOR, START_GAIN_TIME
from sfc_pin.errors import SettingsError
from sfc_pin.model.loading import load_robot
from sfc_pin.model.mismatch import with_payload
from sfc_pin.model.trajectory import default_start
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.sensing import EncoderSensor


def _step_with_extra_feedback(law, extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of ``law`` 5 mrad behind a desired rest at the UR5's start, its feedback
    acceleration raised by ``extra`` [rad/s^2]: (torque [N m], the estimate after it); the
    torque within the limits, so the update was not skipped."""
    robot = law.robot
    q = robot.configuration(default_start(robot))
    zero = np.zeros(robot.nv)
    outer = law._outer
    law._outer = lambda e, v, v_d, a_d: outer(e, v, v_d, a_d) + extra
    law.reset(1e-3)
    tau = law.torque(q, zero, q + 0.005, zero, zero)
    assert law.saturated_samples == 0
    return tau, law._theta.copy()


@pytest.mark.parametrize("counts", [4096, 1024, None])
def test_the_update_leaves_the_feedback_out_under_noise_and_the_torque_keeps_it(counts):
    """With 2 kg estimated at tool0 and the feedback acceleration raised by 0.3 rad/s^2 on
    every joint: the torque grows by that acceleration through the nominal model plus 2 kg at
    the frame (``M(q) + 2 M1(q)``, the unit payload's ``M1`` from the robot carrying 1 kg);
    under an encoder the estimate after the step is the same bit for bit, with exact sensing
    (``counts`` None) the update takes it and the mass differs."""
    robot = load_robot("ur5", geometry=False)
    noise = None if counts is None else EncoderSensor(counts, 1e-3).noise
    bank = default_motion(robot, 10.0, noise=noise).design.bank
    extra = np.full(robot.nv, 0.3)
    runs = [_step_with_extra_feedback(AdaptiveSFCController(
        robot, bank, frame="tool0", noise=noise, initial_mass=2.0, estimate_friction=False,
        blend_start=False),
        x) for x in (np.zeros(robot.nv), extra)]
    q = robot.configuration(default_start(robot))
    m1 = with_payload(robot, 1.0, "tool0").mass_matrix(q) - robot.mass_matrix(q)
    np.testing.assert_allclose(runs[1][0] - runs[0][0], (robot.mass_matrix(q) + 2.0 * m1) @ extra,
                               rtol=1e-9, atol=1e-9)
    assert runs[0][1][0] != 2.0  # the step updated the mass
    if counts is None:
        assert runs[1][1][0] != runs[0][1][0]
    else:
        assert np.array_equal(runs[1][1], runs[0][1])


def test_no_payload_leaves_the_papers_arm_held_under_a_12_bit_encoder():
    """The paper's arm carrying nothing, sfc-adaptive, 4096 counts (the default estimator),
    10 s: ok, at most 1 % of samples saturated, the mass's second-half mean below 0.1 kg
    (measured 0.011 kg, none saturated; with the update along ``Y(a)`` and its noise bias
    removed by the open-loop model, through the Kalman filter, the estimate sat at its 1.2 kg
    bound, 55 % of samples saturated, degraded)."""
    outcome = execute(RunSpec(robot=RobotSpec("cicese_arm2"), controller="sfc-adaptive",
                              imperfections=Imperfections(encoder=4096)))
    mass = outcome.payload_estimate
    assert mass is not None
    assert outcome.judgement.verdict.value == "ok" and outcome.metrics.saturated_any <= 0.01
    assert np.mean(mass[mass.size // 2:]) < 0.1


@pytest.mark.slow
@pytest.mark.parametrize("robot", ["ur10", "kinova"])
def test_robots_without_a_payload_hold_under_a_12_bit_encoder(robot):
    """The UR10 and the Kinova carrying nothing, sfc-adaptive, 4096 counts, 10 s: ok, the
    mass's second-half mean below 0.1 kg (measured 0.0033 and 0.0059 kg; before, through the
    Kalman filter, lost at 245 and 166 deg, the estimate at 7.7 and 4.3 kg)."""
    outcome = execute(RunSpec(robot=RobotSpec(robot), controller="sfc-adaptive",
                              imperfections=Imperfections(encoder=4096)))
    mass = outcome.payload_estimate
    assert mass is not None
    assert outcome.judgement.verdict.value == "ok"
    assert np.mean(mass[mass.size // 2:]) < 0.1


def _carried(robot: str, law: str) -> RunSpec:
    """``robot`` carrying 5 kg at tool0 the law is not told, through a 4096-count encoder."""
    return RunSpec(robot=RobotSpec(robot), controller=law,
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                               encoder=4096))


@pytest.mark.slow
def test_the_ur5s_mass_estimate_is_within_5_percent_at_4096_counts():
    """The UR5, sfc-adaptive, 10 s: the mass estimate's mean over the second half within 5 %
    of the 5 kg (measured 4.94 kg; 5.44 kg when the update took the feedback and its bias was
    left in) and the worst joint's RMS error below 0.06 deg (measured 0.031; 0.072)."""
    outcome = execute(_carried("ur5", "sfc-adaptive"))
    mass = outcome.payload_estimate
    assert mass is not None
    assert np.mean(mass[mass.size // 2:]) == pytest.approx(5.0, rel=0.05)
    assert math.degrees(np.max(outcome.metrics.rms_error)) < 0.06


@pytest.mark.slow
def test_the_ur10_holds_its_payload_at_4096_counts():
    """The UR10, sfc-adaptive, 10 s: ok, at most 1 % of samples saturated and the mass's
    second-half mean within 10 % of 5 kg (measured 0.085 deg, 4.70 kg). When the update took
    the feedback with its bias left in, the estimate climbed to its 14 kg bound within 2.5 s
    and the run was lost (246 deg, 72 % of samples saturated); with the bias removed by the
    open-loop model it held, but 0.8 or 1.2 times that bias lost it."""
    outcome = execute(_carried("ur10", "sfc-adaptive"))
    mass = outcome.payload_estimate
    assert mass is not None
    assert outcome.judgement.verdict.value == "ok"
    assert outcome.metrics.saturated_any <= 0.01
    assert np.mean(mass[mass.size // 2:]) == pytest.approx(5.0, rel=0.1)


def test_the_adaptive_sfc_starts_its_mass_gain_above_the_exact_sensing_value():
    """Under a 1024-count encoder the noise rules cut sfc-adaptive's mass gain to a few
    percent; its start's extra share brings the first sample's gain to START_GAIN_FACTOR
    (1.25) times the same bank's gain without noise, decaying with the time constant
    START_GAIN_TIME / rate (0.5 s), with the centre of mass estimated too (the mass's gain
    alone); ``start_gain=False``, an explicit gamma, exact sensing and ctc-adaptive have
    none; a start_gain other than a boolean is refused. Its leakage is LEAKAGE_SHARE of the
    rate its gains give (the noise factor's), ctc-adaptive's of its rate."""
    robot = load_robot("ur5", geometry=False)
    noise = EncoderSensor(1024, 1e-3).noise
    bank = default_motion(robot, 10.0, noise=noise).design.bank
    noisy = AdaptiveSFCController(robot, bank, frame="tool0", noise=noise)
    exact = AdaptiveSFCController(robot, bank, frame="tool0")
    assert noisy.gains[0] < 0.1 * exact.gains[0]
    assert noisy.gains[0] * (1.0 + noisy.start_boost) == pytest.approx(
        START_GAIN_FACTOR * exact.gains[0], rel=1e-12)
    assert noisy.start_time == pytest.approx(START_GAIN_TIME / DEFAULT_SFC_ADAPTATION_RATE)
    assert START_GAIN_TIME / DEFAULT_SFC_ADAPTATION_RATE == pytest.approx(0.5)
    assert noisy.leakage == pytest.approx(0.01 * DEFAULT_SFC_ADAPTATION_RATE * noisy.gains[0]
                                          / exact.gains[0], rel=1e-12)
    com = AdaptiveSFCController(robot, bank, frame="tool0", noise=noise, estimate_com=True)
    assert com.start_boost == noisy.start_boost and com.gains[0] == noisy.gains[0]
    ctc = AdaptiveComputedTorqueController(robot, frame="tool0", noise=noise)
    assert ctc.leakage == pytest.approx(0.01 * 12.0, rel=1e-12)
    for law in (exact, AdaptiveSFCController(robot, bank, frame="tool0", noise=noise,
                                             start_gain=False),
                AdaptiveSFCController(robot, bank, frame="tool0", noise=noise, gamma=1.0), ctc):
        assert law.start_boost == 0.0
    with pytest.raises(SettingsError, match="start_gain"):
        AdaptiveSFCController(robot, bank, frame="tool0", gamma=1.0, start_gain="yes")
