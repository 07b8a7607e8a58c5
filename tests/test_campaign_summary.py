"""summary.json from rows: counts, statistics and paired comparisons worked out by hand;
the figures are PNG files, one per varied factor."""

from __future__ import annotations

import json

import pytest

from sfc_pin.campaign.row import CampaignRow
from sfc_pin.campaign.spec import parse_campaign
from sfc_pin.campaign.summary import format_table, summarize, write_figures
from tests.test_campaign_support import TINY, campaign, write_campaign

SPEC = parse_campaign({**TINY, "robots": ["cicese_arm2"], "runs": 3,
                       "vary": {"payload": [0.0, 0.5, 1.0], "mass_scale": [0.9, 1.1]}})


def _row(controller: str, sample: int, payload: float, rel: float | None, status: str = "ok",
         saturated: float = 0.0) -> CampaignRow:
    metrics = {} if rel is None else {
        "rms_error_rel": rel, "rms_error": 10 * rel, "error_unit": "rad",
        "peak_torque_ratio": 0.5, "saturated_fraction": saturated}
    return CampaignRow(run_id=f"cicese_arm2/{controller}/{sample:06d}", robot="cicese_arm2",
                       controller=controller, sample=sample, payload=payload, mass_scale=1.0,
                       status=status, **metrics)


ROWS = [_row("sfc", 0, 0.0, 0.01), _row("sfc", 1, 0.5, 0.02),
        _row("sfc", 2, 1.0, None, status="diverged"),
        _row("ctc", 0, 0.0, 0.03), _row("ctc", 1, 0.5, 0.01, saturated=0.1),
        _row("ctc", 2, 1.0, 0.05, saturated=0.2)]


def test_counts_and_statistics_per_controller():
    """ok / diverged counts, median and 95th percentile of the relative error, saturated
    runs, from the rows above (values worked out by hand)."""
    s = summarize(SPEC, ROWS)["robots"]["cicese_arm2"]
    assert (s["sfc"]["runs"], s["sfc"]["ok"], s["sfc"]["diverged"], s["sfc"]["failed"]) == \
        (3, 2, 1, 0)
    assert s["sfc"]["median_rms_error_rel"] == pytest.approx(0.015)
    assert s["ctc"]["median_rms_error_rel"] == pytest.approx(0.03)
    assert s["ctc"]["p95_rms_error_rel"] == pytest.approx(0.03 + 0.9 * 0.02)
    assert (s["sfc"]["saturated_runs"], s["ctc"]["saturated_runs"]) == (0, 2)
    assert s["ctc"]["median_peak_torque_ratio"] == 0.5


def test_paired_comparison_uses_samples_where_both_ran():
    """Sample 2 diverged under the SFC, so 2 pairs: the SFC wins sample 0 by 0.02 and loses
    sample 1 by 0.01; the median paired difference is their mean."""
    (pair,) = summarize(SPEC, ROWS)["paired"]["cicese_arm2"]
    assert (pair["a"], pair["b"], pair["pairs"]) == ("sfc", "ctc", 2)
    assert (pair["a_wins"], pair["b_wins"], pair["ties"]) == (1, 1, 0)
    assert pair["median_difference"] == pytest.approx((-0.02 + 0.01) / 2)


def test_by_level_splits_the_levels_factor_only():
    """Payload (levels) gets a table per level; mass_scale (a range) none."""
    by = summarize(SPEC, ROWS)["by_level"]
    assert list(by) == ["payload"]
    ctc = by["payload"]["cicese_arm2"]["ctc"]
    assert list(ctc) == ["0.0", "0.5", "1.0"]
    assert ctc["1.0"]["median_rms_error"] == pytest.approx(0.5)
    assert by["payload"]["cicese_arm2"]["sfc"]["1.0"]["ok"] == 0
    text = format_table(summarize(SPEC, ROWS))
    assert "median RMS error by payload: 0.0 | 0.5 | 1.0" in text


@pytest.mark.slow  # six figures
def test_figures_one_box_plot_and_one_per_varied_factor(tmp_path):
    """errors.png and error_vs_<factor>.png for each varied factor, as PNG files."""
    written = write_figures(SPEC, ROWS, tmp_path)
    assert [p.name for p in written] == ["errors.png", "error_vs_payload.png",
                                         "error_vs_mass_scale.png"]
    for p in written:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_command_writes_summary_matching_its_rows(tmp_path, capsys):
    """The command's summary.json counts every planned run exactly once."""
    path = write_campaign(tmp_path)
    out = tmp_path / "out"
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--no-plots") == 0
    assert not list(out.glob("*.png"))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"] == summary["planned_runs"] == 8
    assert sum(c["runs"] for r in summary["robots"].values() for c in r.values()) == 8
    shown = capsys.readouterr().out
    assert "cicese_arm2: sfc vs ctc over" in shown and "wrote " in shown
