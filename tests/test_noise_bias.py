"""The mass update's noise bias under an encoder: ``a = a_d + Phi(e, e')`` and ``s = e' +
Lambda e`` take the same estimates' noise, so ``Y(a)' s`` gains a mean the law removes
(docs/control.md#noise-rules). Checked by Monte Carlo on the law's own Phi and regressor,
and in closed loops the bias drove to a wrong mass or lost."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from sfc_pin.control.adaptive import (
    DEFAULT_SFC_ADAPTATION_RATE,
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
)
from sfc_pin.control.design import default_motion
from sfc_pin.errors import SettingsError
from sfc_pin.model.loading import load_robot
from sfc_pin.model.trajectory import default_start
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.sensing import EncoderSensor


@pytest.mark.parametrize("counts", [4096, 1024])
def test_the_mass_bias_is_the_mean_of_the_noises_product(counts):
    """At the UR5's start, the motion at rest and tracked exactly, estimates drawn from the
    sensor's Gaussian error (per joint position and velocity with its covariance): the mean
    of ``(Y(q^, v^, a(e, e')) - Y(q, 0, 0))' s`` over 20000 draws, Y the law's own mass column
    and a its own Phi, is the law's bias at q within 10 % (its standard error is about 2 %);
    without the errors' covariance it would be about 30 % smaller. Exact sensing: no bias."""
    robot = load_robot("ur5", geometry=False)
    noise = EncoderSensor(counts, 1e-3).noise
    bank = default_motion(robot, 10.0, noise=noise).design.bank
    law = AdaptiveSFCController(robot, bank, frame="tool0", noise=noise)
    assert AdaptiveSFCController(robot, bank, frame="tool0").noise_correlation is None
    n = robot.nv
    q = robot.configuration(default_start(robot))
    zero = np.zeros(n)
    data = law._unit_model.createData()
    y0 = pin.rnea(law._unit_model, data, q, zero, zero).copy()
    cov = np.array([[noise.position_std**2, noise.cross_covariance],
                    [noise.cross_covariance, noise.velocity_std**2]])
    draws = np.random.default_rng(7).multivariate_normal(np.zeros(2), cov, size=(20000, n))
    products = np.empty(len(draws))
    for k, (dq, dv) in enumerate(zip(draws[..., 0], draws[..., 1], strict=True)):
        e, de = -dq, -dv  # e = q_d - q^ with q_d = q; e' = v_d - v^ with v_d = 0
        a = law._outer(np.ascontiguousarray(e), np.ascontiguousarray(dv), zero, zero)
        y = pin.rnea(law._unit_model, data, q + dq, dv, a)
        products[k] = (y - y0) @ (de + law.lam * e)
    expected = law._mass_bias(q)
    assert expected > 0
    assert np.std(products) / math.sqrt(products.size) < 0.03 * expected
    assert np.mean(products) == pytest.approx(expected, rel=0.1)


def _carried(robot: str, law: str) -> RunSpec:
    """``robot`` carrying 5 kg at tool0 the law is not told, through a 4096-count encoder."""
    return RunSpec(robot=RobotSpec(robot), controller=law,
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                               encoder=4096))


@pytest.mark.slow
def test_the_ur5s_mass_estimate_is_within_5_percent_at_4096_counts():
    """The UR5, sfc-adaptive, 10 s: the mass estimate's mean over the second half within 5 %
    of the 5 kg (measured 5.05 kg; 5.44 kg with the bias left in) and the worst joint's RMS
    error below 0.06 deg (measured 0.041; 0.072 with the bias)."""
    outcome = execute(_carried("ur5", "sfc-adaptive"))
    mass = outcome.payload_estimate
    assert mass is not None
    assert np.mean(mass[mass.size // 2:]) == pytest.approx(5.0, rel=0.05)
    assert math.degrees(np.max(outcome.metrics.rms_error)) < 0.06


@pytest.mark.slow
def test_the_ur10_holds_its_payload_at_4096_counts():
    """The UR10, sfc-adaptive, 10 s: ok, at most 1 % of samples saturated and the mass's
    second-half mean within 10 % of 5 kg (measured 0.041 deg, 5.01 kg; 0.044 deg, 4.78 kg
    before the mass gain's start at its noiseless value). With the bias left
    in, the estimate climbed to its 14 kg bound within 2.5 s and the run was lost (246 deg,
    72 % of samples saturated). A marginal run: 0.9 to 1.1 times the bias hold it, 0.8 and
    1.2 lose it (the elbow 9.7 deg off at 0.4 s while the mass is learnt, then an overshoot
    to 8 kg saturating the wrists), so this test also watches the start's margin."""
    outcome = execute(_carried("ur10", "sfc-adaptive"))
    mass = outcome.payload_estimate
    assert mass is not None
    assert outcome.judgement.verdict.value == "ok"
    assert outcome.metrics.saturated_any <= 0.01
    assert np.mean(mass[mass.size // 2:]) == pytest.approx(5.0, rel=0.1)


def test_the_adaptive_sfc_starts_its_mass_gain_at_the_exact_sensing_value():
    """Under a 1024-count encoder the noise rules cut sfc-adaptive's mass gain to a few
    percent; its start's extra share brings the first sample's gain back to the same bank's
    gain without noise, decaying with the time constant 1 / rate, with the centre of mass
    estimated too (the mass's gain alone); ``start_gain=False``, an explicit gamma, exact
    sensing and ctc-adaptive have none; a start_gain other than a boolean is refused."""
    robot = load_robot("ur5", geometry=False)
    noise = EncoderSensor(1024, 1e-3).noise
    bank = default_motion(robot, 10.0, noise=noise).design.bank
    noisy = AdaptiveSFCController(robot, bank, frame="tool0", noise=noise)
    exact = AdaptiveSFCController(robot, bank, frame="tool0")
    assert noisy.gains[0] < 0.1 * exact.gains[0]
    assert noisy.gains[0] * (1.0 + noisy.start_boost) == pytest.approx(exact.gains[0],
                                                                        rel=1e-12)
    assert noisy.start_time == pytest.approx(1.0 / DEFAULT_SFC_ADAPTATION_RATE)
    com = AdaptiveSFCController(robot, bank, frame="tool0", noise=noise, estimate_com=True)
    assert com.start_boost == noisy.start_boost and com.gains[0] == noisy.gains[0]
    for law in (exact, AdaptiveSFCController(robot, bank, frame="tool0", noise=noise,
                                             start_gain=False),
                AdaptiveSFCController(robot, bank, frame="tool0", noise=noise, gamma=1.0),
                AdaptiveComputedTorqueController(robot, frame="tool0", noise=noise)):
        assert law.start_boost == 0.0
    with pytest.raises(SettingsError, match="start_gain"):
        AdaptiveSFCController(robot, bank, frame="tool0", gamma=1.0, start_gain="yes")
