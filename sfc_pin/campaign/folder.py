"""A whole campaign from Python, as ``sfc-pin campaign`` runs it (docs/campaigns.md)."""

from __future__ import annotations

import ast
import functools
import multiprocessing
import os
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sfc_pin import outputs
from sfc_pin.campaign.engines import check_engine, open_engine, require_dask
from sfc_pin.campaign.row import CampaignRow, FactorValue, columns, factor_values, format_value
from sfc_pin.campaign.run import check_campaign, model_levels, plan, planned_factors, robot_context
from sfc_pin.campaign.spec import CampaignSpec
from sfc_pin.campaign.store import RUNS_FILE, RowCheck, RunStore, lock_folder, open_store, read_rows
from sfc_pin.campaign.summary import summarize, write_figures
from sfc_pin.errors import MissingDependencyError, SettingsError
from sfc_pin.model.friction_file import sidecar_path
from sfc_pin.runs.inputs import file_entry
from sfc_pin.runs.spec import BANK_WORDS, TRAJECTORY_WORDS
from sfc_pin.simulation.budget import check_run_size

__all__ = ["SUMMARY_FILE", "CampaignOutcome", "Progress", "campaign_record",
           "check_run_sizes", "row_check", "run_campaign_folder"]

SUMMARY_FILE = "summary.json"

#: ``progress(done, total)``: runs done (kept ones included) of all, at start and per batch.
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class CampaignOutcome:
    """A finished campaign: ``folder``, ``rows`` read back, ``summary``, files ``written``, why
    ``figures_skipped`` or None, a torn line ``repaired``, and the ``resumed_runs`` kept."""

    folder: Path
    rows: list[CampaignRow]
    summary: dict[str, Any]
    written: list[Path]
    figures_skipped: str | None
    repaired: bool
    resumed_runs: int


def run_campaign_folder(spec: CampaignSpec, out: str | os.PathLike[str], *, engine: str = "process",
                        jobs: int | None = None, scheduler: str | None = None, resume: bool = False,
                        progress: Progress | None = None, plots: bool = True) -> CampaignOutcome:
    """Run ``spec`` into the folder ``out`` (empty or absent unless ``resume``) on ``engine``
    with ``jobs`` workers (default: the cores) or at ``scheduler`` (``tcp://HOST:PORT``), then
    write its summary and (``plots``) figures; ``progress(runs done, runs in all)``. Raises
    SettingsError (a bad option, robot, run size or folder), MissingDependencyError (Dask) or
    OutputError; a KeyboardInterrupt passes on once the workers stop (the rows kept)."""
    jobs = jobs if jobs is not None else (os.cpu_count() or 1)
    check_engine(engine, jobs, scheduler)
    if engine == "dask":
        require_dask()  # before anything runs
        if scheduler is None:
            _refuse_unguarded_main()
    folder = Path(out)
    check_campaign(spec)
    check_run_sizes(spec)
    keys = plan(spec)
    record = campaign_record(spec)
    lock = lock_folder(folder)
    store = None
    try:
        with open_engine(spec, engine=engine, jobs=jobs, scheduler=scheduler) as run:
            store = open_store(folder, record, {k.run_id for k in keys}, resume=resume,
                               check_row=row_check(spec), columns=columns(spec.varied_fields))
            pending = [k for k in keys if k.run_id not in store.done]
            kept = len(keys) - len(pending)
            report = progress or (lambda done, total: None)
            try:
                report(kept, len(keys))

                def sink(rows: list[CampaignRow], store: RunStore = store) -> None:
                    store.append(rows)
                    report(len(store.done), len(keys))

                run(pending, sink)
            finally:
                store.close()
        rows = read_rows(folder / RUNS_FILE)  # the summary and figures of the complete file
        summary = summarize(spec, rows)
        written = [folder / RUNS_FILE, folder / SUMMARY_FILE]
        skipped = None if plots else "not asked for"
        with outputs.OutputSet() as staged:
            staged.add(folder / SUMMARY_FILE, field="summary")
            staged.write_json(folder / SUMMARY_FILE, summary)
            try:
                written += write_figures(spec, rows, folder, into=staged) if plots else []
            except MissingDependencyError as exc:
                skipped = str(exc)
    except BaseException:
        if store is not None and not resume and not store.done:
            store.remove_created()  # a start that failed leaves nothing behind
        lock.release(remove_created=True)  # folders it made, if empty
        raise
    lock.release()
    return CampaignOutcome(folder=folder, rows=rows, summary=summary, written=written,
                           figures_skipped=skipped, repaired=store.repaired, resumed_runs=kept)


def check_run_sizes(spec: CampaignSpec) -> None:
    """Refuse a campaign whose runs need more memory than the machine has (robots prepared)."""
    for entry in spec.robots:
        robot = robot_context(spec, entry).robot
        duration, dt = entry.run["duration"], entry.run["dt"]
        try:
            check_run_size(round(duration / dt), robot.nq, robot.nv, duration=duration, dt=dt)
        except SettingsError as exc:
            raise SettingsError(f"robot {entry.name!r}: {exc}; every run would fail",
                                field="run.duration", value=duration) from exc


def campaign_record(spec: CampaignSpec) -> dict[str, Any]:
    """What ``DIR/campaign.json`` holds: the campaign and its input files' hashes (prepared)."""
    inputs: dict[str, dict[str, str]] = {}
    try:
        for entry in spec.robots:
            varied = spec.factor("model") is not None
            files = [("robot", robot_context(spec, entry).simulated.source, entry.source)] + [
                (f"model level {i + 1} of" if varied else "model",
                 robot_context(spec, entry, model).robot.source, model)
                for i, model in enumerate(model_levels(spec, entry)) if model is not None]
            for role, source, given in files:
                if source and Path(source).is_file():
                    inputs[f"{role} {entry.name}"] = file_entry(source)
                    sidecar = sidecar_path(source)
                    if sidecar.is_file():
                        inputs[f"{role} {entry.name} friction"] = file_entry(sidecar)
                else:
                    inputs[f"{role} {entry.name}"] = {"path": given, "sha256": ""}
        for key, words in (("trajectory", TRAJECTORY_WORDS), ("bank", BANK_WORDS)):
            for entry in spec.robots:
                value = entry.run[key]
                if value not in words:
                    first = value == spec.robots[0].run[key]
                    inputs[key if first else f"{key} {entry.name}"] = file_entry(value)
    except OSError as exc:
        raise SettingsError(f"cannot read an input file of the campaign: {exc}") from exc
    return {"campaign": spec.to_dict(), "inputs": inputs}


def row_check(spec: CampaignSpec) -> RowCheck:
    """A check of a kept row against its run id and planned factors (robots prepared)."""

    @functools.lru_cache(maxsize=100_000)
    def expected(robot: str, sample: int) -> dict[str, FactorValue]:
        return factor_values(planned_factors(spec, robot, sample))

    def check(row: CampaignRow) -> str | None:
        robot, controller, sample = row.run_id.rsplit("/", 2)
        number = int(sample)
        for column, held, value in (("robot", row.robot, robot),
                                    ("controller", row.controller, controller),
                                    ("sample", str(row.sample), str(number))):
            if held != value:
                return f"{column} is {held!r}, the run's is {value!r}"
        for name, planned in expected(robot, number).items():
            kept = row.factor(name)
            if kept != planned and not (row.status == "failed" and kept is None):
                return (f"{name} is {format_value(kept)!r}, the plan's is "
                        f"{format_value(planned)!r}")
        return None

    return check


_GUARD_HINT = ("put the call under `if __name__ == \"__main__\":`, since each worker of a "
               "local Dask cluster imports the script again, or use engine=\"process\"")


def _refuse_unguarded_main() -> None:
    """Refuse a local Dask cluster started by a script's top level without a ``__main__`` guard."""
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        raise SettingsError("engine='dask': the campaign is being started again while a "
                            f"worker process imports the main script; {_GUARD_HINT}",
                            field="engine", value="dask")
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None or getattr(main, "__spec__", None) is not None:
        return  # -c, -m, an interactive session or a notebook: nothing imports it again
    # the line of the main module's top-level code that is running now
    line = next((n for frame, n in traceback.walk_stack(None) if
                 frame.f_code.co_name == "<module>" and frame.f_globals is main.__dict__), None)
    if line is not None and not _guarded(Path(path), line):
        raise SettingsError(f"engine='dask': {path} starts the campaign at its top level "
                            f"(line {line}); {_GUARD_HINT}", field="engine", value="dask")


def _guarded(path: Path, line: int) -> bool:
    """Whether ``line`` of ``path`` is inside an ``if`` on ``__name__`` (True: unreadable)."""
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError, RecursionError):
        return True
    for node in tree.body:
        end = getattr(node, "end_lineno", None) or node.lineno
        if node.lineno <= line <= end:
            return isinstance(node, ast.If) and any(
                isinstance(n, ast.Name) and n.id == "__name__" for n in ast.walk(node.test))
    return True
