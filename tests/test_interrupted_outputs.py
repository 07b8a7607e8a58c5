"""A campaign interrupted while its summary and figures are drawn leaves neither: its
``runs.csv`` stays complete and a resume writes the whole set."""

from __future__ import annotations

import pytest

from sfc_pin.campaign import summary

from .conftest import copy_of
from .test_campaign_support import campaign

SET = ("summary.json", "errors.png")


def test_an_interrupt_among_the_figures_leaves_no_summary(finished_campaign, tmp_path,
                                                          monkeypatch):
    """The finished tiny campaign with its summary and figures removed, resumed (every run
    done, so only the summary and figures remain) and interrupted at its second figure:
    exit 130 with neither ``summary.json`` nor ``errors.png`` (drawn first) in the folder and
    ``runs.csv`` unchanged; resumed again, both are written."""
    path, finished = finished_campaign
    out = copy_of(finished, tmp_path / "out")
    runs = (out / "runs.csv").read_bytes()
    for item in out.iterdir():
        if item.name.endswith(".png") or item.name == "summary.json":
            item.unlink()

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
