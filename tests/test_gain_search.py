"""The computed-torque gain search under the rule "no sample saturates"."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.runs.gain_search import (
    GAIN_SEARCH_TOLERANCE,
    critically_damped_gains,
    ctc_run,
    search_ctc_gains,
)
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings

from . import two_link_model as ref

SHORT = SimulationSettings(duration=2.0)
TRANSIENT = 1.0


#: At rest hanging down, where the paper's experiment starts [rad].
REST = np.zeros(2)


@pytest.fixture(scope="module")
def search(arm):
    """A short search: 2 s runs, error after 1 s, 24 compass runs."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    return search_ctc_gains(arm, plant, paper_trajectory(), SHORT, transient=TRANSIENT,
                            budget=24, q0=REST)


def test_search_result_respects_the_rule_and_beats_critical_damping(arm, search):
    """At the gains found no commanded torque exceeds its limit over the run, and the RMS
    error after the transient is no larger than at the critically damped gains."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    best = ctc_run(arm, plant, paper_trajectory(), SHORT, search.kp, search.kv, q0=REST)
    crit = ctc_run(arm, plant, paper_trajectory(), SHORT, search.critical_kp,
                   search.critical_kv, q0=REST)
    assert np.all(np.abs(best.tau_cmd) <= best.torque_limit)
    assert np.all(np.abs(crit.tau_cmd) <= crit.torque_limit)
    rms_best = float(np.sum(best.metrics(TRANSIENT).rms_error))
    rms_crit = float(np.sum(crit.metrics(TRANSIENT).rms_error))
    assert rms_best == pytest.approx(search.objective, rel=1e-12)
    assert rms_crit == pytest.approx(search.critical_objective, rel=1e-12)
    assert rms_best < rms_crit  # the critically damped point is not the optimum


def test_search_stays_within_its_budget(arm, search):
    """Runs made <= the bisection's runs (counted separately) + the critical run + the
    compass budget (24); the bisection's w is the search's critical point."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    omega, bisection = critically_damped_gains(arm, plant, paper_trajectory(), SHORT,
                                               q0=REST)
    assert np.allclose(omega**2, search.critical_kp)
    assert bisection + 1 < search.runs <= bisection + 1 + 24


def test_critical_gains_are_fixed_by_the_first_sample(arm, search):
    """At rest, 90 deg from q_d(0), the first torque is M(0) Kp e(0) (e' = a_d = g = 0):
    with the closed-form M(0), it is within the limits at the critical kp and exceeds a limit
    when either joint's w = sqrt(kp) is raised by 5 %. Raising kv changes nothing at t = 0."""
    e0 = paper_trajectory()(0.0).q[0]
    assert np.allclose(e0, 1.57)
    m0 = ref.mass_matrix(np.zeros(2))
    kp = search.critical_kp
    assert np.all(np.abs(m0 @ (kp * e0)) <= ref.TAU_MAX * (1 + 1e-9))
    for j in range(2):
        more = kp.copy()
        more[j] *= 1.05**2
        assert np.any(np.abs(m0 @ (more * e0)) > ref.TAU_MAX)
    assert np.allclose(search.critical_kv, 2 * np.sqrt(kp))


def test_critically_damped_gains_bisection(arm):
    """The bisection alone on a 1 s run: its w is within the tolerance of the first-sample
    bound of the closed-form M(0) for the common w."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    omega, runs = critically_damped_gains(arm, plant, paper_trajectory(),
                                          SimulationSettings(duration=1.0), q0=REST)
    e0 = paper_trajectory()(0.0).q[0]
    # common w: largest w with |M(0) w^2 e0| <= limit on both rows
    row = np.abs(ref.mass_matrix(np.zeros(2)) @ e0)
    w_common = float(np.sqrt(np.min(ref.TAU_MAX / row)))
    assert omega.min() == pytest.approx(w_common, rel=2 * GAIN_SEARCH_TOLERANCE)
    assert runs > 10
