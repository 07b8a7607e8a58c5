"""runs.csv: torn last line cut and redone, rows kept byte for byte, folders checked."""

from __future__ import annotations

import pytest

from sfc_pin.campaign.run import COLUMNS
from sfc_pin.campaign.store import open_store, read_rows
from sfc_pin.errors import SettingsError
from tests.conftest import copy_of
from tests.test_campaign_support import campaign, rows_without_wall, write_campaign


@pytest.fixture
def finished(finished_campaign, tmp_path):
    """The finished tiny campaign, copied: (campaign file, output folder)."""
    path, out = finished_campaign
    return path, copy_of(out, tmp_path / "finished")


@pytest.mark.slow  # the shared finished campaign
def test_torn_last_line_is_cut_and_that_run_redone(finished, tmp_path):
    """A file cut in the middle of its last row: resume keeps every complete row byte for
    byte, redoes the torn run once, and ends with the same rows as the full campaign."""
    path, out = finished
    full = (out / "runs.csv").read_bytes()
    torn = tmp_path / "torn"
    torn.mkdir()
    (torn / "campaign.json").write_bytes((out / "campaign.json").read_bytes())
    lines = full.splitlines(keepends=True)
    kept = b"".join(lines[:-2])
    (torn / "runs.csv").write_bytes(kept + lines[-2][: len(lines[-2]) // 2])
    assert campaign(str(path), "--out", str(torn), "--resume", "--jobs", "1", "--quiet",
                    "--no-plots") == 0
    again = (torn / "runs.csv").read_bytes()
    assert again.startswith(kept)
    assert rows_without_wall(torn / "runs.csv") == rows_without_wall(out / "runs.csv")
    ids = [r.run_id for r in read_rows(torn / "runs.csv")]
    assert len(ids) == len(set(ids)) == 8


@pytest.mark.slow
def test_resume_of_a_complete_campaign_changes_nothing(finished, tmp_path):
    """Nothing is pending: the file stays byte for byte, the summary is written again."""
    path, out = finished
    before = (out / "runs.csv").read_bytes()
    (out / "summary.json").unlink()
    assert campaign(str(path), "--out", str(out), "--resume", "--quiet", "--no-plots") == 0
    assert (out / "runs.csv").read_bytes() == before
    assert (out / "summary.json").exists()


@pytest.mark.slow
def test_non_empty_folder_is_refused_without_resume(finished, capsys):
    """Running into a folder that holds results, without --resume, is a one-line error."""
    path, out = finished
    before = (out / "runs.csv").read_bytes()
    assert campaign(str(path), "--out", str(out), "--quiet") == 2
    assert "is not empty; give --resume" in capsys.readouterr().err
    assert (out / "runs.csv").read_bytes() == before


@pytest.mark.slow
def test_resume_with_another_campaign_is_refused(finished, tmp_path, capsys):
    """The folder records its campaign: another seed cannot resume into it."""
    _, out = finished
    other = write_campaign(tmp_path, seed=99)
    assert campaign(str(other), "--out", str(out), "--resume", "--quiet") == 2
    assert "holds another campaign" in capsys.readouterr().err


def test_a_corrupt_complete_line_is_refused(tmp_path):
    """A complete line that is not a row of the campaign stops the resume (no silent loss)."""
    header = ",".join(COLUMNS) + "\n"
    (tmp_path / "runs.csv").write_text(header + "garbage,1,2\n")
    (tmp_path / "campaign.json").write_text('{\n  "a": 1\n}\n')
    with pytest.raises(SettingsError, match=r"line 2 is not a row of this campaign"):
        open_store(tmp_path, {"a": 1}, {"x/sfc/000000"}, resume=True)
    (tmp_path / "runs.csv").write_text("run_id,other\n")
    with pytest.raises(SettingsError, match=r"has another header"):
        open_store(tmp_path, {"a": 1}, set(), resume=True)


def test_torn_header_is_rewritten(tmp_path):
    """Killed while writing the header: the resumed file starts with the whole header."""
    (tmp_path / "runs.csv").write_text("run_id,rob")
    (tmp_path / "campaign.json").write_text('{\n  "a": 1\n}\n')
    store = open_store(tmp_path, {"a": 1}, set(), resume=True)
    assert store.repaired and store.done == set()
    assert (tmp_path / "runs.csv").read_text() == ",".join(COLUMNS) + "\n"
