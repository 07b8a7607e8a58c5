"""Where the runs execute: this process, a local process pool, or a Dask cluster.

Every engine receives the pending runs cut into batches (a few runs each, so that the
per-task overhead stays small against the simulations) and hands each finished batch's rows
to a callback in the calling process, which writes them; the rows do not depend on the
engine, the number of workers or the order in which batches finish.

- ``process``: ``jobs`` forked worker processes (they inherit the robots prepared by the
  campaign check); ``jobs = 1`` runs in the calling process.
- ``dask``: a local Dask cluster of ``jobs`` single-threaded worker processes, started and
  shut down here, or, with ``scheduler``, a running cluster (``tcp://HOST:PORT``). Dask is
  the optional extra ``cluster`` and is imported only in this module's Dask engine.

On an interrupt (Ctrl-C, SIGTERM turned into ``KeyboardInterrupt`` by the command line) the
workers are stopped before the exception goes on; rows already handed over are on disk.
"""

from __future__ import annotations

import logging
import math
import multiprocessing
import signal
from collections.abc import Callable, Sequence
from functools import partial

from sfc_pin.campaign.run import RunKey, prepared_contexts, run_batch
from sfc_pin.campaign.spec import CampaignSpec
from sfc_pin.errors import CampaignError, MissingDependencyError

__all__ = ["BATCHES_PER_WORKER", "ENGINES", "MAX_BATCH", "RowSink", "batches", "run_campaign"]

#: The engine names ``--engine`` accepts.
ENGINES = ("process", "dask")
#: Batches per worker the pending runs are cut into (for balance at the end).
BATCHES_PER_WORKER = 4
#: Largest number of runs in one batch (rows reach the file at least this often).
MAX_BATCH = 32
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10.0

#: Seconds to wait for the first worker of a running cluster.
WORKER_TIMEOUT = 60.0

#: ``sink(rows)``: called in the calling process with each finished batch's rows.
RowSink = Callable[[list[dict[str, str]]], None]


def batches(keys: Sequence[RunKey], workers: int) -> list[list[RunKey]]:
    """``keys`` cut into consecutive batches, about BATCHES_PER_WORKER per worker and at
    most MAX_BATCH runs each."""
    if not keys:
        return []
    size = max(1, min(MAX_BATCH, math.ceil(len(keys) / (BATCHES_PER_WORKER * max(workers, 1)))))
    return [list(keys[i:i + size]) for i in range(0, len(keys), size)]


def run_campaign(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, *,
                 engine: str = "process", jobs: int = 1,
                 scheduler: str | None = None) -> None:
    """Run ``keys`` on ``engine`` with ``jobs`` workers and give the rows to ``sink``.

    Raises:
        CampaignError: an unknown engine, ``jobs`` < 1, a scheduler that cannot be reached.
        MissingDependencyError: the Dask engine without ``dask[distributed]``.
    """
    if engine not in ENGINES:
        raise CampaignError(f"--engine: unknown engine {engine!r}; engines are: "
                            f"{', '.join(ENGINES)}", field="engine", value=engine)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise CampaignError(f"--jobs: expected an integer >= 1, got {jobs!r}", field="jobs",
                            value=jobs)
    if scheduler is not None and engine != "dask":
        raise CampaignError("--scheduler: only with --engine dask", field="scheduler")
    if engine == "dask":
        _dask(spec, keys, sink, jobs, scheduler)
    elif jobs == 1:
        for batch in batches(keys, 1):
            sink(run_batch(spec, batch))
    else:
        _pool(spec, keys, sink, jobs)


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the calling process, which stops them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _pool(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, jobs: int) -> None:
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else None)
    pool = context.Pool(jobs, initializer=_ignore_sigint)
    try:
        for rows in pool.imap_unordered(partial(run_batch, spec), batches(keys, jobs)):
            sink(rows)
    except BaseException:
        pool.terminate()
        raise
    else:
        pool.close()
    finally:
        pool.join()


def _dask(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, jobs: int,
          scheduler: str | None) -> None:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise MissingDependencyError("dask[distributed]", "cluster") from exc
    cluster = None
    try:
        if scheduler is None:
            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None,
                                   silence_logs=logging.ERROR)
            client = Client(cluster, timeout=CONNECT_TIMEOUT)
        else:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise CampaignError(f"--scheduler: cannot reach a Dask scheduler at "
                                    f"{scheduler}: {exc}", field="scheduler",
                                    value=scheduler) from exc
        try:
            workers = jobs if scheduler is None else _cluster_workers(client, scheduler)
            # the robots prepared here, sent once to every worker (no files needed there)
            [contexts] = client.scatter([prepared_contexts(spec)], broadcast=True)
            futures = [client.submit(run_batch, spec, batch, contexts, pure=False)
                       for batch in batches(keys, workers)]
            try:
                for future in as_completed(futures):
                    sink(future.result())
            except BaseException:
                client.cancel(futures)
                raise
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _cluster_workers(client: object, scheduler: str) -> int:
    """The number of workers of a running cluster, once at least one has joined."""
    try:
        client.wait_for_workers(1, timeout=WORKER_TIMEOUT)  # type: ignore[attr-defined]
    except TimeoutError as exc:
        raise CampaignError(f"--scheduler: no Dask worker joined {scheduler} within "
                            f"{WORKER_TIMEOUT:g} s", field="scheduler",
                            value=scheduler) from exc
    info = client.scheduler_info()  # type: ignore[attr-defined]
    return max(1, len(info.get("workers", {})))
