"""Imperfections of a real robot: they change the plant and what the controller measures,
never the controller's model."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import sfc_pin
from sfc_pin.errors import FrameNotFound, SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.mismatch import tip_frame, with_payload
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.imperfections import FrictionScaleWarning, Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.sensing import DelayedSensor, EncoderSensor, IdealSensor
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from . import two_link_model as ref

G = 9.81
HORIZONTAL = np.array([np.pi / 2, 0.0])  # both links horizontal (angles from the vertical)


def test_tip_frame_of_the_arm_is_the_tool(arm):
    """The arm's longest chain ends at the ``tool`` frame, 0.45 m beyond the elbow."""
    assert tip_frame(arm) == "tool"


def test_tip_frame_of_the_panda_is_the_hand_tcp():
    """With its fingers locked the Panda's tip is the hand's tool centre point."""
    panda = sfc_pin.load_robot("panda", lock_joints=("panda_finger_joint1", "panda_finger_joint2"),
                               geometry=False)
    assert tip_frame(panda) == "panda_hand_tcp"


def test_a_robot_finds_its_tip_once_and_a_changed_robot_its_own():
    """The tip is found once per robot (kept on it); a robot built from an edited model
    (the Panda with its fingers free, whose longest chain ends at a finger) finds its own."""
    import dataclasses

    locked = sfc_pin.load_robot("panda", geometry=False)
    assert locked.tip_frame == "panda_hand_tcp" and locked.__dict__["tip_frame"] == "panda_hand_tcp"
    free = sfc_pin.load_robot("panda", lock_joints=(), geometry=False)
    assert "finger" in free.tip_frame
    assert dataclasses.replace(locked, model=free.model, joints=free.joints).tip_frame \
        == free.tip_frame


def test_tip_payload_adds_m_g_r_at_a_horizontal_pose(arm):
    """A 2 kg point mass at the tip raises the gravity torque by m g r: r = 0.9 m at the
    shoulder, 0.45 m at the elbow, with the arm horizontal; the nominal robot is unchanged."""
    m = 2.0
    heavy = Imperfections(payload=m).apply_to_robot(arm)
    dg = heavy.gravity(HORIZONTAL) - arm.gravity(HORIZONTAL)
    assert np.allclose(dg, [m * G * 0.9, m * G * 0.45], rtol=1e-12)
    assert np.allclose(arm.gravity(HORIZONTAL), ref.gravity(HORIZONTAL), rtol=1e-9)


def test_payload_at_a_named_frame(arm):
    """At the ``elbow`` frame (the elbow's axis) the mass loads only the shoulder, by m g l1."""
    m = 1.5
    heavy = with_payload(arm, m, "elbow")
    dg = heavy.gravity(HORIZONTAL) - arm.gravity(HORIZONTAL)
    assert np.allclose(dg, [m * G * 0.45, 0.0], atol=1e-12)


def test_unknown_frame_lists_the_frames(arm):
    """An unknown frame is refused with the list of frames that can carry a payload."""
    assert "tool" in arm.frame_names(moving=True)
    assert "universe" not in arm.frame_names(moving=True)
    assert "base" in arm.frame_names() and "base" not in arm.frame_names(moving=True)
    with pytest.raises(FrameNotFound, match=r"payload frame 'hand' not found on robot "
                                            r"'cicese_arm2'; frames are: .*tool") as info:
        Imperfections(payload=1.0, payload_frame="hand").apply_to_robot(arm)
    assert info.value.field == "payload_frame" and info.value.value == "hand"
    assert "tool" in info.value.known


@pytest.mark.parametrize("kwargs,error,match", [
    ({"payload": -1.0}, SettingsError, "payload mass"),
    ({"payload": float("nan")}, SettingsError, "payload mass"),
    ({"mass_scale": 0.0}, SettingsError, "mass scale"),
    ({"mass_scale": float("inf")}, SettingsError, "mass scale"),
    ({"friction_scale": -0.5}, SettingsError, "friction scale"),
    ({"friction_scale": float("nan")}, SettingsError, "friction scale"),
    ({"encoder": 1}, SettingsError, "integer >= 2"),
    ({"encoder": 1000.5}, SettingsError, "integer >= 2"),
    ({"encoder": 1000, "velocity_cutoff": 0.0}, SettingsError, "velocity cut-off"),
    ({"velocity_cutoff": 50.0}, SettingsError, "only with an encoder"),
    ({"velocity_estimator": "kalman"}, SettingsError, "estimator: only with an encoder"),
    ({"encoder": 1000, "velocity_estimator": "median"}, SettingsError,
     "estimators are: kalman, observer, difference"),
    ({"encoder": 1000, "velocity_estimator": "kalman", "velocity_cutoff": 50.0},
     SettingsError, "only with the difference estimator"),
    ({"delay": -1}, SettingsError, "delay"),
    ({"delay": 1.5}, SettingsError, "delay"),
    ({"extra_friction": (-1.0, 0.0)}, SettingsError, r"extra friction Coulomb \[N m\]: "
                                                     r"expected a finite number >= 0"),
    ({"extra_friction": (1.0, float("nan"))}, SettingsError, "extra friction viscous"),
    ({"extra_friction": (1.0, 0.5, 0.1)}, SettingsError, r"COULOMB\[,VISCOUS\]"),
    ({"extra_friction": "heavy"}, SettingsError,
     r"extra friction Coulomb \[N m\]: expected a finite number >= 0, got 'heavy'"),
])
def test_bad_values_are_refused(kwargs, error, match):
    """Negative mass, non-finite scales, CPR < 2, negative delay: package errors."""
    with pytest.raises(error, match=match):
        Imperfections(**kwargs)


def test_mass_scale_scales_m_and_g_of_the_plant_only(arm):
    """mass_scale 1.2: the plant's M and g are 1.2 times the nominal; the nominal robot, which
    the controller is built on, keeps the closed-form values."""
    plant_robot = Imperfections(mass_scale=1.2).apply_to_robot(arm)
    q = np.array([0.3, 1.1])
    assert np.allclose(plant_robot.mass_matrix(q), 1.2 * ref.mass_matrix(q), rtol=1e-9)
    assert np.allclose(plant_robot.gravity(q), 1.2 * ref.gravity(q), rtol=1e-9)
    assert np.allclose(arm.mass_matrix(q), ref.mass_matrix(q), rtol=1e-9)


def test_friction_scale_multiplies_every_coefficient(arm):
    """friction_scale 0.5 halves the arm's viscous, Coulomb and break-away values."""
    f = Imperfections(friction_scale=0.5).friction(arm)
    base = Friction.of(arm)
    assert np.allclose(f.viscous, np.array(base.viscous) * 0.5)
    assert np.allclose(f.coulomb, [7.17 * 0.5, 1.734 * 0.5])
    assert np.allclose(f.static_pos, [10.75 * 0.5, 1.49 * 0.5])
    assert np.allclose(f.static_neg, [12.00 * 0.5, 1.45 * 0.5])


def test_extra_friction_is_added_after_the_scale_on_every_joint(arm):
    """extra_friction (1.5 N m, 0.4 N m s/rad) on the arm with its friction doubled: the
    plant's friction torque is 2 (fv v + fc + (fs - fc) exp(-(v / vs)^2)) sign-wise plus
    1.5 sign(v) + 0.4 v, with the reference setup's coefficients written out here (the extra
    Coulomb part adds to the break-away values too: no Stribeck rise of its own)."""
    fv, fc, vs = np.array([2.288, 0.175]), np.array([7.17, 1.734]), 0.05
    fs_pos, fs_neg = np.array([10.75, 1.49]), np.array([12.00, 1.45])
    friction = Imperfections(friction_scale=2.0, extra_friction=(1.5, 0.4)).friction(arm)
    for v in (np.array([0.01, -0.03]), np.array([-0.2, 1.0]), np.array([3.0, -2.0])):
        fs = np.where(v > 0, fs_pos, fs_neg)
        expected = 2 * fv * v + 0.4 * v + np.sign(v) * (
            2 * fc + 1.5 + 2 * (fs - fc) * np.exp(-((v / vs) ** 2)))
        np.testing.assert_allclose(friction.torque(v), expected, rtol=1e-12)
    alone = Imperfections(extra_friction=0.7).friction(arm, Friction.none(2))
    assert Imperfections(extra_friction=0.7).extra_friction == (0.7, 0.0)
    assert alone.coulomb == alone.static_pos == alone.static_neg == (0.7, 0.7)
    assert alone.viscous == (0.0, 0.0)


def test_friction_scale_of_no_friction_warns(arm):
    """A friction scale on a model without friction says that it changes nothing
    (FrictionScaleWarning, naming the robot, the scale and --extra-friction); on the arm's
    own friction, or at scale 1, it says nothing."""
    with pytest.warns(FrictionScaleWarning, match=r"--friction-scale 2 is a no-op: "
                                                  r"cicese_arm2's URDF has no friction; "
                                                  r"--extra-friction") as record:
        Imperfections(friction_scale=2.0).check_friction_scale(arm, Friction.none(2))
    assert len(record) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Imperfections(friction_scale=2.0).check_friction_scale(arm, Friction.of(arm))
        Imperfections(extra_friction=(1.0, 1.0)).check_friction_scale(arm, Friction.none(2))


def test_payload_changes_the_run_not_the_controller(arm):
    """The same controller on the nominal and the perturbed plant: the torques differ; the
    controller's torque at a given state is the nominal inverse dynamics in both runs."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ctrl = sfc_pin.SFCTrackingController(arm, bank)
    s = SimulationSettings(duration=0.5)
    imp = Imperfections(payload=0.5)
    nominal = simulate(PinocchioPlant(arm), ctrl, paper_trajectory(), s, q0=np.zeros(2))
    heavy = simulate(PinocchioPlant(imp.apply_to_robot(arm)), ctrl, paper_trajectory(), s,
                     q0=np.zeros(2))
    assert not np.allclose(nominal.tau, heavy.tau)
    q, v = np.array([0.2, -0.3]), np.array([0.5, 0.1])
    assert np.allclose(ctrl.torque(q, v, q, v, np.zeros(2)), ref.inverse_dynamics(q, v, 0 * v),
                       atol=1e-10)


def test_no_imperfection_gives_the_ideal_run_exactly(arm):
    """Imperfections() (no encoder, delay 0) and a zero delay around the ideal sensor give
    bit-identical runs to the run without a sensor."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    s = SimulationSettings(duration=1.0)
    imp = Imperfections()
    runs = []
    for sensor in (None, imp.sensor(s.dt), DelayedSensor(IdealSensor(), 0)):
        plant = PinocchioPlant(imp.apply_to_robot(arm), imp.friction(arm))
        runs.append(simulate(plant, sfc_pin.SFCTrackingController(arm, bank),
                             paper_trajectory(), s, sensor=sensor, q0=np.zeros(2)))
    for other in runs[1:]:
        assert np.array_equal(other.q, runs[0].q) and np.array_equal(other.tau, runs[0].tau)
    assert imp.apply_to_robot(arm) is arm


def test_delay_shifts_the_measurement_by_n_samples():
    """DelayedSensor(ideal, 3): the k-th measurement is the (k-3)-th input, the first one
    until three have been taken."""
    sensor = DelayedSensor(IdealSensor(), 3)
    sensor.reset(np.zeros(1), np.zeros(1))
    seen = [sensor.measure(np.array([float(k)]), np.array([10.0 * k]))
            for k in range(8)]
    assert [float(p[0]) for p, _ in seen] == [0, 0, 0, 0, 1, 2, 3, 4]
    assert [float(v[0]) for _, v in seen] == [0, 0, 0, 0, 10, 20, 30, 40]
    assert not sensor.ideal


def test_encoder_quantises_to_its_resolution():
    """With 8 counts per revolution positions are multiples of 45 deg; the velocity is the
    backward difference of the quantised positions when the filter is off (cutoff None)."""
    sensor = EncoderSensor(counts_per_rev=8, dt=0.1, cutoff_hz=None, estimator="difference")
    sensor.reset(np.zeros(1), np.zeros(1))
    p, v = sensor.measure(np.array([0.5]), np.zeros(1))  # 0.5 rad rounds to pi/4
    assert p[0] == pytest.approx(np.pi / 4) and v[0] == pytest.approx(np.pi / 4 / 0.1)


def test_imperfection_sensor_and_record(arm):
    """The sensor chain built from the value, and its JSON record with the tip resolved."""
    imp = Imperfections(payload=0.3, encoder=4096, velocity_cutoff=80.0, delay=2)
    sensor = imp.sensor(1e-3)
    assert isinstance(sensor, DelayedSensor) and sensor.samples == 2
    assert isinstance(sensor.inner, EncoderSensor) and sensor.inner.cutoff_hz == 80.0
    d = imp.to_dict(arm)
    assert d == {"payload_kg": 0.3, "payload_frame": "tool", "payload_com_m": [0.0, 0.0, 0.0],
                 "payload_radius_m": 0.0, "payload_inertia_kg_m2": None,
                 "payload_schedule": None, "mass_scale": 1.0,
                 "friction_scale": 1.0, "extra_coulomb_nm": 0.0, "extra_viscous_nms": 0.0,
                 "extra_friction_joints": None,
                 "encoder_cpr": 4096, "velocity_estimator": "difference",
                 "velocity_cutoff_hz": 80.0, "delay_samples": 2,
                 "jitter_s": 0.0, "drop_rate": 0.0, "seed": 0}
    assert imp.actuator() is None


def test_encoder_estimator_resolves_and_reaches_the_sensor_and_the_spec():
    """An encoder alone estimates with the observer (no cut-off recorded); a cut-off alone
    keeps the filtered difference; the choice reaches the sensor and survives the RunSpec's
    JSON form."""
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    observer = Imperfections(encoder=4096)
    assert observer.velocity_estimator == "observer"
    assert observer.sensor(1e-3).estimator == "observer"  # type: ignore[attr-defined]
    assert Imperfections(encoder=4096, velocity_estimator="kalman").sensor(
        1e-3).estimator == "kalman"  # type: ignore[attr-defined]
    record = observer.to_dict()
    assert record["velocity_estimator"] == "observer" and record["velocity_cutoff_hz"] is None
    assert Imperfections(encoder=4096, velocity_cutoff=50.0).velocity_estimator == "difference"
    difference = Imperfections(encoder=1024, velocity_estimator="difference")
    assert difference.to_dict()["velocity_cutoff_hz"] == 200.0
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), imperfections=difference)
    back = RunSpec.from_dict(spec.to_dict())
    assert back.imperfections == difference
    assert Imperfections().velocity_estimator is None
