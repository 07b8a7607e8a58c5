"""The real robot's conditions in a campaign: the ``extra_friction``, ``jitter``,
``drop_rate`` and ``velocity_estimator`` factors and the payload-body, friction and
actuation keys (``[run]`` imperfections and a robot's own) parse, reach each row's RunSpec,
and bad values are refused naming the factor or key."""

from __future__ import annotations

import pytest

from sfc_pin.campaign.design import sample_factors
from sfc_pin.campaign.run import sample_run
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.errors import SettingsError

from .conftest import sfc_pin_cli

DOC = {"runs": 4, "robots": ["cicese_arm2"], "controllers": ["sfc", "ctc"],
       "run": {"duration": 1.0}}


def _run(spec, robot: str, law: str, sample: int, nv: int):
    """The RunSpec of a planned row (``nv``: the robot's joints, so that nothing is
    prepared)."""
    entry = next(e for e in spec.robots if e.name == robot)
    return sample_run(spec, entry, sample_factors(spec, robot, sample, nv), law)


def _spec(imperfections=None, **top):
    """A two-joint campaign with the given top-level keys (``vary`` among them) and
    ``imperfections`` in its [run] table."""
    run = {**DOC["run"], "imperfections": imperfections or {}}
    return parse_campaign({**DOC, **top, "run": run})


def test_factor_levels_parse_to_their_canonical_values():
    """Friction levels 'C,V' or a Coulomb number become (C, V) text; estimator levels are
    kept; jitter and drop rate as ranges or levels are numbers."""
    spec = _spec(vary={"extra_friction": [0, "1,0.5", "3, 2"], "jitter": [0.0, 0.0003],
                       "drop_rate": [0.0, 0.01], "velocity_estimator": ["kalman",
                                                                        "difference"],
                       "encoder": [4096, 1024]})
    assert spec.factor("extra_friction").levels == ("0.0,0.0", "1.0,0.5", "3.0,2.0")
    assert spec.factor("jitter").kind == "range" and spec.factor("jitter").high == 0.0003
    assert spec.factor("drop_rate").kind == "range"
    assert spec.factor("velocity_estimator").levels == ("kalman", "difference")


def test_each_row_runs_the_levels_it_drew():
    """Every planned row's RunSpec carries its sample's friction (N m, N m s/rad), jitter
    [s], drop rate and estimator; the controllers of a sample share them and their
    actuation seed; the drawn values are among the levels or in the range."""
    spec = _spec(vary={"extra_friction": [0, "1,0.5", "3,2"], "jitter": [0.0, 0.0003],
                       "drop_rate": {"levels": [0.0, 0.01]},
                       "velocity_estimator": ["kalman", "difference"],
                       "encoder": [4096, 1024]})
    seen = set()
    for sample in range(spec.runs):
        factors = sample_factors(spec, "cicese_arm2", sample, 2)
        runs = [_run(spec, "cicese_arm2", law, sample, 2) for law in spec.controllers]
        for run in runs:
            imp = run.imperfections
            assert f"{imp.extra_friction[0]!r},{imp.extra_friction[1]!r}" == \
                factors.extra_friction
            assert imp.extra_friction in ((0.0, 0.0), (1.0, 0.5), (3.0, 2.0))
            assert 0.0 <= imp.jitter <= 0.0003 and imp.jitter == factors.jitter
            assert imp.drop_rate in (0.0, 0.01) and imp.drop_rate == factors.drop_rate
            assert imp.velocity_estimator == factors.velocity_estimator
            assert imp.velocity_estimator in ("kalman", "difference")
            assert imp.encoder in (4096, 1024)
        assert runs[0].imperfections == runs[1].imperfections  # paired
        seen.add(runs[0].imperfections.seed)
    assert len(seen) == spec.runs  # each sample misses samples of its own


def test_keys_reach_every_run_and_a_robot_table_overrides_them():
    """[run]'s payload frame, centre of mass [m], radius [m], extra friction, jitter [s]
    and drop rate reach each robot's runs; a robot's table gives its own; a varied factor
    overrides its key."""
    spec = _spec(
        robots={"cicese_arm2": {"imperfections": {"payload_frame": "link2",
                                                  "extra_friction": [2.0, 1.0]}}, "ur5": {}},
        imperfections={"payload_frame": "tool0", "payload_com": [0.0, 0.0, 0.05],
                       "payload_radius": 0.04, "extra_friction": [0.5, 0.0],
                       "jitter": 0.0002, "drop_rate": 0.02},
        vary={"drop_rate": [0.0, 0.05, 0.1]})
    arm = _run(spec, "cicese_arm2", "sfc", 0, 2).imperfections
    ur5 = _run(spec, "ur5", "ctc", 1, 6).imperfections
    assert (arm.payload_frame, arm.extra_friction) == ("link2", (2.0, 1.0))
    assert (ur5.payload_frame, ur5.extra_friction) == ("tool0", (0.5, 0.0))
    for imp in (arm, ur5):
        assert imp.payload_com == (0.0, 0.0, 0.05) and imp.payload_radius == 0.04
        assert imp.jitter == 0.0002 and imp.drop_rate in (0.0, 0.05, 0.1)
    assert spec.robots[1].imperfections.drop_rate == 0.02  # the key, before the factor


def test_a_factor_not_varied_records_the_key_in_its_row():
    """Without the factors, a row holds the robot's extra friction, jitter and drop rate,
    and ``ideal`` for the estimator of a run without an encoder (``observer`` with one)."""
    spec = _spec({"extra_friction": [1.0, 0.25], "jitter": 0.0001},
                 vary={"encoder": ["ideal", 4096]})
    for sample in range(spec.runs):
        factors = sample_factors(spec, "cicese_arm2", sample, 2)
        assert (factors.extra_friction, factors.jitter, factors.drop_rate) == \
            ("1.0,0.25", 0.0001, 0.0)
        assert factors.velocity_estimator == (None if factors.encoder is None else "observer")


@pytest.mark.parametrize(("top", "where"), [
    ({"vary": {"extra_friction": ["1,x", "2"]}}, r"^vary\.extra_friction: expected 'C,V'"),
    ({"vary": {"extra_friction": [0, "-1,0"]}}, r"^vary\.extra_friction: extra friction "),
    ({"vary": {"extra_friction": ["1,2,3"]}}, r"^vary\.extra_friction: "),
    ({"vary": {"jitter": [0.0, 0.002]}}, r"^vary\.jitter: jitter \[s\]: expected below the "
                                          r"sample period"),
    ({"vary": {"jitter": [-0.1, 0.0]}}, r"^vary\.jitter: jitter \[s\]: expected"),
    ({"vary": {"drop_rate": [0.0, 1.0]}}, r"^vary\.drop_rate: drop rate: expected"),
    ({"vary": {"drop_rate": ["a", "b"]}}, r"^vary\.drop_rate: drop rate: expected"),
    ({"vary": {"velocity_estimator": ["kalman", "euler"]}},
     r"^vary\.velocity_estimator: 'euler' is not a level: expected .*'kalman', "
     r"'observer' or 'difference'"),
    ({"imperfections": {"extra_friction": "x"}}, r"^run\.imperfections\.extra_friction: "),
    ({"imperfections": {"jitter": 0.001}},
     r"^run\.imperfections\.jitter: jitter \[s\]: expected below"),
    ({"imperfections": {"drop_rate": 2}}, r"^run\.imperfections\.drop_rate: drop rate"),
    ({"imperfections": {"payload_com": [0, 0]}},
     r"^run\.imperfections\.payload_com: payload centre of mass"),
    ({"imperfections": {"payload_radius": -1}},
     r"^run\.imperfections\.payload_radius: payload radius"),
    ({"imperfections": {"payload_frame": 3}},
     r"^run\.imperfections\.payload_frame: payload frame: expected a frame name"),
    ({"robots": {"cicese_arm2": {"imperfections": {"jitter": "soon"}}}},
     r"^robots\.cicese_arm2\.imperfections\.jitter: "),
])
def test_bad_values_are_refused_naming_the_factor_or_key(top, where):
    """A bad level or key value is one SettingsError whose message starts with its name."""
    with pytest.raises(SettingsError, match=where):
        _spec(**top)


def test_the_command_line_refuses_a_bad_level_in_one_line(tmp_path):
    """``sfc-pin campaign`` with a bad friction level: one ``error:`` line naming
    vary.extra_friction, exit status 2, no folder made."""
    path = tmp_path / "bad.toml"
    path.write_text('runs = 1\nrobots = ["cicese_arm2"]\ncontrollers = ["sfc"]\n'
                    '[vary]\nextra_friction = ["1,a", "0"]\n')
    proc = sfc_pin_cli("campaign", str(path), "--out", str(tmp_path / "out"))
    assert proc.returncode == 2 and proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: vary.extra_friction: "), lines
    assert not (tmp_path / "out").exists()


def test_the_real_conditions_example_holds_the_stated_campaign():
    """The shipped example: the UR5 with 5 kg at tool0 and the Panda with 3 kg at
    panda_hand_tcp, the four laws, no design_payload (track's default), jitter 0.3 ms, and
    encoder, friction and drop-rate levels as docs/campaigns.md states them."""
    from sfc_pin.app.commands.campaign import example_path
    from sfc_pin.campaign.spec import load_campaign

    spec = load_campaign(example_path("real-conditions"))
    robots = {r.name: r.imperfections for r in spec.robots}
    assert (robots["ur5"].payload, robots["ur5"].payload_frame) == (5.0, "tool0")
    assert (robots["panda"].payload, robots["panda"].payload_frame) == (3.0, "panda_hand_tcp")
    assert all(c.jitter == 0.0003 for c in robots.values())
    assert spec.controllers == ("sfc", "sfc-adaptive", "ctc", "ctc-adaptive")
    assert all(r.run["design_payload"] is None for r in spec.robots)
    assert spec.factor("encoder").levels == (None, 4096, 1024)
    assert spec.factor("extra_friction").levels == ("0.0,0.0", "1.0,0.5", "3.0,2.0")
    assert spec.factor("drop_rate").levels == (0.0, 0.01)


@pytest.mark.slow
def test_the_real_conditions_example_runs_shortened(tmp_path):
    """The example cut to 2 samples of 0.3 s runs through the command: every row is judged
    and holds its robot's payload, the drawn friction, the jitter and the drop rate."""
    from sfc_pin.app.commands.campaign import example_path
    from sfc_pin.campaign.row import JUDGED
    from sfc_pin.campaign.store import read_rows

    text = example_path("real-conditions").read_text()
    text = text.replace("runs = 8 ", "runs = 2 ").replace("duration = 6.0", "duration = 0.3")
    text = text.replace("transient = 3.0", "transient = 0.15")
    path = tmp_path / "short.toml"
    path.write_text(text)
    proc = sfc_pin_cli("campaign", str(path), "--out", str(tmp_path / "out"), "--jobs", "1",
                       "--quiet", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    rows = read_rows(tmp_path / "out" / "runs.csv")
    assert len(rows) == 2 * 2 * 4 and all(r.status in JUDGED for r in rows), rows
    for r in rows:
        assert r.payload == {"ur5": 5.0, "panda": 3.0}[r.robot]
        assert r.extra_friction in ("0.0,0.0", "1.0,0.5", "3.0,2.0")
        assert r.jitter == 0.0003 and r.drop_rate in (0.0, 0.01)
        assert r.velocity_estimator == ("ideal" if r.encoder == "ideal" else "observer")
