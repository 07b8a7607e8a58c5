"""Joint position limits: the native plant's inelastic stops, MuJoCo's soft limits, the hit
counters, the start check, and no change at all away from the limits."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import Plant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from .conftest import require

DT = 1e-3  # [s]
#: Full torques of the arm [N m], shoulder and elbow: from rest, both joints reach their
#: stops (+pi and +2 pi rad) within 0.6 s and are then pressed on them.
ARM_PUSH = np.array([150.0, 15.0])
#: The planar arm's elbow limit [rad].
ELBOW_LIMIT = 0.5
#: MuJoCo's overshoot past a limit, measured with the model's limit settings at 1 ms: on
#: impact, relative to the step's travel at the impact speed (0.63 for the planar arm's
#: elbow at 12 rad/s; 0.55 and 0.90 for the arm's joints at 19 and 44 rad/s) ...
MUJOCO_IMPACT_OVERSHOOT = 0.9  # [v timestep]
#: ... and resting on it under 0.5 N m (the planar arm's elbow), [rad].
MUJOCO_RESTING_OVERSHOOT = 7.5e-8


def planar_urdf(shoulder: str = "revolute") -> str:
    """A two-link arm in the horizontal plane (no gravity torque, no friction): shoulder
    ``revolute`` (limits +/-2 rad) or ``continuous``; elbow limited to +/-0.5 rad."""
    limit = '<limit lower="-2.0" upper="2.0" effort="10" velocity="10"/>' \
        if shoulder == "revolute" else '<limit effort="10" velocity="10"/>'
    return f"""<robot name="planar">
  <link name="base"/>
  <link name="link1"><inertial><origin xyz="0.15 0 0"/><mass value="1.0"/>
    <inertia ixx="0.001" iyy="0.008" izz="0.008" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="link2"><inertial><origin xyz="0.1 0 0"/><mass value="0.5"/>
    <inertia ixx="0.0005" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="shoulder" type="{shoulder}"><parent link="base"/><child link="link1"/>
    <axis xyz="0 0 1"/>{limit}</joint>
  <joint name="elbow" type="revolute"><parent link="link1"/><child link="link2"/>
    <origin xyz="0.3 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-{ELBOW_LIMIT}" upper="{ELBOW_LIMIT}" effort="10" velocity="10"/></joint>
</robot>"""


@pytest.fixture(scope="module", params=["revolute", "continuous"])
def planar(request, tmp_path_factory):
    """The planar arm, with a revolute shoulder (the compiled step) or a continuous one (the
    NumPy step, configurations through ``pin.integrate``)."""
    path = tmp_path_factory.mktemp("urdf") / f"planar_{request.param}.urdf"
    path.write_text(planar_urdf(request.param))
    return sfc_pin.load_robot(path)


def _run(plant: Plant, q0, v0, torques, dt: float = DT):
    """Reset ``plant`` to joint positions ``q0`` and velocity ``v0``, advance it under each
    torque of ``torques`` for ``dt``; the joint positions and velocities after each sample,
    shapes (samples, nv)."""
    robot = plant.robot
    plant.reset(robot.configuration(np.asarray(q0, float)), np.asarray(v0, float))
    qs, vs = [], []
    for tau in torques:
        plant.advance(np.ascontiguousarray(tau, dtype=float), dt)
        qs.append(robot.joint_positions(plant.q))
        vs.append(plant.v.copy())
    return np.array(qs), np.array(vs)


def _on_stop(plant: Plant, qs: np.ndarray) -> np.ndarray:
    """Per sample and joint, whether the joint is at or beyond one of its limits."""
    lower, upper = plant.position_limits
    return (qs >= upper) | (qs <= lower)


@pytest.mark.slow
@pytest.mark.parametrize("friction", [False, True])
@pytest.mark.parametrize("substeps", [1, 3])
def test_native_stops_hold_the_arm_exactly(arm, friction, substeps):
    """The arm under its full torques for 1.5 s (with and without its stick/slip friction,
    1 and 3 RK4 steps per sample): neither joint ever passes its limit (to 1e-12 rad: it is
    put exactly on it), both end pressed on their stops (+pi, +2 pi) exactly at rest, every
    sample on a stop has no velocity out of it, and ``limit_hits`` counts those samples."""
    plant = PinocchioPlant(arm, Friction.of(arm) if friction else None, substeps=substeps)
    assert "inelastic stops at the position limits of 2 joint(s)" in plant.description
    qs, vs = _run(plant, np.zeros(2), np.zeros(2), [ARM_PUSH] * 1500)
    lower, upper = plant.position_limits
    assert np.all(qs <= upper + 1e-12) and np.all(qs >= lower - 1e-12)
    assert np.all(qs <= upper) and np.all(qs >= lower)  # exactly, in fact
    on = _on_stop(plant, qs)
    assert np.all(on[-500:])  # pressed on both stops at the end
    np.testing.assert_array_equal(qs[-1], upper)
    np.testing.assert_array_equal(vs[-1], [0.0, 0.0])
    assert np.all(vs[on] == 0.0)  # on a stop: at rest (pressed outward, so never inward)
    np.testing.assert_array_equal(plant.limit_hits, on.sum(axis=0))
    assert plant.limit_hits.dtype.kind == "i" and plant.limit_hits.min() > 500
    stats = plant.stats()
    assert stats["limit_hits"] == on.sum() and stats["stop_impulses"] > 0


def test_native_stop_in_a_tight_range_counts_hits_and_releases(planar):
    """The planar elbow (+/-0.5 rad) driven into its upper stop under 0.5 N m for 0.5 s,
    then pulled back under -0.5 N m for 0.5 s, then pushed into its lower stop: it never
    passes either limit (exactly), each sample on a stop ends exactly at rest, it leaves the
    stop when pulled back (the stop holds, it does not stick), and the samples on a stop are
    those counted (reset clears the count; ``limit_hits`` is a copy)."""
    plant = PinocchioPlant(planar, None)
    torques = [[0.0, 0.5]] * 500 + [[0.0, -0.5]] * 500
    qs, vs = _run(plant, np.zeros(2), np.zeros(2), torques)
    elbow = qs[:, 1]
    assert elbow.max() == ELBOW_LIMIT and elbow.min() == -ELBOW_LIMIT
    on = _on_stop(plant, qs)[:, 1]
    assert on[100:500].all() and not on[500:600].any() and on[-50:].all()
    assert np.all(vs[on, 1] == 0.0)
    hits = plant.limit_hits
    assert hits[0] == 0 and hits[1] == on.sum()
    hits[1] = -1  # a copy: the plant's count is untouched
    assert plant.limit_hits[1] == on.sum()
    plant.reset(planar.configuration(np.zeros(2)), np.zeros(2))
    np.testing.assert_array_equal(plant.limit_hits, [0, 0])
    assert plant.stats()["limit_hits"] == 0 and plant.stats()["stop_impulses"] == 0


def test_native_stop_is_an_impulse_the_other_joint_feels(planar):
    """With no torque on the shoulder and no gravity, the shoulder's generalised momentum
    ``(M v)_0`` is conserved, through the elbow's impact on its stop too: the stop's impulse
    goes through M^-1 (a per-joint stop, zeroing the elbow's velocity only, would change it
    by ``M_01 v_elbow``). From rest the whole arm then ends at rest, a rigid body with zero
    momentum."""
    plant = PinocchioPlant(planar, None)
    qs, vs = _run(plant, np.zeros(2), np.zeros(2), [[0.0, 0.5]] * 400)
    hit = int(np.argmax(qs[:, 1] >= ELBOW_LIMIT))
    assert 0 < hit < 300
    momentum = [(planar.mass_matrix(planar.configuration(q)) @ v)[0]
                for q, v in zip(qs, vs, strict=True)]
    coupling = planar.mass_matrix(planar.configuration(qs[hit - 1]))[0, 1]
    assert abs(coupling * vs[hit - 1, 1]) > 0.1  # what a per-joint stop would change it by
    assert np.abs(momentum).max() < 1e-9
    assert np.abs(vs[hit:]).max() < 1e-8


def test_native_limits_off_passes_through(arm, planar):
    """``limits=False``: the same pushes carry the joints through their limits (the arm's
    shoulder past pi, the planar elbow past 0.5 rad), the plant counts nothing, starts
    anywhere and reports today's counters only."""
    plant = PinocchioPlant(arm, None, limits=False)
    assert "no position limits" in plant.description
    qs, _ = _run(plant, np.zeros(2), np.zeros(2), [ARM_PUSH] * 1500)
    assert qs[:, 0].max() > 4.0  # the shoulder spins on (the elbow stays within 2 pi)
    np.testing.assert_array_equal(plant.limit_hits, [0, 0])
    small = PinocchioPlant(planar, None, limits=False)
    qs, _ = _run(small, [0.0, 0.9], np.zeros(2), [[0.0, 0.5]] * 200)  # starts beyond 0.5
    assert qs[:, 1].min() > ELBOW_LIMIT and not small.limit_hits.any()
    assert set(small.stats()) == {"steps", "impulse_steps", "redone_steps", "aba",
                                  "computeMinverse"}  # today's counters, no stop's


def _paper_run(plant: Plant):
    controller = SFCTrackingController(plant.robot, SectorialFuzzyBank.paper())
    return simulate(plant, controller, paper_trajectory(), SimulationSettings(duration=1.5),
                    q0=np.zeros(2))


def test_away_from_the_limits_limits_change_nothing(arm, planar):
    """Away from the limits a plant with limits equals one without, bit for bit: the paper's
    closed loop on the arm with its friction (compiled step; it stays 0.6 rad from the
    shoulder's limits), and the planar arm swinging under a sinusoidal torque (both steps),
    2 RK4 steps per sample; no hit is counted."""
    runs = [_paper_run(PinocchioPlant(arm, Friction.of(arm), limits=on)) for on in (True, False)]
    for name in ("q", "v", "tau"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name))
    assert runs[0].plant_stats["limit_hits"] == 0
    t = np.arange(1000) * DT
    torques = np.stack([0.01 * np.sin(3 * t), 0.005 * np.cos(5 * t)], axis=1)
    states = []
    for on in (True, False):
        plant = PinocchioPlant(planar, None, substeps=2, limits=on)
        states.append(_run(plant, [0.1, 0.2], [0.0, 0.0], torques))
        assert not plant.limit_hits.any()
    assert np.abs(states[0][0][:, 1]).max() < 0.3  # away from the elbow's stops
    assert np.array_equal(states[0][0], states[1][0])
    assert np.array_equal(states[0][1], states[1][1])


def _plant_class(name: str) -> Callable[..., Plant]:
    """The native plant, or the MuJoCo plant (skipped without MuJoCo)."""
    if name == "native":
        return PinocchioPlant
    require("mujoco")
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    return MujocoPlant


@pytest.mark.parametrize("plant_name", ["native", "mujoco"])
def test_a_start_outside_the_limits_is_refused(arm, planar, plant_name):
    """With limits, reset refuses a joint outside its limits (SettingsError naming
    the joint, its position and its limits in rad), through ``simulate`` too; a start on a
    limit is accepted, and without limits any start is."""
    kind = _plant_class(plant_name)
    plant = kind(arm, None)
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'elbow' at 7 rad is outside its position limits "
                             r"\[-6\.2832, 6\.2832\] rad") as info:
        plant.reset(np.array([0.0, 7.0]), np.zeros(2))
    assert info.value.field == "state" and info.value.value[0] == "elbow"
    with pytest.raises(errors.SettingsError, match=r"joint 'shoulder' at -3\.2 rad"):
        _paper_run_from(plant, [-3.2, 0.0])
    plant.reset(np.array([3.1416, -6.2832]), np.zeros(2))  # on the stops
    kind(arm, None, limits=False).reset(np.array([0.0, 7.0]), np.zeros(2))
    small = kind(planar, None)
    with pytest.raises(errors.SettingsError,
                       match=r"joint 'elbow' at -0.6 rad is outside its position limits "
                             r"\[-0.5, 0.5\] rad"):
        small.reset(planar.configuration(np.array([1.0, -0.6])), np.zeros(2))
    if planar.joints[0].kind == "continuous":  # no limit: any angle
        small.reset(planar.configuration(np.array([3.0, 0.5])), np.zeros(2))


def _paper_run_from(plant: Plant, q0):
    controller = SFCTrackingController(plant.robot, SectorialFuzzyBank.paper())
    return simulate(plant, controller, paper_trajectory(), SimulationSettings(duration=0.01),
                    q0=q0)


def test_the_base_plant_has_no_limits(arm):
    """A plant that does not enforce limits (the base class's default) reports the URDF's
    limits, no limited joint, and zero hits of the robot's size; it accepts any start."""

    class Still(Plant):
        @property
        def description(self) -> str:
            return "does not move"

        def reset(self, q, v) -> None:
            self._state = self.checked_state(q, v)

        def advance(self, tau, dt) -> None:
            pass

        @property
        def q(self) -> np.ndarray:
            return self._state[0]

        @property
        def v(self) -> np.ndarray:
            return self._state[1]

    plant = Still(arm)
    assert not plant.limits and not plant.limited.any()
    np.testing.assert_array_equal(plant.position_limits[1], [3.1416, 6.2832])
    plant.reset(np.array([10.0, 10.0]), np.zeros(2))
    assert plant.limit_hits.tolist() == [0, 0] and plant.limit_hits.dtype.kind == "i"


# ------------------------------------------------------------------------------- MuJoCo


def test_mujoco_model_takes_the_urdf_limits(arm, planar):
    """The MuJoCo model limits the joints with finite URDF limits, in radians (not MuJoCo's
    default degrees), and only those (a continuous shoulder stays free); with
    ``limits=False`` none."""
    require("mujoco")
    from sfc_pin.model.mujoco_model import mujoco_model

    m = mujoco_model(arm)
    np.testing.assert_array_equal(m.jnt_limited, [1, 1])
    np.testing.assert_array_equal(m.jnt_range, [[-3.1416, 3.1416], [-6.2832, 6.2832]])
    np.testing.assert_array_equal(mujoco_model(arm, limits=False).jnt_limited, [0, 0])
    m = mujoco_model(planar)
    continuous = planar.joints[0].kind == "continuous"
    np.testing.assert_array_equal(m.jnt_limited, [0 if continuous else 1, 1])
    np.testing.assert_array_equal(m.jnt_range[1], [-ELBOW_LIMIT, ELBOW_LIMIT])


def _impact_speeds(qs: np.ndarray, vs: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Per joint, |v| [rad/s] at the last sample before the joint first passed ``upper``."""
    first = np.argmax(qs > upper, axis=0)
    assert np.all(first > 0)
    return np.abs(vs[first - 1, np.arange(qs.shape[1])])


def test_mujoco_limits_hold_within_the_measured_penetration(arm, planar):
    """MuJoCo's soft limits: the arm under full torques and the planar elbow under 0.5 N m
    overshoot on impact by less than 10 times the measured
    ``MUJOCO_IMPACT_OVERSHOOT v timestep``, the planar elbow resting on its limit sits less
    than 10 times the measured ``MUJOCO_RESTING_OVERSHOOT`` past it, and the samples at or
    beyond a limit are those counted; without limits the joints go through."""
    require("mujoco")
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    for robot, push, samples in ((arm, ARM_PUSH, 1500), (planar, np.array([0.0, 0.5]), 600)):
        plant = MujocoPlant(robot, None)
        assert "soft limits at the position limits of" in plant.description
        qs, vs = _run(plant, np.zeros(2), np.zeros(2), [push] * samples)
        lower, upper = plant.position_limits
        pushed = push != 0
        impact = _impact_speeds(qs[:, pushed], vs[:, pushed], upper[pushed])
        overshoot = (qs - upper).max(axis=0)[pushed]
        assert np.all(overshoot < 10 * MUJOCO_IMPACT_OVERSHOOT * impact * DT)
        assert np.all(qs >= lower)
        assert np.all(qs[-1, pushed] >= upper[pushed])  # resting on the limits: counted
        np.testing.assert_array_equal(plant.limit_hits, _on_stop(plant, qs).sum(axis=0))
        assert plant.stats()["limit_hits"] == plant.limit_hits.sum() > 0
        free = MujocoPlant(robot, None, limits=False)
        qs_free, _ = _run(free, np.zeros(2), np.zeros(2), [push] * samples)
        assert qs_free[:, pushed].max() > upper[pushed].min() + 0.1  # a joint goes through
        assert not free.limit_hits.any() and free.stats() == {"steps": samples}
    resting = qs[-1, 1] - ELBOW_LIMIT  # the planar elbow, settled on its limit
    assert 0 <= resting < 10 * MUJOCO_RESTING_OVERSHOOT
    plant.reset(planar.configuration(np.zeros(2)), np.zeros(2))
    assert plant.stats() == {"steps": 0, "limit_hits": 0}


def test_mujoco_limits_change_nothing_away_from_them(arm):
    """The paper's closed loop on the MuJoCo arm with its friction is the same, bit for bit,
    with and without limits (it stays away from them); no hit counted."""
    require("mujoco")
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    runs = [_paper_run(MujocoPlant(arm, Friction.of(arm), limits=on)) for on in (True, False)]
    assert np.array_equal(runs[0].q, runs[1].q) and np.array_equal(runs[0].tau, runs[1].tau)
    assert runs[0].plant_stats["limit_hits"] == 0


@pytest.mark.parametrize("plant_name", ["native", "mujoco"])
def test_a_late_torque_counts_its_sample_once(tmp_path, plant_name):
    """The planar elbow pushed onto its stop under 0.5 N m applied 0.4 ms late
    (``advance_late``) for 0.2 s: each sample is counted once, when it ends on the stop (the
    moment its torque changes ends none)."""
    path = tmp_path / "planar.urdf"
    path.write_text(planar_urdf())
    robot = sfc_pin.load_robot(path)
    if plant_name == "mujoco":
        require("mujoco")
        from sfc_pin.simulation.mujoco_plant import MujocoPlant

        plant: Plant = MujocoPlant(robot, None)
    else:
        plant = PinocchioPlant(robot, None)
    plant.reset(np.zeros(2), np.zeros(2))
    push, held, qs = np.array([0.0, 0.5]), np.zeros(2), []
    for _ in range(200):
        plant.advance_late(held, push.copy(), 0.4e-3, DT)
        held = push
        qs.append(robot.joint_positions(plant.q))
    on = _on_stop(plant, np.array(qs))
    assert on[-50:, 1].all() and not on[:, 0].any()
    np.testing.assert_array_equal(plant.limit_hits, on.sum(axis=0))
