"""Friction feed-forward: its torque against the formula, the wrapped law's attributes, and
robots whose URDF friction no bounded feedback overcomes."""

from __future__ import annotations

import math

import numpy as np
import pytest

import sfc_pin
from sfc_pin.control.friction_compensation import FrictionCompensated
from sfc_pin.control.registry import make_controller
from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec


@pytest.mark.parametrize("law", ["sfc", "ctc", "sfc-adaptive"])
def test_torque_is_the_law_plus_the_friction_at_the_desired_velocity(arm, law):
    """For random states, the compensated torque minus the law's own equals
    fv v_d + fc tanh(v_d / vs) of the arm's friction (written out here), to 1e-12; the
    measured velocity does not enter it."""
    friction = Friction.of(arm)
    bank = sfc_pin.SectorialFuzzyBank.paper()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v, q_d, v_d, a_d = (rng.uniform(-2.0, 2.0, 2) for _ in range(5))
        plain = make_controller(law, arm, bank)
        both = make_controller(law, arm, bank, compensate=friction)
        plain.reset(1e-3)
        both.reset(1e-3)
        expected = (np.array(friction.viscous) * v_d
                    + np.array(friction.coulomb) * np.tanh(v_d / friction.stribeck_velocity))
        got = both.torque(q, v, q_d, v_d, a_d) - plain.torque(q, v, q_d, v_d, a_d)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)
        other = both.torque(q, v + 1.0, q_d, v_d, a_d) - plain.torque(q, v + 1.0, q_d, v_d,
                                                                       a_d)
        np.testing.assert_allclose(other, expected, rtol=1e-12, atol=1e-12)


def test_the_wrapped_law_shows_through(arm):
    """Gains and an adaptive law's estimate and history are the wrapped law's; a friction
    model of the wrong size is refused."""
    friction = Friction.of(arm)
    ctc = make_controller("ctc", arm, sfc_pin.SectorialFuzzyBank.paper(), kp=100.0, kv=20.0,
                          compensate=friction)
    assert isinstance(ctc, FrictionCompensated)
    np.testing.assert_array_equal(ctc.kp, [100.0, 100.0])
    adaptive = make_controller("ctc-adaptive", arm, sfc_pin.SectorialFuzzyBank.paper(),
                               compensate=friction)
    adaptive.reset(1e-3)
    adaptive.torque(np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2), np.zeros(2))
    assert adaptive.history == adaptive.law.history and len(adaptive.history) == 1
    with pytest.raises(SettingsError, match="friction: expected 2 joints"):
        FrictionCompensated(adaptive.law, Friction.none(3))


@pytest.mark.slow
def test_compensation_holds_a_robot_no_feedback_holds():
    """The Unitree Z1 (its URDF: 1 N m of Coulomb friction and 1 N m s/rad of damping on
    every joint, links down to 3e-4 kg m^2): without compensation the SFC loses its default
    motion (beyond 4 x 5 deg); with it, every joint stays within the 5 deg tolerance, and the
    JSON records the choice."""
    spec = RunSpec(robot=RobotSpec("z1"), duration=6.0)
    bare = execute(spec)
    assert bare.judgement.verdict.value == "lost"
    compensated = execute(spec.with_changes(compensate_friction=True))
    assert compensated.judgement.verdict.value == "ok"
    assert math.degrees(compensated.metrics.rms_error.max()) < 5.0
    assert compensated.to_dict()["run"]["compensate_friction"] is True
