"""`run_campaign_folder`: the campaign from Python, against the command's own files."""

from __future__ import annotations

import json

import pytest

from sfc_pin.campaign import CampaignOutcome, load_campaign, run_campaign_folder
from sfc_pin.campaign.store import read_rows
from sfc_pin.errors import SettingsError
from tests.conftest import copy_of
from tests.test_campaign_support import rows_without_wall, write_campaign


@pytest.mark.slow  # the shared finished campaign, figures included
def test_python_run_gives_the_files_of_the_command(finished_campaign, tmp_path):
    """The same campaign from Python (without figures) and from `sfc-pin campaign`: the
    same rows (but wall time) and the same summary; the outcome holds what the files hold,
    the command's folder also its figures, and progress goes from 0 to every run without
    going back."""
    path, cli = finished_campaign
    reports: list[tuple[int, int]] = []
    outcome = run_campaign_folder(load_campaign(path), tmp_path / "py", jobs=1, plots=False,
                                  progress=lambda done, total: reports.append((done, total)))
    assert isinstance(outcome, CampaignOutcome)
    py = tmp_path / "py"
    assert rows_without_wall(py / "runs.csv") == rows_without_wall(cli / "runs.csv")
    summary = json.loads((py / "summary.json").read_text())
    assert summary == json.loads((cli / "summary.json").read_text())
    assert outcome.summary == summary and outcome.rows == read_rows(py / "runs.csv")
    assert all(p.is_file() and p.parent == py for p in outcome.written)
    assert {p.name for p in outcome.written} == {p.name for p in py.iterdir()} - {
        "campaign.json"} == {"runs.csv", "summary.json"}
    assert outcome.figures_skipped == "not asked for"
    figures = {p.name for p in cli.iterdir()} - {p.name for p in py.iterdir()}
    assert "errors.png" in figures and all(name.endswith(".png") for name in figures)
    assert reports[0] == (0, 8) and reports[-1] == (8, 8)
    assert [d for d, _ in reports] == sorted(d for d, _ in reports)
    assert not outcome.repaired and outcome.resumed_runs == 0


@pytest.mark.slow
def test_resuming_a_complete_folder_runs_nothing(finished_campaign, tmp_path):
    """resume=True on a finished campaign keeps every row as written and runs none again."""
    path, finished = finished_campaign
    spec = load_campaign(path)
    out = copy_of(finished, tmp_path / "o")
    before = (out / "runs.csv").read_bytes()
    reports: list[tuple[int, int]] = []
    outcome = run_campaign_folder(spec, out, jobs=1, resume=True, plots=False,
                                  progress=lambda done, total: reports.append((done, total)))
    assert (out / "runs.csv").read_bytes() == before
    assert outcome.resumed_runs == 8 and reports == [(8, 8)]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"engine": "threads"}, "unknown engine 'threads'"),
    ({"scheduler": "tcp://127.0.0.1:1"}, "only with --engine dask"),
    ({"jobs": 0}, "expected an integer >= 1"),
])
def test_bad_arguments_raise_before_any_file(tmp_path, kwargs, message):
    """A bad engine, scheduler or job count is a SettingsError, and nothing is written."""
    spec = load_campaign(write_campaign(tmp_path))
    with pytest.raises(SettingsError, match=message):
        run_campaign_folder(spec, tmp_path / "o", **kwargs)
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_a_used_folder_needs_resume(tmp_path):
    """A folder that holds files is refused without resume=True, and left as it was."""
    spec = load_campaign(write_campaign(tmp_path))
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "mine.txt").write_text("keep")
    with pytest.raises(SettingsError):
        run_campaign_folder(spec, tmp_path / "o", jobs=1)
    assert [p.name for p in (tmp_path / "o").iterdir()] == ["mine.txt"]
