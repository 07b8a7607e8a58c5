"""Payload events (simulation/payload_schedule, Plant.set_link_inertia, the simulator's
events, Imperfections.payload_schedule, --payload-schedule): the plant's dynamics before and
after an event against Pinocchio's ABA of the robot with and without the body, built here."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.errors import SettingsError
from sfc_pin.runs.execute import build, execute
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.payload_schedule import check_schedule, mass_at, parse_schedule
from sfc_pin.simulation.plant import LinkInertiaChange
from sfc_pin.simulation.simulator import event_samples

from .conftest import require, sfc_pin_cli
from .test_cli import assert_bad_input

FRAME, MASS, COM, RADIUS = "tool0", 3.0, np.array([0.02, -0.01, 0.08]), 0.06


@pytest.fixture(scope="module")
def ur5() -> sfc_pin.Robot:
    """The UR5, without meshes."""
    return sfc_pin.load_robot("ur5", geometry=False)


def _with_body(robot: sfc_pin.Robot, mass: float) -> pin.Model:
    """The robot's model with the payload appended as a body at :data:`FRAME`
    (``Model.appendBodyToJoint``): a solid sphere of :data:`RADIUS` centred at :data:`COM`
    in the frame."""
    model = pin.Model(robot.model)
    frame = model.frames[model.getFrameId(FRAME)]
    sphere = pin.Inertia(mass, COM, np.eye(3) * 0.4 * mass * RADIUS**2)
    model.appendBodyToJoint(frame.parentJoint, sphere, frame.placement)
    return model


def _aba(model: pin.Model, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
    return pin.aba(model, model.createData(), q, v, tau)


def _rk4(model: pin.Model, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
         h: float) -> np.ndarray:
    """The velocity after one classical RK4 step of ``h`` [s] of the friction-free
    dynamics (revolute joints: q advanced by addition)."""
    a1 = _aba(model, q, v, tau)
    a2 = _aba(model, q + 0.5 * h * v, v + 0.5 * h * a1, tau)
    v2 = v + 0.5 * h * a1
    a3 = _aba(model, q + 0.5 * h * v2, v + 0.5 * h * a2, tau)
    v3 = v + 0.5 * h * a2
    a4 = _aba(model, q + h * v3, v + h * a3, tau)
    return v + h / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4)


def _scheduled(schedule: str, **fields: object) -> RunSpec:
    imp = Imperfections(payload_frame=FRAME, payload_com=tuple(COM), payload_radius=RADIUS,
                        payload_schedule=parse_schedule(schedule))
    values = {"robot": RobotSpec("ur5"), "controller": "ctc", "duration": 0.2,
              "friction": False, "limits": False, "imperfections": imp, **fields}
    return RunSpec(**values)  # type: ignore[arg-type]


def test_schedule_is_read_and_checked():
    """``T:KG`` pairs read as (time, mass); the mass is the last event's at or before a time
    and the fixed payload before the first; bad schedules are refused naming the event."""
    events = parse_schedule("0:0, 3:5,8:0")
    assert events == ((0.0, 0.0), (3.0, 5.0), (8.0, 0.0))
    assert [mass_at(events, t, 9.0) for t in (0.0, 2.999, 3.0, 7.0, 8.0)] == [0, 0, 5, 5, 0]
    assert mass_at(((1.0, 2.0),), 0.5, 9.0) == 9.0
    for bad, match in (("3:1,2:0", "must increase"), ("3:1,3:0", "must increase"),
                       ("-1:0", "finite number >= 0"), ("0:-1", "mass at 0 s"),
                       ("0:nan", "mass at 0 s"), ("1:2:3", "expected T:KG"),
                       ("0:0,,3:1", "expected T:KG"), ("inf:1", "finite number")):
        with pytest.raises(SettingsError, match=f"payload schedule: .*{match}"):
            parse_schedule(bad)
    with pytest.raises(SettingsError, match="pairs of numbers"):
        check_schedule([(1.0, "5")])


@pytest.mark.parametrize("schedule", ["0:0,3:x", "3:1,2:0", "0:-5", "a"])
def test_bad_schedule_is_one_error_line(schedule):
    """A bad --payload-schedule is one ``error:`` line and exit status 2, before any run."""
    assert_bad_input(sfc_pin_cli("track", "ur5", "--payload-schedule", schedule,
                                 "--duration", "0.1"), r"^error: payload schedule: ")


def test_event_samples_fall_on_the_first_sample_at_or_after():
    """An event at 3 s is applied before sample 3000 at 1 ms despite round-off, one between
    samples before the next one, one after the run not at all."""
    inertia = pin.Inertia.Zero()
    events = [LinkInertiaChange(t, 1, inertia) for t in (0.1 * 30, 0.0105, 7.0)]
    assert [k for k, _ in event_samples(events, 1e-3, 5000)] == [11, 3000]


def test_acceleration_before_and_after_an_event_is_abas(ur5):
    """The native and the MuJoCo plant accelerate as ABA of the robot before a change of the
    tool's body, and as ABA of the robot with the payload appended as a body
    (``Model.appendBodyToJoint``) after it; the robot the plant was built from is unchanged."""
    require("mujoco")
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    imp = Imperfections(payload_frame=FRAME, payload_com=tuple(COM), payload_radius=RADIUS,
                        payload_schedule=((0.0, 0.0), (1.0, MASS)))
    (change,) = imp.payload_changes(ur5)
    rng = np.random.default_rng(7)
    q, v, tau = (rng.uniform(-1, 1, ur5.nv) for _ in range(3))
    heavy = _with_body(ur5, MASS)
    native = PinocchioPlant(imp.apply_to_robot(ur5), limits=False)
    mj = MujocoPlant(imp.apply_to_robot(ur5), limits=False)

    def mujoco_acceleration() -> np.ndarray:
        mj.data.qpos[:], mj.data.qvel[:], mj.data.ctrl[:] = q, v, tau
        import mujoco

        mujoco.mj_forward(mj.model, mj.data)
        return np.array(mj.data.qacc)

    before = _aba(ur5.model, q, v, tau)
    assert np.allclose(native.acceleration(q, v, tau), before, rtol=1e-12, atol=1e-12)
    assert np.allclose(mujoco_acceleration(), before, rtol=1e-9, atol=1e-9)
    for plant in (native, mj):
        plant.set_link_inertia(change.joint, change.inertia)
    after = _aba(heavy, q, v, tau)
    assert not np.allclose(after, before, rtol=1e-3)
    assert np.allclose(native.acceleration(q, v, tau), after, rtol=1e-12, atol=1e-12)
    assert np.allclose(mujoco_acceleration(), after, rtol=1e-9, atol=1e-9)
    assert np.allclose(_aba(imp.apply_to_robot(ur5).model, q, v, tau), before, atol=1e-12)


def test_run_switches_the_dynamics_at_the_event_sample(ur5):
    """In a run picking up 3 kg at 0.1 s, the sample before the event steps by RK4 of the
    robot and the sample at it by RK4 of the robot with the body (both by ABA of models
    built here); the controller, not told, commands the same law throughout."""
    result = execute(_scheduled("0:0,0.1:3")).result
    k = 100
    heavy = _with_body(ur5, MASS)
    for j, model in ((k - 1, ur5.model), (k, heavy)):
        stepped = _rk4(model, result.q[j], result.v[j], result.tau[j], 1e-3)
        assert np.allclose(result.v[j + 1], stepped, rtol=1e-10, atol=1e-10), j
    wrong = _rk4(ur5.model, result.q[k], result.v[k], result.tau[k], 1e-3)
    assert not np.allclose(result.v[k + 1], wrong, rtol=1e-6, atol=1e-6)


def test_schedule_from_the_start_is_the_fixed_payload_bit_for_bit():
    """A schedule ``0:5`` is the fixed ``--payload 5``: the very same numbers."""
    fixed = RunSpec(robot=RobotSpec("ur5"), duration=0.3,
                    imperfections=Imperfections(payload=5.0, payload_frame=FRAME))
    scheduled = fixed.with_changes(imperfections=Imperfections(
        payload_frame=FRAME, payload_schedule=((0.0, 5.0),)))
    a, b = execute(fixed).result, execute(scheduled).result
    for name in ("q", "v", "tau_cmd", "tau"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_schedule_reads_back_and_the_controller_is_not_told():
    """The schedule, centre of mass and radius go through the run's JSON form and back; the
    controller is built on the nominal robot, whatever the plant carries."""
    spec = _scheduled("0:0,3:5,8:0", duration=10.0)
    again = RunSpec.from_dict(spec.to_dict())
    assert again == spec
    assert again.imperfections.payload_schedule == ((0.0, 0.0), (3.0, 5.0), (8.0, 0.0))
    run = build(spec, prepare(spec))
    assert [e.time for e in run.events] == [3.0, 8.0]
    nominal = sfc_pin.load_robot("ur5", geometry=False)
    q = nominal.neutral()
    assert np.allclose(run.controller.robot.gravity(q), nominal.gravity(q), atol=0)


@pytest.mark.slow
def test_both_plants_agree_on_a_scheduled_run():
    """Picking up 3 kg at 0.5 s and putting it down at 1.2 s (friction-free, no stops), the
    native and the MuJoCo plant give the same closed-loop motion: joint positions within
    1e-8 rad (the same RK4 on the same dynamics); the events change it by far more."""
    require("mujoco")
    spec = _scheduled("0:0,0.5:3,1.2:0", duration=1.5, controller="sfc")
    native = execute(spec).result
    mj = execute(spec.with_changes(plant="mujoco")).result
    fixed = execute(spec.with_changes(imperfections=Imperfections())).result
    assert np.max(np.abs(mj.q - native.q)) < 1e-8
    assert np.max(np.abs(fixed.q - native.q)) > 1e-4


def test_replay_caption_names_the_schedule():
    """The replay's caption gives a schedule as written, a fixed payload in kg."""
    from sfc_pin.viz.scene import caption_text

    assert caption_text("ur5", "sfc", "0:0,3:5,8:0") == \
        "ur5 · sfc · payload schedule 0:0,3:5,8:0 (s:kg)"
    assert caption_text("ur5", "sfc", 2.0) == "ur5 · sfc · payload 2 kg"


def test_campaign_factor_runs_the_drawn_schedule(tmp_path):
    """A campaign varies the payload schedule by levels ('none' for no events): each level is
    checked and kept in its canonical text, a sample's row carries the one it drew through
    runs.csv's text form, and the run carries it: a schedule picking up 8 kg at 0.1 s gives
    another error than none."""
    from sfc_pin.campaign.row import COLUMNS
    from sfc_pin.campaign.run import RunKey, run_one
    from sfc_pin.campaign.spec import parse_campaign
    from sfc_pin.campaign.store import format_row, read_rows
    from sfc_pin.errors import SettingsError

    document = {"runs": 4, "robots": ["cicese_arm2"], "controllers": ["ctc"],
                "run": {"duration": 0.3}, "vary": {"payload_schedule": ["none", "0:0, 0.10:8"]}}
    spec = parse_campaign(document)
    assert spec.factor("payload_schedule").levels == (None, "0:0,0.1:8")
    rows = [run_one(spec, RunKey("cicese_arm2", "ctc", i)) for i in range(spec.runs)]
    drawn = {r.payload_schedule for r in rows}
    assert drawn == {"none", "0:0,0.1:8"}
    runs = tmp_path / "runs.csv"
    runs.write_text(format_row(COLUMNS) + "".join(format_row(list(r.to_csv().values()))
                                                  for r in rows))
    assert read_rows(runs) == rows
    errors = {r.payload_schedule: r.rms_error for r in rows}
    assert errors["0:0,0.1:8"] > 2 * errors["none"]
    for bad in (["0:0,x"], [[0, 1], [1, 2]], {"low": 0, "high": 1}):
        with pytest.raises(SettingsError, match=r"vary\.payload_schedule"):
            parse_campaign({**document, "vary": {"payload_schedule": bad}})


@pytest.mark.parametrize("plant", ["native", "mujoco"])
def test_a_plant_run_again_starts_as_built(plant):
    """A plant simulated twice with the same events (a gain search's runs) gives the same
    run twice: reset gives every body its built inertia back, bit for bit."""
    from sfc_pin.simulation.simulator import simulate

    if plant == "mujoco":
        require("mujoco")
    spec = _scheduled("0:0,0.05:3,0.1:1", duration=0.15, plant=plant)
    context = prepare(spec)
    run = build(spec, context)
    first, again = (simulate(run.plant, run.controller, context.trajectory, spec.settings,
                             q0=run.q0, events=run.events) for _ in range(2))
    assert np.array_equal(first.q, again.q) and np.array_equal(first.tau_cmd, again.tau_cmd)
    fixed = simulate(run.plant, run.controller, context.trajectory, spec.settings, q0=run.q0)
    assert np.array_equal(fixed.q[:50], first.q[:50]) and not np.array_equal(fixed.q, first.q)
