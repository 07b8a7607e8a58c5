"""The tracking laws: eq. (2) and computed torque against the closed form and M, C, g."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import errors

from . import two_link_model as ref


def _states(robot, n=20, seed=7):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (robot.configuration(rng.uniform(-2, 2, robot.nv)), rng.uniform(-3, 3, robot.nv),
               robot.configuration(rng.uniform(-2, 2, robot.nv)), rng.uniform(-3, 3, robot.nv),
               rng.uniform(-20, 20, robot.nv))


def test_sfc_law_matches_closed_form(arm):
    """SFC torque = M(q)(a_d + Phi(q_d - q, v_d - v)) + C v + g with the analytic M, C, g."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ctrl = sfc_pin.SFCTrackingController(arm, bank)
    for q, v, q_d, v_d, a_d in _states(arm):
        phi = bank(q_d - q, v_d - v)
        expected = ref.inverse_dynamics(q, v, a_d + phi)
        assert np.abs(ctrl.torque(q, v, q_d, v_d, a_d) - expected).max() < 1e-10


def test_ctc_law_matches_closed_form(arm):
    """Computed torque = M(q)(a_d + Kp e + Kv e') + C v + g with the analytic model."""
    kp, kv = np.array([400.0, 900.0]), np.array([40.0, 60.0])
    ctrl = sfc_pin.ComputedTorqueController(arm, kp, kv)
    for q, v, q_d, v_d, a_d in _states(arm):
        expected = ref.inverse_dynamics(q, v, a_d + kp * (q_d - q) + kv * (v_d - v))
        assert np.abs(ctrl.torque(q, v, q_d, v_d, a_d) - expected).max() < 1e-10


def test_zero_error_is_pure_feedforward(arm):
    """With q = q_d and v = v_d, Phi(0, 0) = 0 and the SFC torque is the inverse dynamics."""
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    q, v, a = np.array([0.5, -0.2]), np.array([1.0, 2.0]), np.array([3.0, -4.0])
    assert np.allclose(ctrl.torque(q, v, q, v, a), ref.inverse_dynamics(q, v, a), atol=1e-12)


@pytest.mark.parametrize("name,lock", [
    ("ur5", ()),
    ("double_pendulum_continuous", ()),
    ("panda", ()),
    ("allegro_right_hand", ()),
])
def test_rnea_law_equals_explicit_terms(name, lock):
    """On chains, trees and continuous joints, eq. (2) by one RNEA equals M a + C v + g."""
    robot = sfc_pin.load_robot(name, lock_joints=lock, geometry=False)
    n = robot.nv
    part = sfc_pin.JointPartition(error=(0.1, 1.0), error_rate=(0.5, 2.0), output=(5.0, 20.0))
    bank = sfc_pin.SectorialFuzzyBank([
        sfc_pin.JointPartition(error=part.error, error_rate=part.error_rate,
                               output=part.output, name=j) for j in robot.joint_names])
    ctrl = sfc_pin.SFCTrackingController(robot, bank)
    for q, v, q_d, v_d, a_d in _states(robot, n=5):
        e = pin.difference(robot.model, q, q_d)
        a = a_d + bank(e, v_d - v)
        explicit = (robot.mass_matrix(q) @ a + robot.coriolis_matrix(q, v) @ v
                    + robot.gravity(q))
        tau = ctrl.torque(q, v, q_d, v_d, a_d)
        assert tau.shape == (n,)
        assert np.abs(tau - explicit).max() < 1e-8 * max(1.0, np.abs(explicit).max())


def _rnea_fields(data):
    """Copies of what an RNEA leaves in a Pinocchio data: torques, link accelerations, link
    placements and link forces."""
    return {"tau": np.array(data.tau), "a": [np.array(m.vector) for m in data.a],
            "oMi": [np.array(m.homogeneous) for m in data.oMi],
            "f": [np.array(f.vector) for f in data.f]}


def test_controller_does_not_alias_robot_data(arm):
    """torque() works on the controller's own Pinocchio data: what an earlier RNEA left in the
    robot's data is still there after torques at other states."""
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    pin.rnea(arm.model, arm.data, np.array([0.3, -0.2]), np.array([0.1, 0.2]),
             np.array([1.0, -1.0]))
    before = _rnea_fields(arm.data)
    for q, v, q_d, v_d, a_d in _states(arm, n=5):
        tau = ctrl.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - before["tau"]).max() > 1e-6  # a different state, another torque
    after = _rnea_fields(arm.data)
    np.testing.assert_array_equal(after["tau"], before["tau"])
    for key in ("a", "oMi", "f"):
        for x, y in zip(after[key], before[key], strict=True):
            np.testing.assert_array_equal(x, y)


def test_bank_size_must_match_robot():
    """A bank of 2 joints on a 6-joint robot is refused, naming the joints."""
    ur5 = sfc_pin.load_robot("ur5", geometry=False)
    with pytest.raises(errors.SettingsError, match=r"bank has 2 joints.*has 6"):
        sfc_pin.SFCTrackingController(ur5, sfc_pin.SectorialFuzzyBank.paper())


@pytest.mark.parametrize("kp,msg", [(-1.0, "finite numbers > 0"), ([1.0, 2.0, 3.0], "shape"),
                                    (np.nan, "finite numbers > 0")])
def test_ctc_gains_validated(arm, kp, msg):
    """Computed-torque gains must be positive, finite, one per joint."""
    with pytest.raises(errors.SettingsError, match=f"kp: .*{msg}"):
        sfc_pin.ComputedTorqueController(arm, kp, 10.0)


@pytest.mark.parametrize("law", ["sfc", "ctc"])
@pytest.mark.parametrize("position,value,match", [
    (0, np.zeros(2) + 0j, r"torque: q: expected a float64 array of shape \(2,\), received "
                          r"complex128"),
    (0, np.array([np.nan, 0.0]), r"torque: q: expected finite values"),
    (0, np.zeros((2, 1)), r"torque: q: expected a float64 array of shape \(2,\), received "
                          r"float64 array of shape \(2, 1\)"),
    (2, np.zeros(3), r"torque: q_d: expected a float64 array of shape \(2,\)"),
    (1, np.array([0.0, np.inf]), r"torque: v: expected finite values"),
    (3, [0.0, 0.0], r"torque: v_d: expected a float64 array of shape \(2,\), received list"),
    (4, np.array([np.nan, 1.0]), r"torque: a_d: expected finite values"),
    (3, np.zeros(2, dtype=np.float32), r"torque: v_d: expected a float64 array of shape "
                                       r"\(2,\), received float32"),
])
def test_torque_names_the_bad_argument(arm, law, position, value, match):
    """Complex, non-finite, mis-shaped or non-array inputs raise SettingsError naming the
    argument, never a NumPy or Pinocchio error or a silent NaN torque."""
    ctrl = (sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
            if law == "sfc" else sfc_pin.ComputedTorqueController(arm, 100.0, 20.0))
    args = [np.zeros(2), np.zeros(2), np.full(2, 0.1), np.zeros(2), np.zeros(2)]
    args[position] = value
    with pytest.raises(errors.SettingsError, match=match) as info:
        ctrl.torque(*args)
    assert info.value.field == ("q", "v", "q_d", "v_d", "a_d")[position]


def test_a_subclass_feedback_is_what_runs_compiled_or_not():
    """A law that overrides feedback() gets its own feedback in torque(), whether or not the
    compiled kernels run (the kernel is only used for the class's own feedback)."""
    import pinocchio as pin

    robot = sfc_pin.load_robot("cicese_arm2", geometry=False)

    class Halved(sfc_pin.SFCTrackingController):
        def feedback(self, e, de):
            return 0.5 * super().feedback(e, de)

    bank = sfc_pin.SectorialFuzzyBank.paper()
    law, base = Halved(robot, bank), sfc_pin.SFCTrackingController(robot, bank)
    q, v = np.array([0.3, -0.2]), np.array([0.1, 0.4])
    qd, vd, ad = np.array([0.5, 0.1]), np.array([0.0, 0.2]), np.array([1.0, -1.0])
    expected = pin.rnea(robot.model, robot.model.createData(), q, v,
                        ad + 0.5 * bank(qd - q, vd - v))
    np.testing.assert_allclose(law.torque(q, v, qd, vd, ad), expected, rtol=1e-12)
    assert not np.allclose(base.torque(q, v, qd, vd, ad), expected)


def test_each_law_is_named_on_its_class_and_built_by_that_name(arm):
    """The registry is the laws' own names: ``make_controller(name)`` builds the class whose
    ``name`` it is, each label is distinct, and the paper's comparison keys its laws by the
    same names (``ctc-critical`` being ``ctc`` at other gains)."""
    from sfc_pin.control.registry import LAW_LABELS, LAWS, controller_names
    from sfc_pin.runs.paper import CONTROLLERS

    bank = sfc_pin.SectorialFuzzyBank.paper()
    for name in controller_names():
        law = sfc_pin.make_controller(name, arm, bank)
        assert type(law) is LAWS[name] and type(law).name == name
        assert LAW_LABELS[name] == type(law).label != ""
    assert len(set(LAW_LABELS.values())) == len(LAWS)
    assert set(CONTROLLERS) - {"ctc-critical"} <= set(controller_names())
    matched = sfc_pin.make_controller("ctc-matched", arm, bank)
    assert matched.kp.tolist() == pytest.approx([400.0, 6000.0])  # the bank's, not ctc's


@pytest.mark.parametrize("name", ["sfc", "ctc-bounded", "ctc-matched", "sfc-adaptive",
                                  "ctc-adaptive"])
def test_gains_are_refused_in_the_same_words_by_the_run_and_by_the_law(arm, name):
    """A law that takes no gains refuses them once, with one message, wherever they come
    from: RunSpec and make_controller say where the law's gains come from."""
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    bank = sfc_pin.SectorialFuzzyBank.paper()
    with pytest.raises(errors.SettingsError) as by_law:
        sfc_pin.make_controller(name, arm, bank, kp=100.0)
    with pytest.raises(errors.SettingsError) as by_run:
        RunSpec(robot=RobotSpec("cicese_arm2"), controller=name, kp=(100.0,))
    assert str(by_law.value) == str(by_run.value)
    assert by_run.value.field == "kp"
    source = "its own defaults" if name == "ctc-adaptive" else "the fuzzy bank"
    assert f"kp, kv: {name} takes its gains from {source}" in str(by_run.value)


def test_a_run_builds_its_sampling_once():
    """RunSpec checks its sampling by building it, and hands that one out (floats)."""
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    spec = RunSpec(robot=RobotSpec("cicese_arm2"), duration=2, dt=1e-3, saturate=False)
    assert spec.settings is spec.settings
    assert spec.settings.duration == 2.0 and type(spec.duration) is float
    assert spec.settings.saturate is False and spec.with_changes(dt=2e-3).settings.dt == 2e-3
