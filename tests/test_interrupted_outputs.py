"""A campaign interrupted while its summary and figures are drawn leaves neither: its
``runs.csv`` stays complete and a resume writes the whole set."""

from __future__ import annotations

import pytest

from sfc_pin.campaign import summary

from .test_campaign_support import campaign, write_campaign

SET = ("summary.json", "errors.png")


@pytest.mark.slow  # a campaign and its figures
def test_an_interrupt_among_the_figures_leaves_no_summary(tmp_path, monkeypatch):
    """A finished campaign of the arm (its one varied factor, the payload, gives a second
    figure) with its summary removed, resumed (every run done, so only the summary and
    figures remain) and interrupted at its second figure: exit 130 with neither
    ``summary.json`` nor ``errors.png`` (drawn first) in the folder and ``runs.csv``
    unchanged; resumed again, both are written."""
    path = write_campaign(tmp_path, robots=["cicese_arm2"], vary={"payload": [0.0, 1.0]})
    out = tmp_path / "out"
    assert campaign(str(path), "--out", str(out), "--jobs", "1", "--quiet", "--no-plots") == 0
    runs = (out / "runs.csv").read_bytes()
    assert not list(out.glob("*.png"))
    (out / "summary.json").unlink()

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    with monkeypatch.context() as patch:
        patch.setattr(summary, "_factor_figure", interrupted)
        with pytest.raises((KeyboardInterrupt, SystemExit)) as stop:
            status = campaign(str(path), "--out", str(out), "--resume", "--quiet")
            raise SystemExit(status)
    if stop.type is SystemExit:
        assert stop.value.code == 130
    assert not any((out / name).exists() for name in SET)
    assert not list(out.glob("*.png")) and not list(out.glob(".*"))
    assert (out / "runs.csv").read_bytes() == runs
    assert campaign(str(path), "--out", str(out), "--resume", "--quiet") == 0
    assert all((out / name).exists() for name in SET)
    assert (out / "error_vs_payload.png").exists()
