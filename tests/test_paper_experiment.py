"""The paper's experimental claims (Sec. 6) on the simulated reference run, and the
comparison with the computed-torque baselines."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.runs.gain_search import ctc_run
from sfc_pin.runs.paper import CONTROLLERS, TRANSIENT
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, stop_on_saturation

#: The paper's whole 10 s experiment with its gain search: the slow tier.
pytestmark = pytest.mark.slow

METRIC_KEYS = {"rms_error_deg", "max_error_deg", "peak_torque", "torque_limit",
               "saturated_fraction"}


@pytest.fixture
def outcome(paper_outcome):
    """The 10 s reference run of every law (gain search included)."""
    return paper_outcome


def test_sfc_torques_stay_inside_the_limits(outcome):
    """SFC torques never reach 150 / 15 N m: no sample is clipped (paper Figs. 8, 9)."""
    sfc = outcome.metrics("sfc")
    assert np.all(sfc.peak_torque < np.array([150.0, 15.0]))
    assert np.all(sfc.saturated_fraction == 0.0)


def test_critical_gains_are_the_largest_inside_the_limits(outcome, arm):
    """At the critically damped gains no torque exceeds the limits; 5 % more on either
    joint's natural frequency makes a commanded torque exceed a limit."""
    assert np.all(outcome.metrics("ctc-critical").saturated_fraction == 0.0)
    omega = np.sqrt(outcome.search.critical_kp)
    assert np.allclose(outcome.search.critical_kv, 2 * omega)
    plant = PinocchioPlant(arm, Friction.of(arm))
    stop = stop_on_saturation(arm.effort_limit)
    for j in range(2):
        more = omega.copy()
        more[j] *= 1.05
        run = ctc_run(arm, plant, paper_trajectory(), SimulationSettings(), more**2,
                      2 * more, stop=stop, q0=np.zeros(2))
        assert not run.completed


def test_searched_gains_obey_the_rule_and_beat_critical_damping(outcome):
    """The searched gains saturate no sample and lower the summed RMS error after 2 s
    below the critically damped gains' (the elbow's error at least halves)."""
    ctc, crit = outcome.metrics("ctc"), outcome.metrics("ctc-critical")
    assert np.all(np.abs(outcome.ctc.tau_cmd) <= outcome.ctc.torque_limit)
    assert ctc.rms_error.sum() < crit.rms_error.sum()
    assert ctc.rms_error[1] < 0.5 * crit.rms_error[1]


def test_sfc_errors_far_smaller_than_computed_torque(outcome):
    """After the transient the SFC's RMS errors are smaller than the searched computed
    torque's on both joints, many times on the elbow (paper Figs. 4, 7)."""
    sfc, ctc = outcome.metrics("sfc"), outcome.metrics("ctc")
    assert sfc.transient == TRANSIENT
    assert np.all(sfc.rms_error < ctc.rms_error)
    assert ctc.rms_error[1] > 10 * sfc.rms_error[1]
    assert np.all(np.rad2deg(sfc.rms_error) < 1.0)


def test_bounded_baseline_tracks_as_well_but_saturates(outcome):
    """What the SFC does not win: computed torque with the bank's own near-origin gains and
    bound tracks at least as well after 2 s (within 5 %), but asks more than the limits on
    some samples, all during the initial step; the SFC saturates none."""
    sfc, bounded = outcome.metrics("sfc"), outcome.metrics("ctc-bounded")
    assert np.all(bounded.rms_error <= 1.05 * sfc.rms_error)
    assert np.all(bounded.saturated_fraction > 0)
    res = outcome.runs["ctc-bounded"]
    over = np.any(np.abs(res.tau_cmd) > res.torque_limit, axis=1)
    assert res.t[over].max() < TRANSIENT
    matched = outcome.metrics("ctc-matched")
    assert np.all(matched.saturated_fraction >= bounded.saturated_fraction)


def test_settled_window_is_reported_too(outcome):
    """The settled window (second half) has the SFC's largest shoulder error well below the
    t >= 2 s one, which sits at the start of the window (the tail of the initial step)."""
    early, late = outcome.metrics("sfc"), outcome.metrics("sfc", settled=True)
    assert late.transient == pytest.approx(5.0)
    assert late.max_error[0] < 0.5 * early.max_error[0]
    e = outcome.sfc.error[:, 0]
    window = outcome.sfc.t >= TRANSIENT
    assert outcome.sfc.t[window][np.argmax(np.abs(e[window]))] < TRANSIENT + 0.1


def test_summary_json_layout(outcome):
    """The JSON summary: one entry per law with the documented metrics in degrees, gains
    where the law has gains, both windows, the search and the imperfections."""
    d = outcome.to_dict()
    assert {"sfc", "ctc", "ctc-bounded", "ctc-matched", "ctc-critical"} <= set(d)
    for key in CONTROLLERS:
        assert METRIC_KEYS <= set(d[key])
        assert ("kp" in d[key]) == (key != "sfc")
    sfc = outcome.metrics("sfc")
    assert np.allclose(d["sfc"]["rms_error_deg"], np.rad2deg(sfc.rms_error))
    assert d["sfc"]["torque_limit"] == [150.0, 15.0] and d["transient_s"] == 2.0
    assert d["ctc"]["kp"] == outcome.kp.tolist()
    assert d["ctc-matched"]["kp"] == pytest.approx([400.0, 6000.0])
    assert d["sfc"]["settled"]["from_s"] == 5.0
    assert d["imperfections"]["delay_samples"] == 0
    assert d["gain_search"]["runs"] == d["gain_search_runs"] > 0


def test_outcome_refuses_missing_laws(outcome):
    """An outcome without every law of the comparison is refused."""
    with pytest.raises(SettingsError, match="expected one per law"):
        dataclasses.replace(outcome, outcomes={"sfc": outcome.outcomes["sfc"]})


def test_each_law_is_reported_as_track_reports_a_run(outcome):
    """One report path: each law's entry of the summary is the record ``track --json``
    writes (its keys, its verdict), and the spec it holds reruns to the same errors."""
    from sfc_pin.runs.execute import execute
    from sfc_pin.runs.spec import RunSpec

    d = outcome.to_dict()
    for key in CONTROLLERS:
        assert set(outcome.outcomes[key].to_dict()) <= set(d[key])
        assert d[key]["verdict"] == outcome.verdicts[key]
    spec = RunSpec.from_dict(d["ctc"]["run"])
    assert spec.kp == tuple(outcome.kp) and spec.trajectory == "paper"
    again = execute(spec)
    np.testing.assert_allclose(again.metrics.rms_error, outcome.metrics("ctc").rms_error,
                               rtol=1e-12)
