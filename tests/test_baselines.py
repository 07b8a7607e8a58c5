"""The computed-torque baselines built from the fuzzy bank, against hand computations."""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin.control.baselines import (
    BoundedComputedTorqueController,
    MatchedComputedTorqueController,
    bank_gains,
)
from sfc_pin.control.registry import controller_names, make_controller
from sfc_pin.errors import SettingsError

from . import two_link_model as ref

DEG = np.pi / 180.0
#: The paper's Sec. 6 partitions by hand: y1 / p1 of the error and of the rate, and y2.
KP_PAPER = np.array([2800.0 / 7.0, 3000.0 / 0.5])  # 400, 6000 [1/s^2]
KV_PAPER = np.array([2800.0 / 45.0, 3000.0 / 90.0])  # 62.2, 33.3 [1/s]
Y2_PAPER = np.array([7000.0, 6000.0]) * DEG  # [rad/s^2]


@pytest.fixture
def bank():
    return sfc_pin.SectorialFuzzyBank.paper()


def test_bank_gains_are_the_near_origin_slopes_of_the_paper_bank(bank):
    """Kp = y1/p1 (error), Kv = y1/p1 (rate), y2 the outer singleton, from Sec. 6 by hand."""
    kp, kv, y2 = bank_gains(bank)
    assert np.allclose(kp, KP_PAPER, rtol=1e-12)
    assert np.allclose(kv, KV_PAPER, rtol=1e-12)
    assert np.allclose(y2, Y2_PAPER, rtol=1e-12)


def test_bounded_law_matches_hand_computation(arm, bank):
    """ctc-bounded: tau = M (a_d + clip(Kp e + Kv e', -y2, y2)) + C v + g, with the outer
    loop worked out per joint: inside the bound on one state, clipped on the others."""
    ctrl = BoundedComputedTorqueController.from_bank(arm, bank)
    cases = [
        # small errors: the PD term is inside the bound on both joints
        (np.array([0.3, -0.2]), np.array([0.1, 0.2]), np.array([0.3 + 1e-3, -0.2 - 1e-4]),
         np.array([0.12, 0.19]), np.array([1.0, -2.0])),
        # 90 deg step at rest: both joints ask more than y2
        (np.zeros(2), np.zeros(2), np.full(2, np.pi / 2), np.zeros(2), np.zeros(2)),
        # a large negative rate error on the elbow only
        (np.array([1.0, 0.5]), np.array([0.0, 5.0]), np.array([1.0, 0.5]), np.zeros(2),
         np.array([0.5, 0.5])),
    ]
    expected_u = [
        [400.0 * 1e-3 + 62.2222222 * 0.02, 6000.0 * -1e-4 + 33.3333333 * -0.01],
        [7000.0 * DEG, 6000.0 * DEG],   # 400 * 1.57 = 628 > 122.2; 6000 * 1.57 > 104.7
        [0.0, -6000.0 * DEG],           # 33.3 * -5 = -166.7 < -104.7
    ]
    for (q, v, q_d, v_d, a_d), u in zip(cases, expected_u, strict=True):
        want = ref.inverse_dynamics(q, v, a_d + np.array(u))
        assert np.allclose(ctrl.torque(q, v, q_d, v_d, a_d), want, rtol=1e-6, atol=1e-9)


def test_matched_law_matches_hand_computation(arm, bank):
    """ctc-matched: tau = M (a_d + Kp e + Kv e') + C v + g with the bank's gains, unclipped."""
    ctrl = MatchedComputedTorqueController.from_bank(arm, bank)
    q, v = np.array([0.2, 0.4]), np.array([-0.5, 1.0])
    q_d, v_d, a_d = np.array([0.25, 0.3]), np.array([0.0, 0.0]), np.array([2.0, 3.0])
    u = np.array([400.0 * 0.05 + 62.2222222222 * 0.5, 6000.0 * -0.1 + 33.3333333333 * -1.0])
    assert np.allclose(ctrl.torque(q, v, q_d, v_d, a_d), ref.inverse_dynamics(q, v, a_d + u),
                       rtol=1e-9)


def test_bounded_law_never_asks_more_than_the_bank_bound(arm, bank):
    """Over seeded random states, |u| <= y2 per joint, and equals y2 where the PD term is
    beyond it."""
    ctrl = BoundedComputedTorqueController.from_bank(arm, bank)
    rng = np.random.default_rng(3)
    e = rng.uniform(-3, 3, (500, 2))
    de = rng.uniform(-20, 20, (500, 2))
    u = np.array([ctrl.feedback(a, b) for a, b in zip(e, de, strict=True)])
    assert np.all(np.abs(u) <= Y2_PAPER * (1 + 1e-12))
    pd = KP_PAPER * e + KV_PAPER * de
    beyond = np.abs(pd) > Y2_PAPER
    assert beyond.any() and np.allclose(np.abs(u[beyond]), np.broadcast_to(Y2_PAPER,
                                                                           u.shape)[beyond])


def test_registry_builds_the_baselines_by_name(arm, bank):
    """The four names are known; the bank's baselines refuse explicit gains."""
    assert set(controller_names()) >= {"sfc", "ctc", "ctc-bounded", "ctc-matched"}
    assert isinstance(make_controller("ctc-bounded", arm, bank), BoundedComputedTorqueController)
    assert isinstance(make_controller("ctc-matched", arm, bank), MatchedComputedTorqueController)
    with pytest.raises(SettingsError, match="ctc-bounded takes its gains from the fuzzy bank"):
        make_controller("ctc-bounded", arm, bank, kp=10.0)


def test_bank_of_the_wrong_size_is_refused(arm):
    """A three-joint bank on the two-link arm: SettingsError naming the joints."""
    bank3 = sfc_pin.SectorialFuzzyBank([
        sfc_pin.JointPartition(error=(0.1, 1.0), error_rate=(0.5, 2.0), output=(5.0, 20.0),
                               name=name) for name in ("a", "b", "c")])
    with pytest.raises(SettingsError, match=r"3 joints.*shoulder, elbow"):
        BoundedComputedTorqueController.from_bank(arm, bank3)
