"""The default design for any robot: its torque bound against simulated peaks, its payload
demand on y1, its sampling rule and its closing speed."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.control.allocation import payload_torque_bound
from sfc_pin.control.design import (
    CLOSING_SHARE,
    INNER_OUTPUT_MAX,
    MIN_CLOSING,
    PAYLOAD_DEMAND_FACTOR,
    _sampled_pd_radius,
    default_motion,
)
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections


@pytest.mark.parametrize("name", ["cicese_arm2", "ur5"])
def test_predicted_peak_bounds_the_simulated_torques(name):
    """On the nominal robot without friction, started on its motion, the peak torque of each
    joint stays below the design's a-priori bound (2 % slack for q differing from q_d)."""
    robot = sfc_pin.load_robot(name)
    motion = default_motion(robot, 4.0)
    law = sfc_pin.SFCTrackingController(robot, motion.design.bank)
    result = sfc_pin.simulate(sfc_pin.PinocchioPlant(robot), law, motion.trajectory,
                              sfc_pin.SimulationSettings(duration=4.0), q0=motion.start)
    peak = np.abs(result.tau).max(axis=0)
    assert np.all(peak <= 1.02 * motion.design.predicted_peak), (peak,
                                                                 motion.design.predicted_peak)


def test_payload_demand_is_on_the_held_output():
    """With a stated payload, each joint's y1 (the output Table 1 gives a large error at a
    zero rate) is at least PAYLOAD_DEMAND_FACTOR times the acceleration error the payload's
    torque causes along the motion, computed here from RNEA and CRBA, where the joint's own
    headroom allows it; without a payload the design does not change its bounds for it."""
    robot = sfc_pin.load_robot("ur5")
    motion = default_motion(robot, 10.0, payload=5.0)
    t = np.linspace(0.0, 10.0, 400)
    desired = motion.trajectory(t)
    q = robot.configuration(desired.q)
    torque = payload_torque_bound(robot, q, desired.v, desired.a, "tool0", 5.0)
    data = robot.model.createData()
    need = np.zeros(robot.nv)
    for qk, dk in zip(q, torque, strict=True):
        m = pin.crba(robot.model, data, qk)
        m = np.triu(m) + np.triu(m, 1).T
        need = np.maximum(need, np.abs(np.linalg.solve(m, dk)))
    y1 = np.array([p.output[0] for p in motion.design.bank.partitions])
    y2 = motion.design.output_bound
    met = y1 >= PAYLOAD_DEMAND_FACTOR * need * (1 - 1e-9)
    capped = np.isclose(y1, INNER_OUTPUT_MAX * y2)
    assert np.all(met | capped) and met.sum() >= 4, (y1, need)
    plain = default_motion(robot, 10.0)
    assert np.all(np.array([p.output[0] for p in plain.design.bank.partitions]) < y1 + 1e-9)


def test_sampling_rule_and_closing_speed():
    """omega dt stays at the rule's 0.06 (60 rad/s at 1 ms, 30 at 2 ms), the sampled loop's
    spectral radius is below 1 for it and above 1 for a rate far beyond it, and the rate
    breakpoint p1 (the closing speed of a large error) never passes the stated share of the
    URDF's velocity limit unless a payload demand raised y1."""
    robot = sfc_pin.load_robot("panda")
    for dt, top in ((1e-3, 60.0), (2e-3, 30.0)):
        design = default_motion(robot, 10.0, dt=dt).design
        assert design.omega.max() <= top + 1e-9
        assert _sampled_pd_radius(top**2, 2 * top, dt) < 1.0
    assert _sampled_pd_radius(3000.0**2, 6000.0, 1e-3) > 1.0
    design = default_motion(robot, 10.0).design
    vmax = np.array([j.velocity_limit for j in robot.joints])
    rate_p1 = np.array([p.error_rate[0] for p in design.bank.partitions])
    assert np.all(rate_p1 <= CLOSING_SHARE * vmax + 1e-12)
    assert np.allclose(design.closing_speed, rate_p1)


def test_design_told_the_payload_holds_the_ur5_at_its_rated_payload():
    """The UR5 carrying 5 kg at tool0 it does not know: the SFC whose design was told the
    range tracks within the 5 deg tolerance without saturating; the one whose design was not
    told loses the motion, and the verdict says so."""
    base = RunSpec(robot=RobotSpec("ur5"), imperfections=Imperfections(payload=5.0))
    told = execute(base.with_changes(design_payload=5.0))
    assert told.judgement.verdict.value == "ok" and told.metrics.saturated_any == 0.0
    assert math.degrees(told.metrics.rms_error.max()) < 4.0
    assert execute(base).judgement.verdict.value == "lost"


def test_a_large_start_error_closes_within_the_first_half_on_the_ur5():
    """The UR5 started 0.8 rad off its motion on every joint (alternating sign): every rate
    breakpoint is at least MIN_CLOSING, and over the second half of a 6 s run every joint's
    RMS error is below 1 deg with no sample saturated."""
    spec = RunSpec(robot=RobotSpec("ur5"), initial_error=(0.8,), duration=6.0)
    outcome = execute(spec)
    assert np.all(outcome.context.design.closing_speed >= MIN_CLOSING - 1e-12)
    assert np.all(np.degrees(outcome.metrics.rms_error) < 1.0), outcome.metrics.rms_error
    assert outcome.metrics.saturated_any == 0.0


def test_a_payload_beyond_every_joint_still_gives_a_finite_bank():
    """TALOS's arm on its full default motion with 3 kg stated: the feed-forward alone
    breaks the torque bound, so no joint has headroom to give the payload's demand; the
    design is still finite (the fallback bound) and says the bound is not met."""
    from sfc_pin.control.design import design_bank
    from sfc_pin.model.loading import default_locks
    from sfc_pin.model.trajectory import default_start, default_trajectory

    robot = sfc_pin.load_robot("talos_arm", lock_joints=default_locks("talos_arm"),
                               geometry=False)
    trajectory = default_trajectory(robot, default_start(robot))
    design = design_bank(robot, trajectory, 10.0, payload=3.0)
    assert not design.bound_met and np.all(np.isfinite(design.output_bound))
    for p in design.bank.partitions:
        assert np.all(np.isfinite([*p.error, *p.error_rate, *p.output]))
    assert any("cannot be met" in note for note in design.notes)


def test_a_stated_payload_changes_the_bank_not_the_motion():
    """The xArm7's default motion is the same whether its design is told 1.75 kg or not
    (it is fitted on the nominal design), while the told design's bounds are larger."""
    robot = sfc_pin.load_robot("xarm7", geometry=False)
    plain = default_motion(robot, 10.0)
    told = default_motion(robot, 10.0, payload=1.75)
    assert told.scale == plain.scale
    t = np.linspace(0.0, 10.0, 101)
    np.testing.assert_array_equal(told.trajectory(t).q, plain.trajectory(t).q)
    assert np.all(told.design.output_bound >= plain.design.output_bound - 1e-9)
    assert np.any(told.design.output_bound > plain.design.output_bound)


def test_near_origin_gains_keep_their_rule():
    """On the UR5 (shoulders with little headroom) and the Panda: per joint
    y1 / p1(error) = omega^2 and y1 / p1(rate) = 2 zeta omega with MIN_DAMPING <= zeta <= 1
    and omega >= MIN_OMEGA; a joint below critical damping has its closing speed at
    MIN_CLOSING, and the sampled loop converges at every joint's gains."""
    from sfc_pin.control.design import MIN_DAMPING, MIN_OMEGA

    for name in ("ur5", "panda"):
        design = default_motion(sfc_pin.load_robot(name, geometry=False), 10.0).design
        for p, w, z, c in zip(design.bank.partitions, design.omega, design.damping,
                              design.closing_speed, strict=True):
            y1 = p.output[0]
            assert y1 / p.error[0] == pytest.approx(w**2, rel=1e-9)
            assert y1 / p.error_rate[0] == pytest.approx(2 * z * w, rel=1e-9)
            assert MIN_DAMPING - 1e-12 <= z <= 1.0 and w >= MIN_OMEGA - 1e-9
            if z < 1.0:
                assert c == pytest.approx(MIN_CLOSING, rel=1e-9)
            assert _sampled_pd_radius(w**2, 2 * z * w, 1e-3) < 1.0
