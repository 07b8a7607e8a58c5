"""The paper's experimental claims (Sec. 6) on the simulated reference run."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.app.experiment import TRANSIENT, _ctc_run, run_paper_experiment
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, stop_on_saturation


@pytest.fixture(scope="module")
def outcome():
    """The 10 s reference run of both controllers (gain search included)."""
    return run_paper_experiment()


def test_sfc_torques_stay_inside_the_limits(outcome):
    """SFC torques never reach 150 / 15 N m: no sample is clipped (paper Figs. 8, 9)."""
    sfc, _ = outcome.metrics()
    assert np.all(sfc.peak_torque < np.array([150.0, 15.0]))
    assert np.all(sfc.saturated_fraction == 0.0)


def test_ctc_gains_are_the_largest_inside_the_limits(outcome, arm):
    """At the gains found no torque exceeds the limits; 5 % more on either joint's
    natural frequency makes a commanded torque exceed a limit."""
    _, ctc = outcome.metrics()
    assert np.all(ctc.saturated_fraction == 0.0)
    omega = np.sqrt(outcome.kp)
    assert np.allclose(outcome.kv, 2 * omega)
    plant = PinocchioPlant(arm, Friction.of(arm))
    stop = stop_on_saturation(arm.effort_limit)
    for j in range(2):
        more = omega.copy()
        more[j] *= 1.05
        run = _ctc_run(arm, plant, paper_trajectory(), SimulationSettings(), more, stop)
        assert not run.completed


def test_sfc_errors_far_smaller_than_computed_torque(outcome):
    """After the transient the SFC's RMS errors are several times smaller on both joints,
    and the computed-torque errors oscillate with a large amplitude (paper Figs. 4, 7)."""
    sfc, ctc = outcome.metrics()
    assert sfc.transient == TRANSIENT
    assert np.all(sfc.rms_error * 2 < ctc.rms_error)
    assert ctc.rms_error[1] > 10 * sfc.rms_error[1]
    assert np.rad2deg(ctc.max_error[1]) > 10.0  # large oscillation of the elbow
    assert np.all(np.rad2deg(sfc.rms_error) < 1.0)


def test_summary_json_layout(outcome):
    """The JSON summary has the documented keys, errors in degrees."""
    d = outcome.to_dict()
    sfc, ctc = outcome.metrics()
    assert np.allclose(d["sfc"]["rms_error_deg"], np.rad2deg(sfc.rms_error))
    assert np.allclose(d["ctc"]["max_error_deg"], np.rad2deg(ctc.max_error))
    assert d["sfc"]["torque_limit"] == [150.0, 15.0]
    assert d["ctc"]["kp"] == outcome.kp.tolist() and d["transient_s"] == 2.0
