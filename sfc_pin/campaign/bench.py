"""Campaign benchmarks for ``sfc-pin bench`` (docs/campaigns.md#benchmarks)."""

from __future__ import annotations

import multiprocessing
import statistics
import tempfile
import time
from typing import Any

from sfc_pin.campaign.engines import require_dask, run_campaign, start_method, worker_signals
from sfc_pin.campaign.run import check_campaign, plan
from sfc_pin.campaign.spec import CampaignSpec, parse_campaign
from sfc_pin.campaign.store import open_store
from sfc_pin.errors import MissingDependencyError, SettingsError

__all__ = ["BENCH_GOALS", "CAMPAIGN_REPEAT", "QUICK_RUN_DURATION", "QUICK_SPIN", "bench_campaign",
           "campaign_benchmarks", "engine_wall", "machine_parallel_efficiency"]

#: Iterations of the bare CPU loop of :func:`machine_parallel_efficiency` (about 1 s).
SPIN = 8_000_000

#: The quick benchmark's loop (about 0.1 s) and the length of its campaign's runs [s].
QUICK_SPIN = SPIN // 8
QUICK_RUN_DURATION = 0.25

#: Timings of each engine (taken in turns) in the full benchmark.
CAMPAIGN_REPEAT = 3

#: The campaign measures' goals, printed beside the measurements.
BENCH_GOALS = {"campaign_parallel_efficiency": ">= 0.8", "dask_vs_process_wall_ratio": "<= 1.3"}


def bench_campaign(samples: int, duration: float = 2.0) -> CampaignSpec:
    """The benchmark campaign: 2 robots x 2 controllers x ``samples`` runs of ``duration`` [s]."""
    return parse_campaign({
        "name": "bench", "seed": 1, "runs": samples, "robots": ["ur5", "panda"],
        "controllers": ["sfc", "ctc"],
        "run": {"duration": duration, "dt": 1e-3, "transient": duration / 4},
        "vary": {"payload": [0.0, 1.0], "mass_scale": [0.9, 1.1], "extra_friction": [0.0, 0.5],
                 "initial_error": [0.0, 0.05], "encoder": [4096, 16384, 65536]}})


def engine_wall(spec: CampaignSpec, engine: str, jobs: int) -> float:
    """Wall time [s] of the campaign on ``engine`` with ``jobs`` workers, rows to a tmp folder."""
    keys = plan(spec)
    with tempfile.TemporaryDirectory() as folder:
        store = open_store(folder, spec.to_dict(), {k.run_id for k in keys}, resume=False)
        start = time.perf_counter()
        try:
            run_campaign(spec, keys, store.append, engine=engine, jobs=jobs)
        finally:
            store.close()
        wall = time.perf_counter() - start
        if len(store.done) != len(keys):
            raise SettingsError(f"{engine}: {len(store.done)} of {len(keys)} rows")
    return wall


def _spin(count: int) -> float:
    """Wall time [s] of a bare loop of ``count`` integer operations."""
    start = time.perf_counter()
    total = 0
    for i in range(count):
        total += i & 7
    return time.perf_counter() - start


def machine_parallel_efficiency(jobs: int = 2, count: int = SPIN) -> float:
    """One bare loop's wall time over that of ``jobs`` of them in ``jobs`` processes at once."""
    one = _spin(count)
    context = multiprocessing.get_context(start_method())
    with context.Pool(jobs, initializer=worker_signals) as pool:  # ends them by SIGTERM
        pool.map(_spin, [1] * jobs)  # workers started before the timing
        start = time.perf_counter()
        pool.map(_spin, [count] * jobs)
        together = time.perf_counter() - start
    return one / together


def campaign_benchmarks(quick: bool = False, jobs: int = 2) -> dict[str, Any]:
    """Both campaign measures and their walls [s]; ``quick``: 40 short runs, one timing each."""
    spec = bench_campaign(10, QUICK_RUN_DURATION) if quick else bench_campaign(100)
    repeat = 1 if quick else CAMPAIGN_REPEAT
    check_campaign(spec)  # prepares the robots, as the command does
    machine = machine_parallel_efficiency(jobs, QUICK_SPIN if quick else SPIN)
    one = engine_wall(spec, "process", 1)
    engines: tuple[str, ...] = ("process", "dask")
    try:
        require_dask()
    except MissingDependencyError:
        engines = ("process",)
    walls: dict[str, list[float]] = {engine: [] for engine in engines}
    for _ in range(repeat):
        for engine in engines:
            walls[engine].append(engine_wall(spec, engine, jobs))
    pool = statistics.median(walls["process"])
    out: dict[str, Any] = {"campaign_runs": len(plan(spec)), "campaign_jobs": jobs,
                           "campaign_repeat": repeat, "campaign_jobs1_s": one,
                           "campaign_process_s": pool,
                           "campaign_parallel_efficiency": one / (jobs * pool),
                           "machine_parallel_efficiency": machine}
    dask = statistics.median(walls["dask"]) if "dask" in walls else None
    return {**out, "campaign_dask_s": dask,
            "dask_vs_process_wall_ratio": None if dask is None else dask / pool}

