"""Identification of the UR5 and the Panda against seeded truths (slow tier): noise-free
data recover the base parameters; closed-loop data with an encoder and torque noise predict
held-out torques to the noise and the friction to 5 %; every link stays physical."""

from __future__ import annotations

import numpy as np
import pytest

import sfc_pin
from sfc_pin.identify.acquisition import Measurement
from sfc_pin.identify.consistency import pseudo_inertia_eigenvalues
from sfc_pin.identify.truth import truth_urdf
from sfc_pin.model.loading import load_robot
from sfc_pin.simulation.imperfections import Imperfections

pytestmark = pytest.mark.slow

ROBOTS = ("ur5", "panda")
NOISE = 0.05  # [N m]


@pytest.fixture(scope="module", autouse=True)
def excitations_designed_once():
    """Each excitation designed once in this module: the noise-free and the closed-loop
    identification of a robot design the same two (same robot, period, harmonics, seeds and
    budget), and the design is deterministic, so the second identification gets the first's
    instead of designing them again (the larger part of an identification's time)."""
    from sfc_pin.identify import pipeline
    from sfc_pin.identify.regressor import nominal_parameters

    real = pipeline.design_excitation
    designed: dict[tuple, object] = {}

    def once(robot, base, **options):
        key = (robot.name, tuple(robot.joint_names), nominal_parameters(robot).tobytes(),
               tuple(base.columns), tuple(sorted(options.items())))
        if key not in designed:
            designed[key] = real(robot, base, **options)
        return designed[key]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(pipeline, "design_excitation", once)
        yield


@pytest.fixture(scope="module", params=ROBOTS)
def case(request, tmp_path_factory):
    """A robot and the path and parameters of its truth (seed 1)."""
    robot = load_robot(request.param, geometry=False)
    text, p = truth_urdf(robot, 1)
    path = tmp_path_factory.mktemp(request.param) / "truth.urdf"
    path.write_text(text)
    return robot, str(path), p


def _consistent(result):
    p = result.parameters
    return all(pseudo_inertia_eigenvalues(p[10 * i:10 * i + 10])[0] > 0
               for i in range(result.robot.nv))


def test_noise_free_data_recover_the_base_parameters(case):
    """Exact data: base parameters within 1e-6 relative, held-out torques within 1e-6 N m,
    friction within 1e-6, every link physical."""
    robot, path, p = case
    result = sfc_pin.identify(robot, truth=path, measurement=Measurement(exact=True))
    assert result.base_error().max() < 1e-6
    assert result.validation.rms_torque.max() < 1e-6
    lay = result.layout
    for part in (lay.viscous, lay.coulomb):
        assert np.allclose(result.parameters[part], p[part], rtol=1e-6)
    assert _consistent(result)


def test_closed_loop_data_predict_to_the_noise(case):
    """Closed loop with a 65,536-count encoder and 0.05 N m torque noise: held-out torque
    RMS within 1.1 times the noise on every joint (against the filtered measurement),
    friction within 5 %, every link physical."""
    robot, path, p = case
    measurement = Measurement(imperfections=Imperfections(encoder=65536), torque_noise=NOISE)
    result = sfc_pin.identify(robot, truth=path, measurement=measurement)
    assert np.all(result.validation.rms_torque <= 1.1 * NOISE)
    lay = result.layout
    for part in (lay.viscous, lay.coulomb):
        assert np.allclose(result.parameters[part], p[part], rtol=0.05)
    assert _consistent(result)


def test_identified_model_tracks_like_the_truth_in_closed_loop(tmp_path):
    """On the paper's arm: ctc and sfc tracking the truth with the identified model (closed
    loop data, encoder and torque noise) err at least 5 times less than with the nominal
    URDF, and within 1.2 times of the truth as its own model."""
    from sfc_pin.identify.closed_loop import tracking_error
    from sfc_pin.identify.regressor import nominal_parameters
    from sfc_pin.identify.urdf import write_urdf

    robot = load_robot("cicese_arm2", geometry=False)
    paths = {key: tmp_path / f"{key}.urdf" for key in ("truth", "nominal", "identified")}
    paths["truth"].write_text(truth_urdf(robot, 1)[0])
    write_urdf(robot, nominal_parameters(robot), paths["nominal"])
    measurement = Measurement(imperfections=Imperfections(encoder=65536), torque_noise=NOISE)
    result = sfc_pin.identify(robot, truth=paths["truth"], measurement=measurement)
    write_urdf(robot, result.parameters, paths["identified"])
    for law in ("ctc", "sfc"):
        error = {key: tracking_error(paths["truth"], path, law) for key, path in paths.items()}
        assert error["nominal"] >= 5 * error["identified"], (law, error)
        assert error["identified"] <= 1.2 * error["truth"], (law, error)


def test_scripts_run_as_they_are():
    """The identification scripts run with --quick on the arm and print a header and one
    row per case (two data kinds, or two laws); both run in one interpreter, each as
    ``python SCRIPT --quick cicese_arm2`` runs it."""
    from tests.conftest import run_scripts

    runs = run_scripts(["identify_robots.py", "--quick", "cicese_arm2"],
                       ["identify_closed_loop.py", "--quick", "cicese_arm2"])
    for status, out, err in runs:
        assert status == 0, err
        rows = [line for line in out.splitlines() if line.startswith("cicese_arm2 |")]
        assert len(rows) == 2 and out.startswith("robot |")


def test_make_truth_script_writes_a_loadable_truth(tmp_path):
    """scripts/make_truth.py writes a URDF that loads as the robot's joints with the
    parameters truth_urdf gives for that seed."""
    import subprocess
    import sys
    from pathlib import Path

    from sfc_pin.identify.regressor import nominal_parameters

    script = Path(__file__).resolve().parent.parent / "scripts" / "make_truth.py"
    out = tmp_path / "truth.urdf"
    done = subprocess.run([sys.executable, str(script), "cicese_arm2", str(out), "--seed",
                           "3"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    arm = load_robot("cicese_arm2", geometry=False)
    loaded = load_robot(str(out), lock_joints=(), geometry=False)
    assert np.allclose(nominal_parameters(loaded), truth_urdf(arm, 3)[1], rtol=1e-12,
                       atol=1e-14)
