"""One run description: RunSpec's checks and JSON round trip, the verdict, the start error,
and one executor that gives the same numbers as a hand-built simulation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.runs.execute import build, execute, start_offset
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.runs.verdict import LOST_FACTOR, Verdict, judge
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.result import TrackingMetrics
from sfc_pin.simulation.simulator import SimulationSettings, simulate

ARM = RobotSpec("cicese_arm2")


def test_spec_round_trips_through_json():
    """to_dict -> JSON -> from_dict gives an equal spec, imperfections (extra friction, jitter,
    drops and their seed) included."""
    spec = RunSpec(robot=RobotSpec("panda", ("panda_finger_joint1",), False), controller="ctc",
                   kp=(100.0,), kv=(20.0,),
                   imperfections=Imperfections(payload=1.5, delay=2, extra_friction=(1.0, 0.5),
                                               jitter=2e-4, drop_rate=0.05, seed=4),
                   initial_error=(0.1, -0.2), duration=3.0, transient=1.0,
                   tolerance=0.01, design_payload=2.0)
    record = json.loads(json.dumps(spec.to_dict()))
    assert record == spec.to_dict()  # plain data: lists where JSON has lists
    again = RunSpec.from_dict(record)
    assert again == spec


@pytest.mark.parametrize(("changes", "match"), [
    ({"controller": "pid"}, r"controller: unknown law 'pid'; laws are: sfc, ctc"),
    ({"plant": "bullet"}, r"plant: unknown plant 'bullet'; plants are: native"),
    ({"kp": (100.0,)}, r"kp, kv: sfc takes its gains from the fuzzy bank"),
    ({"controller": "ctc", "kp": (-1.0,)}, r"kp: expected finite numbers > 0, got \(-1.0,\)"),
    ({"initial_error": (math.nan,)}, r"initial_error: expected finite numbers"),
    ({"transient": 10.0}, r"transient: expected 0 <= transient < duration"),
    ({"tolerance": 0.0}, r"tolerance: expected a finite number > 0, got 0.0"),
    ({"substeps": 0}, r"substeps: expected an integer >= 1"),
    ({"trajectory": ""}, r"trajectory: expected a word or a file path"),
])
def test_spec_refuses_bad_fields_by_name(changes, match):
    """Every bad field raises SettingsError naming the field and what it expected."""
    with pytest.raises(SettingsError, match=match):
        RunSpec(robot=ARM, **changes)


def test_from_dict_refuses_unknown_fields():
    """A record with a field RunSpec does not have is refused, the field named."""
    data = RunSpec(robot=ARM).to_dict() | {"gain": 3}
    with pytest.raises(SettingsError, match=r"run: unknown field\(s\) gain"):
        RunSpec.from_dict(data)


def test_start_offset_alternates_one_value_and_checks_sizes():
    """One value is spread with alternating sign; a list must have one value per joint."""
    assert start_offset((0.8,), 4).tolist() == [0.8, -0.8, 0.8, -0.8]
    assert start_offset((), 3).tolist() == [0.0, 0.0, 0.0]
    assert start_offset((0.1, 0.2), 2).tolist() == [0.1, 0.2]
    with pytest.raises(SettingsError, match=r"initial_error: expected one value or 3"):
        start_offset((0.1, 0.2), 3)


def _metrics(rms: list[float]) -> TrackingMetrics:
    a = np.array(rms)
    return TrackingMetrics(transient=0.0, rms_error=a, max_error=a, relative_rms_error=a,
                           peak_torque=a, torque_limit=a, saturated_fraction=0 * a)


def test_verdict_thresholds_per_joint_unit():
    """ok within the tolerance, degraded beyond it, lost beyond LOST_FACTOR times it;
    prismatic joints are judged against the metre tolerance."""
    units = ("rad", "m")
    assert judge(_metrics([0.01, 0.005]), units, 0.02, 0.01).verdict is Verdict.OK
    worse = judge(_metrics([0.01, 0.02]), units, 0.02, 0.01)
    assert worse.verdict is Verdict.DEGRADED and worse.worst == 1
    lost = judge(_metrics([0.02 * LOST_FACTOR * 1.01, 0.0]), units, 0.02, 0.01)
    assert lost.verdict is Verdict.LOST and lost.worst == 0
    assert judge(_metrics([0.0, 0.0]), units, 0.02, 0.01,
                 completed=False).verdict is Verdict.LOST


def test_executor_equals_a_hand_built_run_and_judges_a_lost_one():
    """The paper's arm, paper bank, eq. (9) from rest over 1 s: execute() gives the numbers
    of a simulation built by hand, and the verdict is lost (the 90 deg start is not closed
    in 1 s: the window's RMS error is beyond ten tolerances), with a warning naming the
    joint."""
    spec = RunSpec(robot=ARM, trajectory="paper", bank="paper", duration=1.0, transient=0.5)
    outcome = execute(spec)
    robot = load_robot("cicese_arm2")
    plant = PinocchioPlant(robot, Friction.of(robot))
    law = SFCTrackingController(robot, SectorialFuzzyBank.paper(names=robot.joint_names))
    hand = simulate(plant, law, paper_trajectory(), SimulationSettings(1.0, 1e-3),
                    q0=np.zeros(2))
    np.testing.assert_array_equal(outcome.result.error, hand.error)
    rms = hand.metrics(0.5).rms_error
    assert rms.max() > LOST_FACTOR * spec.tolerance
    assert outcome.judgement.verdict is Verdict.LOST
    worst = hand.joint_names[int(np.argmax(rms))]
    assert outcome.warning is not None and outcome.warning.startswith(f"joint {worst!r}")
    record = outcome.to_dict()
    assert record["verdict"] == "lost" and RunSpec.from_dict(record["run"]) == spec
    assert record["tolerance"][worst] == pytest.approx(math.degrees(spec.tolerance))


def test_extra_friction_reaches_the_plant_never_the_law():
    """extra_friction (1.5 N m, 0.4 N m s/rad) with --compensate-friction: the plant's
    friction is the arm's plus the extra on both joints; the law, its compensation (the
    arm's own friction, written out here) and so its torque at any state are those of the run
    without it; with the robot's friction off the plant keeps the extra alone."""
    spec = RunSpec(robot=ARM, controller="ctc", compensate_friction=True, duration=0.2,
                   imperfections=Imperfections(extra_friction=(1.5, 0.4)))
    context = prepare(spec)
    extra, plain = build(spec, context), build(spec.with_changes(imperfections=Imperfections()),
                                               context)
    np.testing.assert_allclose(extra.plant.friction.viscous, [2.288 + 0.4, 0.175 + 0.4])
    np.testing.assert_allclose(extra.plant.friction.coulomb, [7.17 + 1.5, 1.734 + 1.5])
    np.testing.assert_allclose(extra.plant.friction.static_neg, [12.00 + 1.5, 1.45 + 1.5])
    for run in (extra, plain):
        assert run.controller.friction.viscous == (2.288, 0.175)
        assert run.controller.friction.coulomb == (7.17, 1.734)
        run.controller.reset(spec.dt)
    rng = np.random.default_rng(5)
    for _ in range(5):
        q, v, qd, vd, ad = rng.uniform(-1, 1, (5, 2))
        np.testing.assert_array_equal(extra.controller.torque(q, v, qd, vd, ad),
                                      plain.controller.torque(q, v, qd, vd, ad))
    alone = build(spec.with_changes(friction=False), context).plant.friction
    assert alone.viscous == (0.4, 0.4) and alone.coulomb == (1.5, 1.5)
    assert build(spec.with_changes(friction=False, imperfections=Imperfections()),
                 context).plant.friction == Friction.none(2)


def test_initial_error_moves_the_start():
    """initial_error is added to the motion's start: the first recorded error changes by
    minus it (alternating sign)."""
    spec = RunSpec(robot=ARM, trajectory="paper", bank="paper", duration=0.01)
    plain = execute(spec).result.error[0]
    moved = execute(spec.with_changes(initial_error=(0.3,))).result.error[0]
    np.testing.assert_allclose(moved - plain, [-0.3, 0.3], atol=1e-12)


def test_unstable_bank_from_a_file_is_refused_for_every_law(tmp_path):
    """A bank file that fails the stability conditions is refused whichever law takes it
    (the campaign and track alike), and runs with a warning when allowed."""
    from sfc_pin.fuzzy.config import bank_to_toml
    from sfc_pin.fuzzy.rules import JointPartition

    mirrored = SectorialFuzzyBank([  # Table 1 with its columns mirrored
        JointPartition(p.error, p.error_rate, p.output,
                       tuple(tuple(row[::-1]) for row in p.rules), p.name)
        for p in SectorialFuzzyBank.paper().partitions])
    bad = tmp_path / "mirrored.toml"
    bad.write_text(bank_to_toml(mirrored))
    for law in ("sfc", "ctc-bounded"):
        spec = RunSpec(robot=ARM, controller=law, trajectory="paper", bank=str(bad),
                       duration=0.01)
        with pytest.raises(SettingsError, match=r"fails the conditions of the stability proof"):
            execute(spec)
    with pytest.warns(UserWarning, match=r"fails the conditions"):
        execute(RunSpec(robot=ARM, trajectory="paper", bank=str(bad), duration=0.01,
                        allow_unstable=True))


def test_limits_flag_reaches_the_plant():
    """limits=True gives the plant the URDF's position stops, limits=False none; the JSON
    counts the samples on a stop per joint."""
    from sfc_pin.runs.execute import build
    from sfc_pin.runs.prepare import prepare

    spec = RunSpec(robot=ARM, trajectory="paper", bank="paper", duration=0.01)
    context = prepare(spec)
    on = build(spec, context).plant
    off = build(spec.with_changes(limits=False), context).plant
    assert np.allclose(on.position_limits[1], [j.upper for j in context.robot.joints])
    assert on.limited.all() and not off.limited.any()
    assert execute(spec, context=context).to_dict()["limit_hits"] == {"shoulder": 0,
                                                                      "elbow": 0}


@pytest.mark.parametrize("law", ["ctc-adaptive", "sfc-adaptive"])
def test_adaptive_laws_by_name_estimate_the_run_payload(law):
    """The adaptive laws run by name at the run's payload frame; the JSON's ``adaptive``
    record starts at 0 kg and ends near the plant's 0.5 kg (no friction, default motion);
    the estimate per sample is the outcome's payload_estimate."""
    spec = RunSpec(robot=ARM, controller=law, friction=False, duration=6.0,
                   imperfections=Imperfections(payload=0.5, payload_frame="tool"))
    outcome = execute(spec)
    record = outcome.to_dict()["adaptive"]
    assert record["frame"] == "tool" and record["initial_kg"] == 0.0
    assert record["final_kg"] == pytest.approx(0.5, rel=0.02)
    estimate = outcome.payload_estimate
    assert estimate is not None and estimate.shape == outcome.result.t.shape
    assert outcome.judgement.verdict is Verdict.OK
