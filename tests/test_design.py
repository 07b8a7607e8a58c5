"""The default design for any robot: its torque bound against simulated peaks, its payload
demand on y1, its sampling rule and its closing speed."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.control.design import (
    CLOSING_SHARE,
    DEFAULT_MARGIN,
    INNER_OUTPUT_MAX,
    MIN_CLOSING,
    PAYLOAD_DEMAND_FACTOR,
    STIFF_COUNTS,
    STIFF_ERROR,
    STIFF_OMEGA_DT,
    _sampled_pd_radius,
    carried_payload,
    default_motion,
    design_bank,
    stiff_omega,
)
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections


@pytest.mark.parametrize("name", ["cicese_arm2", "ur5"])
def test_predicted_peak_bounds_the_simulated_torques(name):
    """On the nominal robot without friction, started on its motion, the peak torque of each
    joint stays below the design's a-priori bound (2 % slack for q differing from q_d)."""
    robot = sfc_pin.load_robot(name, geometry=False)
    motion = default_motion(robot, 4.0)
    law = sfc_pin.SFCTrackingController(robot, motion.design.bank)
    result = sfc_pin.simulate(sfc_pin.PinocchioPlant(robot), law, motion.trajectory,
                              sfc_pin.SimulationSettings(duration=4.0), q0=motion.start)
    peak = np.abs(result.tau).max(axis=0)
    assert np.all(peak <= 1.02 * motion.design.predicted_peak), (peak,
                                                                 motion.design.predicted_peak)


def _payload_acceleration_error(robot, q, v, a, frame, mass):
    """``|M^-1 (RNEA with the payload - RNEA without)|`` per sample [rad/s^2], from a robot
    carrying the payload as a body (not from the design's Jacobian formula)."""
    from sfc_pin.model.mismatch import with_payload

    loaded = with_payload(robot, mass, frame)
    data, data_p = robot.model.createData(), loaded.model.createData()
    out = []
    for qk, vk, ak in zip(q, v, a, strict=True):
        extra = pin.rnea(loaded.model, data_p, qk, vk, ak) - pin.rnea(robot.model, data, qk, vk, ak)
        m = pin.crba(robot.model, data, qk)
        out.append(np.abs(np.linalg.solve(np.triu(m) + np.triu(m, 1).T, extra)))
    return np.array(out)


def test_payload_demand_is_on_the_held_output():
    """With a stated payload, each joint's y1 (the output Table 1 gives a large error at a
    zero rate) is at least PAYLOAD_DEMAND_FACTOR times the acceleration error the payload
    causes along the motion, computed here from RNEA of the robot carrying it and CRBA, where
    the joint's own headroom allows it; without a payload (and not sized for the carried
    one) the design's y1 are no larger."""
    robot = sfc_pin.load_robot("ur5", geometry=False)
    motion = default_motion(robot, 10.0)
    design = design_bank(robot, motion.trajectory, 10.0, payload=5.0)
    t = np.linspace(0.0, 10.0, 400)
    desired = motion.trajectory(t)
    q = robot.configuration(desired.q)
    need = _payload_acceleration_error(robot, q, desired.v, desired.a, "tool0", 5.0).max(axis=0)
    y1 = np.array([p.output[0] for p in design.bank.partitions])
    y2 = design.output_bound
    met = y1 >= PAYLOAD_DEMAND_FACTOR * need * (1 - 1e-6)
    capped = np.isclose(y1, INNER_OUTPUT_MAX * y2)
    assert np.all(met | capped) and met.sum() >= 4, (y1, need)
    plain = design_bank(robot, motion.trajectory, 10.0, payload=0.0)
    assert np.all(np.array([p.output[0] for p in plain.bank.partitions]) < y1 + 1e-9)


@pytest.mark.parametrize("name", ["ur5", "panda", "cicese_arm2"])
def test_the_default_design_is_sized_for_the_heaviest_payload_the_motion_carries(name):
    """``carried_payload`` is the mass at the tip frame at which the robot carrying it as a
    body (RNEA) first reaches DEFAULT_MARGIN of an effort limit along the motion: exactly
    there at that mass, beyond at 1 % more; the default design is sized for it, the same
    design as one stated that payload."""
    from sfc_pin.model.mismatch import tip_frame, with_payload

    robot = sfc_pin.load_robot(name, geometry=False)
    motion = default_motion(robot, 10.0)
    frame = tip_frame(robot)
    t = np.linspace(0.0, 10.0, 400)
    desired = motion.trajectory(t)
    q = robot.configuration(desired.q)
    heaviest = carried_payload(robot, q, desired.v, desired.a, frame)
    assert 0.0 < heaviest < 100.0

    def worst_share(mass):
        loaded = with_payload(robot, mass, frame)
        data = loaded.model.createData()
        tau = np.array([pin.rnea(loaded.model, data, *x)
                        for x in zip(q, desired.v, desired.a, strict=True)])
        return np.max(np.abs(tau) / (DEFAULT_MARGIN * robot.effort_limit))

    assert worst_share(heaviest) == pytest.approx(1.0, abs=1e-9)
    assert worst_share(1.01 * heaviest) > 1.0
    assert motion.design.payload == pytest.approx(heaviest, rel=1e-12)
    stated = default_motion(robot, 10.0, payload=heaviest)
    np.testing.assert_array_equal(stated.design.output_bound, motion.design.output_bound)


def test_sampling_rule_and_closing_speed():
    """omega dt stays at the rule's 0.06 (60 rad/s at 1 ms, 30 at 2 ms), the sampled loop's
    spectral radius is below 1 for it and above 1 for a rate far beyond it, and the rate
    breakpoint p1 (the closing speed of a large error) never passes the stated share of the
    URDF's velocity limit unless a payload demand raised y1."""
    robot = sfc_pin.load_robot("panda", geometry=False)
    for dt, top in ((1e-3, 60.0), (2e-3, 30.0)):
        design = default_motion(robot, 10.0, dt=dt, stiffen=False).design
        assert design.omega.max() <= top + 1e-9
        assert _sampled_pd_radius(top**2, 2 * top, dt) < 1.0
        stiff = default_motion(robot, 10.0, dt=dt).design  # light joints up to 0.15 / dt
        assert design.omega.max() < stiff.omega.max() <= STIFF_OMEGA_DT / dt + 1e-9
        assert _sampled_pd_radius((STIFF_OMEGA_DT / dt)**2, 2 * STIFF_OMEGA_DT / dt, dt) < 1.0
    assert _sampled_pd_radius(3000.0**2, 6000.0, 1e-3) > 1.0
    design = design_bank(robot, default_motion(robot, 10.0).trajectory, 10.0, payload=0.0)
    vmax = np.array([j.velocity_limit for j in robot.joints])
    rate_p1 = np.array([p.error_rate[0] for p in design.bank.partitions])
    assert np.all(rate_p1 <= CLOSING_SHARE * vmax + 1e-12)
    assert np.allclose(design.closing_speed, rate_p1)


@pytest.mark.parametrize(("name", "frame", "mass"), [("ur5", "tool0", 5.0),
                                                     ("panda", "panda_hand_tcp", 3.0)])
def test_the_untold_default_design_holds_a_rated_payload(name, frame, mass):
    """A rated payload the controller is not told (UR5 5 kg at tool0, Panda 3 kg at its
    TCP): the default design, sized for what the motion can carry, tracks within 4 deg
    without saturating; the same law with bounds sized for no payload loses the motion."""
    base = RunSpec(robot=RobotSpec(name),
                   imperfections=Imperfections(payload=mass, payload_frame=frame))
    held = execute(base)
    assert held.judgement.verdict.value == "ok" and held.metrics.saturated_any == 0.0
    assert math.degrees(held.metrics.rms_error.max()) < 4.0
    robot = held.context.robot
    unsized = design_bank(robot, held.context.trajectory, base.duration, payload=0.0)
    from sfc_pin.model.mismatch import with_payload

    law = sfc_pin.SFCTrackingController(robot, unsized.bank)
    result = sfc_pin.simulate(sfc_pin.PinocchioPlant(with_payload(robot, mass, frame)), law,
                              held.context.trajectory,
                              sfc_pin.SimulationSettings(duration=base.duration),
                              q0=held.context.start)
    late = result.t >= base.duration / 2
    assert np.degrees(np.sqrt(np.mean(result.error[late] ** 2, axis=0))).max() > 20.0


@pytest.mark.slow
def test_the_told_design_holds_the_ur5_for_a_minute():
    """The UR5 with 5 kg at tool0 and its design told it, over 60 s: the design is made for
    the whole motion (it used to depart after about 17 s), ``ok`` with its worst joint's RMS
    error within 1.5 times that of the 10 s run."""
    base = RunSpec(robot=RobotSpec("ur5"), design_payload=5.0,
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0"))
    short, long = execute(base), execute(base.with_changes(duration=60.0))
    assert long.judgement.verdict.value == "ok" and long.metrics.saturated_any == 0.0
    assert long.metrics.rms_error.max() <= 1.5 * short.metrics.rms_error.max()


def test_a_large_start_error_closes_within_the_first_half_on_the_ur5():
    """The UR5 started 0.8 rad off its motion on every joint (alternating sign): every rate
    breakpoint is at least MIN_CLOSING, and over the second half of a 6 s run every joint's
    RMS error is below 1 deg with under 1 % of the samples saturated (the bounds are sized
    for the payload the motion can carry, which a large error may briefly use)."""
    spec = RunSpec(robot=RobotSpec("ur5"), initial_error=(0.8,), duration=6.0)
    outcome = execute(spec)
    assert np.all(outcome.context.design.closing_speed >= MIN_CLOSING - 1e-12)
    assert np.all(np.degrees(outcome.metrics.rms_error) < 1.0), outcome.metrics.rms_error
    assert outcome.metrics.saturated_any < 0.01


def test_a_payload_beyond_every_joint_still_gives_a_finite_bank():
    """TALOS's arm on its full default motion with 3 kg stated: the feed-forward alone
    breaks the torque bound, so no joint has headroom to give the payload's demand; the
    design is still finite (the fallback bound) and says the bound is not met."""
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
    """The xArm7's default motion is the same whether its design is told a payload heavier
    than the one it is sized for untold or not (it is fitted on the nominal design), while
    the told design's outputs (y1, y2) are no smaller and some larger (its stiffened joints'
    y2 are their own headroom either way)."""
    robot = sfc_pin.load_robot("xarm7", geometry=False)
    plain = default_motion(robot, 10.0)
    told = default_motion(robot, 10.0, payload=plain.design.payload + 1.0)
    assert told.scale == plain.scale
    t = np.linspace(0.0, 10.0, 101)
    np.testing.assert_array_equal(told.trajectory(t).q, plain.trajectory(t).q)
    outputs = [np.array([p.output for p in m.design.bank.partitions]) for m in (plain, told)]
    assert np.all(outputs[1] >= outputs[0] - 1e-9) and np.any(outputs[1] > outputs[0] + 1e-9)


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


def test_noise_torque_grows_with_the_quantisation_and_is_zero_for_exact_sensing():
    """The torque noise the gains pass: zero for an exact sensor, NOISE_SIGMAS standard
    deviations of |M_jj| sigma_Phi with sigma_Phi from the estimator's own steady-state
    errors, larger for a 1024- than a 4096-count encoder and for larger gains."""
    from sfc_pin.control.design import NOISE_SIGMAS, noise_torque
    from sfc_pin.simulation.sensing import EncoderSensor

    abs_m = np.abs(np.array([[[2.0, 0.5], [0.5, 0.3]], [[1.5, 0.2], [0.2, 0.4]]]))
    assert np.all(noise_torque(abs_m, None, 60.0) == 0.0)
    fine, coarse = EncoderSensor(4096, 1e-3).noise, EncoderSensor(1024, 1e-3).noise
    sigma = math.hypot(60.0**2 * fine.position_std, 120.0 * fine.velocity_std)
    np.testing.assert_allclose(noise_torque(abs_m, fine, 60.0),
                               NOISE_SIGMAS * sigma * np.array([2.0, 0.4]))
    assert np.all(noise_torque(abs_m, coarse, 60.0) > noise_torque(abs_m, fine, 60.0))
    assert np.all(noise_torque(abs_m, fine, 30.0) < noise_torque(abs_m, fine, 60.0))


@pytest.mark.slow
def test_a_coarse_encoder_keeps_the_payload_bounds_within_their_headroom(tmp_path):
    """The UR5 with 5 kg at tool0 it is not told, through a 1024-count encoder: the default
    design, told the sensor's noise, stays within its tolerance with at most 3 % of its
    samples saturated (0.8 %; 5.1 % and degraded before its near-origin frequency was held
    below the velocity estimate's bandwidth), while the same design made as for exact
    sensing lets the noise saturate more than 20 %. The state from the Kalman filter, whose
    noise the design is told (the observer, told the torque, passes less: 3.5 % there)."""
    from sfc_pin.fuzzy.config import bank_to_toml

    spec = RunSpec(robot=RobotSpec("ur5"),
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                               encoder=1024, velocity_estimator="kalman"))
    told = execute(spec)
    assert np.max(told.judgement.ratio) < 1.0
    assert np.max(told.judgement.peak_ratio) < 4.0
    assert told.metrics.saturated_any < 0.03
    assert told.judgement.verdict.value == "ok"
    exact = design_bank(told.context.robot, told.context.trajectory, spec.duration,
                        payload_frame="tool0")
    bank = tmp_path / "exact.toml"
    bank.write_text(bank_to_toml(exact.bank))
    blind = execute(spec.with_changes(bank=str(bank)))
    assert blind.metrics.saturated_any > 0.2


@pytest.mark.parametrize("name", ["ur5", "panda", "ur10"])
@pytest.mark.parametrize("encoder", [4096, 1024])
def test_the_near_origin_frequency_stays_below_the_velocity_estimates_bandwidth(name, encoder,
                                                                               monkeypatch):
    """Under an encoder's noise every joint's near-origin frequency, read from its bank as
    sqrt(y1 / p1(error)) (Phi's slope in e at the origin), is at most ESTIMATOR_SHARE of the
    estimate's bandwidth sigma_v / sigma_q, except a stiffened light joint whose inner cell
    ends within RING_COUNTS quantisation steps: at most STIFF_ESTIMATOR_SHARE of it (the
    UR5's and the Panda's last joints; none of the UR10's wrists, whose inner cells span
    50-130 counts). A joint the uncapped design leaves below the quarter keeps its
    frequency; at 1024 counts the quarter binds below the base 60 rad/s; inf without noise."""
    import sfc_pin.control.design as design_module
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = sfc_pin.load_robot(name, geometry=False)
    noise = EncoderSensor(encoder, 1e-3).noise
    bandwidth = noise.velocity_std / noise.position_std
    cap = design_module.ESTIMATOR_SHARE * bandwidth

    def bank():
        return default_motion(robot, 10.0, noise=noise).design.bank

    parts = bank().partitions
    w = np.array([math.sqrt(p.output[0] / p.error[0]) for p in parts])
    inner = np.array([p.error[0] for p in parts]) / noise.resolution  # [counts]
    monkeypatch.setattr(design_module, "ESTIMATOR_SHARE", math.inf)
    monkeypatch.setattr(design_module, "STIFF_ESTIMATOR_SHARE", math.inf)
    free = np.array([math.sqrt(p.output[0] / p.error[0]) for p in bank().partitions])
    past = w > cap * (1 + 1e-9)
    assert np.all(w <= design_module.STIFF_ESTIMATOR_SHARE * bandwidth * (1 + 1e-9))
    assert np.all(inner[past] <= design_module.RING_COUNTS * (1 + 1e-9))
    assert past.any() == (name != "ur10")  # the last joint of the UR5 and of the Panda
    np.testing.assert_allclose(w[free <= cap], free[free <= cap], rtol=1e-9)
    assert np.any((free > cap) & (free <= 60.0 + 1e-9)) == (encoder == 1024)
    assert design_module.estimator_omega(None) == math.inf


@pytest.mark.parametrize(("name", "frame", "mass", "friction", "verdicts"),
                         [("ur5", "tool0", 5.0, (3.0, 2.0), ("ok", "degraded")),
                          ("panda", "panda_hand_tcp", 3.0, (1.0, 0.5), ("ok",))])
def test_stiffened_joints_hold_unknown_friction_under_a_12_bit_encoder(name, frame, mass,
                                                                       friction, verdicts):
    """A 4096-count encoder, friction on every joint the model does not know and the payload
    not told: the default SFC's verdict is among ``verdicts`` (the UR5 at 3 N m + 2 N m s/rad
    measured degraded at 5.87 deg, the Panda at 1 N m + 0.5 N m s/rad ok at 1.18 deg). With
    their stiffened last joints held to a quarter of the estimate's bandwidth the UR5 was lost
    (42.5 deg) and the Panda degraded (6.39 deg)."""
    spec = RunSpec(robot=RobotSpec(name), imperfections=Imperfections(
        payload=mass, payload_frame=frame, encoder=4096, extra_friction=friction))
    assert execute(spec).judgement.verdict.value in verdicts


@pytest.mark.parametrize("encoder", [None, 4096, 1024])
def test_under_an_encoder_no_outer_cell_is_steeper_than_the_inner_one(encoder):
    """The UR10's default design: under an encoder every joint's output bound y2 is at most
    RATE_SPREAD times its y1, so that Phi's slope in e' between the inner and the outer cell,
    (y2 - y1) / (p2(rate) - p1(rate)), is at most the near-origin one, y1 / p1(rate); exact
    sensing leaves its light wrists their headroom (wrist_3's y2 is then 48 times y1)."""
    import sfc_pin.control.design as design_module
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = sfc_pin.load_robot("ur10", geometry=False)
    noise = None if encoder is None else EncoderSensor(encoder, 1e-3).noise
    parts = default_motion(robot, 10.0, noise=noise).design.bank.partitions
    ratio = np.array([p.output[1] / p.output[0] for p in parts])
    slope = np.array([(p.output[1] - p.output[0]) / (p.error_rate[1] - p.error_rate[0])
                      / (p.output[0] / p.error_rate[0]) for p in parts])
    if encoder is None:
        assert ratio.max() > 10
    else:
        assert np.all(ratio <= design_module.RATE_SPREAD * (1 + 1e-12))
        assert np.all(slope <= 1 + 1e-9)


@pytest.mark.slow
def test_the_ur10s_last_wrist_holds_under_a_12_bit_encoder():
    """The UR10 with 5 kg at tool0 it is not told, 4096 counts, the default SFC: wrist_3's
    RMS error within its 5 deg tolerance and the run not lost (measured 3.4 deg, degraded at
    6.4 deg on wrist_2: the payload's own error under gains the noise caps). With its whole
    headroom as output bound wrist_3 chattered at 30 Hz between +-19 N m and lost the motion
    (46 deg)."""
    spec = RunSpec(robot=RobotSpec("ur10"), controller="sfc",
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                               encoder=4096))
    outcome = execute(spec)
    assert math.degrees(outcome.metrics.rms_error[-1]) < 5.0
    assert outcome.judgement.verdict.value != "lost"


@pytest.mark.slow
def test_the_adaptive_sfc_holds_a_coarse_encoder_within_a_third_of_a_degree():
    """The UR5 with 5 kg at tool0 it is not told, through a 1024-count encoder, under
    sfc-adaptive: ok, within 0.3 deg (worst joint's RMS over the second half; 0.75 deg before
    its bank's frequency was capped, 0.19 deg after, 0.085 deg with the noise bias removed
    from its mass update), the elbow's sag before the window within 4 tolerances (32.6 deg,
    degraded, before its mass gain started at the exact-sensing value), at most 1.5 % of its
    samples saturated (1.04 %; 0.22 % with the sag)."""
    spec = RunSpec(robot=RobotSpec("ur5"), controller="sfc-adaptive",
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0",
                                               encoder=1024))
    outcome = execute(spec)
    assert math.degrees(np.max(outcome.metrics.rms_error)) < 0.3
    assert outcome.judgement.verdict.value == "ok"
    assert outcome.metrics.saturated_any <= 0.015


def _motion_inertia(robot, motion, samples=50):
    """|M(q_d(t))| at ``samples`` instants of ``motion``'s trajectory over 10 s [kg m^2]."""
    data = robot.model.createData()
    q = motion.trajectory(np.linspace(0.0, 10.0, samples)).q
    return np.array([np.abs(pin.crba(robot.model, data, qk)) for qk in q])


@pytest.mark.parametrize("encoder", [None, 4096, 1024])
def test_light_joints_get_the_stiffness_their_limit_sets_within_the_noise(encoder):
    """stiff_omega on the Panda's motion: every limited joint gets at least the base omega and
    at most 0.15 / dt; a joint raised above the base reaches exactly the torque stiffness
    min_t M_jj omega^2 = 10 % of its limit per STIFF_ERROR (or per STIFF_COUNTS counts when
    coarser), unless a cap holds it, where the noise its gains pass reaches some joint's
    10 % budget; below every cap no joint's budget is passed."""
    from sfc_pin.control.design import NOISE_SIGMAS
    from sfc_pin.simulation.sensing import EncoderSensor

    robot = sfc_pin.load_robot("panda", geometry=False)
    abs_m = _motion_inertia(robot, default_motion(robot, 10.0, stiffen=False))
    limit = robot.effort_limit
    noise = None if encoder is None else EncoderSensor(encoder, 1e-3).noise
    w = stiff_omega(abs_m, limit, DEFAULT_MARGIN, 1e-3, noise, 60.0)
    assert np.all(w >= 60.0) and np.all(w <= 150.0 + 1e-9)
    budget = (1 - DEFAULT_MARGIN) * limit
    error = STIFF_ERROR if noise is None else max(STIFF_ERROR, STIFF_COUNTS * noise.resolution)
    light = np.diagonal(abs_m, axis1=1, axis2=2).min(axis=0)
    for j in np.flatnonzero(w > 60.0 + 1e-9):
        passed = 0.0 if noise is None else NOISE_SIGMAS * math.hypot(
            w[j]**2 * noise.position_std, 2 * w[j] * noise.velocity_std) * \
            np.max(abs_m[:, :, j], axis=0) / budget
        assert np.all(passed <= 1 + 1e-9)
        stiffness = light[j] * w[j]**2 * error / budget[j]
        assert stiffness == pytest.approx(1.0, rel=1e-9) or \
            w[j] == pytest.approx(150.0, rel=1e-9) or np.max(passed) == pytest.approx(1.0)
    assert np.any(w > 60.0 + 1e-9)  # the hand's last joint, 0.007 kg m^2 against 12 N m


def test_the_stiff_light_joints_hold_friction_the_model_does_not_know(tmp_path):
    """The Panda with 3 kg at its TCP it is not told and 1 N m + 0.5 N m s/rad of friction on
    every joint its model does not know: the default design (light joints stiffened) is ok
    within 2 deg, the same design without the stiffening leaves the last joint beyond 5 deg."""
    from sfc_pin.fuzzy.config import bank_to_toml

    spec = RunSpec(robot=RobotSpec("panda"), imperfections=Imperfections(
        payload=3.0, payload_frame="panda_hand_tcp", extra_friction=(1.0, 0.5)))
    held = execute(spec)
    assert held.judgement.verdict.value == "ok"
    assert math.degrees(held.metrics.rms_error.max()) < 2.0
    [note] = [n for n in held.context.notes if n.startswith("light joints stiffened")]
    assert "panda_joint7 (" in note and "panda_joint1" not in note
    soft = default_motion(held.context.robot, spec.duration, payload_frame="panda_hand_tcp",
                          stiffen=False).design
    bank = tmp_path / "soft.toml"
    bank.write_text(bank_to_toml(soft.bank))
    loose = execute(spec.with_changes(bank=str(bank)))
    assert math.degrees(loose.metrics.rms_error[-1]) > 5.0


def test_stiffened_joints_take_their_own_headroom_with_an_exact_sensor():
    """On the Panda's motion: with an exact sensor each stiffened joint's outer bound y2 is at
    least its headroom alone (the largest y2 within the margin with every other output at 0:
    the torque bound rebuilt here from |M| along the motion), the unstiffened joints keep
    the allocation's; with a 4096-count encoder none is raised beyond the allocation. And
    the Panda under 3 N m + 2 N m s/rad of unknown friction, 3 kg untold, is not lost."""
    robot = sfc_pin.load_robot("panda", geometry=False)
    exact = default_motion(robot, 10.0).design
    soft = default_motion(robot, 10.0, stiffen=False).design
    from sfc_pin.simulation.sensing import EncoderSensor

    coarse = default_motion(robot, 10.0, noise=EncoderSensor(4096, 1e-3).noise).design
    plain = default_motion(robot, 10.0, noise=EncoderSensor(4096, 1e-3).noise,
                           stiffen=False).design
    raised = exact.omega > soft.omega + 1e-9
    assert raised[-1] and not raised[:4].any()
    data = robot.model.createData()
    desired = default_motion(robot, 10.0).trajectory(np.linspace(0.0, 10.0, 400))
    limit = robot.effort_limit
    headroom = np.full(robot.nv, np.inf)
    for qk, vk, ak in zip(desired.q, desired.v, desired.a, strict=True):
        m = np.abs(pin.crba(robot.model, data, qk))
        m = np.triu(m) + np.triu(m, 1).T
        base = m @ np.abs(ak) + np.abs(pin.nonLinearEffects(robot.model, data, qk, vk))
        slack = DEFAULT_MARGIN * limit - base
        headroom = np.minimum(headroom, np.min(slack[:, None] / m, axis=0))
    np.testing.assert_array_less(headroom[raised] * (1 - 1e-3), exact.output_bound[raised])
    np.testing.assert_allclose(exact.output_bound[~raised], soft.output_bound[~raised])
    np.testing.assert_allclose(coarse.output_bound, plain.output_bound)
    run = execute(RunSpec(robot=RobotSpec("panda"), imperfections=Imperfections(
        payload=3.0, payload_frame="panda_hand_tcp", extra_friction=(3.0, 2.0))))
    assert run.judgement.verdict.value == "degraded"
