"""The compiled closed loop (``PinocchioPlant.closed_loop``) against the loop that advances
the plant one sample at a time: the same record, counters, endings and messages."""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import errors, kernels
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import DesiredMotion, StepSineTrajectory, Trajectory, paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import LinkInertiaChange
from sfc_pin.simulation.sensing import EncoderSensor
from sfc_pin.simulation.simulator import SimulationSettings, simulate, stop_on_saturation

pytestmark = pytest.mark.skipif(kernels.native is None, reason="the kernels are not compiled")

RECORD = ("t", "q", "v", "tau", "tau_cmd", "error")


def _hold(q):
    """A constant desired position [rad] (zero velocity and acceleration)."""
    q = np.asarray(q, float)
    return StepSineTrajectory(center=q, step=0 * q, amplitude=0 * q, omega=0 * q + 1,
                              alpha=0 * q + 1)


class _HugeAfter(Trajectory):
    """``paper_trajectory()`` whose desired accelerations are 1e308 rad/s^2 from ``when``
    [s] on (finite, but the law's torque is not a number)."""

    nv = 2

    def __init__(self, when: float) -> None:
        self.when, self.inner = when, paper_trajectory()

    def __call__(self, t: npt.ArrayLike) -> DesiredMotion:
        m = self.inner(t)
        late = (np.atleast_1d(t) >= self.when)[:, None]
        return dataclasses.replace(m, a=np.where(late, [1e308, 1e308], m.a))


def _run(arm, law, trajectory, *, generic, friction=True, substeps=1, **kwargs):
    """One run on fresh pieces: (result, (message, time, joint) or None, plant stats,
    plant_run calls, progress calls); ``generic`` hides the law's ``euclidean_law`` so that
    the plant is advanced one sample at a time."""
    plant = PinocchioPlant(arm, Friction.of(arm) if friction else None, substeps=substeps)
    ctrl = law()
    if generic:
        ctrl.euclidean_law = lambda: None
    seen: list[tuple[int, int]] = []
    before = kernels.native.calls()["plant_run"]  # type: ignore[union-attr]
    try:
        res, failure = simulate(plant, ctrl, trajectory, q0=np.zeros(2),
                                progress=lambda done, total: seen.append((done, total)),
                                **kwargs), None
    except errors.SimulationError as exc:
        res, failure = exc.result, (str(exc), exc.time, exc.joint)
    runs = kernels.native.calls()["plant_run"] - before  # type: ignore[union-attr]
    return res, failure, plant.stats(), runs, seen


def _same(arm, law, trajectory, **kwargs):
    """Both loops on the same run: assert the same record, stats, ending and progress calls,
    and that only the first went through plant_run; returns the compiled run's parts."""
    fast = _run(arm, law, trajectory, generic=False, **kwargs)
    slow = _run(arm, law, trajectory, generic=True, **kwargs)
    for name in RECORD:
        np.testing.assert_array_equal(getattr(fast[0], name), getattr(slow[0], name),
                                      err_msg=name)
    assert fast[0].completed == slow[0].completed
    assert fast[1:3] == slow[1:3]
    assert fast[4] == slow[4]
    assert fast[3] > 0 and slow[3] == 0
    return fast


def _sfc(arm):
    return lambda: sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())


def test_paper_run_is_the_same_and_reports_progress(arm):
    """The paper's run (friction, stops, saturation) for 1 s: the same record and plant
    counters, the progress calls every 256 samples and at the end, one plant_run per
    stretch between two progress calls."""
    res, failure, stats, runs, seen = _same(arm, _sfc(arm), paper_trajectory(),
                                            settings=SimulationSettings(duration=1.0))
    assert res.completed and failure is None and stats["impulse_steps"] > 0
    assert seen == [(0, 1000), (256, 1000), (512, 1000), (768, 1000), (1000, 1000)]
    assert runs == 5


def test_stops_with_substeps_are_the_same(arm):
    """A computed-torque law holding the arm beyond its stops, three RK4 steps per sample:
    the stops' impulses and the samples on a stop are the same as sample by sample."""
    law = lambda: sfc_pin.ComputedTorqueController(arm, 400.0, 40.0)  # noqa: E731
    res, _, stats, _, _ = _same(arm, law, _hold([4.0, 7.0]), substeps=3,
                                settings=SimulationSettings(duration=0.75))
    assert stats["stop_impulses"] > 0 and stats["limit_hits"] > 250
    assert np.any(res.tau != res.tau_cmd)  # saturated


def test_a_stop_condition_sees_the_same_torques_and_ends_both_alike(arm):
    """A stop condition asked at every sample with the asked torque: the same calls in both
    loops, both ended after the sample it says so, not completed, without an error (also
    stop_on_saturation at the first sample)."""
    asked: dict[bool, list] = {True: [], False: []}
    for generic in (False, True):
        def stop(k, cmd, seen=asked[generic]):
            seen.append((k, cmd.tolist()))
            return k == 123
        res, failure, _, _, _ = _run(arm, _sfc(arm), paper_trajectory(), generic=generic,
                                     settings=SimulationSettings(duration=1.0), stop=stop)
        assert res.t.size == 124 and not res.completed and failure is None
    assert asked[False] == asked[True] and len(asked[False]) == 124
    res, failure, _, _, _ = _same(arm, _sfc(arm), paper_trajectory(),
                                  settings=SimulationSettings(duration=1.0),
                                  stop=stop_on_saturation(0.0 * arm.effort_limit))
    assert not res.completed and failure is None and res.t.size == 1


def test_divergence_is_the_same_error(arm):
    """Gains far beyond 1/dt^2 without saturation: the same SimulationError (message, time,
    joint) and the same partial record."""
    law = lambda: sfc_pin.ComputedTorqueController(arm, 4e6, 1e4)  # noqa: E731
    res, failure, _, _, _ = _same(arm, law, paper_trajectory(), friction=False,
                                  settings=SimulationSettings(duration=2.0, saturate=False))
    assert failure is not None and "diverged at t = " in failure[0]
    assert not res.completed and res.t.size == round(failure[1] / 1e-3)


def test_a_torque_not_a_number_is_reported_alike(arm):
    """Desired accelerations of 1e308 from 0.3 s: the law's torque is NaN there, and both
    runs end at that sample with the same error."""
    res, failure, _, _, _ = _same(arm, _sfc(arm), _HugeAfter(0.3),
                                  settings=SimulationSettings(duration=1.0))
    assert failure is not None and "not a number at t = 0.3 s" in failure[0]
    assert res.t.size == 301


def test_a_payload_event_is_the_same(arm):
    """A payload on the elbow's body from 0.25 s (the plant takes its own model and a new
    compiled handle there): the same record and counters."""
    body = arm.model.inertias[2]
    heavier = pin.Inertia(body.mass + 1.0, body.lever, body.inertia)
    res, _, stats, runs, _ = _same(arm, _sfc(arm), paper_trajectory(),
                                   settings=SimulationSettings(duration=0.5),
                                   events=[LinkInertiaChange(0.25, 2, heavier)])
    assert res.completed and stats["steps"] == 500 and runs >= 2


def test_a_sensor_keeps_the_sample_loop(arm):
    """With an encoder the run advances one sample at a time: no plant_run."""
    sensor = EncoderSensor(counts_per_rev=2**16, dt=1e-3, cutoff_hz=100.0)
    res, _, _, runs, _ = _run(arm, _sfc(arm), paper_trajectory(), generic=False,
                              settings=SimulationSettings(duration=0.2), sensor=sensor)
    assert res.completed and runs == 0


def test_laws_with_their_own_torque_have_no_euclidean_law(arm):
    """euclidean_law is (outer, rnea, model, data) on the arm: the compiled bank for the SFC,
    an outer loop that gives torque's torque through RNEA for computed torque; None for a law
    overriding torque."""
    q, v, q_d, v_d, a_d = (np.array(x) for x in ([0.1, 0.2], [0.3, -0.4], [0.5, 0.1],
                                                 [0.0, 1.0], [2.0, -1.0]))
    sfc = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    bank, rnea, model, data = sfc.euclidean_law()
    assert bank is sfc.bank.grid.compiled and rnea is pin.rnea and model is sfc.model
    ctc = sfc_pin.ComputedTorqueController(arm, 30.0, 11.0)
    outer, rnea, model, data = ctc.euclidean_law()
    assert data is ctc.data
    np.testing.assert_array_equal(rnea(model, data, q, v, outer(q_d - q, v, v_d, a_d)),
                                  ctc.torque(q, v, q_d, v_d, a_d))

    class Own(sfc_pin.ComputedTorqueController):
        def torque(self, q, v, q_d, v_d, a_d):
            return super().torque(q, v, q_d, v_d, a_d)

    assert Own(arm, 1.0, 1.0).euclidean_law() is None


def test_a_plant_with_its_own_advance_keeps_the_sample_loop(arm):
    """A subclass of the native plant overriding advance is advanced by it, sample by
    sample (its closed_loop is None)."""
    calls = []

    class Counted(PinocchioPlant):
        def advance(self, tau, dt):
            calls.append(dt)
            super().advance(tau, dt)

    res = simulate(Counted(arm, Friction.of(arm)), _sfc(arm)(), paper_trajectory(),
                   SimulationSettings(duration=0.1), q0=np.zeros(2))
    assert res.completed and len(calls) == 100
