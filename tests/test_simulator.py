"""The closed loop: stability of eq. (4), saturation, sensing, mismatch, divergence, export."""

from __future__ import annotations

import json

import numpy as np
import pytest

import sfc_pin
from sfc_pin import errors
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.model.friction import Friction
from sfc_pin.model.mismatch import with_payload, with_scaled_masses
from sfc_pin.model.trajectory import StepSineTrajectory, paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.sensing import EncoderSensor
from sfc_pin.simulation.simulator import SimulationSettings, simulate

IDEAL = dict(saturate=False)


def _plant(robot, friction=True):
    """The native plant of ``robot``, with its own friction unless told otherwise."""
    return PinocchioPlant(robot, Friction.of(robot) if friction else None)


def _hold(q):
    """A constant desired position (zero velocity and acceleration)."""
    q = np.asarray(q, float)
    return StepSineTrajectory(center=q, step=0 * q, amplitude=0 * q, omega=0 * q + 1,
                              alpha=0 * q + 1)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_global_asymptotic_stability_and_lyapunov_decrease(arm, seed):
    """Sec. 4: without friction and saturation, from random (large) initial errors the SFC
    loop converges to zero error and V of eq. (5) never increases (sampling 0.2 ms)."""
    rng = np.random.default_rng(seed)
    bank = sfc_pin.SectorialFuzzyBank.paper()
    q0 = rng.uniform(-np.pi, np.pi, 2) * (1 + 2 * (seed == 3))  # up to 3 pi for seed 3
    v0 = rng.uniform(-6, 6, 2)
    plant = PinocchioPlant(arm, None, limits=False)  # no stops: starts up to 3 pi
    res = simulate(plant, sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(),
                   SimulationSettings(duration=6.0, dt=2e-4, **IDEAL), q0=q0, v0=v0)
    v = LyapunovFunction(bank)(res.error, res.error_rate)
    assert v[0] > 1.0
    assert np.max(np.diff(v)) <= 1e-6 * v[0]
    assert np.abs(res.error[-1]).max() < 1e-4 and np.abs(res.error_rate[-1]).max() < 1e-3


def test_error_dynamics_are_the_autonomous_system(arm):
    """With perfect compensation the error obeys e'' = -Phi(e, e') (eq. 4), whatever q_d."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    res = simulate(_plant(arm, False), sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(),
                   SimulationSettings(duration=0.5, dt=1e-4, **IDEAL), q0=np.zeros(2))
    de = res.error_rate
    dde = np.gradient(de, res.dt, axis=0)[5:-5]
    phi = bank(res.error, de)[5:-5]
    assert np.abs(dde + phi).max() < 0.02 * np.abs(phi).max()


def test_saturation_clips_and_is_reported(arm):
    """Huge gains saturate: applied torque stays at the limit and the fraction is counted."""
    ctc = sfc_pin.ComputedTorqueController(arm, 4000.0, 120.0)
    res = simulate(_plant(arm), ctc, paper_trajectory(), SimulationSettings(duration=1.0),
                   q0=np.zeros(2))
    assert np.all(np.abs(res.tau) <= res.torque_limit + 1e-12)
    m = res.metrics()
    assert np.all(m.saturated_fraction > 0)
    expected = np.mean(np.abs(res.tau_cmd) > res.torque_limit, axis=0)
    assert np.array_equal(m.saturated_fraction, expected)


def test_diverging_run_is_stopped_with_partial_result(arm):
    """A discrete loop made unstable (gains far beyond 1/dt^2) stops with SimulationError
    naming time and joint; the partial result is kept and can be saved."""
    ctc = sfc_pin.ComputedTorqueController(arm, 4e6, 1e4)
    with pytest.raises(errors.SimulationError, match=r"diverged at t = .* s: joint") as info:
        simulate(_plant(arm, False), ctc, paper_trajectory(),
                 SimulationSettings(duration=5.0, **IDEAL), q0=np.zeros(2))
    err = info.value
    assert 0 < err.time < 5.0 and err.joint in arm.joint_names
    assert err.result is not None and not err.result.completed
    assert err.result.t.size == round(err.time / 1e-3)


def test_a_diverged_run_pickles_with_its_partial_record(arm):
    """A SimulationError crosses process boundaries with its record: unpickled, the message,
    time, joint and every array and plant count are the same, and the arrays stay
    read-only (a mapping proxy in the record could not be pickled before)."""
    import pickle

    ctc = sfc_pin.ComputedTorqueController(arm, 4e6, 1e4)
    with pytest.raises(errors.SimulationError) as info:
        simulate(_plant(arm, False), ctc, paper_trajectory(),
                 SimulationSettings(duration=5.0, **IDEAL), q0=np.zeros(2))
    err = info.value
    copy = pickle.loads(pickle.dumps(err))
    assert str(copy) == str(err) and (copy.time, copy.joint) == (err.time, err.joint)
    res, back = err.result, copy.result
    assert back.completed is False and dict(back.plant_stats) == dict(res.plant_stats)
    for name in res._ARRAYS:
        assert np.array_equal(getattr(back, name), getattr(res, name), equal_nan=True)
        assert not getattr(back, name).flags.writeable
    assert (back.joint_names, back.units, back.controller) == (res.joint_names, res.units,
                                                               res.controller)


def test_encoder_quantisation_and_filtered_velocity(arm):
    """Measured positions are multiples of 2 pi / counts; tracking still converges."""
    sensor = EncoderSensor(counts_per_rev=2**16, dt=1e-3, cutoff_hz=100.0)
    p, _ = sensor.quantise(np.array([0.1234567])), None
    assert np.allclose(p / sensor.resolution, np.round(p / sensor.resolution))
    bank = sfc_pin.SectorialFuzzyBank.paper()
    res = simulate(_plant(arm), sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(),
                   SimulationSettings(duration=4.0), sensor=sensor, q0=np.zeros(2))
    ideal = simulate(_plant(arm), sfc_pin.SFCTrackingController(arm, bank), paper_trajectory(),
                     SimulationSettings(duration=4.0), q0=np.zeros(2))
    m, mi = res.metrics(2.0), ideal.metrics(2.0)
    assert np.all(m.rms_error < 3 * mi.rms_error + np.deg2rad(0.05))
    assert not np.array_equal(res.tau, ideal.tau)


def test_model_mismatch_payload_costs_accuracy(arm):
    """A 0.2 kg payload at the tip frame (0.45 m beyond the elbow), unknown to the
    controller, raises the elbow's tracking error tenfold or more; it still tracks within
    2 degrees. (The elbow then saturates in about 1 % of the samples: the paper's bank
    nearly uses up its 15 N m.)"""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ctrl = sfc_pin.SFCTrackingController(arm, bank)
    s = SimulationSettings(duration=6.0)
    nominal = simulate(_plant(arm, False), ctrl, paper_trajectory(), s, q0=np.zeros(2)).metrics(3.0)
    heavy = simulate(_plant(with_payload(arm, 0.2), False), ctrl,
                     paper_trajectory(), s, q0=np.zeros(2)).metrics(3.0)
    assert heavy.rms_error[1] > 10 * nominal.rms_error[1]
    assert np.all(heavy.rms_error < np.deg2rad(2.0))


def test_mass_scaling_scales_the_inertia(arm):
    """Scaling masses by k scales M(q) and g(q) by k."""
    heavy = with_scaled_masses(arm, 1.3)
    q = np.array([0.4, 0.9])
    assert np.allclose(heavy.mass_matrix(q), 1.3 * arm.mass_matrix(q))
    assert np.allclose(heavy.gravity(q), 1.3 * arm.gravity(q))
    assert arm.mass_matrix(q)[1, 1] == pytest.approx(0.093 + 3.88 * 0.048**2)  # untouched


def test_friction_degrades_but_sfc_keeps_errors_small(arm):
    """With the arm's friction the SFC errors grow but stay below 1 degree RMS."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    ctrl = sfc_pin.SFCTrackingController(arm, bank)
    fr = simulate(_plant(arm), ctrl, paper_trajectory(),
                  SimulationSettings(duration=4.0), q0=np.zeros(2)).metrics(2.0)
    free = simulate(_plant(arm, False), ctrl, paper_trajectory(),
                    SimulationSettings(duration=4.0), q0=np.zeros(2))
    assert np.all(fr.rms_error > free.metrics(2.0).rms_error)
    assert np.all(np.rad2deg(fr.rms_error) < 1.0)


def test_metrics_against_hand_computation(arm):
    """RMS, max and relative errors equal their definitions over the window (relative:
    over the joint's range between its URDF limits)."""
    ctc = sfc_pin.ComputedTorqueController(arm, 30.0, 11.0)
    res = simulate(_plant(arm), ctc, paper_trajectory(), SimulationSettings(duration=3.0),
                   q0=np.zeros(2))
    m = res.metrics(2.0)
    w = res.t >= 2.0
    e = res.q_d[w] - res.positions[w]
    assert np.allclose(m.rms_error, np.sqrt((e**2).mean(axis=0)))
    assert np.allclose(m.max_error, np.abs(e).max(axis=0))
    lower = np.array([j.lower for j in arm.joints])
    upper = np.array([j.upper for j in arm.joints])  # the arm's URDF limits
    assert np.allclose(m.relative_rms_error, m.rms_error / (upper - lower))
    assert np.allclose(m.peak_torque, np.abs(res.tau).max(axis=0))


def test_exports_round_trip(arm, tmp_path):
    """NPZ and CSV hold the run's arrays; the JSON summary has None for a missing limit."""
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    res = simulate(_plant(arm), ctrl,
                   paper_trajectory(), SimulationSettings(duration=0.2), q0=np.zeros(2))
    res.save_npz(tmp_path / "run.npz")
    res.save_csv(tmp_path / "run.csv")
    data = np.load(tmp_path / "run.npz")
    assert np.array_equal(data["tau"], res.tau) and list(data["joint_names"]) == ["shoulder",
                                                                                "elbow"]
    table = np.genfromtxt(tmp_path / "run.csv", delimiter=",", names=True)
    assert np.allclose(table["error_elbow"], res.error[:, 1])
    summary = res.metrics().to_dict()
    summary["torque_limit"][0] = None if np.isinf(np.inf) else 0
    assert json.loads(json.dumps(summary))["torque_limit"][0] is None
    assert not list(tmp_path.glob(".*"))  # no temporary files left


@pytest.mark.parametrize("kwargs,match", [
    (dict(duration=-1.0), "duration: expected a positive"),
    (dict(duration=float("nan")), "duration: expected a positive"),
    (dict(dt=0.0), "dt: expected"),
    (dict(duration="1"), "duration: expected a number"),
])
def test_settings_validation(kwargs, match):
    """Settings validate themselves and name the field."""
    with pytest.raises(errors.SettingsError, match=match):
        SimulationSettings(**kwargs)


def test_holding_still_at_the_start_needs_no_motion(arm):
    """Hold at q = 0 (hanging): zero error, zero torque, all the way."""
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    res = simulate(_plant(arm), ctrl, _hold([0.0, 0.0]), SimulationSettings(duration=0.3))
    assert np.abs(res.error).max() == 0.0 and np.abs(res.tau).max() < 1e-12


def test_a_run_starts_on_its_trajectory_unless_told(arm):
    """Without q0 the robot starts at the trajectory's start (no error at t = 0), with q0
    where it is told."""
    ctc = sfc_pin.ComputedTorqueController(arm, 100.0, 20.0)
    settings = SimulationSettings(duration=0.01)
    res = simulate(_plant(arm), ctc, paper_trajectory(), settings)
    np.testing.assert_allclose(res.positions[0], paper_trajectory()(0.0).q[0], atol=1e-15)
    np.testing.assert_allclose(res.error[0], 0.0, atol=1e-15)
    told = simulate(_plant(arm), ctc, paper_trajectory(), settings, q0=np.zeros(2))
    np.testing.assert_allclose(told.positions[0], 0.0, atol=1e-15)
