"""The shipped campaigns: each reads, passes the checks and runs (shortened) by --example."""

from __future__ import annotations

import pytest

from sfc_pin.app.commands.campaign import example_names, example_path
from sfc_pin.campaign.row import JUDGED
from sfc_pin.campaign.run import check_campaign
from sfc_pin.campaign.spec import load_campaign
from sfc_pin.campaign.store import read_rows
from tests.test_campaign_support import campaign, toml_text

#: Processes, signals, sweeps: the slow tier.
pytestmark = pytest.mark.slow


def test_examples_are_shipped():
    """The arm-payload example, one for a 7-joint arm and the hold-any-robot one (its design
    sized for 3 kg, the adaptive laws among its controllers) are package data."""
    assert example_names() == ["arm-payload", "hold-any-robot", "panda-robustness",
                             "real-conditions"]
    arms = {name: load_campaign(example_path(name)) for name in example_names()}
    assert [r.name for r in arms["arm-payload"].robots] == ["cicese_arm2"]
    assert [r.name for r in arms["panda-robustness"].robots] == ["panda"]
    assert arms["arm-payload"].factor("payload").levels == (0.0, 0.5, 1.0)
    hold = arms["hold-any-robot"]
    assert all(r.run["design_payload"] == 3.0 for r in hold.robots)
    assert "sfc-adaptive" in hold.controllers


@pytest.mark.parametrize("name", ["arm-payload", "hold-any-robot", "panda-robustness"])
def test_examples_pass_the_registry_checks(name):
    """Every controller, plant and robot an example names is known."""
    check_campaign(load_campaign(example_path(name)))


@pytest.mark.parametrize("name", ["arm-payload", "hold-any-robot", "panda-robustness"])
def test_examples_run_shortened(name, tmp_path):
    """Each example, cut to 1 sample of 0.5 s, runs through the command and every run
    reaches its end and is judged (too short to close the arm's 90 deg start: its verdicts
    may be lost)."""
    spec = load_campaign(example_path(name))
    text = example_path(name).read_text()
    run = {k: v for k, v in spec.robots[0].run.items()  # every robot's run in these three
           if k not in ("robot", "imperfections") and v is not None}
    document = {"name": spec.name, "seed": spec.seed, "runs": 1,
                "robots": [r.name for r in spec.robots],
                "controllers": list(spec.controllers),
                "run": {**run, "duration": 0.5, "transient": 0.25},
                "vary": {f.name: list(f.levels) if f.kind == "levels" else [f.low, f.high]
                         for f in spec.factors}}
    assert "[vary]" in text
    path = tmp_path / "short.toml"
    path.write_text(toml_text(document))
    assert campaign(str(path), "--out", str(tmp_path / "out"), "--jobs", "1", "--quiet",
                    "--no-plots") == 0
    rows = read_rows(tmp_path / "out" / "runs.csv")
    assert len(rows) == len(document["controllers"]) * len(document["robots"])
    assert all(r.status in JUDGED for r in rows), [r.message for r in rows]
