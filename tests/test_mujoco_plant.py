"""The MuJoCo plant: its model against the analytic arm, integration against scipy's DOP853,
friction, continuous joints, and closed loops against the native plant."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import sfc_pin
import sfc_pin.control.design
from sfc_pin import errors
from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.mismatch import with_payload, with_scaled_masses
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plants import make_plant, plant_names
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from . import two_link_model as ref
from .conftest import require
from .test_plant import TURNTABLE as UNPHYSICAL_TURNTABLE

mujoco = require("mujoco")

from sfc_pin.model.mujoco_model import mujoco_model  # noqa: E402
from sfc_pin.simulation.mujoco_plant import MujocoPlant  # noqa: E402

PANDA_FINGERS = ("panda_finger_joint1", "panda_finger_joint2")
PAYLOAD = 2.0  # [kg], for the model's terms
#: Payload of the closed loops [kg]: the most each robot carries without saturating.
LOOP_PAYLOAD = {"cicese_arm2": 0.1, "panda": 0.5}


#: A disc on a vertical axis (no gravity torque), J = 0.015 + 2 * 0.1^2 kg m^2, fv 0.2,
#: fc 0.5; unlike the native plant's test turntable its inertia is physical.
TURNTABLE = UNPHYSICAL_TURNTABLE.replace('izz="0.05"', 'izz="0.015"')


def _load(tmp_path_factory, text, name):
    path = tmp_path_factory.mktemp("urdf") / f"{name}.urdf"
    path.write_text(text)
    return sfc_pin.load_robot(path)


@pytest.fixture(scope="module")
def turntable(tmp_path_factory):
    """A single joint about the vertical (no gravity torque), fv 0.2, fc 0.5."""
    return _load(tmp_path_factory, TURNTABLE, "turntable")


def test_unphysical_inertia_is_refused_with_the_reason(tmp_path_factory):
    """An inertia violating the triangle inequality (0.01 + 0.01 < 0.05 kg m^2), which
    Pinocchio accepts, is refused by MuJoCo: RobotError saying why (no silent rebalancing,
    which would change the dynamics)."""
    robot = _load(tmp_path_factory, UNPHYSICAL_TURNTABLE, "unphysical")
    with pytest.raises(errors.RobotError, match="MuJoCo cannot compile robot 'turntable': "
                       "Error: inertia must satisfy A \\+ B >= C"):
        MujocoPlant(robot)


def _mujoco_terms(robot, theta, v):
    """MuJoCo's M(q) [kg m^2] and bias C v + g [N m] at joint positions ``theta``."""
    m = mujoco_model(robot)
    d = mujoco.MjData(m)
    d.qpos[:] = theta
    d.qvel[:] = v
    mujoco.mj_forward(m, d)
    full = np.zeros((robot.nv, robot.nv))
    mujoco.mj_fullM(m, d, full)
    return full, d.qfrc_bias.copy()


def _payload_terms(q):
    """Analytic M and g [N m] of a point mass PAYLOAD at the end of the arm's link 2."""
    s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    l1 = l2 = ref.L1
    jac = np.array([[l1 * c1 + l2 * c12, l2 * c12], [l1 * s1 + l2 * s12, l2 * s12]])
    return PAYLOAD * jac.T @ jac, PAYLOAD * ref.G * np.array([l1 * s1 + l2 * s12, l2 * s12])


def test_import_does_not_load_mujoco():
    """``import sfc_pin`` leaves MuJoCo unimported (it is an optional extra)."""
    code = "import sys, sfc_pin; print('mujoco' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_missing_mujoco_names_the_extra():
    """Without MuJoCo, asking for the plant raises MissingDependencyError naming the extra."""
    code = ("import sys; sys.modules['mujoco'] = None\n"
            "import sfc_pin\nfrom sfc_pin.simulation.plants import make_plant\n"
            "try:\n    make_plant('mujoco', sfc_pin.load_robot('cicese_arm2'))\n"
            "except sfc_pin.errors.MissingDependencyError as e:\n    print(e.extra, '|', e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.startswith("mujoco | ")
    assert "pip install 'sfc_pin[mujoco]'" in out.stdout


def test_mass_matrix_and_bias_match_the_analytic_arm(arm):
    """MuJoCo's M(q) and C v + g of the arm equal the closed-form model of the reference
    setup (built from m, l, lc, I, g), to round-off."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-3, 3, 2)
        full, bias = _mujoco_terms(arm, q, v)
        np.testing.assert_allclose(full, ref.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias, ref.coriolis_matrix(q, v) @ v + ref.gravity(q),
                                   rtol=0, atol=1e-11)


def test_payload_and_mass_scaling_reach_the_mujoco_model(arm):
    """A perturbed robot gives a perturbed MuJoCo model: a 0.5 kg payload at the end of link 2
    adds m J^T J to M and m g J^T to the gravity torque (analytic); scaling every mass and
    inertia by 1.3 scales M and g by 1.3."""
    heavy = with_payload(arm, PAYLOAD, "elbow", (0.0, 0.0, -ref.L1))
    scaled = with_scaled_masses(arm, 1.3)
    rng = np.random.default_rng(5)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, 2)
        dm, dg = _payload_terms(q)
        full, bias = _mujoco_terms(heavy, q, np.zeros(2))
        np.testing.assert_allclose(full, ref.mass_matrix(q) + dm, rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias, ref.gravity(q) + dg, rtol=0, atol=1e-11)
        full, bias = _mujoco_terms(scaled, q, np.zeros(2))
        np.testing.assert_allclose(full, 1.3 * ref.mass_matrix(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(bias, 1.3 * ref.gravity(q), rtol=0, atol=1e-11)


def test_model_settings(arm):
    """One motor per joint with the effort limit as force range, damping and frictionloss
    from the friction, gravity from Pinocchio's model, contacts off, no joint limit, RK4,
    and the timestep dt / substeps once a sample is taken."""
    fr = Friction.of(arm)
    plant = MujocoPlant(arm, fr, substeps=4, limits=False)
    m = plant.model
    assert m.nu == 2 and list(m.actuator_trnid[:, 0]) == [0, 1]
    np.testing.assert_array_equal(m.actuator_forcerange, [[-150, 150], [-15, 15]])
    np.testing.assert_array_equal(m.actuator_gear[:, 0], [1.0, 1.0])
    np.testing.assert_array_equal(m.dof_damping, fr.viscous)
    np.testing.assert_array_equal(m.dof_frictionloss, fr.coulomb)
    np.testing.assert_array_equal(m.opt.gravity, arm.model.gravity.linear)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not m.jnt_limited.any() and m.ngeom == 0
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    plant.reset(np.zeros(2), np.zeros(2))
    plant.advance(np.zeros(2), 2e-3)
    assert plant.timestep == pytest.approx(5e-4)
    assert plant.stats() == {"steps": 4}
    assert "frictionloss" in plant.description and "no break-away" in plant.description


def test_registry_builds_the_mujoco_plant(arm):
    """``make_plant("mujoco", ...)`` gives the MuJoCo plant with its substeps; a run on it
    records the plant's name."""
    assert "mujoco" in plant_names()
    plant = make_plant("mujoco", arm, None, substeps=2)
    assert isinstance(plant, MujocoPlant) and plant.substeps == 2
    ctrl = SFCTrackingController(arm, SectorialFuzzyBank.paper(names=arm.joint_names))
    result = simulate(plant, ctrl, paper_trajectory(), SimulationSettings(duration=0.05),
                      q0=np.zeros(2))
    assert result.plant == "mujoco" and result.plant_stats["steps"] == 100


def test_bad_settings_raise_package_errors(arm):
    """Bad substeps, integrator, friction size or initial state: package errors."""
    with pytest.raises(errors.SettingsError, match="substeps: expected an integer"):
        MujocoPlant(arm, substeps=0)
    with pytest.raises(errors.SettingsError, match="unknown integrator 'leapfrog'; "
                       "integrators are: rk4, implicitfast, euler"):
        MujocoPlant(arm, integrator="leapfrog")
    with pytest.raises(errors.SettingsError, match="friction has 1 joints"):
        MujocoPlant(arm, Friction.none(1))
    with pytest.raises(errors.SettingsError, match="expected q of 2 and v of 2"):
        MujocoPlant(arm).reset(np.zeros(3), np.zeros(2))


def test_non_finite_state_has_infinite_speed(arm):
    """A non-finite velocity reads as infinite speed, which the simulator treats as
    divergence."""
    plant = MujocoPlant(arm)
    plant.reset(np.zeros(2), np.array([0.5, -2.0]))
    assert plant.speed == 2.0
    plant.reset(np.zeros(2), np.array([np.nan, 0.0]))
    assert plant.speed == np.inf


def _dop853_error(arm, plant, taus, dt):
    """Largest |q - q_ref| [rad] and |v - v_ref| [rad/s] of ``plant`` against DOP853
    (rtol 1e-12) under the held torques ``taus``, friction-free."""
    data = arm.model.createData()

    def rhs(_t, s, tau):
        return np.concatenate([s[2:], pin.aba(arm.model, data, s[:2], s[2:], tau)])

    q0 = np.array([0.3, -0.4])
    plant.reset(q0, np.zeros(2))
    x = np.concatenate([q0, np.zeros(2)])
    err_q = err_v = 0.0
    for tau in taus:
        plant.advance(tau, dt)
        x = solve_ivp(rhs, (0.0, dt), x, method="DOP853", rtol=1e-12, atol=1e-12,
                      args=(tau,)).y[:, -1]
        err_q = max(err_q, float(np.abs(plant.q - x[:2]).max()))
        err_v = max(err_v, float(np.abs(plant.v - x[2:]).max()))
    return err_q, err_v


def test_rk4_matches_dop853_and_implicitfast_is_first_order(arm):
    """0.5 s of held random torques at 1 ms: MuJoCo's RK4 agrees with DOP853 to 1e-9 rad and
    1e-8 rad/s (like the native plant); implicitfast errs by about 1e-3 rad, and four
    substeps divide its error by about four (first order)."""
    rng = np.random.default_rng(11)
    taus = rng.uniform(-1, 1, (500, 2)) * np.array([60.0, 6.0])
    q_rk4, v_rk4 = _dop853_error(arm, MujocoPlant(arm), taus, 1e-3)
    assert q_rk4 < 1e-9 and v_rk4 < 1e-8
    q1, _ = _dop853_error(arm, MujocoPlant(arm, integrator="implicitfast"), taus, 1e-3)
    q4, _ = _dop853_error(arm, MujocoPlant(arm, integrator="implicitfast", substeps=4), taus,
                          1e-3)
    assert 1e-4 < q1 < 1e-2
    assert 3.0 < q1 / q4 < 5.0


def test_friction_holds_a_joint_below_coulomb_on_both_plants(arm):
    """The arm hanging at rest (no gravity torque) under constant torques below its Coulomb
    friction (5 < 7.17 N m, 1 < 1.734 N m) for 2 s: the native plant keeps it exactly at rest,
    MuJoCo's frictionloss lets it creep below 1e-5 rad/s (and 1e-4 rad)."""
    fr = Friction.of(arm)
    tau = np.array([5.0, 1.0])
    assert np.all(tau < fr.coulomb)
    for plant in (PinocchioPlant(arm, fr), MujocoPlant(arm, fr),
                  MujocoPlant(arm, fr, integrator="implicitfast")):
        plant.reset(np.zeros(2), np.zeros(2))
        for _ in range(2000):
            plant.advance(tau, 1e-3)
        assert np.abs(plant.v).max() < 1e-5, (plant.name, plant.v)
        assert np.abs(plant.q).max() < 1e-4, (plant.name, plant.q)
        if plant.name == "native":
            assert np.all(plant.v == 0.0)


def test_sliding_speed_is_coulomb_plus_viscous(turntable):
    """Above friction the turntable slides at (tau - fc) / fv [rad/s] on both plants: MuJoCo's
    frictionloss is the Coulomb value and its damping the viscous one."""
    fr = Friction.of(turntable)
    for plant in (PinocchioPlant(turntable, fr), MujocoPlant(turntable, fr)):
        plant.reset(np.zeros(1), np.zeros(1))
        for _ in range(20000):  # 20 s, time constant J / fv = 0.175 s
            plant.advance(np.array([1.5]), 1e-3)
        assert plant.v[0] == pytest.approx((1.5 - 0.5) / 0.2, rel=1e-6), plant.name


def test_continuous_joints_use_cos_sin():
    """A robot with continuous joints: the plant takes and gives (cos, sin) configurations,
    and 0.5 s under held torques agrees with the native plant."""
    robot = sfc_pin.load_robot("double_pendulum_continuous", geometry=False)
    assert robot.nq == 2 * robot.nv
    start = robot.configuration([0.4, -2.9])
    plants = (PinocchioPlant(robot), MujocoPlant(robot))
    for plant in plants:
        plant.reset(start, np.zeros(2))
        for _ in range(500):
            plant.advance(np.array([0.3, -0.1]), 1e-3)
    native, mj = plants
    assert mj.q.shape == (4,)
    np.testing.assert_allclose(np.hypot(mj.q[0::2], mj.q[1::2]), 1.0, atol=1e-12)
    np.testing.assert_allclose(mj.q, native.q, atol=1e-9)
    np.testing.assert_allclose(mj.v, native.v, atol=1e-8)
    assert np.abs(robot.joint_positions(mj.q) - [0.4, -2.9]).max() > 0.1  # it moved


def _rms_pair(controller_robot, plant_robot, controller, trajectory, settings, start):
    """RMS tracking errors [rad] (second half) on the native and the MuJoCo plant."""
    out = []
    for plant in (PinocchioPlant(plant_robot), MujocoPlant(plant_robot)):
        result = simulate(plant, controller, trajectory, settings, q0=start)
        m = result.metrics()
        assert result.completed and np.all(m.saturated_fraction == 0.0)
        out.append(m.rms_error)
    return out


def test_closed_loop_with_unknown_payload_agrees_on_the_arm(arm):
    """The SFC on the arm carrying a 0.1 kg payload it does not know, no friction, no
    saturation: the RMS tracking errors on the two plants agree to 1e-11 relative (1.2e-15
    measured: the same RK4 on the same dynamics); the payload changes them (100-fold on the
    elbow), so a plant ignoring it would fail."""
    heavy = with_payload(arm, LOOP_PAYLOAD["cicese_arm2"], "elbow", (0.0, 0.0, -ref.L1))
    ctrl = SFCTrackingController(arm, SectorialFuzzyBank.paper(names=arm.joint_names))
    native, mj = _rms_pair(arm, heavy, ctrl, paper_trajectory(),
                           SimulationSettings(duration=4.0), np.zeros(2))
    nominal, _ = _rms_pair(arm, arm, ctrl, paper_trajectory(),
                           SimulationSettings(duration=4.0), np.zeros(2))
    assert native[1] > 10 * nominal[1]
    np.testing.assert_allclose(mj, native, rtol=1e-11)


def test_closed_loop_with_unknown_payload_agrees_on_panda():
    """The default SFC design on the 7-joint panda (fingers locked) with a 0.5 kg payload at
    its tip frame that the controller does not know, no friction: per-joint RMS tracking
    errors on the two plants agree to 1e-11 relative (2.8e-14 measured), without
    saturation."""
    robot = sfc_pin.load_robot("panda", lock_joints=PANDA_FINGERS, geometry=False)
    assert robot.nv == 7
    motion = sfc_pin.control.design.default_motion(robot, 2.0)
    heavy = with_payload(robot, LOOP_PAYLOAD["panda"])
    native, mj = _rms_pair(robot, heavy, SFCTrackingController(robot, motion.design.bank),
                           motion.trajectory, SimulationSettings(duration=2.0), motion.start)
    assert np.all(native > 0)
    np.testing.assert_allclose(mj, native, rtol=1e-11)


def test_reference_run_on_mujoco_stays_inside_the_limits(arm):
    """The reference run (paper's bank, eq. (9), friction, 10 s) on the MuJoCo plant: the
    SFC's commanded torques never exceed 150 / 15 N m, and its errors after 2 s are within
    1.5 % of the native plant's (0.15 % measured; printed: the difference is the friction
    model)."""
    bank = SectorialFuzzyBank.paper(names=arm.joint_names)
    fr = Friction.of(arm)
    metrics = {}
    for plant in (PinocchioPlant(arm, fr), MujocoPlant(arm, fr)):
        result = simulate(plant, SFCTrackingController(arm, bank), paper_trajectory(),
                          SimulationSettings(duration=10.0), q0=np.zeros(2))
        m = result.metrics(2.0)
        assert np.all(np.abs(result.tau_cmd).max(axis=0) <= m.torque_limit), plant.name
        assert np.all(m.saturated_fraction == 0.0)
        metrics[plant.name] = m
        print(f"\n{plant.name:7s} RMS {np.degrees(m.rms_error)} deg, max "
              f"{np.degrees(m.max_error)} deg, peak torque {m.peak_torque} N m")
    np.testing.assert_allclose(metrics["mujoco"].rms_error, metrics["native"].rms_error,
                               rtol=0.015)


def test_bench_reports_the_ratios():
    """The MuJoCo benchmark returns a positive realtime factor and wall-time ratios to the
    native plant timed in the same run (no timing asserted)."""
    from sfc_pin.app.bench_mujoco import mujoco_simulation

    out = mujoco_simulation(duration=0.2, repeat=1)
    for key in ("mujoco_sim_realtime_factor", "mujoco_vs_native_wall_ratio",
                "mujoco_implicitfast_vs_native_wall_ratio"):
        assert np.isfinite(out[key]) and out[key] > 0, key
    assert out["mujoco_vs_native_wall_ratio"] == pytest.approx(
        out["mujoco_wall_s"] / out["native_wall_s"])


def test_extra_friction_reaches_mujoco(arm, turntable):
    """A MuJoCo run with extra_friction (0.3 N m, 0.1 N m s/rad): the arm's MuJoCo model
    has the URDF's damping and frictionloss plus the extra (built as every run is, by
    ``build``), and the turntable slides at (tau - fc - 0.3) / (fv + 0.1) [rad/s]."""
    from sfc_pin.runs.execute import build
    from sfc_pin.runs.prepare import prepare
    from sfc_pin.runs.spec import RobotSpec, RunSpec
    from sfc_pin.simulation.imperfections import Imperfections

    imp = Imperfections(extra_friction=(0.3, 0.1))
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), plant="mujoco", duration=0.2,
                   imperfections=imp)
    model = build(spec, prepare(spec, arm)).plant.model
    np.testing.assert_allclose(model.dof_damping, [2.288 + 0.1, 0.175 + 0.1])
    np.testing.assert_allclose(model.dof_frictionloss, [7.17 + 0.3, 1.734 + 0.3])
    plant = MujocoPlant(turntable, imp.friction(turntable))
    plant.reset(np.zeros(1), np.zeros(1))
    for _ in range(8000):  # 8 s, time constant J / (fv + 0.1) = 0.12 s
        plant.advance(np.array([1.5]), 1e-3)
    assert plant.v[0] == pytest.approx((1.5 - 0.5 - 0.3) / (0.2 + 0.1), rel=1e-6)
