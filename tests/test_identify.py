"""Dynamic identification on the paper's two-link arm: the regressor, the base parameters,
the fit, physical consistency, the excitation, logs, the identified URDF and the command."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin.errors import SettingsError
from sfc_pin.identify.acquisition import Measurement, record_truth
from sfc_pin.identify.base import base_parameters, random_states
from sfc_pin.identify.consistency import (
    consistent_parameters,
    is_consistent,
    pseudo_inertia_eigenvalues,
)
from sfc_pin.identify.excitation import (
    ExcitationLimits,
    FourierExcitation,
    check_excitation,
    design_excitation,
)
from sfc_pin.identify.fit import fit_base
from sfc_pin.identify.recording import Recording, read_log
from sfc_pin.identify.regressor import layout_of, nominal_parameters, regressor
from sfc_pin.identify.truth import truth_urdf
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.simulation.imperfections import Imperfections

from .conftest import sfc_pin_cli

#: Small budgets, so that every test here takes well under a second or two.
QUICK = {"evaluations": 15, "restarts": 1, "duration": 10.0}


@pytest.fixture(scope="module")
def arm():
    return load_robot("cicese_arm2", geometry=False)


@pytest.fixture(scope="module")
def truth(arm, tmp_path_factory):
    """A truth drawn from the arm (seed 1), its URDF path and full parameters."""
    text, p = truth_urdf(arm, 1)
    path = tmp_path_factory.mktemp("truth") / "truth.urdf"
    path.write_text(text)
    return str(path), p


@pytest.fixture(scope="module")
def exact_result(arm, truth):
    """The arm identified from exact (noise-free) data on the truth."""
    return sfc_pin.identify(arm, truth=truth[0], measurement=Measurement(exact=True), **QUICK)


def test_regressor_times_parameters_is_rnea_plus_friction(arm):
    """Y(q, v, a) p equals Pinocchio's RNEA plus viscous and Coulomb friction at random
    states, to 1e-10 N m (the friction without the arm's break-away rise)."""
    rng = np.random.default_rng(3)
    fv, fc = rng.uniform(0.1, 2.0, 2), rng.uniform(0.5, 3.0, 2)
    friction = Friction(tuple(fv), tuple(fc), tuple(fc), tuple(fc))
    p = nominal_parameters(arm, friction)
    q, v, a = random_states(arm, 30, seed=5)
    tau = np.array([pin.rnea(arm.model, arm.data, q[k], v[k], a[k]) for k in range(30)])
    tau += fv * v + fc * np.sign(v)
    assert np.abs(regressor(arm, q, v, a) @ p - tau.reshape(-1)).max() < 1e-10


def test_base_parameters_rank_is_the_regressors_numerical_rank(arm):
    """The number of base parameters is the rank of the regressor stacked over other random
    states (SVD, columns scaled, singular values above 1e-9 of the largest), and the base
    columns reproduce every torque the full ones do."""
    base = base_parameters(arm)
    y = regressor(arm, *random_states(arm, 200, seed=11))
    scaled = y / np.maximum(np.linalg.norm(y, axis=0), 1e-300)
    s = np.linalg.svd(scaled, compute_uv=False)
    assert base.count == int(np.sum(s > 1e-9 * s[0]))
    p = np.random.default_rng(0).normal(size=y.shape[1])
    assert np.allclose(y[:, base.columns] @ base.of(p), y @ p, atol=1e-9)


def test_noise_free_data_recover_the_base_parameters(arm, truth, exact_result):
    """From the truth's exact torques along the excitation, the base parameters come back
    within 1e-6 relative, and the held-out torques within 1e-6 N m."""
    assert exact_result.base_error().max() < 1e-6
    assert exact_result.validation.rms_torque.max() < 1e-6
    assert exact_result.validation.nominal_rms_torque.min() > 0.1  # the URDF is off


def test_the_truth_reported_carries_the_scaled_friction(arm, truth):
    """Data taken with the truth's friction doubled: the parameters reported as the truth
    carry the doubled friction (those the data were taken with), so exact data give them
    back (the URDF's own friction was reported when no friction was added)."""
    doubled = Measurement(exact=True, imperfections=Imperfections(friction_scale=2.0))
    result = sfc_pin.identify(arm, truth=truth[0], measurement=doubled, **QUICK)
    nv = arm.nv
    friction = slice(10 * nv, 12 * nv)  # viscous [N m s/rad], then Coulomb [N m]
    assert np.abs(truth[1][friction]).min() > 0
    assert np.allclose(result.truth[friction], 2.0 * truth[1][friction], rtol=1e-12)
    assert result.base_error().max() < 1e-6


def test_identified_links_are_physically_consistent(exact_result):
    """Every identified body has a positive definite pseudo-inertia."""
    p = exact_result.parameters
    for i in range(exact_result.robot.nv):
        assert pseudo_inertia_eigenvalues(p[10 * i:10 * i + 10])[0] > 0


def test_an_inconsistent_fit_is_projected_to_a_consistent_one(arm):
    """A body whose unconstrained parameters are not physical (negative mass, inertia
    against the triangle inequality) comes out of the projection with a positive definite
    pseudo-inertia, still matching the base parameters of the data where it can."""
    layout, base = layout_of(arm), base_parameters(arm)
    bad = nominal_parameters(arm)
    bad[10:20] = [-0.5, 0.01, 0.0, 0.02, 0.001, 0.0, 0.5, 0.0, 0.0, 0.001]
    assert not is_consistent(bad[10:20])
    beta = base.of(bad)
    fit = consistent_parameters(layout, base, beta, np.eye(base.count),
                                nominal_parameters(arm))
    for i in range(arm.nv):
        assert pseudo_inertia_eigenvalues(fit.parameters[10 * i:10 * i + 10])[0] > 0


def test_fit_weights_and_leaves_out_rows_of_joints_that_stick(arm):
    """Torques that one set of parameters makes exactly are fitted back exactly, whatever
    the rows left out as sticking hold (their torques are garbage here)."""
    base = base_parameters(arm)
    q, v, a = random_states(arm, 60, seed=2)
    p = nominal_parameters(arm)
    y = regressor(arm, q, v, a)
    tau = (y @ p).reshape(-1, 2)
    sliding = np.ones_like(tau, dtype=bool)
    sliding[::7, 1] = False
    tau[::7, 1] += 100.0
    fit = fit_base(y[:, base.columns], tau, sliding, 2)
    assert np.allclose(fit.beta, base.of(p), rtol=1e-8, atol=1e-9)


@pytest.mark.parametrize("case", ["repeated column", "no motion", "zero torques"])
def test_fit_refuses_a_motion_that_leaves_a_parameter_free(arm, case):
    """A regressor of lower rank than its columns (a column repeated, or a motion that moves
    nothing: every column zero) is a SettingsError naming the rank, not NumPy's LinAlgError
    or an infinite covariance; zero torques on a full-rank motion fit to zero."""
    base = base_parameters(arm)
    q, v, a = random_states(arm, 60, seed=2)
    y = regressor(arm, q, v, a)[:, base.columns]
    tau = np.zeros((60, 2))
    if case == "zero torques":
        fit = fit_base(y, tau, np.ones_like(tau, dtype=bool), 2)
        assert np.all(np.isfinite(fit.covariance)) and np.allclose(fit.beta, 0.0)
        return
    y = np.column_stack([y, y[:, 0]]) if case == "repeated column" else np.zeros_like(y)
    expected = y.shape[1] - 1 if case == "repeated column" else 0
    with pytest.raises(SettingsError, match=f"excites {expected} of the {y.shape[1]} base"):
        fit_base(y, tau, np.ones_like(tau, dtype=bool), 2)


def test_excitation_stays_inside_every_limit_over_its_whole_span(arm):
    """The designed excitation stays within its position, velocity, acceleration and
    torque limits at 0.1 ms over a whole period (ten times finer than its own check), and
    starts at rest."""
    base = base_parameters(arm)
    limits = ExcitationLimits()
    series = design_excitation(arm, base, evaluations=15, restarts=1, period=5.0).trajectory
    t = np.arange(0.0, series.period, 1e-4)
    m = series(t)
    b = limits.bounds(arm)
    assert np.all(m.q <= b["upper"] + 1e-12) and np.all(m.q >= b["lower"] - 1e-12)
    assert np.all(np.abs(m.v) <= b["velocity"] + 1e-12)
    assert np.all(np.abs(m.a) <= b["acceleration"] + 1e-12)
    tau = (regressor(arm, m.q[::10], m.v[::10], m.a[::10]) @ nominal_parameters(arm))
    assert np.all(np.abs(tau.reshape(-1, 2)) <= b["torque"])
    assert np.allclose(series(0.0).v, 0.0, atol=1e-12)
    assert np.allclose(series(0.0).a, 0.0, atol=1e-12)


def test_an_excitation_beyond_a_limit_is_refused(arm):
    """check_excitation names a series that leaves the velocity limit."""
    fast = FourierExcitation(2.0, np.zeros(2), [[50.0, -50.0], [0.0, 0.0]], np.zeros((2, 2)))
    with pytest.raises(sfc_pin.errors.SettingsError, match="shoulder"):
        check_excitation(fast, arm, ExcitationLimits(), nominal_parameters(arm))


@pytest.mark.parametrize("args,field", [
    ((0.0, [0.0], [[0.1]], [[0.1]]), "period"),
    ((1.0, [0.0], [[0.1, 0.2]], [[0.1]]), "a"),
    ((1.0, [0.0], [[np.nan]], [[0.1]]), "excitation"),
])
def test_a_bad_fourier_series_names_its_field(args, field):
    """FourierExcitation's refusals say which argument is at fault (``field``)."""
    with pytest.raises(sfc_pin.errors.SettingsError) as raised:
        FourierExcitation(*args)
    assert raised.value.field == field


def test_fourier_derivatives_match_finite_differences():
    """The series' velocity and acceleration are its position's time derivatives (central
    differences, to 1e-6)."""
    s = FourierExcitation(4.0, [0.1], [[0.3, -0.2, 0.1]], [[0.05, 0.2, -0.1]])
    t, h = np.linspace(0.1, 3.9, 50), 1e-5
    assert np.allclose((s(t + h).q - s(t - h).q) / (2 * h), s(t).v, atol=1e-6)
    assert np.allclose((s(t + h).v - s(t - h).v) / (2 * h), s(t).a, atol=1e-6)


@pytest.mark.slow
def test_a_log_identifies_the_same_from_npz_and_csv(arm, truth, tmp_path):
    """A closed-loop run on the truth, written as `track --npz` writes it and as a CSV,
    gives the same identification from either file (and close friction to the truth's)."""
    from sfc_pin.runs.execute import execute
    from sfc_pin.runs.spec import RobotSpec, RunSpec

    base = base_parameters(arm)
    series = design_excitation(arm, base, evaluations=30, restarts=1).trajectory
    from sfc_pin.identify.excitation import write_excitation_csv

    csv = tmp_path / "excitation.csv"
    write_excitation_csv(series, arm, 12.0, csv)
    spec = RunSpec(robot=RobotSpec(truth[0], ()), model="cicese_arm2", controller="ctc",
                   trajectory=str(csv), duration=12.0)
    result = execute(spec).result
    result.save_npz(tmp_path / "run.npz")
    result.save_csv(tmp_path / "run.csv")
    from_npz = sfc_pin.identify(arm, log=tmp_path / "run.npz")
    from_csv = sfc_pin.identify(arm, log=tmp_path / "run.csv")
    assert np.allclose(from_npz.parameters, from_csv.parameters, rtol=1e-9, atol=1e-12)
    layout = layout_of(arm)
    assert np.allclose(from_npz.parameters[layout.coulomb], truth[1][layout.coulomb],
                       rtol=0.05)


def test_a_log_with_a_nan_or_missing_columns_is_refused(arm, tmp_path):
    """A CSV log with a NaN, or without a joint's torque column, is refused by name."""
    rows = "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n0,0,0,0,0\n0.001,nan,0,0,0\n"
    (tmp_path / "nan.csv").write_text(rows)
    with pytest.raises(ValueError, match="non-finite"):
        read_log(tmp_path / "nan.csv", arm)
    (tmp_path / "short.csv").write_text("t,q_shoulder,q_elbow,tau_shoulder\n0,0,0,0\n")
    with pytest.raises(SettingsError, match="tau_elbow"):
        read_log(tmp_path / "short.csv", arm)
    with pytest.raises(SettingsError, match="evenly spaced"):
        Recording([0.0, 0.001, 0.003], np.zeros((3, 2)), np.zeros((3, 2)), None,
                  ("shoulder", "elbow"))


def test_the_identified_urdf_loads_with_the_fitted_parameters(exact_result, tmp_path):
    """load_robot on identified.urdf gives exactly the fitted inertial parameters and
    friction (so that it alone is the model `track --model` reads)."""
    from sfc_pin.identify.urdf import write_urdf

    path = tmp_path / "identified.urdf"
    write_urdf(exact_result.robot, exact_result.parameters, path)
    loaded = load_robot(str(path), geometry=False)
    layout = exact_result.layout
    got = nominal_parameters(loaded)
    want = exact_result.parameters.copy()
    want[layout.offset] = 0.0
    assert np.allclose(got, want, rtol=1e-12, atol=1e-14)


def test_identify_is_callable_from_the_package_front(arm):
    """sfc_pin.identify is the function, also once a submodule has been imported."""
    import sfc_pin.identify.base

    assert callable(sfc_pin.identify)
    with pytest.raises(sfc_pin.errors.SettingsError, match="truth"):
        sfc_pin.identify(arm)


def test_record_truth_exact_is_the_truths_inverse_dynamics(arm, truth):
    """Exact data are the truth's RNEA plus its friction along the excitation."""
    tr = load_robot(truth[0], lock_joints=(), geometry=False)
    series = FourierExcitation(5.0, [0.2, 0.3], [[0.0, 0.4], [0.1, -0.1]],
                               [[0.2, -0.1], [0.0, 0.0]])
    rec = record_truth(tr, arm, series, 1.0, Measurement(exact=True, dt=0.01))
    m = series(rec.t)
    want = np.array([pin.rnea(tr.model, tr.data, m.q[k], m.v[k], m.a[k])
                     for k in range(rec.t.size)]) + Friction.of(tr).torque(m.v)
    assert np.allclose(rec.torques, want, atol=1e-12)


@pytest.mark.slow
def test_command_writes_every_file(truth, tmp_path):
    """`sfc-pin identify ROBOT --truth ... --exact` writes the URDF, the excitation CSV
    (which track reads), the figure and the report with held-out RMS per joint."""
    import json

    out = tmp_path / "out"
    done = sfc_pin_cli("identify", "cicese_arm2", "--truth", truth[0], "--exact",
                       "--evaluations", "20", "--duration", "10", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["excitation.csv", "identified.urdf",
                                                     "report.json", "torques.png"]
    report = json.loads((out / "report.json").read_text())
    assert max(report["validation"]["rms_torque"].values()) < 1e-6
    assert set(report["validation"]["nominal_rms_torque"]) == {"shoulder", "elbow"}
    from sfc_pin.model.trajectory import CsvTrajectory

    assert CsvTrajectory(out / "excitation.csv", load_robot("cicese_arm2")).nv == 2


@pytest.mark.parametrize(("args", "message"), [
    (("nosuchrobot", "--truth", "TRUTH"), "unknown robot"),
    (("ur5", "--truth", "TRUTH"), "joints shoulder, elbow"),
    (("cicese_arm2",), "give --truth"),
    (("cicese_arm2", "--log", "MISSING.npz"), "not found"),
    (("cicese_arm2", "--log", "BAD.csv"), "non-finite"),
    (("cicese_arm2", "--log", "MALFORMED.csv"), "no column t"),
    (("cicese_arm2", "--log", "MALFORMED.npz"), "not a readable NPZ"),
    (("cicese_arm2", "--truth", "TRUTH", "--out", "FILE"), "not a folder"),
    (("cicese_arm2", "--log", "BAD.csv", "--encoder", "4096"), "with --truth"),
    (("cicese_arm2", "--truth", "TRUTH", "--encoder", "many"), "--encoder"),
    (("cicese_arm2", "--truth", "TRUTH", "--extra-friction", "-1"), "extra"),
    (("cicese_arm2", "--truth", "TRUTH", "--torque-noise", "-1"), "--torque-noise"),
])
def test_command_refuses_bad_input_in_one_line(truth, tmp_path, args, message):
    """Bad input: one `error:` line, exit status 2, no output folder."""
    (tmp_path / "BAD.csv").write_text("t,q_shoulder,q_elbow,tau_shoulder,tau_elbow\n"
                                      "0,0,0,0,0\n0.001,nan,0,0,0\n")
    (tmp_path / "FILE").write_text("x")
    (tmp_path / "MALFORMED.csv").write_text("time,a,b\n0,1,2\n")
    (tmp_path / "MALFORMED.npz").write_bytes(b"not a zip file")
    names = {"TRUTH": truth[0], "MISSING.npz": str(tmp_path / "missing.npz"),
             "MALFORMED.csv": str(tmp_path / "MALFORMED.csv"),
             "MALFORMED.npz": str(tmp_path / "MALFORMED.npz"),
             "BAD.csv": str(tmp_path / "BAD.csv"), "FILE": str(tmp_path / "FILE")}
    given = [names.get(a, a) for a in args]
    if "--out" not in given:
        given += ["--out", str(tmp_path / "out")]
    done = sfc_pin_cli("identify", *given, "--evaluations", "5")
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and message in lines[0], lines
    assert done.stdout == "" and not (tmp_path / "out").exists()


def test_command_help_shows_examples():
    """`sfc-pin identify --help` exits 0 with its usage and examples."""
    done = sfc_pin_cli("identify", "--help")
    assert done.returncode == 0
    assert "usage: sfc-pin identify" in done.stdout and "examples:" in done.stdout


def test_a_csv_log_of_sampled_torques_recovers_the_parameters(arm, truth, tmp_path):
    """A CSV log of positions alone (velocities and accelerations differentiated from them)
    and torques measured at their sample times (the truth's exact ones) gives back the base
    parameters within 1e-5 relative and zero offsets within 1e-4 N m."""
    tr = load_robot(truth[0], lock_joints=(), geometry=False)
    base = base_parameters(arm)
    series = design_excitation(arm, base, evaluations=15, restarts=1).trajectory
    rec = record_truth(tr, arm, series, 20.0, Measurement(exact=True))
    header = "t,q_shoulder,q_elbow,tau_shoulder,tau_elbow"
    rows = np.column_stack([rec.t, rec.positions, rec.torques])
    np.savetxt(tmp_path / "log.csv", rows, delimiter=",", header=header, comments="",
               fmt="%.17g")
    result = sfc_pin.identify(arm, log=tmp_path / "log.csv", held_torques=False)
    true = base.of(truth[1])
    offset = np.array([name.endswith(".offset") for name in base.names])
    assert np.all(true[offset] == 0.0)
    assert np.abs(result.fit.beta[offset]).max() < 1e-4
    error = np.abs(result.fit.beta - true)[~offset] / np.abs(true[~offset])
    assert error.max() < 1e-5


def test_truth_changes_stay_in_their_ranges_and_physical(arm):
    """A truth's masses are within 30 % of the URDF's, its centres of mass within 3 cm, its
    added friction within 0.5-3 N m (Coulomb) and 0.2-2 N m s/rad (viscous), every body
    physical; the same seed gives the same truth."""
    text, p = truth_urdf(arm, 7)
    nominal = nominal_parameters(arm)
    layout = layout_of(arm)
    for i in range(arm.nv):
        body, base = p[10 * i:10 * i + 10], nominal[10 * i:10 * i + 10]
        assert abs(body[0] / base[0] - 1.0) <= 0.3
        assert np.linalg.norm(body[1:4] / body[0] - base[1:4] / base[0]) <= 0.03 + 1e-12
        assert is_consistent(body)
    added_c = p[layout.coulomb] - nominal[layout.coulomb]
    added_v = p[layout.viscous] - nominal[layout.viscous]
    assert np.all((added_c >= 0.5) & (added_c <= 3.0))
    assert np.all((added_v >= 0.2) & (added_v <= 2.0))
    assert truth_urdf(arm, 7)[0] == text


def test_a_written_panda_urdf_is_its_parameters_with_the_fingers_fixed(tmp_path):
    """The Panda (fingers locked) written with a truth's parameters loads by path, nothing
    locked, as the same seven joints with exactly those parameters: links fixed to a moving
    body emptied, the locked fingers fixed."""
    panda = load_robot("panda", geometry=False)
    text, p = truth_urdf(panda, 2)
    path = tmp_path / "panda.urdf"
    path.write_text(text)
    loaded = load_robot(str(path), lock_joints=(), geometry=False)
    assert loaded.joint_names == panda.joint_names
    assert np.allclose(nominal_parameters(loaded), p, rtol=1e-12, atol=1e-14)


def test_consistent_fit_of_noise_free_base_parameters_matches_them(arm, truth):
    """Base parameters known to 1e-10 (a truth's own, with a covariance that small) are
    matched by the consistent full parameters to 1e-9 relative, starting from the URDF
    far away, and the friction is the truth's."""
    layout, base = layout_of(arm), base_parameters(arm)
    p = truth[1]
    beta = base.of(p)
    cov = np.diag((1e-10 * np.abs(beta)) ** 2 + 1e-24)
    fit = consistent_parameters(layout, base, beta, cov, nominal_parameters(arm))
    assert fit.base_residual < 1e-9
    for part in (layout.viscous, layout.coulomb):
        assert np.allclose(fit.parameters[part], p[part], rtol=1e-9)
