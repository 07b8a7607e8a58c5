"""sfc-adaptive's start blend (control/start_blend.py): a quintic checked by finite
differences and its acceleration bound, the law on the blend against the paper's law on the
blended reference, and the UR5 with a payload it is not told held from start errors."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from sfc_pin.control.adaptive import AdaptiveSFCController
from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.control.start_blend import StartBlend
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.loading import ARM_URDF, load_robot
from sfc_pin.model.mismatch import tip_frame, with_payload
from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.runs.verdict import SATURATION_LIMIT, Verdict
from sfc_pin.simulation.imperfections import Imperfections

CELL_ERROR, CELL_OUTPUT = np.full(3, 0.02), np.array([8.0, 8.0, 12.0])


def _quintic(x: float) -> float:
    """1 - 10 x^3 + 15 x^4 - 6 x^5 written out, the blend's shape."""
    return 1.0 - 10.0 * x**3 + 15.0 * x**4 - 6.0 * x**5


def test_the_blend_fades_the_start_error_within_the_cell_output():
    """From the start error to none, its rate and acceleration the finite differences of its
    offset, both zero at the ends, the acceleration within each joint's cell output and at it
    for the joint that sizes the duration; no blend for an error inside the cell."""
    error = np.array([0.05, -0.2, 0.01])
    blend = StartBlend.sized(error, CELL_ERROR, CELL_OUTPUT)
    T = blend.duration
    assert T > 0
    np.testing.assert_array_equal(blend.offsets(0.0)[0], error)
    assert not np.any(blend.offsets(0.0)[1]) and not np.any(blend.offsets(0.0)[2])
    assert blend.offsets(T) is None
    h = 1e-6
    peak = np.zeros(3)
    for t in np.linspace(0.01 * T, 0.99 * T, 99):
        off, rate, acc = blend.offsets(t)
        np.testing.assert_allclose(off, _quintic(t / T) * error, rtol=1e-12, atol=1e-15)
        ahead, behind = blend.offsets(t + h)[0], blend.offsets(t - h)[0]
        np.testing.assert_allclose(rate, (ahead - behind) / (2 * h), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(acc, (ahead - 2 * off + behind) / h**2, rtol=1e-3,
                                   atol=1e-3)
        peak = np.maximum(peak, np.abs(acc))
    dense = np.linspace(0.0, T, 20001)[:-1]
    exact = np.max([np.abs(blend.offsets(t)[2]) for t in dense], axis=0)
    assert np.all(exact <= CELL_OUTPUT * (1 + 1e-9))
    assert exact[1] == pytest.approx(CELL_OUTPUT[1], rel=1e-6)
    assert np.all(peak <= exact)
    inside = StartBlend.sized(np.array([0.02, -0.01, 0.0]), CELL_ERROR, CELL_OUTPUT)
    assert inside.duration == 0.0 and inside.offsets(0.0) is None


def test_the_law_on_the_blend_is_the_paper_law_on_the_blended_reference():
    """With the payload known and fixed, sample k's torque is SFCTrackingController's on the
    robot carrying it, tracking q_d - h(k dt / T) e0 (the quintic written out here), to 1e-9;
    once the blend is over, the desired motion itself; without it, the desired motion."""
    robot = load_robot(ARM_URDF)
    bank = SectorialFuzzyBank.paper(robot.joint_names)
    mass, dt = 1.2, 1e-3
    oracle = SFCTrackingController(with_payload(robot, mass, tip_frame(robot)), bank)
    law = AdaptiveSFCController(robot, bank, initial_mass=mass, gamma=0.0,
                                mass_bounds=(0.0, 5.0), estimate_friction=False)
    plain = AdaptiveSFCController(robot, bank, initial_mass=mass, gamma=0.0,
                                  mass_bounds=(0.0, 5.0), estimate_friction=False,
                                  blend_start=False)
    law.reset(dt)
    plain.reset(dt)
    rng = np.random.default_rng(3)
    q0, e0 = np.array([0.3, -0.4]), np.array([0.3, -0.2])
    T = None
    for k in range(2000):
        q = q0 + 0.01 * rng.standard_normal(2)
        v = rng.standard_normal(2)
        t = k * dt
        q_d, v_d, a_d = q0 + e0 + 0.1 * t, np.full(2, 0.1), np.zeros(2)
        tau = law.torque(q, v, q_d, v_d, a_d)
        if T is None:  # the first sample sizes the blend from its own error
            T = law.start_blend.duration
            first = q_d - q
            assert T > 0
        x = t / T
        if x < 1.0:
            shape = _quintic(x)
            rate = (-30 * x**2 + 60 * x**3 - 30 * x**4) / T
            acc = (-60 * x + 180 * x**2 - 120 * x**3) / T**2
            ref = oracle.torque(q, v, q_d - shape * first, v_d - rate * first,
                                a_d - acc * first)
        else:
            ref = oracle.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        direct = oracle.torque(q, v, q_d, v_d, a_d)
        assert np.abs(plain.torque(q, v, q_d, v_d, a_d) - direct).max() \
            < 1e-9 * max(1.0, np.abs(direct).max())
    assert T < 1500 * dt  # both regimes were compared


@pytest.mark.parametrize("start", [0.05, 0.1, 0.2])
def test_sfc_adaptive_holds_the_ur5_from_a_start_error(start):
    """The UR5 carrying 5 kg at tool0 it is not told, every joint ``start`` rad off: ok, at
    most the verdict's 1 % goal of samples saturated, the mass within 5 % of the truth, the
    blend in the record (without it the first of these was lost at 280 deg RMS)."""
    spec = RunSpec(robot=RobotSpec("ur5"), controller="sfc-adaptive", duration=4.0,
                   initial_error=(start,),
                   imperfections=Imperfections(payload=5.0, payload_frame="tool0"))
    run = execute(spec)
    assert run.judgement.verdict is Verdict.OK
    assert run.metrics.saturated_any <= 0.01 < SATURATION_LIMIT
    record = run.adaptive_record()
    assert record["final_kg"] == pytest.approx(5.0, rel=0.05)
    assert 0.0 < record["start_blend_s"] < 1.0
    assert execute(spec.with_changes(initial_error=(0.0,))).adaptive_record()[
        "start_blend_s"] == 0.0


def test_the_blend_follows_the_configuration_space_of_continuous_joints():
    """On a robot with continuous joints (nq > nv) the blended reference starts at the
    measured configuration: the first sample's error is zero, so its torque is the law's at
    zero error (the paper's law with e = e' = 0 at the desired rates)."""
    robot = _continuous()
    bank = SectorialFuzzyBank.paper(robot.joint_names)
    law = AdaptiveSFCController(robot, bank, initial_mass=0.5, gamma=0.0,
                                mass_bounds=(0.0, 2.0), estimate_friction=False)
    oracle = SFCTrackingController(with_payload(robot, 0.5, tip_frame(robot)), bank)
    law.reset(1e-3)
    q = pin.neutral(robot.model)
    q_d = pin.integrate(robot.model, q, np.array([0.4, -0.3]))
    v, v_d, a_d = np.zeros(2), np.array([0.2, 0.1]), np.zeros(2)
    tau = law.torque(q, v, q_d, v_d, a_d)
    np.testing.assert_allclose(tau, oracle.torque(q, v, q, v_d, a_d), rtol=1e-9, atol=1e-9)


def _continuous():
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its missing effort limits warn
        return load_robot("double_pendulum_continuous", geometry=False)
