"""Options that change nothing or contradict another: ``track`` prints one ``warning:`` line
each, exits 0 and records them in its JSON as given; campaigns say the same of their keys
(``CampaignWarning``); a waypoint file starting before 0 s warns that its start is never
run."""

from __future__ import annotations

import json
import warnings

import pytest

from sfc_pin.campaign.run import CampaignWarning, check_campaign, meaningless_keys
from sfc_pin.campaign.spec import parse_campaign

from .conftest import ARM_URDF, require, sfc_pin_cli
from .test_actuation import DISC  # one joint, no gravity torque, no friction

#: The disc given the travel and the motor of a joint (its default motion then fits).
JOINT_DISC = DISC.replace('lower="-1e6" upper="1e6" effort="100" velocity="100"',
                          'lower="-3" upper="3" effort="10" velocity="5"')


@pytest.fixture
def disc(tmp_path):
    """A URDF without friction: one disc spinning about z."""
    path = tmp_path / "disc.urdf"
    path.write_text(JOINT_DISC)
    return str(path)


def _track(robot: str, *options: str, where) -> tuple[list[str], dict]:
    """``track ROBOT OPTIONS`` for 0.1 s: its warning lines (status 0 asserted, nothing
    but warnings on stderr) and its JSON."""
    out = where / "run.json"
    proc = sfc_pin_cli("track", robot, *options, "--duration", "0.1", "--json", str(out),
                       "--quiet")
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert all(line.startswith("warning: ") for line in lines), lines
    return lines, json.loads(out.read_text())


def test_friction_scale_without_urdf_friction(disc, tmp_path):
    """--friction-scale on a URDF without friction: one line saying it is a no-op and
    pointing at --extra-friction; the JSON keeps the scale."""
    lines, record = _track(disc, "--friction-scale", "2", where=tmp_path)
    assert lines == ["warning: --friction-scale 2 is a no-op: disc's URDF has no friction; "
                     "--extra-friction adds friction the model does not know "
                     "(Imperfections.friction_scale, extra_friction)"]
    assert record["run"]["imperfections"]["friction_scale"] == 2.0


@pytest.mark.parametrize("law", ["ctc", "ctc-adaptive"])
def test_design_payload_for_a_law_without_a_bank(law, tmp_path):
    """--design-payload with ctc or ctc-adaptive (which run no fuzzy bank): one line; the
    JSON keeps the payload."""
    lines, record = _track(str(ARM_URDF), "--controller", law, "--design-payload", "1.5",
                           where=tmp_path)
    assert lines == [f"warning: --design-payload 1.5 is a no-op: {law} uses no fuzzy bank "
                     "(sfc, sfc-adaptive, ctc-bounded and ctc-matched do)"]
    assert record["run"]["design_payload"] == 1.5


@pytest.mark.parametrize("law", ["sfc", "ctc-bounded", "ctc-matched", "sfc-adaptive"])
def test_design_payload_for_a_law_with_a_bank_says_nothing(law, tmp_path):
    """The laws whose bank the design payload sizes (ctc-bounded and ctc-matched take its
    near-origin gains) print no warning."""
    lines, _ = _track(str(ARM_URDF), "--controller", law, "--design-payload", "1.5",
                      where=tmp_path)
    assert lines == []


def test_compensating_friction_a_model_without_it(disc, tmp_path):
    """--compensate-friction on a URDF without friction: one line, a no-op."""
    lines, record = _track(disc, "--compensate-friction", where=tmp_path)
    assert lines == ["warning: --compensate-friction is a no-op: disc's URDF has no friction "
                     "(it adds the model's friction at the desired velocity)"]
    assert record["run"]["compensate_friction"] is True


def test_compensating_friction_on_a_plant_without_it(tmp_path):
    """--compensate-friction with --no-friction: a warning (the law adds the arm's friction
    to a plant without any), not an error; the JSON records both as given."""
    lines, record = _track(str(ARM_URDF), "--compensate-friction", "--no-friction",
                           where=tmp_path)
    assert lines == ["warning: --compensate-friction with --no-friction: the law adds "
                     "cicese_arm2's friction to a plant that has none (over-compensation)"]
    assert record["run"]["compensate_friction"] is True and record["run"]["friction"] is False


def test_waypoints_before_zero_seconds(tmp_path):
    """A waypoint file whose t column starts at -0.5 s: one line naming the file, the count
    of times below 0 and the first; the run goes on."""
    require("ruckig")
    path = tmp_path / "points.csv"
    path.write_text("t,shoulder,elbow\n-0.5,0,0\n-0.1,0.01,0.01\n1.5,0.02,0.01\n")
    lines, record = _track(str(ARM_URDF), "--waypoints", str(path), where=tmp_path)
    assert lines == [f"warning: {path}: 2 waypoint time(s) below 0 s (line 2 at -0.5 s): a "
                     "run starts at 0 s, so the motion before it is never run (the robot "
                     "starts where the motion is at 0 s)"]
    assert record["run"]["trajectory"] == str(path)


def test_campaign_keys_that_change_nothing(disc):
    """A design payload when every law is bankless (one sentence per robot given it), a
    friction_scale factor and compensate_friction on a robot without friction (one sentence
    each, none for the arm, which has friction), warned by the campaign's checks as
    CampaignWarning."""
    spec = parse_campaign({"runs": 1, "robots": [disc, str(ARM_URDF)], "controllers": ["ctc"],
                           "run": {"duration": 0.5, "design_payload": 1.0,
                                   "compensate_friction": True},
                           "vary": {"friction_scale": [0.5, 2]}})
    expected = [
        *(f"design_payload is a no-op on {name}: ctc uses no fuzzy bank (sfc, sfc-adaptive, "
          "ctc-bounded and ctc-matched do)" for name in (disc, str(ARM_URDF))),
        f"vary.friction_scale is a no-op on {disc}: its URDF has no friction; "
        "vary.extra_friction adds friction the model does not know",
        f"compensate_friction is a no-op on {disc}: its URDF has no friction (it adds the "
        "model's friction at the desired velocity)"]
    with pytest.warns(CampaignWarning) as record:
        check_campaign(spec)
    assert [str(w.message) for w in record if w.category is CampaignWarning] == expected
    assert meaningless_keys(spec) == expected
    fine = spec.with_changes(controllers=("sfc", "ctc"), robots=spec.robots[1:])
    with warnings.catch_warnings():
        warnings.simplefilter("error", CampaignWarning)
        check_campaign(fine)


def test_an_estimator_factor_without_an_encoder():
    """A velocity_estimator factor when the encoder is not varied, or only 'ideal': one
    sentence; with some encoder level, none."""
    base = {"runs": 1, "robots": [str(ARM_URDF)], "controllers": ["sfc"],
            "run": {"duration": 0.5}}
    sentence = "vary.velocity_estimator is a no-op: no sample has an encoder (vary.encoder)"
    for vary in ({"velocity_estimator": ["kalman", "difference"]},
                 {"velocity_estimator": "difference", "encoder": "ideal"}):
        assert meaningless_keys(parse_campaign({**base, "vary": vary})) == [sentence]
    spec = parse_campaign({**base, "vary": {"velocity_estimator": "difference",
                                            "encoder": ["ideal", 4096]}})
    assert meaningless_keys(spec) == []
