"""The adaptive laws' estimate of the payload's 10 inertial parameters (``estimate_inertia``):
the ten columns against RNEA of Pinocchio's own model with the body appended, the
physically consistent projection against the pseudo-inertia built from point masses, a
closed loop against the truth, and the option through RunSpec, a campaign and the command
line."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pinocchio as pin
import pytest

from sfc_pin import kernels
from sfc_pin.control.adaptive import (
    AdaptiveComputedTorqueController,
    AdaptiveSFCController,
    estimate_regressor,
)
from sfc_pin.control.payload_terms import EstimatorNumpy, _second_moment, project_inertia_numpy
from sfc_pin.control.registry import make_controller
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.model.loading import load_robot
from sfc_pin.runs.spec import RobotSpec, RunSpec

from .conftest import sfc_pin_cli

_ROBOTS: dict[str, object] = {}


def _robot(name: str):
    """The robot by name, loaded once per session."""
    if name not in _ROBOTS:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _ROBOTS[name] = load_robot(name, geometry=False)
    return _ROBOTS[name]


def _random_body(rng: np.random.Generator) -> pin.Inertia:
    """A physical rigid body: a random mass [kg], centre of mass [m] and a rotational inertia
    about it [kg m^2] from random principal moments that obey the triangle inequality."""
    a, b, c = rng.uniform(0.01, 0.1, 3)
    moments = np.array([b + c, a + c, a + b])  # of a box-like mass distribution
    rot = pin.exp3(rng.standard_normal(3))
    return pin.Inertia(rng.uniform(0.5, 4.0), rng.uniform(-0.1, 0.1, 3),
                       rot @ np.diag(moments) @ rot.T)


def _with_body(robot, frame: str, body: pin.Inertia) -> pin.Model:
    """The robot's model with ``body`` (given in ``frame``) appended to the frame's parent
    joint by Pinocchio (``appendBodyToJoint`` moves it by the frame's placement)."""
    model = pin.Model(robot.model)
    fr = model.frames[model.getFrameId(frame)]
    model.appendBodyToJoint(fr.parentJoint, body, fr.placement)
    return model


def _slotine_li(model: pin.Model, q, v, v_r, a_r) -> np.ndarray:
    """``M a_r + C(q, v) v_r + g`` [N m] with the Christoffel C, from Pinocchio's CRBA,
    Coriolis matrix and gravity."""
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    return (mass @ a_r + pin.computeCoriolisMatrix(model, data, q, v) @ v_r
            + pin.computeGeneralizedGravity(model, data, q))


def _bank(robot) -> SectorialFuzzyBank:
    return SectorialFuzzyBank([JointPartition(error=(0.05, 1.0), error_rate=(0.5, 3.0),
                                              output=(20.0, 50.0), name=j)
                               for j in robot.joint_names])


def test_the_ten_columns_are_the_appended_body():
    """For random physical bodies at the UR5's tool0 and random (q, v, v_r, a_r): the
    regressor's 10 payload columns times the body's dynamic parameters equal RNEA of the
    robot with the body appended minus the nominal RNEA (sfc-adaptive's form, v_r = v), and
    the Slotine-Li terms of the two models' difference (ctc-adaptive's form), to 1e-9; so
    do both laws' torques with the estimate set to the body, against the same models
    (sfc-adaptive: the body's terms along the desired motion, the fuzzy feedback through its
    mass at the frame's origin), and the estimate's record gives the body's centre of mass
    and inertia about it (1e-12)."""
    robot, frame = _robot("ur5"), "tool0"
    rng = np.random.default_rng(11)
    n = robot.nv
    nominal = robot.model
    ctc = AdaptiveComputedTorqueController(robot, frame=frame, estimate_inertia=True,
                                           estimate_friction=False)
    sfc = AdaptiveSFCController(robot, _bank(robot), frame=frame, estimate_inertia=True,
                                estimate_friction=False)
    for _ in range(3):
        body = _random_body(rng)
        theta = body.toDynamicParameters()
        model = _with_body(robot, frame, body)
        q = pin.randomConfiguration(nominal)
        v, v_r, a_r = (rng.standard_normal(n) for _ in range(3))
        y = estimate_regressor(robot, frame, q, v, v, a_r, estimate_friction=False,
                               estimate_inertia=True)
        assert y.shape == (n, 10)
        ref = pin.rnea(model, model.createData(), q, v, a_r) \
            - pin.rnea(nominal, nominal.createData(), q, v, a_r)
        assert np.abs(y @ theta - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        y = estimate_regressor(robot, frame, q, v, v_r, a_r, estimate_friction=False,
                               estimate_inertia=True)
        ref = _slotine_li(model, q, v, v_r, a_r) - _slotine_li(nominal, q, v, v_r, a_r)
        assert np.abs(y @ theta - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        # the laws' fast paths, the estimate set to the body
        q_d = q + rng.uniform(-0.02, 0.02, n)
        v_d, a_d = rng.standard_normal(n), rng.standard_normal(n)
        ctc.reset(1e-3)
        ctc._theta[:] = theta
        est = ctc.estimates  # the record: Pinocchio's centre of mass and inertia about it
        assert np.abs(est.com - body.lever).max() < 1e-12
        assert np.abs(est.inertia - body.inertia).max() < 1e-12
        e, rate = q_d - q, v_d - v
        s = rate + ctc.lam * e
        data = nominal.createData()
        mass = pin.crba(nominal, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        ref = _slotine_li(model, q, v, v_d + ctc.lam * e, a_d + ctc.lam * rate) \
            + ctc.kd * (mass @ s)
        tau = ctc.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())
        sfc.reset(1e-3)
        sfc._theta[:] = theta
        a = sfc._outer(pin.difference(nominal, q, q_d), v, v_d, a_d)
        unit = _with_body(robot, frame, pin.Inertia(1.0, np.zeros(3), np.zeros((3, 3))))
        mass_o = [pin.crba(m, m.createData(), q) for m in (unit, nominal)]
        mass_o = [np.triu(m) + np.triu(m, 1).T for m in mass_o]
        # the body's extra RNEA along the desired motion, Phi through its mass at the origin
        ref = pin.rnea(nominal, nominal.createData(), q, v, a) \
            + pin.rnea(model, model.createData(), q, v_d, a_d) \
            - pin.rnea(nominal, nominal.createData(), q, v_d, a_d) \
            + body.mass * ((mass_o[0] - mass_o[1]) @ (a - a_d))
        tau = sfc.torque(q, v, q_d, v_d, a_d)
        assert np.abs(tau - ref).max() < 1e-9 * max(1.0, np.abs(ref).max())


def _point_masses_j(masses: np.ndarray, points: np.ndarray) -> np.ndarray:
    """The pseudo-inertia ``sum_i m_i [x_i; 1][x_i; 1]'`` of point masses (its definition)."""
    ext = np.hstack([points, np.ones((len(points), 1))])
    return np.einsum("i,ij,ik->jk", masses, ext, ext)


def pseudo_inertia(theta: np.ndarray) -> np.ndarray:
    """Pinocchio's 4 x 4 pseudo-inertia of 10 dynamic parameters."""
    return pin.PseudoInertia.FromDynamicParameters(np.asarray(theta, dtype=float)).toMatrix()


def test_the_pseudo_inertia_of_point_masses():
    """The pseudo-inertia of the summed dynamic parameters of point masses (Pinocchio's
    ``Inertia(m, x, 0)``) is ``sum m_i [x_i; 1][x_i; 1]'`` (1e-12), and the projection's
    second moment about the centre of mass is its Schur complement ``Sigma - h h' / m``."""
    rng = np.random.default_rng(3)
    masses, points = rng.uniform(0.1, 2.0, 5), rng.uniform(-0.3, 0.3, (5, 3))
    theta = sum(pin.Inertia(float(m), x, np.zeros((3, 3))).toDynamicParameters()
                for m, x in zip(masses, points, strict=True))
    j = pseudo_inertia(theta)
    assert np.abs(j - _point_masses_j(masses, points)).max() < 1e-12
    schur = j[:3, :3] - np.outer(j[:3, 3], j[:3, 3]) / j[3, 3]
    assert np.abs(np.array(_second_moment(theta.tolist(), theta[0])) - schur).max() < 1e-12


def test_the_projection_lands_in_the_physical_set():
    """Random parameters come out with J >= 0 (eigenvalues >= -1e-12 relative to the
    largest), the mass within its bounds, |h| <= radius m and the body's mean squared
    distance from the origin at most radius^2 (tr(Sigma) <= radius^2 m); a second projection
    changes nothing (1e-12); a physical body inside the bounds (point masses) comes out
    exactly as it went in, and with only its rotational inertia made non-physical it keeps
    its mass and first moments exactly."""
    rng = np.random.default_rng(5)
    low, high, radius = 0.2, 5.0, 0.3
    for _ in range(200):
        theta = rng.standard_normal(10) * rng.choice([0.01, 1.0, 10.0], 10)
        out = project_inertia_numpy(theta, low, high, radius)
        values = np.linalg.eigvalsh(pseudo_inertia(out))
        assert values[0] >= -1e-12 * max(1.0, values[-1])
        assert low - 1e-12 <= out[0] <= high + 1e-12
        assert np.linalg.norm(out[1:4]) <= radius * out[0] + 1e-12
        assert np.trace(pseudo_inertia(out)[:3, :3]) <= radius**2 * out[0] * (1 + 1e-12)
        again = project_inertia_numpy(out, low, high, radius)
        assert np.abs(again - out).max() < 1e-12
    for _ in range(50):
        masses = rng.uniform(0.05, 1.0, 4)
        points = rng.uniform(-0.1, 0.1, (4, 3))
        theta = sum(pin.Inertia(float(m), x, np.zeros((3, 3))).toDynamicParameters()
                    for m, x in zip(masses, points, strict=True))
        assert np.array_equal(project_inertia_numpy(theta, low, high, radius), theta)
        bad = theta.copy()
        bad[4] -= 1.0  # Ixx alone: the rotational part is no body's
        out = project_inertia_numpy(bad, low, high, radius)
        assert np.array_equal(out[:4], theta[:4])
        assert np.linalg.eigvalsh(pseudo_inertia(out))[0] >= -1e-12


@pytest.mark.skipif(kernels.native is None, reason=kernels.describe())
@pytest.mark.parametrize("stacked", [False, True])
def test_the_compiled_handle_takes_ten_columns(stacked):
    """The compiled Estimator with p = 10 payload columns (and friction) gives the torques,
    s and estimates of its NumPy twin along 30 random samples (1e-13)."""
    from .test_kernels import _estimator_args

    rng = np.random.default_rng(21 + stacked)
    n, p = 3, 10
    args = _estimator_args(rng, n, p, True, stacked)
    copy = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    handles = [kernels.native.estimator_new(*args), EstimatorNumpy(*copy)]
    for h in handles:
        h.reset(1e-3, 1e-4, 0.0, 1.0)
    for _ in range(30):
        v, v_d, e, a_d = (rng.uniform(-1, 1, n) for _ in range(4))
        q, y = rng.uniform(-1, 1, n), rng.uniform(-2, 2, p * n)
        r0 = rng.uniform(-1, 1, 2 * (p + 1) * n)
        results = []
        for h, a in zip(handles, (args, copy), strict=True):
            if stacked:
                h.ctc_inputs(q, q + e, v, v_d, a_d)
                out = r0.copy()
                results.append((h.ctc_torque(out, v_d), out[:n], a[1].copy(), a[0].copy()))
            else:
                out = np.full(n, 3.0)
                results.append((h.sfc_step(out, y, e, v, v_d), out, a[1].copy(), a[0].copy()))
        for x, y_ in zip(*results, strict=True):
            np.testing.assert_allclose(x, y_, rtol=1e-13, atol=1e-13)


def test_the_laws_estimate_ten_parameters(arm):
    """With estimate_inertia both laws estimate 10 payload parameters (the centre of mass
    implied), with one gain for the six inertia parameters; a law that estimates nothing
    refuses it, naming the field; RunSpec keeps the flag through JSON (absent: False)."""
    bank = SectorialFuzzyBank.paper()
    for law in ("sfc-adaptive", "ctc-adaptive"):
        ctrl = make_controller(law, arm, bank, estimate_inertia=True)
        assert ctrl.gains.size == 10 + 2 * arm.nv
        assert np.all(ctrl.gains[4:10] == ctrl.gains[4]) and ctrl.gains[4] > 0
        est = ctrl.estimates
        assert est.com is not None and est.inertia is not None
        assert np.all(est.inertia == 0.0)
        assert ctrl.estimates_com and ctrl.estimates_inertia
    with pytest.raises(SettingsError, match=r"^estimate_inertia: ctc estimates nothing") as info:
        make_controller("ctc", arm, bank, estimate_inertia=True)
    assert info.value.field == "estimate_inertia"
    with pytest.raises(SettingsError, match=r"^estimate_inertia: expected true or false"):
        RunSpec(robot=RobotSpec("cicese_arm2"), controller="sfc-adaptive",
                estimate_inertia="yes")
    spec = RunSpec(robot=RobotSpec("cicese_arm2"), controller="ctc-adaptive",
                   estimate_inertia=True)
    data = json.loads(json.dumps(spec.to_dict()))
    assert data["estimate_inertia"] is True and RunSpec.from_dict(data) == spec
    del data["estimate_inertia"]  # a record written before the option: not estimated
    assert RunSpec.from_dict(data).estimate_inertia is False


def _closed_loop(robot: str, law: str, duration: float, inertia: bool, mass: float = 3.0,
                 com: tuple[float, float, float] = (0.05, -0.03, 0.1), radius: float = 0.15):
    """A run of ``law`` with a solid sphere of ``mass`` [kg] and ``radius`` [m] centred at
    ``com`` [m] in the tip frame, estimating its centre of mass, and its inertia when
    asked."""
    from sfc_pin.runs.execute import execute
    from sfc_pin.simulation.imperfections import Imperfections

    imp = Imperfections(payload=mass, payload_com=com, payload_radius=radius)
    spec = RunSpec(robot=RobotSpec(robot), controller=law, imperfections=imp,
                   duration=duration, estimate_com=True, estimate_inertia=inertia)
    return execute(spec)


@pytest.mark.slow
@pytest.mark.parametrize("law", ["ctc-adaptive", "sfc-adaptive"])
def test_a_closed_loop_estimates_the_body(law):
    """UR5, 10 s, the payload a 3 kg sphere of radius 0.15 m centred at (5, -3, 10) cm: the
    mass comes within 3 % and the centre of mass within 2.5 cm of the truth, J >= 0 at every
    recorded sample, and the worst joint's RMS error is at most 1.5 times that of the
    centre of mass alone (measured: ctc-adaptive 0.0236 against 0.138 deg, sfc-adaptive
    0.0177 against 0.0136; mass 2.93 and 2.95 kg, centre of mass 1.4 and 2.2 cm off)."""
    with_inertia = _closed_loop("ur5", law, 10.0, True)
    com_only = _closed_loop("ur5", law, 10.0, False)
    rows = with_inertia.controller.parameter_history
    values = np.linalg.eigvalsh(np.array([pseudo_inertia(r[:10]) for r in rows]))
    assert np.all(values[:, 0] >= -1e-12 * np.maximum(values[:, -1], 1.0))
    record = with_inertia.adaptive_record()
    assert abs(record["final_kg"] - 3.0) < 0.09
    assert np.linalg.norm(np.subtract(record["final_com_m"], (0.05, -0.03, 0.1))) < 0.025
    assert with_inertia.metrics.rms_error.max() <= 1.5 * com_only.metrics.rms_error.max()


@pytest.mark.parametrize("law", ["ctc-adaptive", "sfc-adaptive"])
def test_a_short_closed_loop_stays_physical(law):
    """The two-link arm, 1 s with a 0.5 kg sphere (radius 5 cm) centred at (5, 0, 5) cm:
    the pseudo-inertia of every recorded estimate is >= 0, the inertia history has one
    3 x 3 per sample, the mass comes within 0.2 kg of the truth (measured 0.35 to 0.39 kg
    after this transient, 0.32 to 0.37 with the centre of mass alone) and the worst joint's
    RMS error within 1.6 times that of the centre of mass alone (measured 1.09 under
    sfc-adaptive, 1.45 under ctc-adaptive, whose faster mass rate leaves the inertia's
    columns more of the transient)."""
    body = {"mass": 0.5, "com": (0.05, 0.0, 0.05), "radius": 0.05}
    with_inertia = _closed_loop("cicese_arm2", law, 1.0, True, **body)
    com_only = _closed_loop("cicese_arm2", law, 1.0, False, **body)
    rows = with_inertia.controller.parameter_history
    values = np.linalg.eigvalsh(np.array([pseudo_inertia(r[:10]) for r in rows]))
    assert np.all(values[:, 0] >= -1e-12 * np.maximum(values[:, -1], 1.0))
    histories = with_inertia.estimate_histories()
    assert histories["inertia_estimate_kg_m2"].shape == (rows.shape[0], 3, 3)
    assert abs(with_inertia.adaptive_record()["final_kg"] - 0.5) < 0.2
    assert with_inertia.metrics.rms_error.max() <= 1.6 * com_only.metrics.rms_error.max()


def test_the_command_line_and_a_campaign_reach_the_law(tmp_path):
    """``track --estimate-inertia`` records a 3 x 3 inertia [kg m^2] and the run's option;
    without it the field is null; a campaign's [run] table and a factor take the flag."""
    from sfc_pin.campaign.spec import parse_campaign

    from .test_campaign_spec import _runs
    from .test_campaign_support import tiny

    base = ("track", "cicese_arm2", "--duration", "0.3", "--payload", "0.3", "--quiet",
            "--controller", "sfc-adaptive")
    records = {}
    for extra in ((), ("--estimate-inertia",)):
        out = tmp_path / f"run{len(extra)}.json"
        proc = sfc_pin_cli(*base, *extra, "--json", str(out))
        assert proc.returncode == 0, proc.stderr
        records[extra] = json.loads(out.read_text())
    assert records[()]["adaptive"]["final_inertia_kg_m2"] is None
    assert records[()]["run"]["estimate_inertia"] is False
    data = records[("--estimate-inertia",)]
    assert np.shape(data["adaptive"]["final_inertia_kg_m2"]) == (3, 3)
    assert len(data["adaptive"]["final_com_m"]) == 3 and data["run"]["estimate_inertia"] is True
    proc = sfc_pin_cli("track", "cicese_arm2", "--duration", "0.3", "--quiet", "--controller",
                       "ctc", "--estimate-inertia")
    assert proc.returncode == 2 and proc.stderr.startswith("error: ")
    assert proc.stderr.count("\n") == 1 and "estimate_inertia" in proc.stderr
    spec = parse_campaign(tiny(controllers=["sfc-adaptive"], estimate_inertia=True),
                          base=tmp_path)
    assert all(run.estimate_inertia for run in _runs(spec))
    spec = parse_campaign(tiny(controllers=["sfc-adaptive"],
                               vary={"estimate_inertia": [True, False]}), base=tmp_path)
    assert {run.estimate_inertia for run in _runs(spec)} == {True, False}
