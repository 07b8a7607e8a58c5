"""The campaign file: what it accepts, and every kind of bad file refused before any run."""

from __future__ import annotations

import re

import pytest

from sfc_pin.campaign.run import check_campaign
from sfc_pin.campaign.spec import load_campaign, parse_campaign
from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.runs.spec import RunSpec
from tests.conftest import ROOT
from tests.test_campaign_support import TINY, campaign, tiny, toml_text, write_campaign


def test_tiny_campaign_reads_into_validated_fields(tmp_path):
    """Ranges, levels, defaults and the robot table form come out as written."""
    spec = parse_campaign({**TINY, "robots": {"cicese_arm2": {}, "panda": {
        "lock": ["panda_finger_joint1", "panda_finger_joint2"]}}}, base=tmp_path)
    assert [r.name for r in spec.robots] == ["cicese_arm2", "panda"]
    assert spec.robots[1].spec("sfc").robot.lock == ("panda_finger_joint1", "panda_finger_joint2")
    payload = spec.factor("payload")
    assert payload is not None and (payload.kind, payload.low, payload.high) == ("range", 0, 1)
    encoder = spec.factor("encoder")
    assert encoder is not None and encoder.kind == "levels"
    assert encoder.levels == (4096, 16384, 65536)
    assert spec.factor("delay") is None
    run = spec.robots[0].spec("sfc")
    assert (run.plant, run.trajectory, run.bank, run.duration) == ("native", "default",
                                                                    "design", 0.5)
    assert isinstance(SettingsError("x"), SettingsError)


@pytest.mark.parametrize(("change", "match"), [
    ({"colour": "red"}, r"unknown key\(s\) 'colour'; keys are: name, seed"),
    ({"runs": 0}, r"runs: expected an integer >= 1, got 0"),
    ({"runs": "ten"}, r"runs: expected an integer >= 1, got 'ten'"),
    ({"runs": None}, r"runs: missing"),
    ({"seed": 1.5}, r"seed: expected an integer >= 0"),
    ({"duration": -1.0}, r"run.duration: expected a positive number of seconds"),
    ({"dt": 2.0}, r"run.dt: expected 0 < dt <= duration"),
    ({"transient": 0.5}, r"run.transient: expected 0 <= transient < duration"),
    ({"plant": "gazebo"}, r"run.plant: unknown plant 'gazebo'; plants are: native"),
    ({"controllers": []}, r"controllers: expected a non-empty list"),
    ({"controllers": ["sfc", "sfc"]}, r"controllers: names repeat"),
    ({"controllers": ["sfc", "pid"]}, r"controllers: unknown controller 'pid'; controllers "
                                      r"are: sfc, ctc"),
    ({"robots": "ur5"}, r"robots: expected a list of names or a table"),
    ({"robots": {"ur5": {"lok": []}}}, r"robots.ur5: unknown key\(s\) 'lok'"),
    ({"trajectory": "nowhere.csv"}, r"run.trajectory: 'nowhere.csv' is not a file"),
    ({"vary": {"mass": [1, 2]}}, r"vary: unknown factor\(s\) 'mass'; factors are: payload"),
    ({"vary": {"payload": [1.0, 0.5]}}, r"vary.payload: low > high"),
    ({"vary": {"payload": [0.5, 0.5]}}, r"vary.payload: empty range"),
    ({"vary": {"payload": []}}, r"vary.payload: empty list"),
    ({"vary": {"payload": [-1.0, 1.0]}}, r"vary.payload: .*payload mass \[kg\]: expected"),
    ({"vary": {"mass_scale": [0.0, 1.0]}}, r"vary.mass_scale: .*mass scale: expected"),
    ({"vary": {"payload": ["heavy", "light"]}}, r"vary.payload: .*expected"),
    ({"vary": {"payload": True}}, r"vary.payload: .*expected"),
    ({"vary": {"encoder": [1000.5, 2000, 3000]}}, r"vary.encoder: 1000.5 is not a level"),
    ({"vary": {"encoder": {"low": 1000, "high": 4000}}}, r"vary.encoder: expected levels"),
    ({"vary": {"payload": [0.0, 0.0, 1.0]}}, r"vary.payload: levels repeat"),
    ({"vary": {"tolerance": [0.1, -0.1, 0.3]}}, r"vary.tolerance: tolerance: expected"),
    ({"vary": {"substeps": {"low": 1, "high": 3}}}, r"vary.substeps: expected levels"),
    ({"vary": {"bank": ["design", "paper"]}}, r"vary.bank: not a factor \(the robot is "
                                              r"prepared with it"),
    ({"vary": {"kp": [1.0, 2.0, 3.0]}}, r"vary.kp: not a factor \(a value per joint"),
    ({"vary": {"imperfections": {"seed": [1, 2, 3]}}},
     r"vary.imperfections.seed: not a factor \(each sample's own"),
    ({"vary": {"imperfections": {"payload": [0.0, 1.0]}}},
     r"vary.imperfections.payload: a named factor; vary it as vary.payload"),
    ({"vary": {"imperfections": {"jiter": [0.0, 1e-4]}}},
     r"vary: unknown factor\(s\) 'imperfections.jiter'"),
    ({"vary": {"jitter": [0.0, 0.002]}}, r"vary.jitter: jitter \[s\]: expected below the "
                                         r"sample period"),
    ({"run": {"duration": 0.5, "robot": "ur5"}}, r"run.robot: the robots come from robots"),
    ({"run": {"duration": 0.5, "colour": "red"}}, r"run.colour: unknown key; keys are: model"),
    ({"run": {"imperfections": {"jiter": 1e-4}}}, r"run.imperfections.jiter: unknown field"),
    ({"run": {"imperfections": {"payload": -1}}}, r"run.imperfections.payload: payload mass"),
    ({"run": {"kp": [30.0]}, "controllers": ["sfc"]}, r"run.kp, run.kv: the gains of the ctc "
                                                       r"law, and no controller is ctc"),
    ({"robots": {"ur5": {"imperfections": {"drop_rate": 1.0}}}},
     r"robots.ur5.imperfections.drop_rate: "),
    ({"robots": {"ur5": {"kv": [10.0] * 6}}, "controllers": ["sfc"]},
     r"robots.ur5.kp, robots.ur5.kv: the gains of the ctc law, and no controller is ctc"),
])
def test_bad_fields_are_refused_naming_the_key(tmp_path, change, match):
    """Each malformed field raises SettingsError whose message names it."""
    with pytest.raises(SettingsError, match=match):
        parse_campaign(tiny(**change), base=tmp_path)


@pytest.mark.parametrize(("change", "error", "match"), [
    ({"robots": ["no_such_robot"]}, UnknownNameError, r"unknown robot 'no_such_robot'"),
    ({"robots": ["ur5"], "trajectory": "paper"}, SettingsError, r"eq. \(9\), is for 2 joints"),
    ({"robots": ["ur5"], "bank": "paper"}, SettingsError, r"the paper's bank is for 2 joints"),
])
def test_names_the_registries_do_not_know_are_refused(tmp_path, change, error, match):
    """Robots, trajectories and banks are checked by the loader and the preparation."""
    spec = parse_campaign(tiny(**change), base=tmp_path)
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
    path = write_campaign(tmp_path / "sub", trajectory="motion.csv", model="arm.urdf",
                          robots=["cicese_arm2"])
    (tmp_path / "sub" / "arm.urdf").write_text((ROOT / "urdf" / "cicese_arm2.urdf").read_text())
    spec = load_campaign(path)
    run = spec.robots[0].spec("sfc")
    assert run.trajectory == str((tmp_path / "sub" / "motion.csv").resolve())
    assert run.model == str((tmp_path / "sub" / "arm.urdf").resolve())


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

    arm = {"robots": ["cicese_arm2"], "controllers": ["ctc", "sfc"]}
    spec = parse_campaign(tiny(**arm, kp=[33.0, 33.6], kv=11.5), base=tmp_path)
    entry = spec.robots[0]
    assert (entry.spec("ctc").kp, entry.spec("ctc").kv) == ((33.0, 33.6), (11.5,))
    assert (entry.spec("sfc").kp, entry.spec("sfc").kv) == ((), ())
    check_campaign(spec)
    default = parse_campaign(tiny(**arm), base=tmp_path)
    key = RunKey(spec.robots[0].name, "ctc", 0)
    assert run_one(spec, key).rms_error != run_one(default, key).rms_error
    with pytest.raises(SettingsError, match=r"run\.kp: expected finite numbers > 0"):
        parse_campaign(tiny(kp=[33.0, -1.0]), base=tmp_path)


def test_compensate_friction_reaches_every_run(tmp_path):
    """``compensate_friction = true`` is carried to each run's spec (and its law is then
    the friction-compensated one); off by default; a value that is not true or false is
    refused naming the key."""
    from sfc_pin.campaign.run import base_spec
    from sfc_pin.control.friction_compensation import FrictionCompensated
    from sfc_pin.runs.execute import build
    from sfc_pin.runs.prepare import prepare

    spec = parse_campaign(tiny(compensate_friction=True), base=tmp_path)
    run = base_spec(spec, spec.robots[0])
    assert run.compensate_friction
    assert isinstance(build(run, prepare(run)).controller, FrictionCompensated)
    plain = parse_campaign(TINY, base=tmp_path)
    assert not base_spec(plain, plain.robots[0]).compensate_friction
    with pytest.raises(SettingsError, match=r"run.compensate_friction: expected true or "
                                            r"false"):
        parse_campaign(tiny(compensate_friction="yes"), base=tmp_path)


# --- the [run] table: a RunSpec, the robots' own keys, varied fields -----------------------

def _runs(spec):
    """The RunSpec of every planned row of ``spec``."""
    from sfc_pin.campaign.run import key_run, plan

    return [key_run(spec, key) for key in plan(spec)]


def test_a_run_key_reaches_every_row_and_a_robot_key_beats_it(tmp_path):
    """Keys of [run] the former file could not give (limits, an imperfection, estimate_com)
    are in every row's RunSpec; a robot's own key overrides [run] for that robot only."""
    spec = parse_campaign(tiny(
        controllers=["sfc-adaptive", "ctc-adaptive"], limits=False, estimate_com=True,
        imperfections={"extra_friction": [0.5, 0.1], "payload": 1.0},
        robots={"cicese_arm2": {}, "ur5": {"imperfections": {"payload": 5.0,
                                                             "payload_frame": "tool0"},
                                           "tolerance": 0.2}},
        vary={"mass_scale": [0.9, 1.1]}), base=tmp_path)
    runs = _runs(spec)
    assert len(runs) == 8
    for run in runs:
        assert not run.limits and run.estimate_com
        assert run.imperfections.extra_friction == (0.5, 0.1)
        assert 0.9 <= run.imperfections.mass_scale <= 1.1
    arm = [r for r in runs if r.robot.source == "cicese_arm2"]
    ur5 = [r for r in runs if r.robot.source == "ur5"]
    assert {(r.imperfections.payload, r.imperfections.payload_frame, r.tolerance)
            for r in arm} == {(1.0, None, RunSpec.__dataclass_fields__["tolerance"].default)}
    assert {(r.imperfections.payload, r.imperfections.payload_frame, r.tolerance)
            for r in ur5} == {(5.0, "tool0", 0.2)}


def test_a_varied_run_field_gives_the_rows_its_levels(tmp_path):
    """A field of the run under [vary] (levels, or a range for a real number; dotted for an
    imperfection) sets each row's RunSpec and its own result column, read back as written."""
    from sfc_pin.campaign.row import CampaignRow, columns
    from sfc_pin.campaign.run import planned_factors

    spec = load_campaign(write_campaign(
        tmp_path, robots=["cicese_arm2"], runs=12, vary={
            "tolerance": [0.05, 0.1, 0.2], "limits": [True, False],
            "imperfections.payload_radius": {"low": 0.0, "high": 0.1}}))
    assert spec.varied_fields == ("tolerance", "limits", "imperfections.payload_radius")
    runs = _runs(spec)
    assert {r.tolerance for r in runs} == {0.05, 0.1, 0.2}
    assert {r.limits for r in runs} == {True, False}
    radii = {r.imperfections.payload_radius for r in runs}
    assert len(radii) == 12 and all(0.0 <= x <= 0.1 for x in radii)
    names = columns(spec.varied_fields)
    assert names.index("velocity_estimator") + 1 == names.index("tolerance")
    factors = planned_factors(spec, "cicese_arm2", 0)
    row = CampaignRow(run_id="cicese_arm2/sfc/000000", robot="cicese_arm2",
                      controller="sfc", sample=0, status="ok").with_factors(factors)
    cells = row.to_csv(names)
    assert cells["limits"] in ("true", "false") and list(cells) == list(names)
    assert CampaignRow.from_csv(cells) == row
    assert row.factor("tolerance") == dict(factors.varied)["tolerance"]


@pytest.mark.parametrize(("document", "line"), [
    ({"duration": 4.0}, "duration: now a key of [run] (run.duration)"),
    ({"ctc_kp": [33.0]}, "ctc_kp: now a key of [run] (run.kp)"),
    ({"jitter": 3e-4}, "jitter: now a key of [run] (run.imperfections.jitter)"),
    ({"robots": {"ur5": {"payload": 5.0}}},
     "robots.ur5.payload: now robots.ur5.imperfections.payload"),
])
def test_the_former_flat_keys_are_refused_saying_where_they_go(tmp_path, capsys, document,
                                                               line):
    """A key of the former form (top level, or a robot table's short imperfection) is one
    line naming the key and its place now, status 2 on the command line."""
    with pytest.raises(SettingsError, match=re.escape(line)) as caught:
        parse_campaign({**TINY, **document}, base=tmp_path)
    assert str(caught.value) == line
    path = tmp_path / "old.toml"
    path.write_text(toml_text({**TINY, **document}))
    assert campaign(str(path), "--out", str(tmp_path / "out"), "--quiet") == 2
    assert capsys.readouterr().err == f"error: {line}\n"


def test_a_run_table_from_a_track_record_is_the_rerun_run(tmp_path):
    """[run] holding what `track --json` records under `run` (robot and controller left to
    robots and controllers) gives the RunSpec `track --rerun` reads from that record."""
    import json

    from sfc_pin.app.commands.track import _rerun_spec
    from tests.conftest import sfc_pin_cli

    record = tmp_path / "run.json"
    proc = sfc_pin_cli("track", "cicese_arm2", "--controller", "ctc", "--kp", "400",
                       "--payload", "0.5", "--initial-error", "0.05", "--duration", "0.3",
                       "--quiet", "--json", str(record))
    assert proc.returncode == 0, proc.stderr
    run = json.loads(record.read_text())["run"]
    robot, controller = run.pop("robot"), run.pop("controller")

    def present(table):  # TOML has no null: a field left out is the same default
        return {k: present(v) if isinstance(v, dict) else v for k, v in table.items()
                if v is not None}

    path = tmp_path / "from-record.toml"
    path.write_text(toml_text({"runs": 1, "robots": {robot["source"]: {
        "fixed_base": robot["fixed_base"]}}, "controllers": [controller],
        "run": present(run)}))
    entry = load_campaign(path).robots[0]
    assert entry.spec(controller) == _rerun_spec(str(record), False)
    assert entry.spec(controller).imperfections.payload == 0.5


def test_a_varied_run_field_is_a_column_of_runs_csv_and_resumes(tmp_path):
    """A varied field of the run gets its runs.csv column after the named factors', holding
    each row's level; the summary groups by it; --resume reads the rows back against the
    plan."""
    import json

    from sfc_pin.campaign.store import read_rows

    path = write_campaign(tmp_path, robots=["cicese_arm2"], controllers=["sfc"], runs=3,
                          duration=0.2, transient=0.1,
                          vary={"tolerance": {"levels": [0.05, 0.5]}, "limits": False})
    out = tmp_path / "out"
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet",
                    "--no-plots") == 0
    header = (out / "runs.csv").read_text().splitlines()[0].split(",")
    at = header.index("velocity_estimator")
    assert header[at + 1:at + 4] == ["tolerance", "limits", "status"]
    rows = read_rows(out / "runs.csv")
    assert {r.factor("tolerance") for r in rows} <= {0.05, 0.5}
    assert {r.factor("limits") for r in rows} == {False}
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["by_level"]["tolerance"]["cicese_arm2"]["sfc"]) == {"0.05", "0.5"}
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet", "--no-plots",
                    "--resume") == 0
    assert read_rows(out / "runs.csv") == rows
