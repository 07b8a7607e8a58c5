"""The campaign file: what it accepts, and every kind of bad file refused before any run."""

from __future__ import annotations

import pytest

from sfc_pin.campaign.run import check_campaign
from sfc_pin.campaign.spec import load_campaign, parse_campaign
from sfc_pin.errors import CampaignError, SettingsError, TrajectoryError, UnknownNameError
from tests.test_campaign_support import TINY, campaign, write_campaign


def test_tiny_campaign_reads_into_validated_fields(tmp_path):
    """Ranges, levels, defaults and the robot table form come out as written."""
    spec = parse_campaign({**TINY, "robots": {"cicese_arm2": {}, "panda": {
        "lock": ["panda_finger_joint1", "panda_finger_joint2"]}}}, base=tmp_path)
    assert [r.name for r in spec.robots] == ["cicese_arm2", "panda"]
    assert spec.robots[1].lock == ("panda_finger_joint1", "panda_finger_joint2")
    payload = spec.factor("payload")
    assert payload is not None and (payload.kind, payload.low, payload.high) == ("range", 0, 1)
    encoder = spec.factor("encoder")
    assert encoder is not None and encoder.kind == "levels"
    assert encoder.levels == (4096, 16384, 65536)
    assert spec.factor("delay") is None
    assert spec.plant == "native" and spec.trajectory == "default" and spec.bank == "design"
    assert isinstance(CampaignError("x"), SettingsError)


@pytest.mark.parametrize(("change", "match"), [
    ({"colour": "red"}, r"unknown key\(s\) 'colour'; keys are: name, seed"),
    ({"runs": 0}, r"runs: expected an integer >= 1, got 0"),
    ({"runs": "ten"}, r"runs: expected an integer >= 1, got 'ten'"),
    ({"runs": None}, r"runs: missing"),
    ({"seed": 1.5}, r"seed: expected an integer >= 0"),
    ({"duration": -1.0}, r"duration: expected a finite number > 0 \[s\]"),
    ({"dt": 2.0}, r"dt: expected <= duration"),
    ({"transient": 0.5}, r"transient: expected 0 <= transient < duration"),
    ({"controllers": []}, r"controllers: expected a non-empty list"),
    ({"controllers": ["sfc", "sfc"]}, r"controllers: names repeat"),
    ({"robots": "ur5"}, r"robots: expected a list of names or a table"),
    ({"robots": {"ur5": {"lok": []}}}, r"robots.ur5: unknown key\(s\) 'lok'"),
    ({"trajectory": "nowhere.csv"}, r"trajectory: 'nowhere.csv' is not a file"),
    ({"vary": {"mass": [1, 2]}}, r"vary: unknown factor\(s\) 'mass'; factors are: payload"),
    ({"vary": {"payload": [1.0, 0.5]}}, r"vary.payload: low > high"),
    ({"vary": {"payload": [0.5, 0.5]}}, r"vary.payload: empty range"),
    ({"vary": {"payload": []}}, r"vary.payload: empty list"),
    ({"vary": {"payload": [-1.0, 1.0]}}, r"vary.payload: -1.0 out of range"),
    ({"vary": {"mass_scale": [0.0, 1.0]}}, r"vary.mass_scale: 0.0 out of range"),
    ({"vary": {"payload": ["heavy", "light"]}}, r"vary.payload: expected numbers"),
    ({"vary": {"payload": True}}, r"vary.payload: expected numbers"),
    ({"vary": {"encoder": [1000.5, 2000, 3000]}}, r"vary.encoder: expected integers"),
    ({"vary": {"encoder": {"low": 1000, "high": 4000}}}, r"vary.encoder: expected levels"),
    ({"vary": {"payload": [0.0, 0.0, 1.0]}}, r"vary.payload: levels repeat"),
])
def test_bad_fields_are_refused_naming_the_key(tmp_path, change, match):
    """Each malformed field raises CampaignError whose message names it."""
    document = {k: v for k, v in {**TINY, **change}.items() if v is not None}
    with pytest.raises(CampaignError, match=match):
        parse_campaign(document, base=tmp_path)


@pytest.mark.parametrize(("change", "error", "match"), [
    ({"controllers": ["sfc", "pid"]}, CampaignError,
     r"controllers: unknown controller 'pid'; controllers are: sfc, ctc"),
    ({"plant": "gazebo"}, CampaignError, r"plant: unknown plant 'gazebo'; plants are: native"),
    ({"robots": ["no_such_robot"]}, UnknownNameError, r"unknown robot 'no_such_robot'"),
    ({"robots": ["ur5"], "trajectory": "paper"}, TrajectoryError, r"eq. \(9\), is for 2 joints"),
    ({"robots": ["ur5"], "bank": "paper"}, SettingsError, r"the paper's bank is for 2 joints"),
])
def test_names_the_registries_do_not_know_are_refused(tmp_path, change, error, match):
    """Controllers, plants and robots are checked against the registries and the loader."""
    spec = parse_campaign({**TINY, **change}, base=tmp_path)
    with pytest.raises(error, match=match):
        check_campaign(spec)


def test_a_measurement_delay_changes_the_run_and_nothing_else(tmp_path):
    """`delay` is accepted; a sample measured 2 samples late differs from the same sample
    measured at once (same plant, same start), so the factor reaches the sensor."""
    from sfc_pin.campaign.run import RunKey, run_one

    arm = {**TINY, "robots": ["cicese_arm2"]}
    late = parse_campaign({**arm, "vary": {"delay": 2}}, base=tmp_path)
    ideal = parse_campaign(arm, base=tmp_path)
    check_campaign(late)
    key = RunKey(late.robots[0].name, late.controllers[0], 0)
    a, b = run_one(late, key), run_one(ideal, key)
    assert a.status == b.status == "ok", (a.message, b.message)
    assert a.delay == 2 and b.delay in (0, None)
    assert a.rms_error != b.rms_error


def test_relative_paths_resolve_against_the_campaign_file(tmp_path):
    """A trajectory CSV named relative to the campaign file is found from any folder."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "motion.csv").write_text("t,shoulder,elbow\n0,0,0\n1,0.1,0.1\n")
    path = write_campaign(tmp_path / "sub", trajectory="motion.csv")
    spec = load_campaign(path)
    assert spec.trajectory == str((tmp_path / "sub" / "motion.csv").resolve())


@pytest.mark.parametrize(("change", "message"), [
    ({"vary": {"payload": [1.0, 0.0]}}, "error: vary.payload: low > high in [1.0, 0.0]"),
    ({"controllers": ["sfc", "pid"]}, "error: controllers: unknown controller 'pid'"),
])
def test_command_line_gives_one_line_and_status_2_before_running(tmp_path, capsys, change,
                                                                   message):
    """A bad file: exit status 2, a single `error: ...` line, no output folder created."""
    path = write_campaign(tmp_path, **change)
    out = tmp_path / "out"
    assert campaign(str(path), "--out", str(out), "--quiet") == 2
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1
    assert not out.exists()


def test_command_line_refuses_missing_file_and_unknown_example(tmp_path, capsys):
    """A missing campaign file and an unknown --example are one-line errors with status 2."""
    assert campaign(str(tmp_path / "none.toml")) == 2
    assert "error: campaign file not found" in capsys.readouterr().err
    assert campaign("--example", "nope") == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --example: unknown example 'nope'; examples are: arm-payload")


def test_scheduler_needs_the_dask_engine(tmp_path, capsys):
    """--scheduler with --engine process is refused before anything runs."""
    path = write_campaign(tmp_path)
    assert campaign(str(path), "--engine", "process", "--scheduler", "tcp://127.0.0.1:1") == 2
    assert "error: --scheduler: only with --engine dask" in capsys.readouterr().err


def test_ctc_gains_from_the_file_reach_the_law(tmp_path):
    """ctc_kp / ctc_kv set the computed-torque gains (one per joint or one for all); other
    laws keep theirs; a non-positive gain is refused before anything runs."""
    from sfc_pin.campaign.run import RunKey, run_one

    arm = {**TINY, "robots": ["cicese_arm2"], "controllers": ["ctc"]}
    spec = parse_campaign({**arm, "ctc_kp": [33.0, 33.6],
                           "ctc_kv": 11.5}, base=tmp_path)
    assert spec.gains("ctc") == ((33.0, 33.6), (11.5,)) and spec.gains("sfc") == ((), ())
    check_campaign(spec)
    default = parse_campaign(arm, base=tmp_path)
    key = RunKey(spec.robots[0].name, "ctc", 0)
    assert run_one(spec, key).rms_error != run_one(default, key).rms_error
    with pytest.raises(CampaignError, match="ctc_kp: expected finite numbers > 0"):
        parse_campaign({**TINY, "ctc_kp": [33.0, -1.0]}, base=tmp_path)


def test_compensate_friction_reaches_every_run(tmp_path):
    """``compensate_friction = true`` is carried to each run's spec (and its law is then
    the friction-compensated one); off by default; a value that is not true or false is
    refused naming the key."""
    from sfc_pin.campaign.run import base_spec
    from sfc_pin.control.friction_compensation import FrictionCompensated
    from sfc_pin.runs.execute import build
    from sfc_pin.runs.prepare import prepare

    spec = parse_campaign({**TINY, "compensate_friction": True}, base=tmp_path)
    run = base_spec(spec, spec.robots[0])
    assert run.compensate_friction
    assert isinstance(build(run, prepare(run)).controller, FrictionCompensated)
    plain = parse_campaign(TINY, base=tmp_path)
    assert not base_spec(plain, plain.robots[0]).compensate_friction
    with pytest.raises(CampaignError, match=r"compensate_friction: expected true or false"):
        parse_campaign({**TINY, "compensate_friction": "yes"}, base=tmp_path)
