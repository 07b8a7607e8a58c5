"""The compiled kernels against the NumPy references they replace, and proof that they run.

Which path runs is observable: the compiled module counts the completed calls of each of its
entry points (``_kernels.calls()``), so a test that the compiled path gives the reference's
result also checks that the compiled path is the one that ran.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import sfc_pin
from sfc_pin import kernels
from sfc_pin.control.adaptive import AdaptiveComputedTorqueController, AdaptiveSFCController
from sfc_pin.control.payload_terms import (
    EstimatorNumpy,
    adapt_update_numpy,
    payload_step_numpy,
    slotine_inputs_numpy,
    slotine_torque_numpy,
)
from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate

from .conftest import ROOT

compiled = pytest.mark.skipif(not kernels.COMPILED, reason=kernels.describe())


def _calls(name: str) -> int:
    assert kernels.native is not None
    return int(kernels.native.calls()[name])


def test_kernels_are_built_where_required():
    """In CI, unless the NumPy path is asked for, the compiled kernels must be what runs."""
    if os.environ.get("CI") == "true" and os.environ.get("SFC_PIN_PURE", "") in ("", "0"):
        assert kernels.COMPILED, kernels.describe()


def test_describe_says_which_path_runs():
    """describe() names the compiled module, or the NumPy reference and why (SFC_PIN_PURE)."""
    script = "from sfc_pin import kernels; print(kernels.COMPILED, kernels.describe())"
    env = dict(os.environ, SFC_PIN_PURE="1")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         env=env, cwd=ROOT, timeout=120, check=True).stdout.strip()
    assert out == "False NumPy reference (no compiled kernels: SFC_PIN_PURE is set)"
    if kernels.COMPILED:
        assert kernels.describe() == "compiled kernels (sfc_pin._kernels, C)"


def _hostile_inputs(bank, rng, rows):
    pk = np.array([p.error[-1] for p in bank.partitions])
    rk = np.array([p.error_rate[-1] for p in bank.partitions])
    e = rng.uniform(-3, 3, (rows, bank.n)) * pk
    de = rng.uniform(-3, 3, (rows, bank.n)) * rk
    nodes = bank.controllers[0].error_nodes
    e[:4, 0] = [np.inf, -np.inf, np.nan, nodes[1]]  # beyond, NaN, exactly at a node
    de[4:6] = np.inf
    return e, de


@compiled
@pytest.mark.parametrize("n", [1, 2, 7])
def test_bank_kernel_matches_numpy_interpolation(n):
    """bank((n,)) runs bank_eval (counted) and equals the NumPy interpolation of the same
    tables, with mixed table sizes, beyond the outer nodes, at +/- inf and for NaN (that
    joint only)."""
    rng = np.random.default_rng(5 + n)
    parts = []
    for k in range(n):
        k1, k2 = int(rng.integers(1, 4)), int(rng.integers(1, 4))
        ky = max(k1, k2)
        parts.append(sfc_pin.JointPartition(
            error=tuple(np.cumsum(rng.uniform(0.01, 1.0, k1))),
            error_rate=tuple(np.cumsum(rng.uniform(0.1, 3.0, k2))),
            output=tuple(np.cumsum(rng.uniform(1.0, 50.0, ky))),
            rules=tuple(map(tuple, rng.integers(-ky, ky + 1, (2 * k1 + 1, 2 * k2 + 1)).tolist())),
            name=f"j{k}"))
    bank = sfc_pin.SectorialFuzzyBank(parts)
    e, de = _hostile_inputs(bank, rng, 300)
    before = _calls("bank_eval")
    rows = np.array([bank(a, b) for a, b in zip(e, de, strict=True)])
    assert _calls("bank_eval") == before + len(e)
    reference = bank.grid.interpolate(e, de)
    np.testing.assert_array_equal(np.isnan(rows), np.isnan(e) | np.isnan(de))
    ok = ~np.isnan(reference)
    assert np.abs(rows[ok] - reference[ok]).max() < 1e-12


@compiled
def test_scalar_phi_kernel_matches_eq8():
    """A joint controller at two scalars runs phi (counted) and equals eq. (8) evaluated
    literally."""
    ctrl = sfc_pin.SectorialFuzzyBank.paper().controllers[0]
    rng = np.random.default_rng(8)
    e, de = rng.uniform(-4, 4, 200), rng.uniform(-5, 5, 200)
    before = _calls("phi")
    values = np.array([ctrl(float(a), float(b)) for a, b in zip(e, de, strict=True)])
    assert _calls("phi") == before + len(e)
    np.testing.assert_allclose(values, ctrl.evaluate_eq8(e, de), rtol=1e-12, atol=1e-9)


def _states(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv),
               rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv),
               rng.uniform(-20, 20, robot.nv))


@compiled
@pytest.mark.parametrize("name", ["cicese_arm2", "ur5"])
def test_torque_runs_the_compiled_outer_loop(name):
    """Each torque() call runs the law's compiled outer loop exactly once (sfc_accel or
    pd_accel, counted), and gives the torque of the NumPy law: rnea at acceleration()."""
    robot = sfc_pin.load_robot(name, geometry=False)
    bank = sfc_pin.SectorialFuzzyBank([sfc_pin.JointPartition(
        (0.1, 1.0), (0.5, 2.0), (5.0, 20.0), name=j) for j in robot.joint_names])
    data = robot.model.createData()
    for ctrl, entry in ((sfc_pin.SFCTrackingController(robot, bank), "sfc_accel"),
                        (sfc_pin.ComputedTorqueController(robot, 300.0, 30.0), "pd_accel")):
        states = list(_states(robot, 20, 2))
        before = _calls(entry)
        torques = [ctrl.torque(*s) for s in states]
        assert _calls(entry) == before + len(states)
        for tau, (q, v, q_d, v_d, a_d) in zip(torques, states, strict=True):
            reference = pin.rnea(robot.model, data, q, v, ctrl.acceleration(q, v, q_d, v_d, a_d))
            assert np.abs(tau - reference).max() < 1e-10


@compiled
@pytest.mark.parametrize("friction", ["none", "arm"])
def test_compiled_step_matches_reference_step(arm, friction):
    """step() runs plant_step (counted) and equals the NumPy reference step: sliding,
    sticking, reversing and breaking-away states (velocities exactly zero included); the
    counters report the Pinocchio calls the compiled step made."""
    fr = None if friction == "none" else Friction.of(arm)
    plant = PinocchioPlant(arm, fr)
    assert "compiled step" in plant.description
    plant.reset(np.zeros(2), np.zeros(2))
    rng = np.random.default_rng(9)
    worst = 0.0
    before = _calls("plant_step")
    for k in range(400):
        q = rng.uniform(-2, 2, 2)
        v = rng.uniform(-0.5, 0.5, 2) * (k % 4 != 0)  # every 4th at rest
        if k % 7 == 0:
            v[0] = 0.0
        tau = rng.uniform(-1, 1, 2) * np.array([60.0, 6.0])
        qc, vc = plant.step(q, v, tau, 1e-3)
        qr, vr = plant.reference_step(q, v, tau, 1e-3)
        worst = max(worst, np.abs(qc - qr).max(), np.abs(vc - vr).max())
        assert np.array_equal(vc == 0.0, vr == 0.0)  # same joints stick
    assert worst < 1e-12
    assert _calls("plant_step") == before + 400
    stats = plant.stats()  # the compiled step's own counters
    assert stats["steps"] == 400
    assert stats["aba"] == 4 * (400 + stats["redone_steps"])
    assert stats["computeMinverse"] == stats["impulse_steps"]
    assert (stats["impulse_steps"] > 0) == (friction == "arm")


@compiled
def test_simulation_runs_the_compiled_loop(arm):
    """A closed-loop run without progress calls is one plant_run: two RK4 steps per sample
    in the handle, the bank's outer loop within it, no sfc_accel, plant_step nor clip call."""
    settings = SimulationSettings(duration=0.2)
    plant = PinocchioPlant(arm, Friction.of(arm), substeps=2)
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    before = kernels.native.calls()  # type: ignore[union-attr]
    result = simulate(plant, ctrl, paper_trajectory(), settings, q0=np.zeros(2))
    after = kernels.native.calls()  # type: ignore[union-attr]
    samples = settings.samples
    assert result.completed
    assert after["plant_run"] - before["plant_run"] == 1
    for entry in ("plant_step", "clip", "sfc_accel"):
        assert after[entry] == before[entry]
    assert result.plant_stats["steps"] == 2 * samples


CLIPS = [pytest.param(kernels.clip_numpy, id="numpy")] + (
    [pytest.param(kernels.native.clip, id="compiled")] if kernels.native is not None else [])


@pytest.mark.parametrize("clip", CLIPS)
def test_clip_contract(clip):
    """cmd = x and out = clip(x, -limit, limit); 1 when clipped, 0 when not, -1 for NaN with
    out = x; an inf limit never clips; a negative or NaN limit is refused."""
    out, cmd = np.empty(3), np.empty(3)
    limit = np.array([1.0, 2.0, np.inf])
    assert clip(out, cmd, np.array([0.5, -1.5, 1e300]), limit) == 0
    np.testing.assert_array_equal(out, [0.5, -1.5, 1e300])
    assert clip(out, cmd, np.array([3.0, -2.5, -1e300]), limit) == 1
    np.testing.assert_array_equal(out, [1.0, -2.0, -1e300])
    np.testing.assert_array_equal(cmd, [3.0, -2.5, -1e300])
    x = np.array([5.0, np.nan, 0.0])
    assert clip(out, cmd, x, limit) == -1
    np.testing.assert_array_equal(out, x)
    np.testing.assert_array_equal(cmd, x)
    for bad in (-1.0, np.nan):
        with pytest.raises(SettingsError, match=r"clip: limit: expected limits >= 0"):
            clip(out, cmd, x, np.array([1.0, bad, 1.0]))
    with pytest.raises(SettingsError, match=r"clip: x: expected shape \(3,\)"):
        clip(out, cmd, np.zeros(4), limit)


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("sfc_pin._kernels") is None,
                    reason="sfc_pin._kernels is not built")
def test_simulation_is_the_same_without_kernels():
    """A run with SFC_PIN_PURE=1 (NumPy only) gives the compiled run's result."""
    script = (
        "import json, sys, sfc_pin\n"
        "from sfc_pin.simulation.simulator import simulate, SimulationSettings\n"
        "from sfc_pin.model.trajectory import paper_trajectory\n"
        "from sfc_pin.kernels import COMPILED\n"
        "from sfc_pin.simulation.native_plant import PinocchioPlant\n"
        "from sfc_pin.model.friction import Friction\n"
        "arm = sfc_pin.load_robot('cicese_arm2')\n"
        "c = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())\n"
        "r = simulate(PinocchioPlant(arm, Friction.of(arm)), c, paper_trajectory(),"
        " SimulationSettings(duration=3.0))\n"
        "json.dump({'compiled': COMPILED, 'q': r.q.tolist(), 'tau': r.tau.tolist(),"
        " 'stats': dict(r.plant_stats)}, sys.stdout)\n")
    runs = {}
    for pure in ("0", "1"):
        env = dict(os.environ, SFC_PIN_PURE=pure)
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=env, cwd=ROOT, timeout=600, check=True).stdout
        runs[pure] = json.loads(out)
    assert runs["0"]["compiled"] and not runs["1"]["compiled"]
    assert runs["0"]["stats"] == runs["1"]["stats"]  # the same steps, the same calls
    for key in ("q", "tau"):
        a, b = np.array(runs["0"][key]), np.array(runs["1"][key])
        assert np.abs(a - b).max() < 1e-9 * max(1.0, np.abs(b).max())


#: The NumPy definition (the compiled Estimator is tested against it below).
PAYLOAD_STEPS = [pytest.param(payload_step_numpy, id="numpy")]


def _friction(w, width, s, zone):
    """The friction columns' smooth sign and their Y's (s shrunk by the dead zone per
    joint), written out element by element."""
    sign = np.array([np.tanh(x / width) for x in w])
    shrunk = np.array([max(abs(x) - z, 0.0) * np.sign(x) for x, z in zip(s, zone, strict=True)])
    return sign, np.concatenate([w * shrunk, sign * shrunk])


@pytest.mark.parametrize("step", PAYLOAD_STEPS)
@pytest.mark.parametrize("p", [1, 4])
def test_payload_step_contract(step, p):
    """sat(s), tau + sum_k theta_k Y_k + fv v_d + fc tanh(v_d / width) (Y_k = y_k - y_0 for
    k >= 1), g = Y's (the friction's with s shrunk by the dead zone) and s's against np.clip
    and sums written out, with the torque clip's verdict on the new tau; a NaN torque gives
    -1; bad gains, bounds, limits, zones, widths and sizes are refused."""
    rng = np.random.default_rng(5)
    n = 6
    lam, bound = rng.uniform(1, 40, n), rng.uniform(0.1, 2, n)
    e, v, v_d = (rng.uniform(-1, 1, n) for _ in range(3))
    y = rng.uniform(-1, 1, p * n)
    theta = rng.uniform(0.1, 2, p + 2 * n)
    tau0, width = rng.uniform(-50, 50, n), 0.3
    zone = np.where(np.arange(n) % 2 == 0, 0.0, 0.05)
    raw = lam * e + (v_d - v)
    s_ref = np.clip(raw, -bound, bound)
    assert np.any(np.abs(raw) > bound) and np.any(np.abs(raw) < bound)
    cols = [y[:n]] + [y[k * n:(k + 1) * n] - y[:n] for k in range(1, p)]
    sign, g_fric = _friction(v_d, width, s_ref, zone)
    tau_ref = tau0 + sum(theta[k] * cols[k] for k in range(p)) + theta[p:p + n] * v_d \
        + theta[p + n:] * sign
    g_ref = np.concatenate([[float(c @ s_ref) for c in cols], g_fric])
    for limit, verdict in ((np.full(n, np.inf), 0), (np.abs(tau_ref) + 1, 0),
                           (np.where(np.arange(n) == 3, 0.5 * abs(tau_ref[3]), np.inf), 1)):
        s, tau, g = np.empty(n), tau0.copy(), np.empty(p + 2 * n)
        total, ss, clipped = step(s, lam, bound, limit, tau, y, e, v, v_d, theta, width, zone,
                                  g)
        np.testing.assert_array_equal(s, s_ref)
        np.testing.assert_allclose(tau, tau_ref, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(g, g_ref, rtol=1e-12, atol=1e-13)
        assert total == pytest.approx(float(np.sum(g_ref)), rel=1e-12, abs=1e-12)
        assert ss == pytest.approx(sum(a * a for a in s_ref), rel=1e-13)
        assert clipped == verdict
    g1 = np.empty(p)  # no friction: theta and g of p values
    tau = tau0.copy()
    step(np.empty(n), lam, bound, np.full(n, np.inf), tau, y, e, v, v_d, theta[:p], width,
         zone, g1)
    np.testing.assert_allclose(tau, tau0 + sum(theta[k] * cols[k] for k in range(p)),
                               rtol=1e-13, atol=1e-12)
    y_nan = y.copy()
    y_nan[2] = np.nan
    total, _, clipped = step(np.empty(n), lam, bound, np.zeros(n), tau0.copy(), y_nan, e, v, v_d,
                             theta, width, zone, np.empty(p + 2 * n))
    assert clipped == -1 and np.isnan(total)
    args = [np.empty(n), lam, bound, np.ones(n), tau0.copy(), y, e, v, v_d, theta, width, zone,
            np.empty(p + 2 * n)]
    for k, bad, message in ((1, np.full(n, np.nan), "lam: expected finite gains"),
                            (2, -np.ones(n), r"bound: expected values >= 0"),
                            (3, np.full(n, np.nan), r"limit: expected values >= 0"),
                            (10, 0.0, "width: expected a finite"),
                            (11, -np.ones(n), r"zone: expected values >= 0"),
                            (9, np.ones(p + 1), r"theta: expected shape"),
                            (5, np.zeros(n + 1), r"y: expected shape \(6,\)"),
                            (6, np.zeros(n + 1), r"e: expected shape \(6,\)")):
        with pytest.raises(SettingsError, match=f"^payload_step: {message}"):
            step(*args[:k], bad, *args[k + 1:])


#: The NumPy definition (the compiled Estimator is tested against it below).
UPDATES = [pytest.param(adapt_update_numpy, id="numpy")]


@pytest.mark.parametrize("update", UPDATES)
def test_adapt_update_contract(update):
    """The projected Euler step against its formula: a box clip, then first moments scaled
    into |h| <= radius m (none with radius inf); bad gains, bounds and sizes refused."""
    rng = np.random.default_rng(3)
    size = 10
    theta = rng.uniform(0, 1, size)
    theta[0] = 2.0
    g, gain = rng.uniform(-100, 100, size), rng.uniform(0, 0.02, size)
    theta0 = rng.uniform(0, 1, size)
    lo, hi = np.zeros(size), np.full(size, 0.8)
    lo[1:4], hi[1:4], hi[0] = -np.inf, np.inf, 5.0
    expected = np.clip(theta + gain * g - 0.01 * (theta - theta0), lo, hi)
    free = theta.copy()
    assert update(free, g, gain, 0.01, theta0, lo, hi, np.inf) is None
    np.testing.assert_allclose(free, expected, rtol=1e-14, atol=1e-15)
    assert np.any(expected[4:] == 0.0) and np.any(expected[4:] == 0.8)  # both bounds bite
    cone = theta.copy()
    cone[1:4] = [1.0, -2.0, 2.0]  # |h| = 3 kg m with m about 2 kg: |c| = 1.5 m
    cone_expected = np.clip(cone + gain * g - 0.01 * (cone - theta0), lo, hi)
    update(cone, g, gain, 0.01, theta0, lo, hi, 0.3)
    h = cone_expected[1:4]
    np.testing.assert_allclose(cone[1:4], h * 0.3 * cone_expected[0] / np.linalg.norm(h),
                               rtol=1e-13)
    np.testing.assert_allclose(cone[[0, *range(4, size)]],
                               cone_expected[[0, *range(4, size)]], rtol=1e-14)
    assert np.linalg.norm(cone[1:4]) <= 0.3 * cone[0] * (1 + 1e-12)
    for args, message in (((theta, g, -gain, 0.01, theta0, lo, hi, np.inf), "gain_dt"),
                          ((theta, g, gain, 0.01, theta0, hi + 1, hi, np.inf), "lo"),
                          ((theta, g, gain, np.inf, theta0, lo, hi, np.inf), "leak_dt"),
                          ((theta, g, gain, 0.01, theta0, lo, hi, -1.0), "radius"),
                          ((theta[:3], g[:3], gain[:3], 0.0, theta0[:3], lo[:3], hi[:3], 0.3),
                           "theta"),
                          ((theta, g[:3], gain, 0.01, theta0, lo, hi, np.inf), "g")):
        with pytest.raises(SettingsError, match=f"^adapt_update: {message}:"):
            update(*args)


@compiled
def test_sfc_adaptive_runs_the_compiled_payload_step(arm):
    """sfc-adaptive makes one estimator step per sample, and its torques, estimates and
    history equal those of the same law on the NumPy twin of the estimator."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    laws = [AdaptiveSFCController(arm, bank, initial_mass=0.2) for _ in range(2)]
    twin = laws[1]
    twin._payload_terms = twin._bind_estimator(factory=EstimatorNumpy).sfc_step
    rng = np.random.default_rng(2)
    for law in laws:
        law.reset(1e-3)
    before = _calls("estimator_step")
    for _ in range(50):
        q, v, q_d, v_d, a_d = (rng.uniform(-2, 2, 2) for _ in range(5))
        tau = [law.torque(q, v, q_d, v_d, a_d) for law in laws]
        np.testing.assert_allclose(tau[0], tau[1], rtol=1e-14, atol=1e-12)
        np.testing.assert_allclose(laws[0]._theta, laws[1]._theta, rtol=1e-12, atol=1e-15)
    assert _calls("estimator_step") - before == 50
    np.testing.assert_allclose(laws[0].parameter_history, laws[1].parameter_history,
                               rtol=1e-12, atol=1e-15)
    assert laws[0].parameter_history.shape == (50, 5)
    assert laws[0].estimate != 0.2  # the estimate moved


#: The NumPy definition (the compiled Estimator is tested against it below).
SLOTINE = [pytest.param((slotine_inputs_numpy, slotine_torque_numpy), id="numpy")]


@pytest.mark.parametrize("kernel", SLOTINE)
@pytest.mark.parametrize("euclidean", [1, 0])
@pytest.mark.parametrize("p", [1, 4])
def test_slotine_kernels_contract(kernel, euclidean, p):
    """ctc-adaptive's stacked RNEA inputs (2 (p + 1) copies) and its torque from the result,
    against the formulas of its docstring written out per copy, friction at the given w
    (the desired velocity) with s shrunk by the dead zone; e =
    q_d - q in euclidean mode, e = d otherwise (a configuration of another size)."""
    inputs, torque = kernel
    rng = np.random.default_rng(9)
    n, nq, half = 4, (4 if euclidean else 6), p + 1
    lam, kd = rng.uniform(1, 40, n), rng.uniform(1, 40, n)
    q = rng.uniform(-1, 1, nq)
    d, v, v_d, a_d = (rng.uniform(-1, 1, n) for _ in range(4))
    q4, v4, a4 = np.empty(2 * half * nq), np.empty(2 * half * n), np.empty(2 * half * n)
    s = np.empty(n)
    assert inputs(q4, v4, a4, s, lam, kd, euclidean, q, d, v, v_d, a_d) is None
    e = d - q if euclidean else d
    v_r, s_ref = v_d + lam * e, v_d - v + lam * e
    a_r = a_d + lam * (v_d - v)
    x1, x2 = v + v_r / 8, np.sqrt(2) * (v - v_r / 8)
    np.testing.assert_array_equal(q4, np.concatenate([q] * 2 * half))
    np.testing.assert_allclose(v4, np.concatenate([x1] * half + [x2] * half), rtol=1e-14,
                               atol=1e-15)
    np.testing.assert_allclose(a4, np.concatenate([(a_r + kd * s_ref) / 2] + [a_r / 2] * p
                                                  + [np.zeros(n)] * half),
                               rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(s, s_ref, rtol=1e-14, atol=1e-15)
    r = rng.uniform(-10, 10, 2 * half * n)
    blocks = r.reshape(2 * half, n).copy()
    raw = [2 * (blocks[1 + k] + blocks[half + 1 + k]) for k in range(p)]
    cols = [raw[0]] + [c - raw[0] for c in raw[1:]]
    theta, width = rng.uniform(0.1, 2, p + 2 * n), 0.2
    zone = np.array([0.0, 0.1, 0.0, 0.3])
    sign, g_fric = _friction(v_d, width, s, zone)
    tau_ref = 2 * blocks[0] - blocks[half] + sum(theta[k] * cols[k] for k in range(p)) \
        + theta[p:p + n] * v_d + theta[p + n:] * sign
    g = np.empty(p + 2 * n)
    total, ss, clipped = torque(s, np.full(n, np.inf), r, theta, v_d, width, zone, g)
    np.testing.assert_allclose(r[:n], tau_ref, rtol=1e-13, atol=1e-12)
    np.testing.assert_array_equal(r[n:], blocks[1:].reshape(-1))  # the rest is left alone
    np.testing.assert_allclose(g, np.concatenate([[float(c @ s) for c in cols], g_fric]),
                               rtol=1e-12, atol=1e-13)
    assert total == pytest.approx(float(np.sum(g)), rel=1e-12, abs=1e-12)
    assert ss == pytest.approx(float(s @ s), rel=1e-13)
    assert clipped == 0
    r = np.concatenate([np.full(n, 100.0), np.zeros((2 * half - 1) * n)])
    assert torque(s, np.full(n, 150.0), r, theta[:p], v_d, width, zone, g[:p])[2] == 1  # 200
    r[5] = np.nan
    assert torque(s, np.full(n, 150.0), r, theta[:p], v_d, width, zone, g[:p])[2] == -1
    with pytest.raises(SettingsError, match=r"^slotine_inputs: kd: expected finite gains"):
        inputs(q4, v4, a4, s, lam, np.full(n, np.inf), euclidean, q, d, v, v_d, a_d)
    with pytest.raises(SettingsError, match=r"^slotine_inputs: v4: expected shape"):
        inputs(q4, np.empty(3 * n), a4, s, lam, kd, euclidean, q, d, v, v_d, a_d)
    with pytest.raises(SettingsError, match=r"^slotine_torque: limit: expected values >= 0"):
        torque(s, -np.ones(n), r, theta, v_d, width, zone, g)
    with pytest.raises(SettingsError, match=r"^slotine_torque: r: expected shape \(16,\)"):
        torque(s, np.ones(n), np.zeros(3 * n), theta, v_d, width, zone, g)
    with pytest.raises(SettingsError, match=r"^slotine_torque: width: expected a finite"):
        torque(s, np.ones(n), r, theta, v_d, -1.0, zone, g)
    with pytest.raises(SettingsError, match=r"^slotine_torque: zone: expected values >= 0"):
        torque(s, np.ones(n), r, theta, v_d, 1.0, -zone - 1.0, g)


@compiled
def test_ctc_adaptive_runs_the_compiled_kernels():
    """ctc-adaptive makes one estimator input and one estimator step per sample, with the
    torques and estimates of the same law on the NumPy twin of the estimator."""
    robot = sfc_pin.load_robot("panda", geometry=False)
    laws = [AdaptiveComputedTorqueController(robot, initial_mass=0.5, freeze_when_saturated=False)
            for _ in range(2)]
    twin = laws[1]
    est = twin._bind_estimator(factory=EstimatorNumpy)
    twin._inputs, twin._terms = est.ctc_inputs, est.ctc_torque
    rng = np.random.default_rng(4)
    for law in laws:
        law.reset(1e-3)
    before = {k: _calls(k) for k in ("estimator_inputs", "estimator_step")}
    for _ in range(30):
        q, q_d = (robot.configuration(rng.uniform(-1, 1, robot.nv)) for _ in range(2))
        v, v_d, a_d = (rng.uniform(-1, 1, robot.nv) for _ in range(3))
        tau = [law.torque(q, v, q_d, v_d, a_d) for law in laws]
        np.testing.assert_allclose(tau[0], tau[1], rtol=1e-13, atol=1e-10)
        np.testing.assert_allclose(laws[0]._theta, laws[1]._theta, rtol=1e-12, atol=1e-12)
    assert all(_calls(k) - before[k] == 30 for k in before)
    assert laws[0].estimate != 0.5


@pytest.mark.parametrize("law", ["sfc", "ctc", "sfc-adaptive"])
def test_laws_take_strided_inputs(arm, law):
    """Float64 views with strides give the torques of contiguous inputs, bit for bit (the
    compiled kernels read contiguous copies)."""
    from sfc_pin.control.registry import make_controller

    bank = sfc_pin.SectorialFuzzyBank.paper()
    plain, strided = (make_controller(law, arm, bank) for _ in range(2))
    rng = np.random.default_rng(8)
    for _ in range(5):
        args = [rng.uniform(-1, 1, 2) for _ in range(5)]
        views = []
        for x in args:
            wide = np.zeros(4)
            wide[::2] = x
            views.append(wide[::2])
        assert strided.torque(*views).tolist() == plain.torque(*args).tolist()


def _estimator_args(rng, n, p, friction, stacked, euclidean=1):
    """Valid, random arguments of ``estimator_new`` (a law's parameters, fresh arrays)."""
    P = p + 2 * n if friction else p
    lo = np.r_[0.0, np.full(p - 1, -np.inf), np.zeros(P - p)]
    hi = np.r_[5.0, np.full(p - 1, np.inf), np.full(P - p, 3.0)]
    half = p + 1
    stacks = ((np.empty(2 * half * n), np.empty(2 * half * n), np.empty(2 * half * n))
              if stacked else (None, None, None))
    return [np.r_[1.0, np.zeros(P - 1)], np.empty(n), rng.uniform(1, 5, n),
            np.full(n, np.inf) if stacked else rng.uniform(0.5, 2, n), np.full(n, 3.0),
            rng.uniform(3, 8, n), rng.uniform(0, 0.3, n), rng.uniform(10, 200, P),
            np.r_[1.0, np.zeros(P - 1)], lo, hi, p, 0.05, 0.3 if p == 4 else np.inf, 0.2, 1,
            euclidean, *stacks]


@pytest.mark.skipif(kernels.native is None, reason=kernels.describe())
@pytest.mark.parametrize("p", [1, 4])
@pytest.mark.parametrize("friction", [True, False])
@pytest.mark.parametrize("stacked", [False, True])
def test_estimator_handle_is_its_numpy_twin(p, friction, stacked):
    """The compiled Estimator and EstimatorNumpy, built from the same arguments, give the same
    s, torques (tau for sfc-adaptive, r[:n] for ctc-adaptive), estimates, history and frozen
    count along 40 random samples, some clipped (frozen) and some inside the dead zone; a
    non-finite sample records nothing; reset returns theta0 and clears the history; each
    step equals the stateless kernels (payload_step or slotine_torque, then adapt_update),
    the mass's gain times 1 + 0.5 * 0.9^k at sample k (reset's boost and decay)."""
    rng = np.random.default_rng(11 + p + 2 * friction + 4 * stacked)
    n = 3
    args = _estimator_args(rng, n, p, friction, stacked)
    copy = [a.copy() if isinstance(a, np.ndarray) else a for a in args]
    handles = [kernels.native.estimator_new(*args), EstimatorNumpy(*copy)]
    own = [args, copy]
    for h in handles:
        h.reset(1e-3, 1e-4, 0.5, 0.9)
    theta_ref, boost = args[0].copy(), 0.5
    for sample in range(40):
        scale = 0.01 if sample % 5 == 0 else 1.0  # inside the dead zone now and then
        v, v_d, e, a_d = (scale * rng.uniform(-1, 1, n) for _ in range(4))
        q = rng.uniform(-1, 1, n)
        y = rng.uniform(-2, 2, p * n)
        big = 4.0 if sample % 7 == 0 else 1.0  # a clipped torque: the update frozen
        r0 = rng.uniform(-1, 1, 2 * (p + 1) * n) * big
        results = []
        for h, a in zip(handles, own, strict=True):
            if stacked:
                h.ctc_inputs(q, q + e, v, v_d, a_d)
                r = r0.copy()
                ok = h.ctc_torque(r, v_d)
                results.append((ok, r[:n].copy(), a[1].copy(), a[0].copy(), *(x.copy()
                                for x in a[17:20])))
            else:
                tau = np.full(n, 3.0 * big)
                ok = h.sfc_step(tau, y, e, v, v_d)
                results.append((ok, tau, a[1].copy(), a[0].copy()))
        for x, y_ in zip(*results, strict=True):
            np.testing.assert_allclose(x, y_, rtol=1e-13, atol=1e-13)
        # the stateless kernels, step by step
        g = np.empty(args[0].size)
        if stacked:
            s = np.empty(n)
            slotine_inputs_numpy(*(np.empty(x.size) for x in args[17:20]), s, args[2], args[4], 1,
                                 q, q + e, v, v_d, a_d)
            r = r0.copy()
            _, ss, clipped = slotine_torque_numpy(s, args[5], r, theta_ref, v_d, 0.05,
                                                      args[6], g)
        else:
            tau, s = np.full(n, 3.0 * big), np.empty(n)
            _, ss, clipped = payload_step_numpy(s, args[2], args[3], args[5], tau, y, e, v,
                                                    v_d, theta_ref, 0.05, args[6], g)
        if not clipped and ss >= 0.2**2:  # theta[0]'s gain times 1 + 0.5 * 0.9^sample
            gain_dt = args[7] * 1e-3
            gain_dt[0] *= 1.0 + boost
            adapt_update_numpy(theta_ref, g, gain_dt, 1e-4, args[8], args[9],
                               args[10], args[13])
        boost *= 0.9
        np.testing.assert_allclose(args[0], theta_ref, rtol=1e-12, atol=1e-14)
    history = [np.frombuffer(h.history()).reshape(-1, args[0].size) for h in handles]
    np.testing.assert_allclose(history[0], history[1], rtol=1e-13, atol=1e-13)
    assert history[0].shape == (40, args[0].size)
    assert handles[0].saturated_samples == handles[1].saturated_samples > 0
    assert not np.allclose(args[0], args[8])  # the estimate moved
    for h, a in zip(handles, own, strict=True):
        bad = np.full(n, np.nan)
        if stacked:
            h.ctc_inputs(q, q, bad, v_d, a_d)
            assert h.ctc_torque(np.full(2 * (p + 1) * n, np.nan), v_d) is False
        else:
            assert h.sfc_step(np.ones(n), y, bad, v, v_d) is False
        assert h.samples == 40
        h.reset(1e-3, 0.0, 0.0, 1.0)
        assert h.samples == 0 and h.saturated_samples == 0
        np.testing.assert_array_equal(a[0], a[8])


@pytest.mark.skipif(kernels.native is None, reason=kernels.describe())
@pytest.mark.parametrize("p", [1, 4])
@pytest.mark.parametrize("friction", [True, False])
def test_the_split_step_takes_the_torque_from_y_and_the_update_from_u(p, friction):
    """``sfc_step_split(tau, y, u, ...)``, compiled and NumPy alike (same torques, estimates,
    history), gives the torque ``sfc_step`` gives from the columns y and the estimate
    ``sfc_step`` gives from the columns u: along 30 random samples, some clipped (the check
    on the whole torque) and some in the dead zone, against two handles stepped with y and
    with u."""
    rng = np.random.default_rng(5 + p + 2 * friction)
    n = 3
    args = _estimator_args(rng, n, p, friction, False)
    made = [[a.copy() if isinstance(a, np.ndarray) else a for a in args] for _ in range(4)]
    split = [kernels.native.estimator_new(*made[0]), EstimatorNumpy(*made[1])]
    by_y, by_u = (kernels.native.estimator_new(*m) for m in made[2:])
    for h in (*split, by_y, by_u):
        h.reset(1e-3, 1e-4, 0.5, 0.9)
    compared = 0
    for sample in range(30):
        scale = 0.01 if sample % 5 == 0 else 1.0
        v, v_d, e = (scale * rng.uniform(-1, 1, n) for _ in range(3))
        y, u = rng.uniform(-2, 2, p * n), rng.uniform(-2, 2, p * n)
        start = 10.0 if sample % 7 == 0 else 0.5  # beyond every limit (3 to 8): clipped
        taus = [np.full(n, start) for _ in range(4)]
        theta_y = made[2][0].copy()  # the estimate by_y's step uses
        oks = [h.sfc_step_split(taus[k], y, u, e, v, v_d) for k, h in enumerate(split)]
        by_y.sfc_step(taus[2], y, e, v, v_d)
        made[3][0][:] = theta_y  # by_u steps from the same estimate, with the columns u
        by_u.sfc_step(taus[3], u, e, v, v_d)
        assert oks == [True, True]
        np.testing.assert_allclose(taus[0], taus[1], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(taus[0], taus[2], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(made[0][0], made[1][0], rtol=1e-13, atol=1e-13)
        if not (np.abs(taus[0]) > args[5]).any() and not (np.abs(taus[3]) > args[5]).any():
            # (the split step freezes on y's torque, by_u on its own)
            np.testing.assert_allclose(made[0][0], made[3][0], rtol=1e-13, atol=1e-14)
            compared += 1
        made[2][0][:] = made[0][0]  # by_y follows the split estimate
        made[3][0][:] = made[0][0]
    assert compared >= 10  # most samples: the others clip or sit in the dead zone
    history = [np.frombuffer(h.history()).reshape(-1, args[0].size) for h in split]
    np.testing.assert_allclose(history[0], history[1], rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("factory", [pytest.param(EstimatorNumpy, id="numpy")] + (
    [pytest.param(kernels.native.estimator_new, id="compiled")]
    if kernels.native is not None else []))
def test_estimator_refuses_the_other_laws_step(factory):
    """A handle built without stacked RNEA inputs refuses ctc-adaptive's steps and one built
    with them refuses sfc-adaptive's, with SettingsError naming the method; theta of a size
    other than p or p + 2 n is refused at construction."""
    rng = np.random.default_rng(3)
    sfc = factory(*_estimator_args(rng, 2, 1, True, False))
    ctc = factory(*_estimator_args(rng, 2, 1, True, True))
    with pytest.raises(SettingsError, match=r"^Estimator.ctc_inputs: self: expected"):
        sfc.ctc_inputs(*(np.ones(2) for _ in range(5)))
    with pytest.raises(SettingsError, match=r"^Estimator.ctc_torque: self: expected"):
        sfc.ctc_torque(np.ones(8), np.ones(2))
    with pytest.raises(SettingsError, match=r"^Estimator.sfc_step: self: expected"):
        ctc.sfc_step(np.ones(2), np.ones(2), np.ones(2), np.ones(2), np.ones(2))
    args = _estimator_args(rng, 2, 1, True, False)
    args[0] = np.zeros(3)
    with pytest.raises(SettingsError, match=r"^estimator_new: theta: expected shape \(5,\)"):
        factory(*args)
