"""``scripts/stress_matrix.py`` runs as it is and prints what the runs give."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sfc_pin.runs.execute import execute

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import stress_matrix  # noqa: E402


@pytest.mark.slow
def test_the_quick_matrix_prints_one_row_per_case_with_every_law():
    """``--quick``: the header names the four laws, one row per quick case on the UR5, and
    each law's cell starts with the worst joint's RMS error [deg] that the same run through
    ``execute`` gives (to the three digits printed)."""
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "stress_matrix.py"),
                           "--quick"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    assert lines[0] == "| case | robot | `sfc` | `sfc-adaptive` | `ctc` | `ctc-adaptive` |"
    rows = [line.strip("| ").split(" | ") for line in lines[2:]]
    assert [row[:2] for row in rows] == [["`--encoder 4096`", "ur5"],
                                         ["`--drop-rate 0.01 --jitter 0.0003`", "ur5"]]
    runs, imperfect = stress_matrix.CASES["--encoder 4096"]
    for law, text in zip(stress_matrix.LAWS, rows[0][2:], strict=True):
        outcome = execute(stress_matrix.spec_for("ur5", law, runs, imperfect, 1.0))
        assert float(text.split()[0]) == pytest.approx(
            math.degrees(float(outcome.metrics.rms_error.max())), rel=5e-3)


def test_a_case_builds_the_run_it_names():
    """The cases' runs carry what their names say: the encoder, delay and mass scale, the
    extra friction, the robot's payload frame and mass, and the events case's schedule."""
    spec = stress_matrix.spec_for("ur5", "sfc", *stress_matrix.CASES[
        "--encoder 4096 --delay 2 --mass-scale 1.2"])
    imp = spec.imperfections
    assert (imp.encoder, imp.delay, imp.mass_scale) == (4096, 2, 1.2)
    assert (imp.payload, imp.payload_frame) == (5.0, "tool0")
    events = stress_matrix.spec_for("panda", "ctc", *stress_matrix.CASES[
        "payload events, --duration 12"])
    assert events.duration == 12.0 and events.imperfections.payload == 0.0
    assert tuple(events.imperfections.payload_schedule) == ((0.0, 0.0), (3.0, 3.0), (8.0, 0.0))
    friction = stress_matrix.spec_for("ur5", "ctc-adaptive",
                                      *stress_matrix.CASES["--extra-friction 3,2"])
    assert friction.imperfections.extra_friction == (3.0, 2.0)


def test_the_estimator_reaches_only_the_encoder_cases():
    """``spec_for(estimator="kalman")`` sets the estimator of a case with an encoder (the
    run then differs from the default one, the observer: 1 s, ctc-adaptive, the UR5 at 1024
    counts) and leaves a case without one as it is (ideal sensing takes no estimator)."""
    runs, imperfect = stress_matrix.CASES["--encoder 1024"]
    kalman = stress_matrix.spec_for("ur5", "ctc-adaptive", runs, imperfect, 1.0,
                                    estimator="kalman")
    assert kalman.imperfections.velocity_estimator == "kalman"
    default = stress_matrix.spec_for("ur5", "ctc-adaptive", runs, imperfect, 1.0)
    assert default.imperfections.velocity_estimator == "observer"
    assert not np.array_equal(execute(kalman).result.tau, execute(default).result.tau)
    runs, imperfect = stress_matrix.CASES["--extra-friction 1,0.5"]
    ideal = stress_matrix.spec_for("ur5", "sfc", runs, imperfect, 1.0, estimator="kalman")
    assert ideal == stress_matrix.spec_for("ur5", "sfc", runs, imperfect, 1.0)


UR5_JOINTS = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
              "wrist_2_joint", "wrist_3_joint"]


def _estimated(spec, mass, friction):
    """An outcome-like record of ``spec``: 10 s at 1 ms, the mass history [kg] and the
    friction history (samples, 2, 6) [N m s/rad], [N m] given, the UR5 model's friction (none)."""
    from types import SimpleNamespace

    from sfc_pin.model.friction import Friction

    t = np.arange(10000) * 1e-3
    controller = SimpleNamespace(friction_history=friction)
    robot = SimpleNamespace(joint_names=UR5_JOINTS)
    return SimpleNamespace(spec=spec, result=SimpleNamespace(t=t), payload_estimate=mass,
                           controller=controller,
                           context=SimpleNamespace(friction=Friction.none(6), robot=robot))


def test_estimate_notes_weigh_the_second_half_against_the_truth():
    """The mass note is the second half's mean against the payload (5 kg, 4 kg from 5 s on:
    -20 %), none within 5 % and none when the links' masses are scaled; the friction notes
    are the worst joint's share off the extra friction (1 N m, 0.5 N m s/rad: a viscous
    estimate of 0.25 on one joint is 50 % off, Coulomb 0.97 everywhere 3 %, no note)."""
    runs, imperfect = stress_matrix.CASES["--extra-friction 1,0.5"]
    spec = stress_matrix.spec_for("ur5", "sfc-adaptive", runs, imperfect)
    mass = np.where(np.arange(10000) < 5000, 5.0, 4.0)
    friction = np.empty((10000, 2, 6))
    friction[:, 0], friction[:, 1] = 0.5, 0.97
    friction[5000:, 0, 2] = 0.25
    assert stress_matrix.estimate_notes(_estimated(spec, mass, friction)) == \
        ["m -20 %", "fv 50 % off"]
    close = np.where(np.arange(10000) < 5000, 1.0, 5.2)
    assert stress_matrix.estimate_notes(_estimated(spec, close, friction)) == ["fv 50 % off"]
    scaled = stress_matrix.spec_for("ur5", "sfc-adaptive", {}, {"mass_scale": 1.2})
    assert stress_matrix.estimate_notes(_estimated(scaled, mass, None)) == []


def test_estimate_notes_take_a_joints_own_extra_friction_as_its_truth():
    """With the elbow's own extra friction (2 N m, 1 N m s/rad) in place of 1 N m, 0.5 N m
    s/rad, estimates of 0.5 and 0.97 everywhere are 50 % and 51.5 % off there (the worst
    joint); with that joint's friction alone, the joints without any are left out."""
    runs, imperfect = stress_matrix.CASES["--extra-friction 1,0.5"]
    own = {**imperfect, "extra_friction_joints": {"elbow_joint": [2.0, 1.0]}}
    spec = stress_matrix.spec_for("ur5", "sfc-adaptive", runs, own)
    friction = np.empty((10000, 2, 6))
    friction[:, 0], friction[:, 1] = 0.5, 0.97
    assert stress_matrix.estimate_notes(_estimated(spec, np.full(10000, 5.0), friction)) == \
        ["fv 50 % off", "fc 52 % off"]
    alone = stress_matrix.spec_for("ur5", "sfc-adaptive", {},
                                   {"extra_friction_joints": {"elbow_joint": [2.0, 1.0]}})
    assert stress_matrix.estimate_notes(_estimated(alone, np.full(10000, 5.0), friction)) == \
        ["fv 50 % off", "fc 52 % off"]
    friction[:, :, 2] = 1.0, 2.0  # the elbow right; every other joint 0.5 and 0.97 over none
    assert stress_matrix.estimate_notes(_estimated(alone, np.full(10000, 5.0), friction)) == []


def test_estimate_com_reaches_the_adaptive_laws_and_their_cells():
    """``spec_for(estimate_com=True)`` asks the adaptive laws alone for the centre of mass
    (a law that estimates nothing would refuse it); an adaptive cell then ends with the
    distance [mm] from its final estimate to the case's centre of mass, 10 cm off the frame
    (1 s, ctc-adaptive, the UR5), and has no such note when the run ends with no payload
    held (the events case, 8.5 s)."""
    runs, imperfect = stress_matrix.CASES["--payload-com 0,0,0.1"]
    assert stress_matrix.spec_for("ur5", "sfc", runs, imperfect, 1.0, True).estimate_com is False
    spec = stress_matrix.spec_for("ur5", "ctc-adaptive", runs, imperfect, 1.0, True)
    assert spec.estimate_com is True
    outcome = execute(spec)
    off = 1e3 * math.dist(outcome.to_dict()["adaptive"]["final_com_m"], (0.0, 0.0, 0.1))
    assert off > 0.1  # 1 s does not settle it: the note has something to say
    assert stress_matrix.cell(outcome).endswith(f"c {off:.2g} mm off)")
    assert "mm off" not in stress_matrix.cell(execute(stress_matrix.spec_for(
        "ur5", "ctc-adaptive", runs, imperfect, 1.0)))
    runs, imperfect = stress_matrix.CASES["payload events, --duration 12"]  # put down at 8 s
    assert "mm off" not in stress_matrix.cell(execute(stress_matrix.spec_for(
        "ur5", "ctc-adaptive", runs, imperfect, 8.5, True)))


def test_hold_any_robot_asks_only_the_adaptive_laws_for_the_centre_of_mass():
    """``hold_any_robot.row(estimate_com=True)``: the SFC's row is the row without it (the
    flag does not reach a law that estimates nothing), the adaptive law's row differs
    (1 s, the UR5 carrying 5 kg at tool0: 0.0118 against 0.0127 deg)."""
    import hold_any_robot

    rows = {(column, com): hold_any_robot.row("ur5", "tool0", 5.0, 5.0, column, 1.0,
                                              estimate_com=com)
            for column in ("sfc (not told)", "ctc-adaptive") for com in (False, True)}
    assert rows[("sfc (not told)", True)] == rows[("sfc (not told)", False)]
    assert rows[("ctc-adaptive", True)] != rows[("ctc-adaptive", False)]
