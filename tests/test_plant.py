"""The plant: RK4 against scipy's solve_ivp, and stick/slip friction on a single joint."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import sfc_pin
from sfc_pin import errors
from sfc_pin.model.friction import Friction
from sfc_pin.simulation.native_plant import PinocchioPlant

TURNTABLE = """<robot name="turntable">
  <link name="base"/>
  <link name="disc"><inertial><origin xyz="0.1 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.05" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/>
    <axis xyz="0 0 1"/><limit lower="-100" upper="100" effort="10" velocity="50"/>
    <dynamics damping="0.2" friction="0.5"/></joint>
</robot>"""


@pytest.fixture(scope="module")
def turntable(tmp_path_factory):
    """A single joint about the vertical: gravity exerts no torque on it."""
    path = tmp_path_factory.mktemp("urdf") / "turntable.urdf"
    path.write_text(TURNTABLE)
    return sfc_pin.load_robot(path)


def _inertia(robot):
    return float(robot.mass_matrix(np.zeros(1))[0, 0])


def test_rk4_matches_solve_ivp_on_held_torques(arm):
    """Friction-free: 0.5 s of RK4 at 1 ms under held torques agrees with solve_ivp (DOP853,
    rtol 1e-12) over the same intervals to 1e-9 rad and 1e-8 rad/s."""
    plant = PinocchioPlant(arm, None)
    rng = np.random.default_rng(11)
    taus = rng.uniform(-1, 1, (500, 2)) * np.array([60.0, 6.0])
    dt = 1e-3
    q, v = np.array([0.3, -0.4]), np.zeros(2)
    x = np.concatenate([q, v])

    def rhs(_t, s, tau):
        return np.concatenate([s[2:], pin.aba(arm.model, arm.model.createData(), s[:2], s[2:],
                                              tau)])

    for tau in taus:
        q, v = plant.step(q, v, tau, dt)
        x = solve_ivp(rhs, (0.0, dt), x, method="DOP853", rtol=1e-12, atol=1e-12,
                      args=(tau,)).y[:, -1]
    assert np.abs(q - x[:2]).max() < 1e-9
    assert np.abs(v - x[2:]).max() < 1e-8


def test_static_friction_holds_below_break_away(turntable):
    """A torque below the break-away value leaves the joint exactly at rest (stick)."""
    fr = Friction(viscous=(0.2,), coulomb=(0.5,), static_pos=(0.8,), static_neg=(1.2,))
    plant = PinocchioPlant(turntable, fr)
    q, v = np.zeros(1), np.zeros(1)
    for tau in (0.79, -1.19):
        for _ in range(500):
            q, v = plant.step(q, v, np.array([tau]), 1e-3)
        assert v[0] == 0.0 and q[0] == 0.0


def test_break_away_is_direction_dependent(turntable):
    """1.0 N m exceeds the + break-away (0.8) but not the - one (1.2)."""
    fr = Friction(viscous=(0.2,), coulomb=(0.5,), static_pos=(0.8,), static_neg=(1.2,))
    plant = PinocchioPlant(turntable, fr)
    qp, vp = np.zeros(1), np.zeros(1)
    qn, vn = np.zeros(1), np.zeros(1)
    for _ in range(300):
        qp, vp = plant.step(qp, vp, np.array([1.0]), 1e-3)
        qn, vn = plant.step(qn, vn, np.array([-1.0]), 1e-3)
    assert vp[0] > 0.01 and vn[0] == 0.0


def test_sliding_steady_state_velocity(turntable):
    """Under a constant torque the sliding speed tends to (tau - fc) / fv: while a joint
    slides, its friction is integrated within RK4, with no splitting error."""
    fr = Friction.of(turntable)
    assert (fr.viscous, fr.coulomb) == ((0.2,), (0.5,))
    plant = PinocchioPlant(turntable, fr)
    q, v = np.zeros(1), np.zeros(1)
    for _ in range(20000):  # 20 s, time constant J / fv = 0.07 / 0.2 s
        q, v = plant.step(q, v, np.array([1.5]), 1e-3)
    assert v[0] == pytest.approx((1.5 - 0.5) / 0.2, rel=1e-9)


def test_break_away_is_judged_through_the_viscous_damping(turntable):
    """A torque above the break-away value starts the joint however strong its viscous
    damping: with h fv / J = 0.86 per 1 ms step, 0.7 N m against 0.5 N m of dry friction
    slides at (tau - fc) / fv. (Judging the break-away on the free step's velocity change
    without the damping asks only (1 - e^-0.86) / 0.86 of the torque, 0.47 N m, and holds
    the joint at rest.)"""
    fr = Friction(viscous=(60.0,), coulomb=(0.5,), static_pos=(0.5,), static_neg=(0.5,))
    plant = PinocchioPlant(turntable, fr)
    assert plant.steps_per_sample(1e-3) == 1
    q, v = np.zeros(1), np.zeros(1)
    for _ in range(500):  # 0.5 s, time constant J / fv = 1.2 ms
        q, v = plant.step(q, v, np.array([0.7]), 1e-3)
    assert v[0] == pytest.approx((0.7 - 0.5) / 60.0, rel=1e-6)
    assert q[0] > 0.4 * v[0]


def test_damped_operator_is_the_rk4_response_to_a_held_torque(turntable):
    """h P(h M^-1 D) M^-1 is what an RK4 step of J v' = tau - fv v does with a held torque
    (the turntable without dry friction: linear, so exactly); beyond RK4's stability
    interval (h fv / J = 3) it is not positive definite and M^-1 is kept."""
    from sfc_pin.simulation.native_plant import damped_delassus

    inertia = _inertia(turntable)
    plant = PinocchioPlant(turntable, Friction(viscous=(60.0,), coulomb=(0.0,),
                                               static_pos=(0.0,), static_neg=(0.0,)))
    h = 1e-3
    _, moved = plant.step(np.zeros(1), np.zeros(1), np.array([0.7]), h)
    operator = damped_delassus(np.array([[1.0 / inertia]]), np.array([60.0]), h)
    assert moved[0] == pytest.approx(h * operator[0, 0] * 0.7, rel=1e-12)
    stiff = 3.0 * inertia / h
    np.testing.assert_array_equal(
        damped_delassus(np.array([[1.0 / inertia]]), np.array([stiff]), h),
        [[1.0 / inertia]])


def test_sliding_deceleration_matches_coulomb(turntable):
    """A spinning joint with no torque and Coulomb friction only stops at t = J v0 / fc,
    then stays at rest."""
    fr = Friction(viscous=(0.0,), coulomb=(0.5,), static_pos=(0.5,), static_neg=(0.5,),
                  stribeck_velocity=1e-6)
    plant = PinocchioPlant(turntable, fr)
    inertia = _inertia(turntable)
    q, v = np.zeros(1), np.array([2.0])
    t, dt = 0.0, 1e-3
    while v[0] > 0:
        q, v = plant.step(q, v, np.zeros(1), dt)
        t += dt
    assert t == pytest.approx(inertia * 2.0 / 0.5, abs=2 * dt)
    for _ in range(100):
        q, v = plant.step(q, v, np.zeros(1), dt)
    assert v[0] == 0.0


def test_coupled_joints_stick_together(arm):
    """Hanging at rest with small torques below break-away, both arm joints stay still."""
    plant = PinocchioPlant(arm, Friction.of(arm))
    q, v = np.zeros(2), np.zeros(2)
    for _ in range(200):
        q, v = plant.step(q, v, np.array([5.0, 0.8]), 1e-3)
    assert np.all(v == 0.0) and np.all(q == 0.0)


def test_friction_validation():
    """Friction values must be finite and non-negative, one per joint."""
    with pytest.raises(errors.SettingsError, match="friction coulomb: expected finite"):
        Friction(viscous=(0.1,), coulomb=(-1.0,), static_pos=(1.0,), static_neg=(1.0,))
    with pytest.raises(errors.SettingsError, match="friction static_pos: expected 2 values"):
        Friction(viscous=(0.1, 0.1), coulomb=(1.0, 1.0), static_pos=(1.0,),
                 static_neg=(1.0, 1.0))


def test_light_damped_link_takes_the_steps_rk4_needs():
    """The xArm7's last link is light and its URDF damping large (the largest eigenvalue of
    M^-1 D is about 1.5e4 1/s): one RK4 step per 1 ms sample diverges, so the plant takes as
    many as VISCOUS_STEP_LIMIT asks, and agrees with a run of 50 steps per sample (the arm
    falling under gravity from zero, its last joint spinning down)."""
    from sfc_pin.simulation.native_plant import VISCOUS_STEP_LIMIT

    robot = sfc_pin.load_robot("xarm7", geometry=False)
    friction = sfc_pin.model.friction.Friction.of(robot)
    q0 = robot.configuration(np.zeros(robot.nv))
    v0 = np.zeros(robot.nv)
    v0[-1] = 1.0  # [rad/s] the last joint spun up, left to its friction
    tau = np.zeros(robot.nv)
    auto = sfc_pin.PinocchioPlant(robot, friction)
    auto.reset(q0, v0)
    steps = auto.steps_per_sample(1e-3)
    rate = VISCOUS_STEP_LIMIT * steps / 1e-3
    assert steps > 1 and rate > 1e4
    fine = sfc_pin.PinocchioPlant(robot, friction, substeps=50)
    fine.reset(q0, v0)
    one = sfc_pin.PinocchioPlant(robot, friction)
    q, v = q0.copy(), v0.copy()
    for _ in range(200):
        auto.advance(tau, 1e-3)
        fine.advance(tau, 1e-3)
        q, v = one.reference_step(q, v, tau, 1e-3)  # one RK4 step per sample
    assert not np.all(np.abs(v) < 1e3)  # one step per sample blows up
    # the dry friction's impulse is first order in the step: 1.2e-4 rad/s measured
    np.testing.assert_allclose(auto.v, fine.v, atol=1.5e-3)
    np.testing.assert_allclose(auto.q, fine.q, atol=1e-4)


def test_a_step_cap_that_binds_is_said_once_per_run(tmp_path):
    """A link of 1e-5 kg m^2 against 1 N m s/rad of damping decays at 1e5 1/s: 72 RK4 steps
    per 1 ms sample, above the cap. The plant says so once per run, naming the joint, the
    rate and the substeps that suffice; with those substeps it says nothing."""
    from sfc_pin.simulation.native_plant import (
        MAX_VISCOUS_STEPS,
        VISCOUS_STEP_LIMIT,
        StiffFrictionWarning,
    )

    urdf = TURNTABLE.replace('izz="0.05"', 'izz="1e-5"').replace('mass value="2.0"',
                                                                 'mass value="1e-9"')
    urdf = urdf.replace('damping="0.2" friction="0.5"', 'damping="1.0" friction="0"')
    path = tmp_path / "light.urdf"
    path.write_text(urdf)
    robot = sfc_pin.load_robot(path)
    rate = 1.0 / _inertia(robot)
    need = int(np.ceil(rate * 1e-3 / VISCOUS_STEP_LIMIT))
    assert need > MAX_VISCOUS_STEPS
    plant = sfc_pin.PinocchioPlant(robot, sfc_pin.model.friction.Friction.of(robot))
    for _ in range(2):  # each run warns once
        plant.reset(np.zeros(1), np.ones(1))
        with pytest.warns(StiffFrictionWarning) as record:
            for _ in range(3):
                plant.advance(np.zeros(1), 1e-3)
        assert len(record) == 1
        message = str(record[0].message)
        assert "joint spin" in message and f"substeps={need}" in message
        assert f"{rate:.3g} 1/s" in message
    fine = sfc_pin.PinocchioPlant(robot, sfc_pin.model.friction.Friction.of(robot), substeps=need)
    fine.reset(np.zeros(1), np.ones(1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fine.advance(np.zeros(1), 1e-3)
    assert fine.v[0] == pytest.approx(np.exp(-rate * 1e-3), abs=1e-6)  # decayed, stable


def test_extra_friction_slides_at_the_summed_coefficients(turntable):
    """The turntable (fv 0.2 N m s/rad, fc 0.5 N m) with 0.3 N m and 0.1 N m s/rad of
    friction its model does not know (``Imperfections.extra_friction``) slides under 1.5 N m
    at (tau - fc - 0.3) / (fv + 0.1) = 7/3 rad/s."""
    from sfc_pin.simulation.imperfections import Imperfections

    plant = PinocchioPlant(turntable, Imperfections(extra_friction=(0.3, 0.1)).friction(
        turntable))
    plant.reset(np.zeros(1), np.zeros(1))
    for _ in range(10000):  # 10 s, time constant J / (fv + 0.1) = 0.23 s
        plant.advance(np.array([1.5]), 1e-3)
    assert plant.v[0] == pytest.approx((1.5 - 0.5 - 0.3) / (0.2 + 0.1), rel=1e-9)
