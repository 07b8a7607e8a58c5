"""One run -> one row: metrics against a direct simulation; divergence and failure rows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sfc_pin.campaign.run import COLUMNS, RunKey, plan, run_one
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.model.mismatch import with_payload
from sfc_pin.model.trajectory import paper_trajectory, position_range
from sfc_pin.runs import execute as run_execute
from sfc_pin.runs.spec import DEFAULT_TOLERANCE
from sfc_pin.runs.verdict import LOST_FACTOR
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.simulator import SimulationSettings, simulate
from tests.test_campaign_support import TINY, tiny


def test_row_metrics_match_a_direct_simulation_of_the_same_plant():
    """The paper's arm with a 0.5 kg payload and 1.5 x friction, simulated by hand: the row's
    errors, peak torque ratio and saturation are the hand-made run's."""
    spec = parse_campaign(tiny(robots=["cicese_arm2"], controllers=["sfc"],
                               trajectory="paper", bank="paper", duration=1.0, transient=0.5,
                               vary={"payload": 0.5, "friction_scale": 1.5}))
    row = run_one(spec, RunKey("cicese_arm2", "sfc", 0))
    robot = load_robot("cicese_arm2")
    plant = PinocchioPlant(with_payload(robot, 0.5), Friction.of(robot).scaled(1.5))
    ctrl = SFCTrackingController(robot, SectorialFuzzyBank.paper(names=robot.joint_names))
    result = simulate(plant, ctrl, paper_trajectory(), SimulationSettings(1.0, 1e-3),
                      q0=np.zeros(2))
    m = result.metrics(0.5)
    lo, hi = position_range(robot)
    assert row.rms_error == float(m.rms_error.max())
    assert row.max_error == float(m.max_error.max())
    assert row.rms_error_rel == float((m.rms_error / (hi - lo)).max())
    assert row.peak_torque_ratio == float((m.peak_torque / m.torque_limit).max())
    sat = np.mean(np.any(np.abs(result.tau_cmd) > result.torque_limit, axis=1))
    assert row.saturated_fraction == float(sat)
    assert row.payload == 0.5 and row.friction_scale == 1.5
    assert row.error_unit == "rad" and list(row.to_csv()) == list(COLUMNS)
    # one second is too short to close the 90 deg start: the verdict says so by the joint
    assert m.rms_error[1] > LOST_FACTOR * DEFAULT_TOLERANCE
    assert row.status == "lost" and row.message.startswith("joint 'elbow' lost")


def test_controllers_of_a_sample_meet_the_same_plant():
    """Rows of one sample carry the same factor values whatever the controller."""
    spec = parse_campaign({**TINY, "robots": ["cicese_arm2"]})
    rows = [run_one(spec, RunKey("cicese_arm2", c, 1)) for c in spec.controllers]
    factors = ("payload", "mass_scale", "friction_scale", "initial_error", "encoder", "delay")
    assert rows[0].controller != rows[1].controller
    assert [rows[0].factor(f) for f in factors] == [rows[1].factor(f) for f in factors]


def test_a_diverging_run_is_a_row_with_its_reason():
    """A plant with a millionth of the masses diverges: status diverged, metrics empty."""
    spec = parse_campaign({**TINY, "robots": ["cicese_arm2"], "vary": {"mass_scale": 1e-6}})
    row = run_one(spec, RunKey("cicese_arm2", "ctc", 0))
    assert row.status == "diverged"
    assert row.message.startswith("simulation diverged at t =")
    assert math.isnan(row.rms_error_rel) and row.mass_scale == 1e-6
    assert row.to_csv()["rms_error_rel"] == "" and row.to_csv()["mass_scale"] == "1e-06"


def test_a_failing_run_is_a_row_not_an_exception(monkeypatch):
    """Whatever a run raises becomes status failed with the exception on one line."""
    def broken(*args, **kwargs):
        raise RuntimeError("plant exploded\non two lines")

    monkeypatch.setattr(run_execute, "make_plant", broken)
    spec = parse_campaign({**TINY, "robots": ["cicese_arm2"]})
    row = run_one(spec, RunKey("cicese_arm2", "sfc", 0))
    assert row.status == "failed"
    assert row.message == "RuntimeError: plant exploded on two lines"


def test_plan_covers_every_run_once_in_sample_order():
    """runs x robots x controllers keys, unique ids, sample by sample."""
    spec = parse_campaign({**TINY, "runs": 3})
    keys = plan(spec)
    assert len(keys) == len({k.run_id for k in keys}) == 3 * 2 * 2
    assert [k.sample for k in keys] == sorted(k.sample for k in keys)
    assert keys[0].run_id == "cicese_arm2/sfc/000000"


def test_a_campaign_tracks_waypoints(tmp_path):
    """trajectory_kind = "waypoints" reads the CSV as joint waypoints (ruckig's segments from
    rest to rest): the run starts on the first waypoint and is judged; a kind the runs do not
    read, or a frame without a Cartesian trajectory, is refused by name."""
    from sfc_pin.errors import SettingsError

    path = tmp_path / "w.csv"
    path.write_text("shoulder,elbow\n0.0,0.0\n0.4,-0.3\n0.0,0.0\n")
    spec = parse_campaign(tiny(robots=["cicese_arm2"], controllers=["sfc"],
                               trajectory=str(path), trajectory_kind="waypoints",
                               duration=3.0, vary={}))
    row = run_one(spec, RunKey("cicese_arm2", "sfc", 0))
    assert row.status in ("ok", "degraded", "lost"), row.message
    assert row.rms_error < 0.05
    with pytest.raises(SettingsError, match=r"run.trajectory_kind: expected one of joints"):
        parse_campaign(tiny(trajectory=str(path), trajectory_kind="spline"))
    with pytest.raises(SettingsError, match=r"run.frame: a cartesian trajectory needs the "
                                            r"frame it moves"):
        parse_campaign(tiny(trajectory=str(path), frame="tool"))
