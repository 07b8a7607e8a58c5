"""The compiled kernels against the NumPy reference code they replace, to round-off."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import sfc_pin
from sfc_pin import kernels
from sfc_pin.model.friction import Friction
from sfc_pin.simulation.native_plant import PinocchioPlant

from .conftest import ROOT

if kernels.native is None:
    if os.environ.get("CI") == "true":
        pytest.fail("the compiled kernels are not built (sfc_pin._kernels)",
                    pytrace=False)
    pytest.skip("the compiled kernels are not built", allow_module_level=True)


def test_bank_kernel_matches_numpy_batch():
    """bank((n,)) runs in C; the batched (T, n) NumPy evaluation gives the same values,
    including beyond the outer breakpoints, at +/- inf and for NaN (that joint only)."""
    bank = sfc_pin.SectorialFuzzyBank.paper()
    rng = np.random.default_rng(5)
    e = rng.uniform(-4, 4, (500, 2))
    de = rng.uniform(-5, 5, (500, 2))
    e[:3] = [[np.inf, -np.inf], [np.nan, 0.1], [0.0, 0.0]]
    batch = bank(e, de)
    rows = np.array([bank(a, b) for a, b in zip(e, de, strict=True)])
    assert np.isnan(rows[1, 0]) and np.isnan(batch[1, 0]) and np.isfinite(rows[1, 1])
    ok = ~np.isnan(batch)
    assert np.abs(rows[ok] - batch[ok]).max() < 1e-12


def _states(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv),
               rng.uniform(-2, 2, robot.nv), rng.uniform(-3, 3, robot.nv),
               rng.uniform(-20, 20, robot.nv))


@pytest.mark.parametrize("name", ["cicese_arm2", "ur5"])
def test_controller_kernels_match_numpy_law(name):
    """Both laws' compiled acceleration gives the torque of the NumPy path."""
    import pinocchio as pin
    robot = sfc_pin.load_robot(name)
    part = sfc_pin.JointPartition(error=(0.1, 1.0), error_rate=(0.5, 2.0), output=(5.0, 20.0))
    bank = sfc_pin.SectorialFuzzyBank([sfc_pin.JointPartition(
        part.error, part.error_rate, part.output, name=j) for j in robot.joint_names])
    for ctrl in (sfc_pin.SFCTrackingController(robot, bank),
                 sfc_pin.ComputedTorqueController(robot, 300.0, 30.0)):
        for q, v, q_d, v_d, a_d in _states(robot, 20, 2):
            reference = pin.rnea(robot.model, robot.model.createData(), q, v,
                                 ctrl.acceleration(q, v, q_d, v_d, a_d))
            assert np.abs(ctrl.torque(q, v, q_d, v_d, a_d) - reference).max() < 1e-10


def test_controller_accepts_lists_through_the_numpy_path(arm):
    """Inputs the kernels cannot take (lists) fall back to NumPy, same torque."""
    ctrl = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())
    a = ctrl.torque([0.1, 0.2], [0.0, 0.1], [0.3, 0.1], [0.2, 0.0], [1.0, 2.0])
    b = ctrl.torque(*(np.array(x) for x in ([0.1, 0.2], [0.0, 0.1], [0.3, 0.1], [0.2, 0.0],
                                            [1.0, 2.0])))
    assert np.array_equal(a, b)


@pytest.mark.parametrize("friction", ["none", "arm"])
def test_compiled_step_matches_reference_step(arm, friction):
    """The plant's compiled step equals its NumPy reference step: sliding, sticking,
    reversing and breaking-away states (velocities exactly zero included)."""
    fr = None if friction == "none" else Friction.of(arm)
    plant = PinocchioPlant(arm, fr)
    rng = np.random.default_rng(9)
    worst = 0.0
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


def test_simulation_is_the_same_without_kernels(tmp_path):
    """A run with SFC_PIN_PURE=1 (NumPy only) gives the compiled run's result."""
    script = (
        "import json, sys, sfc_pin\n"
        "from sfc_pin.simulation.simulator import simulate, SimulationSettings\n"
        "from sfc_pin.model.trajectory import paper_trajectory\n"
        "from sfc_pin.kernels import native\n"
        "arm = sfc_pin.load_robot('cicese_arm2')\n"
        "c = sfc_pin.SFCTrackingController(arm, sfc_pin.SectorialFuzzyBank.paper())\n"
        "from sfc_pin.simulation.native_plant import PinocchioPlant\n"
        "from sfc_pin.model.friction import Friction\n"
        "r = simulate(PinocchioPlant(arm, Friction.of(arm)), c, paper_trajectory(),"
        " SimulationSettings(duration=3.0))\n"
        "json.dump({'native': native is not None, 'q': r.q.tolist(), 'tau': r.tau.tolist()},"
        " sys.stdout)\n")
    runs = {}
    for pure in ("0", "1"):
        env = dict(os.environ, SFC_PIN_PURE=pure)
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=env, cwd=ROOT, timeout=600, check=True).stdout
        runs[pure] = json.loads(out)
    assert runs["0"]["native"] and not runs["1"]["native"]
    for key in ("q", "tau"):
        a, b = np.array(runs["0"][key]), np.array(runs["1"][key])
        assert np.abs(a - b).max() < 1e-9 * max(1.0, np.abs(b).max())
