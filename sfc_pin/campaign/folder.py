"""A whole campaign from Python: its runs into a folder, then its summary and figures.

:func:`run_campaign_folder` is what ``sfc-pin campaign`` does, without the command line: it
checks the campaign (robots, controllers, plant) before anything runs, opens or resumes
``DIR/runs.csv``, runs the pending runs on the chosen engine, and writes ``summary.json``
and the figures::

    from sfc_pin.campaign import load_campaign, run_campaign_folder

    spec = load_campaign("my.toml")
    outcome = run_campaign_folder(spec, "out/my", jobs=2)
    print(outcome.summary["robots"])

Interrupted (``KeyboardInterrupt``), it stops the workers and lets the exception go on; the
rows written so far stay in ``runs.csv`` and ``resume=True`` completes the campaign.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sfc_pin.campaign.engines import check_engine, require_dask, run_campaign
from sfc_pin.campaign.run import COLUMNS, check_campaign, plan
from sfc_pin.campaign.spec import CampaignSpec
from sfc_pin.campaign.store import RUNS_FILE, open_store, read_rows
from sfc_pin.campaign.summary import summarize, write_figures
from sfc_pin.errors import MissingDependencyError

__all__ = ["SUMMARY_FILE", "CampaignOutcome", "Progress", "run_campaign_folder"]

#: The summary's file name in the campaign folder.
SUMMARY_FILE = "summary.json"

#: ``progress(done, total)``: runs done (kept from before included) out of all the runs;
#: called once before the first run and after each finished batch.
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class CampaignOutcome:
    """A finished campaign.

    Attributes:
        folder: The campaign folder.
        rows: Every row of ``runs.csv`` (strings, as written).
        summary: The content of ``summary.json``.
        written: The files written or completed: ``runs.csv``, ``summary.json`` and the
            figures.
        figures_skipped: Why there are no figures (matplotlib missing), or None.
        repaired: A torn last line of a resumed ``runs.csv`` was cut and its run redone.
        resumed_runs: Runs kept from an earlier, interrupted execution.
    """

    folder: Path
    rows: list[dict[str, str]]
    summary: dict[str, Any]
    written: list[Path]
    figures_skipped: str | None
    repaired: bool
    resumed_runs: int


def run_campaign_folder(spec: CampaignSpec, out: str | os.PathLike[str], *,
                        engine: str = "process", jobs: int | None = None,
                        scheduler: str | None = None, resume: bool = False,
                        progress: Progress | None = None) -> CampaignOutcome:
    """Run ``spec`` into the folder ``out`` and write its summary and figures.

    Args:
        spec: The campaign (:func:`~sfc_pin.campaign.load_campaign`).
        out: Its folder; it must be empty or absent unless ``resume``.
        engine: ``"process"`` (a local process pool) or ``"dask"``.
        jobs: Workers (default: the machine's cores); on a running Dask cluster, its own.
        scheduler: ``tcp://HOST:PORT`` of a running Dask scheduler (``engine="dask"``).
        resume: Complete the campaign ``out`` holds (its rows are kept byte for byte).
        progress: Called with (runs done, runs in all) as rows arrive.

    Raises:
        CampaignError: A bad engine, ``jobs`` or scheduler, a robot or controller that
            cannot run, a non-empty folder without ``resume``, or another campaign's folder.
        MissingDependencyError: ``engine="dask"`` without ``dask[distributed]``.
        OutputError: The folder cannot be written.
        KeyboardInterrupt: Passed on once the workers are stopped; rows written are kept.
    """
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    check_engine(engine, jobs, scheduler)
    if engine == "dask":
        require_dask()  # before anything runs
    folder = Path(out)
    check_campaign(spec)
    keys = plan(spec)
    store = open_store(folder, COLUMNS, spec.to_dict(), {k.run_id for k in keys},
                       resume=resume)
    pending = [k for k in keys if k.run_id not in store.done]
    kept = len(keys) - len(pending)
    report = progress if progress is not None else _no_progress
    try:
        report(kept, len(keys))

        def sink(rows: list[dict[str, str]]) -> None:
            store.append(rows)
            report(len(store.done), len(keys))

        run_campaign(spec, pending, sink, engine=engine, jobs=jobs, scheduler=scheduler)
    finally:
        store.close()
    return _finish(spec, folder, store.repaired, kept)


def _no_progress(done: int, total: int) -> None:
    """No progress report."""


def _finish(spec: CampaignSpec, folder: Path, repaired: bool, kept: int) -> CampaignOutcome:
    """The summary and figures of the complete ``runs.csv`` in ``folder``."""
    from sfc_pin import outputs

    rows = read_rows(folder / RUNS_FILE)
    summary = summarize(spec, rows)
    outputs.write_json(folder / SUMMARY_FILE, summary)
    written = [folder / RUNS_FILE, folder / SUMMARY_FILE]
    skipped = None
    try:
        written += write_figures(spec, rows, folder)
    except MissingDependencyError as exc:
        skipped = str(exc)
    return CampaignOutcome(folder=folder, rows=rows, summary=summary, written=written,
                           figures_skipped=skipped, repaired=repaired, resumed_runs=kept)

