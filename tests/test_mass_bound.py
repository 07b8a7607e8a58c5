"""The adaptive laws' payload estimate in a run is bounded by the heaviest payload the run's
motion carries inside 90 % of the torque limits (``control.design.motion_payload``)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.control.design import BOUND_SAMPLES, DEFAULT_MARGIN, motion_payload
from sfc_pin.model.loading import NoEffortLimitWarning
from sfc_pin.model.trajectory import default_trajectory
from sfc_pin.runs.execute import execute
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections


def _peak_share(robot: sfc_pin.Robot, frame: str, mass: float, traj, duration: float) -> float:
    """The largest |torque| / limit along the sampled motion of the robot with a point mass
    ``mass`` [kg] added at ``frame``'s origin (a model of its own, by RNEA)."""
    model = pin.Model(robot.model)
    fid = model.getFrameId(frame)
    joint = model.frames[fid].parentJoint
    model.inertias[joint] = model.inertias[joint] + model.frames[fid].placement.act(
        pin.Inertia(mass, np.zeros(3), np.zeros((3, 3))))
    data = model.createData()
    desired = traj(np.linspace(0.0, duration, BOUND_SAMPLES))
    q = robot.configuration(desired.q)
    tau = np.array([pin.rnea(model, data, *row) for row in zip(q, desired.v, desired.a,
                                                                     strict=True)])
    return float(np.max(np.abs(tau) / robot.effort_limit))


def test_the_bound_is_the_payload_that_reaches_the_margin():
    """With the bound's mass at the frame the motion's torque reaches 90 % of a limit and no
    more; 1 % more mass passes it (checked by RNEA of a model carrying the mass)."""
    robot = sfc_pin.load_robot("ur5", geometry=False)
    traj = default_trajectory(robot)
    bound = motion_payload(robot, traj, 4.0, "tool0")
    assert 0 < bound < 50
    assert _peak_share(robot, "tool0", bound, traj, 4.0) == pytest.approx(DEFAULT_MARGIN, abs=1e-9)
    assert _peak_share(robot, "tool0", 1.01 * bound, traj, 4.0) > DEFAULT_MARGIN


def test_a_motion_without_a_limited_joint_gives_no_bound():
    """A robot without effort limits carries any payload: no bound (inf)."""
    with pytest.warns(NoEffortLimitWarning):
        robot = sfc_pin.load_robot("double_pendulum_continuous", geometry=False)
    assert not np.isfinite(robot.effort_limit).any()
    assert motion_payload(robot, default_trajectory(robot), 2.0) == math.inf


@pytest.mark.parametrize("law", ["sfc-adaptive", "ctc-adaptive"])
def test_an_adaptive_run_bounds_its_estimate_by_the_motion(law):
    """A run's adaptive law gets (0, the motion's payload) as its mass bounds, and its notes
    say so; a law that estimates nothing gets no bound."""
    imp = Imperfections(payload=3.0, payload_frame="panda_hand_tcp")
    spec = RunSpec(robot=RobotSpec("panda"), controller=law, imperfections=imp, duration=2.0)
    context = prepare(spec)
    expected = motion_payload(context.robot, context.trajectory, 2.0, "panda_hand_tcp")
    assert context.mass_bound == pytest.approx(expected, rel=1e-12) and expected > 3.0
    assert f"the payload estimate is bounded by {expected:.3g} kg" in " ".join(context.notes)
    outcome = execute(spec.with_changes(duration=0.05))
    assert outcome.controller.mass_bounds[1] == pytest.approx(
        motion_payload(context.robot, outcome.context.trajectory, 0.05, "panda_hand_tcp"))
    assert prepare(spec.with_changes(controller="sfc")).mass_bound == math.inf


def test_the_bound_holds_the_panda_delayed_with_heavier_links():
    """The Panda with 3 kg, a 12-bit encoder, 2 samples of delay and links 20 % heavier under
    sfc-adaptive: ok, at most 1 % of samples saturated. Without the bound the estimate took
    the heavier links for a payload of 5.3-6.3 kg, whose wrist inertia (1.6 times the
    truth's) set panda_joint5 and 6 oscillating at 20-50 Hz: 7 % saturated, degraded. Before
    its mass gain started at the exact-sensing value, panda_joint4 swung by 51.9 deg in the
    first 3 s (degraded for that swing)."""
    imp = Imperfections(payload=3.0, payload_frame="panda_hand_tcp", encoder=4096, delay=2,
                        mass_scale=1.2)
    outcome = execute(RunSpec(robot=RobotSpec("panda"), controller="sfc-adaptive",
                              imperfections=imp, duration=10.0))
    assert outcome.judgement.verdict.value == "ok"
    assert outcome.metrics.saturated_any <= 0.01
    assert outcome.controller.estimate <= outcome.controller.mass_bounds[1]
