"""Late and missed samples: the torques each sample applies, against sequences computed here
from the seeded draws the actuation module documents, and a free joint's exact motion."""

from __future__ import annotations

import numpy as np
import pytest

from sfc_pin.control.laws import TrackingController
from sfc_pin.errors import SettingsError
from sfc_pin.model.loading import load_robot
from sfc_pin.model.trajectory import StepSineTrajectory
from sfc_pin.runs.execute import build
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.actuation import Actuator
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from .conftest import require

DT = 1e-3  # [s]
#: A disc on a vertical axis, no friction: J q'' = tau with J = 0.015 + 2 * 0.1^2 kg m^2.
DISC = """<robot name="disc">
  <link name="base"/>
  <link name="disc"><inertial><origin xyz="0.1 0 0"/><mass value="2.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.015" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="spin" type="revolute"><parent link="base"/><child link="disc"/>
    <axis xyz="0 0 1"/><limit lower="-1e6" upper="1e6" effort="100" velocity="100"/></joint>
</robot>"""
J = 0.035  # [kg m^2]


@pytest.fixture(scope="module")
def disc(tmp_path_factory):
    """The free disc (no gravity torque, no friction, no stops)."""
    path = tmp_path_factory.mktemp("urdf") / "disc.urdf"
    path.write_text(DISC)
    return load_robot(path)


class Scripted(TrackingController):
    """Asks for a given torque at each sample [N m], whatever it measures."""

    def __init__(self, robot, torques: np.ndarray) -> None:
        super().__init__(robot)
        self.torques = np.asarray(torques, dtype=float)
        self.k = 0

    def reset(self, dt: float) -> None:
        super().reset(dt)
        self.k = 0

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        return np.zeros_like(e)

    def torque(self, q, v, q_d, v_d, a_d) -> np.ndarray:
        self.k += 1
        return self.torques[self.k - 1].copy()


def _still(n: int) -> StepSineTrajectory:
    zero = np.zeros(n)
    return StepSineTrajectory(center=zero, step=zero, amplitude=zero, omega=zero + 1,
                              alpha=zero + 1)


def _run(plant, torques, actuator):
    samples = len(torques)
    return simulate(plant, Scripted(plant.robot, torques), _still(plant.robot.nv),
                    SimulationSettings(duration=samples * DT, dt=DT, saturate=False),
                    q0=np.zeros(plant.robot.nv), actuator=actuator)


def _held(torques: np.ndarray, missed: np.ndarray) -> np.ndarray:
    """The torque each sample ends with: its own, or the last applied one when it is missed
    (zero before the first)."""
    out, last = np.empty_like(torques), np.zeros(torques.shape[1])
    for k, tau in enumerate(torques):
        last = last if missed[k] else tau
        out[k] = last
    return out


def test_missed_samples_keep_the_previous_torque(arm):
    """Drop rate 0.3, seed 7, 2500 samples of the arm (more than two blocks of draws): the
    missed samples are those whose uniform from default_rng((7, 1)) is below 0.3, and the
    applied torques are the commanded ones held over every missed sample; the count is
    kept."""
    rng = np.random.default_rng(3)
    torques = rng.uniform(-1.0, 1.0, (2500, 2)) * [5.0, 1.0]
    missed = np.random.default_rng((7, 1)).random(2500) < 0.3
    actuator = Actuator(drop_rate=0.3, seed=7)
    result = _run(PinocchioPlant(arm, None, limits=False), torques, actuator)
    np.testing.assert_array_equal(result.tau_cmd, torques)
    np.testing.assert_array_equal(result.tau, _held(torques, missed))
    assert actuator.dropped == missed.sum() and 600 < missed.sum() < 900
    runs = np.diff(np.flatnonzero(np.diff(np.concatenate([[0], missed, [0]]))))[::2]
    assert runs.max() >= 3  # some torque is held over three missed samples or more


def _exact(torques: np.ndarray, delays: np.ndarray, missed: np.ndarray) -> np.ndarray:
    """Positions [rad] of J q'' = tau at the samples, integrated by hand: within sample k the
    acceleration is the held torque / J for d_k, then the new torque / J (all of it held
    when the sample is missed)."""
    q = v = 0.0
    held, out = 0.0, []
    for tau, d, miss in zip(torques, delays, missed, strict=True):
        out.append(q)
        d = DT if miss else d
        a1, a2 = held / J, (held if miss else tau) / J
        q += v * DT + a1 * d**2 / 2 + a1 * d * (DT - d) + a2 * (DT - d) ** 2 / 2
        v += a1 * d + a2 * (DT - d)
        held = held if miss else tau
    return np.array(out)


@pytest.mark.parametrize("plant_name", ["native", "mujoco"])
def test_late_and_missed_torques_move_a_free_disc_exactly(disc, plant_name):
    """A free disc (J = 0.035 kg m^2, no gravity, no friction) under random torques with
    0.8 ms of jitter and 20 % of samples missed, seed 11: its positions at every sample are
    those of the piecewise-constant acceleration computed here, the torque switching d_k =
    0.8 ms * w_k (w_k from default_rng((11, 2))) after each applied sample; RK4 is exact for
    it on both plants."""
    if plant_name == "mujoco":
        require("mujoco")
        from sfc_pin.simulation.mujoco_plant import MujocoPlant

        plant = MujocoPlant(disc, None, limits=False)
    else:
        plant = PinocchioPlant(disc, None, limits=False)
    assert disc.mass_matrix(np.zeros(1))[0, 0] == pytest.approx(J, rel=1e-12)
    n = 300
    torques = np.random.default_rng(5).uniform(-0.5, 0.5, (n, 1))
    missed = np.random.default_rng((11, 1)).random(n) < 0.2
    delays = 0.8e-3 * np.random.default_rng((11, 2)).random(n)
    result = _run(plant, torques, Actuator(jitter=0.8e-3, drop_rate=0.2, seed=11))
    expected = _exact(torques[:, 0], delays, missed)
    np.testing.assert_allclose(result.q[:, 0], expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(result.tau, _held(torques, missed))
    on_time = _run(plant, torques, None).q[:, 0]
    assert np.abs(on_time - expected).max() > 1e-4  # the jitter and the drops are seen


def test_jittered_step_ends_at_the_closed_form(disc):
    """A step of 0.7 N m asked at sample 100 of 200 and applied 0.5 ms * w_100 late: the
    disc ends at (0.7 / J) (T - t_100 - d)^2 / 2 with speed (0.7 / J) (T - t_100 - d)."""
    torques = np.where(np.arange(200)[:, None] >= 100, 0.7, 0.0)
    d = 0.5e-3 * np.random.default_rng((4, 2)).random(200)[100]
    plant = PinocchioPlant(disc, None, limits=False)
    _run(plant, torques, Actuator(jitter=0.5e-3, seed=4))
    late = 200 * DT - 100 * DT - d
    assert plant.q[0] == pytest.approx(0.7 / J * late**2 / 2, rel=1e-12)
    assert plant.v[0] == pytest.approx(0.7 / J * late, rel=1e-12)


def test_streams_are_seeded_and_independent(arm):
    """The same seed gives the same run; the missed samples do not depend on the jitter (one
    stream each), another seed misses other samples."""
    torques = np.random.default_rng(1).uniform(-1, 1, (400, 2))

    def tau(**kw):
        return _run(PinocchioPlant(arm, None, limits=False), torques, Actuator(**kw)).tau

    first = tau(drop_rate=0.2, seed=3)
    np.testing.assert_array_equal(first, tau(drop_rate=0.2, seed=3))
    np.testing.assert_array_equal(first, tau(drop_rate=0.2, jitter=0.9e-3, seed=3))
    assert not np.array_equal(first, tau(drop_rate=0.2, seed=4))


@pytest.mark.parametrize("kwargs,match", [
    ({"jitter": -1e-4}, r"jitter \[s\]: expected a number >= 0 and below the sample period"),
    ({"jitter": float("nan")}, r"jitter \[s\]: expected a number >= 0"),
    ({"drop_rate": 1.0}, r"drop rate: expected a number >= 0 and below 1, got 1.0"),
    ({"drop_rate": -0.1}, r"drop rate: expected a number >= 0"),
    ({"seed": -1}, r"seed: expected an integer >= 0, got -1"),
    ({"seed": 1.5}, r"seed: expected an integer >= 0"),
])
def test_bad_values_are_refused(kwargs, match):
    """Negative or non-finite jitter, a drop rate outside [0, 1), a seed that is not a whole
    number >= 0: SettingsError, from the actuator and from the imperfections alike."""
    with pytest.raises(SettingsError, match=match):
        Actuator(**kwargs)
    with pytest.raises(SettingsError, match=match):
        Imperfections(**kwargs)


def test_jitter_must_be_below_the_sample_period(arm):
    """A jitter of a whole sample or more is refused by the run (RunSpec, naming dt) and by
    the actuator when a run starts."""
    imp = Imperfections(jitter=1e-3)
    with pytest.raises(SettingsError, match=r"jitter \[s\]: expected below the sample "
                                            r"period 0.001 s, got 0.001 s"):
        RunSpec(robot=RobotSpec("cicese_arm2"), imperfections=imp)
    assert RunSpec(robot=RobotSpec("cicese_arm2"), imperfections=imp, dt=2e-3).dt == 2e-3
    with pytest.raises(SettingsError, match="below the sample period"):
        _run(PinocchioPlant(arm, None), np.zeros((10, 2)), Actuator(jitter=1e-3))


def test_runs_build_the_actuator_of_their_imperfections(arm):
    """A run with jitter and a drop rate is built with an actuator of those values (and
    seed); a run without either has none."""
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), trajectory="paper", bank="paper",
                   duration=0.2,
                   imperfections=Imperfections(jitter=3e-4, drop_rate=0.01, seed=9))
    context = prepare(spec, arm)
    actuator = build(spec, context).actuator
    assert actuator is not None
    assert (actuator.jitter, actuator.drop_rate, actuator.seed) == (3e-4, 0.01, 9)
    assert build(spec.with_changes(imperfections=Imperfections()), context).actuator is None
