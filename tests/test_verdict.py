"""The verdict: the RMS error, the largest error and the saturated share against their limits,
and the reasons the JSON, the table line and the warning give."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from sfc_pin.app.cli import main
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import DEFAULT_TOLERANCE, RobotSpec, RunSpec
from sfc_pin.runs.verdict import (
    LOST_FACTOR,
    PEAK_FACTOR,
    SATURATION_LIMIT,
    Verdict,
    judge,
)
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.result import TrackingMetrics

from .conftest import ARM_URDF

TOL = 0.02  # [rad]
UNITS = ("rad", "rad")
NAMES = ("shoulder", "elbow")
ARM = RobotSpec(str(ARM_URDF))


def _metrics(rms: list[float], peak: list[float], saturated: float = 0.0) -> TrackingMetrics:
    """Synthetic metrics over a window from 1 s: RMS and largest errors [rad], the
    saturated share of samples."""
    r, p = np.array(rms), np.array(peak)
    return TrackingMetrics(transient=1.0, rms_error=r, max_error=p, relative_rms_error=r,
                           peak_torque=r, torque_limit=np.full(r.size, np.inf),
                           saturated_fraction=np.full(r.size, saturated),
                           saturated_any=saturated)


def _kinds(judgement) -> list[tuple[str, str, int | None]]:
    return [(r.kind, r.verdict.value, r.joint) for r in judgement.reasons]


def test_peak_and_saturation_limits_are_strict():
    """At exactly PEAK_FACTOR tolerances of largest error and SATURATION_LIMIT of saturated
    samples a run is still ok; just beyond either it is degraded, with that one reason and
    its value and limit."""
    edge = judge(_metrics([0.5 * TOL, 0.0], [PEAK_FACTOR * TOL, 0.0], SATURATION_LIMIT),
                 UNITS, TOL, 0.01)
    assert edge.verdict is Verdict.OK and edge.reasons == ()
    peak = judge(_metrics([0.5 * TOL, 0.0], [0.0, 1.01 * PEAK_FACTOR * TOL]), UNITS, TOL, 0.01)
    assert peak.verdict is Verdict.DEGRADED
    assert _kinds(peak) == [("peak_error", "degraded", 1)]
    assert peak.reasons[0].value == pytest.approx(1.01 * PEAK_FACTOR)
    assert peak.reasons[0].limit == PEAK_FACTOR
    assert peak.worst == 0  # the worst RMS joint is still the shoulder
    saturated = judge(_metrics([0.0, 0.0], [0.0, 0.0], 0.0501), UNITS, TOL, 0.01)
    assert saturated.verdict is Verdict.DEGRADED
    assert _kinds(saturated) == [("saturated", "degraded", None)]
    assert saturated.reasons[0].value == 0.0501 and saturated.saturated == 0.0501


def test_peak_and_saturation_never_make_a_run_lost():
    """A run within its RMS tolerance, peaking at 100 tolerances with every sample
    saturated, is degraded; a run lost by its RMS error keeps lost and lists every
    reason in order (ended early, RMS, peak, saturated)."""
    bad = judge(_metrics([TOL, 0.0], [100 * TOL, 0.0], 1.0), UNITS, TOL, 0.01)
    assert bad.verdict is Verdict.DEGRADED
    assert _kinds(bad) == [("peak_error", "degraded", 0), ("saturated", "degraded", None)]
    lost = judge(_metrics([0.0, 1.01 * LOST_FACTOR * TOL], [0.0, 10 * TOL], 0.5), UNITS, TOL,
                 0.01, completed=False)
    assert lost.verdict is Verdict.LOST
    assert _kinds(lost) == [("ended_early", "lost", None), ("rms_error", "lost", 1),
                            ("peak_error", "degraded", 1), ("saturated", "degraded", None)]


def test_judgement_record_gives_the_reasons_by_joint_name():
    """to_dict: the verdict, its reasons with joint names, values and limits, each joint's
    RMS and largest error in tolerances; a non-finite error is null, not NaN."""
    j = judge(_metrics([1.5 * TOL, float("nan")], [5 * TOL, float("nan")]), UNITS, TOL, 0.01)
    record = j.to_dict(NAMES, UNITS)
    assert record["verdict"] == "lost"  # a NaN RMS error is beyond every tolerance
    assert record["reasons"][0] == {"reason": "rms_error", "verdict": "lost", "joint": "elbow",
                                    "value": None, "limit": LOST_FACTOR}
    assert record["error_to_tolerance"] == {"shoulder": pytest.approx(1.5), "elbow": None}
    assert record["peak_error_to_tolerance"] == {"shoulder": pytest.approx(5.0), "elbow": None}
    assert record["tolerance"]["shoulder"] == pytest.approx(math.degrees(TOL))


def test_saturating_run_is_degraded_for_its_saturation_alone():
    """Computed torque at kp = 2000 1/s^2 started 0.4 rad off clips its torque on more than
    5 % of the samples (counted here from the commanded torques and the URDF's limits) and
    tracks within a fraction of the tolerance over the second half: degraded, the one reason
    the saturated share; the record and the warning say so."""
    spec = RunSpec(robot=ARM, controller="ctc", kp=(2000.0,), kv=(90.0,), duration=1.0,
                   initial_error=(0.4,))
    outcome = execute(spec)
    result, j = outcome.result, outcome.judgement
    over = np.any(np.abs(result.tau_cmd) > np.array([150.0, 15.0]), axis=1)
    assert over.mean() > SATURATION_LIMIT and j.saturated == pytest.approx(over.mean())
    assert np.all(np.abs(result.tau) <= [150.0, 15.0])
    window = result.t >= 0.5
    rms = np.sqrt(np.mean(result.error[window] ** 2, axis=0))
    assert np.all(rms < DEFAULT_TOLERANCE)
    assert np.all(np.abs(result.error[window]) < PEAK_FACTOR * DEFAULT_TOLERANCE)
    assert j.verdict is Verdict.DEGRADED and _kinds(j) == [("saturated", "degraded", None)]
    record = outcome.to_dict()
    assert record["verdict"] == "degraded" and record["reasons"][0]["reason"] == "saturated"
    assert record["reasons"][0]["value"] == pytest.approx(over.mean())
    assert outcome.warning is not None
    assert outcome.warning.startswith(f"{100 * over.mean():.3g} % of samples saturated")


def test_peaking_run_is_degraded_for_its_peak_alone():
    """Computed torque without friction, its elbow started 0.36 rad (20.6 deg, 4.1
    tolerances) off and the window from t = 0: the largest error is the start error itself,
    the RMS error over 2 s stays within the tolerance, no sample saturates: degraded for the
    elbow's peak."""
    start = 0.36
    spec = RunSpec(robot=ARM, controller="ctc", kp=(400.0,), kv=(40.0,), friction=False,
                   duration=2.0, transient=0.0, initial_error=(0.0, start))
    outcome = execute(spec)
    j = outcome.judgement
    assert outcome.result.error[0, 1] == pytest.approx(-start, abs=1e-12)
    assert j.peak_ratio[1] == pytest.approx(start / DEFAULT_TOLERANCE, rel=1e-9)
    assert j.ratio.max() < 1.0 and j.saturated == 0.0
    assert j.verdict is Verdict.DEGRADED and _kinds(j) == [("peak_error", "degraded", 1)]
    assert outcome.warning is not None and outcome.warning.startswith(
        f"joint 'elbow' errs by up to {math.degrees(start):.3g} deg over t >= 0 s, beyond 4 "
        "times its tolerance")


def test_a_swing_before_the_window_beyond_the_start_error_is_strict():
    """The largest error before the window, beyond the first sample's, at exactly PEAK_FACTOR
    tolerances is ok; just beyond, degraded for that joint, in the record too."""
    def swinging(excess: float) -> TrackingMetrics:
        return replace(_metrics([0.5 * TOL, 0.0], [TOL, 0.0]),
                       transient_excess=np.array([0.0, excess]))

    assert judge(swinging(PEAK_FACTOR * TOL), UNITS, TOL, 0.01).reasons == ()
    j = judge(swinging(1.01 * PEAK_FACTOR * TOL), UNITS, TOL, 0.01)
    assert j.verdict is Verdict.DEGRADED and _kinds(j) == [("transient_error", "degraded", 1)]
    assert j.reasons[0].value == pytest.approx(1.01 * PEAK_FACTOR)
    assert j.to_dict(NAMES, UNITS)["reasons"][0]["joint"] == "elbow"


def test_a_run_that_swings_early_and_recovers_is_degraded():
    """Computed torque picking up 2 kg at 0.2 s and putting it down at 0.6 s, without
    knowing it: the elbow sags tens of degrees before the window (from 1 s) and tracks
    within the tolerance over it, no sample saturated: degraded for the swing alone, its
    size taken from the error samples before the window less the first; the JSON gives it
    ([rad], and in tolerances), and so does the verdict line."""
    imp = Imperfections(payload_schedule=parse_schedule("0:0,0.2:2,0.6:0"))
    outcome = execute(RunSpec(robot=ARM, controller="ctc", kp=(100.0,), kv=(20.0,),
                              friction=False, duration=2.0, imperfections=imp))
    error, t, j = np.abs(outcome.result.error), outcome.result.t, outcome.judgement
    before = error[t < 1.0]
    swing = before.max(axis=0) - before[0]
    assert swing[1] > PEAK_FACTOR * DEFAULT_TOLERANCE and j.ratio.max() < 1.0
    assert j.saturated == 0.0 and j.peak_ratio.max() < PEAK_FACTOR
    assert j.verdict is Verdict.DEGRADED and _kinds(j) == [("transient_error", "degraded", 1)]
    assert j.reasons[0].value == pytest.approx(swing[1] / DEFAULT_TOLERANCE, rel=1e-12)
    assert outcome.warning == (f"joint 'elbow' errs by up to {math.degrees(swing[1]):.3g} deg "
                               "more than at the start before t = 1 s, beyond 4 times its "
                               "tolerance of 5 deg (verdict degraded)")
    record = outcome.to_dict()
    assert record["transient_excess"] == pytest.approx(swing.tolist(), rel=1e-12)
    assert record["swing_to_tolerance"]["elbow"] == pytest.approx(swing[1] / DEFAULT_TOLERANCE)
    assert (f"worst swing before the window {swing[1] / DEFAULT_TOLERANCE:.3g} tolerances "
            "(degraded beyond 4)") in j.summary()


def test_a_start_error_that_decays_is_not_a_swing():
    """Computed torque started 0.36 rad off on the elbow, lightly damped: every error before
    the window stays within the start's, so its swing is zero (the shoulder's, from the
    coupling, a thousandth of a tolerance) and the run ok."""
    outcome = execute(RunSpec(robot=ARM, controller="ctc", kp=(400.0,), kv=(16.0,),
                              friction=False, duration=2.0, initial_error=(0.0, 0.36)))
    swing = outcome.metrics.transient_excess
    assert swing is not None and swing[1] == 0.0 and swing[0] < 1e-3 * DEFAULT_TOLERANCE
    assert outcome.judgement.verdict is Verdict.OK


def test_track_prints_the_verdict_line_and_one_warning(capsys):
    """`track` prints the verdict with its reasons and limits under its table, and one
    `warning:` line saying why the run is not ok."""
    status = main(["track", str(ARM_URDF), "--controller", "ctc", "--kp", "2000", "--kv",
                   "90", "--initial-error", "0.4", "--duration", "1"])
    out, err = capsys.readouterr()
    assert status == 0
    lines = [line for line in out.splitlines() if line.startswith("verdict ")]
    assert len(lines) == 1 and lines[0].startswith("verdict degraded (saturated): ")
    assert "degraded beyond 5 %" in lines[0]
    warnings = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warnings) == 1 and "% of samples saturated" in warnings[0]


def test_a_load_with_torque_to_spare_names_the_law_that_estimates_it():
    """The Panda under 3 N m + 2 N m s/rad of friction its model does not know: the default
    bank leaves the light last joint beyond tolerance at under half its limit, and the
    warning names sfc-adaptive, which then holds the same run; a joint beyond tolerance at
    its limit (the arm's saturating ctc above) gets no such hint."""
    unknown = Imperfections(extra_friction=(3.0, 2.0))
    fixed = execute(RunSpec(robot=RobotSpec("panda"), duration=4.0, imperfections=unknown))
    assert fixed.judgement.verdict is not Verdict.OK
    j = fixed.judgement.worst
    assert fixed.metrics.peak_torque[j] < 0.5 * fixed.metrics.torque_limit[j]
    assert fixed.warning is not None
    assert f"joint '{fixed.result.joint_names[j]}' used " in fixed.warning
    assert "which --controller sfc-adaptive estimates" in fixed.warning
    assert fixed.warning.endswith(f"(verdict {fixed.judgement.verdict.value})")
    adaptive = execute(RunSpec(robot=RobotSpec("panda"), duration=4.0, imperfections=unknown,
                               controller="sfc-adaptive"))
    assert adaptive.judgement.verdict is Verdict.OK and adaptive.warning is None
    saturating = execute(RunSpec(robot=ARM, controller="ctc", kp=(2000.0, 2000.0),
                                 kv=(90.0, 90.0), initial_error=(0.4,), duration=1.0))
    assert saturating.warning is not None and "sfc-adaptive" not in saturating.warning
