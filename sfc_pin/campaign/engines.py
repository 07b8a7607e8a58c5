"""Where the runs execute: this process, a local process pool, or a Dask cluster.

Every engine receives the pending runs cut into batches (large ones first, so that the
per-task overhead stays small against the simulations, then smaller ones down to single runs,
so that no worker idles at the end behind another's large batch) and hands each finished
batch's rows to a callback in the calling process, which writes them; the rows do not
depend on the engine, the number of workers or the order in which batches finish.

- ``process``: ``jobs`` forked worker processes (they inherit the robots prepared by the
  campaign check); ``jobs = 1`` runs in the calling process.
- ``dask``: a local Dask cluster of ``jobs`` single-threaded worker processes, started and
  shut down here, or, with ``scheduler``, a running cluster (``tcp://HOST:PORT``). Dask is
  the optional extra ``cluster`` and is imported only in this module's Dask engine. The
  local workers are forked from a fork server that has imported sfc_pin and Dask, started
  before Dask is imported here so that the two imports overlap: a worker then starts in
  a fraction of a second instead of importing everything again, and nothing forks this
  (multi-threaded) process. For this local cluster only, the start method and
  ``LOCAL_CLUSTER_CONFIG`` take precedence over the user's Dask configuration; a running
  cluster (``scheduler``) is used as it was started.

On an interrupt (Ctrl-C, SIGTERM turned into ``KeyboardInterrupt`` by the command line) the
workers are stopped before the exception goes on; rows already handed over are on disk.
"""

from __future__ import annotations

import importlib.util
import logging
import multiprocessing
import signal
from collections.abc import Callable, Sequence
from functools import partial

from sfc_pin.campaign.run import RunKey, prepared_contexts, run_batch
from sfc_pin.campaign.spec import CampaignSpec
from sfc_pin.errors import CampaignError, MissingDependencyError

__all__ = ["BATCHES_PER_WORKER", "ENGINES", "FORK_SERVER_PRELOAD", "LOCAL_CLUSTER_CONFIG",
           "MAX_BATCH", "RowSink", "batches", "check_engine", "require_dask",
           "run_campaign", "worker_signals"]

#: The engine names ``--engine`` accepts.
ENGINES = ("process", "dask")
#: A batch holds 1 / (BATCHES_PER_WORKER x workers) of the runs still to cut (guided
#: scheduling: large batches first, single runs at the end).
BATCHES_PER_WORKER = 2
#: Largest number of runs in one batch (rows reach the file at least this often).
MAX_BATCH = 32
#: Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT = 10.0

#: Seconds to wait for the first worker of a running cluster.
WORKER_TIMEOUT = 60.0

#: Modules the fork server of local Dask workers imports before it forks them.
FORK_SERVER_PRELOAD = ("sfc_pin.campaign.run", "distributed")

#: Dask settings of the local cluster: its workers run long CPU-bound tasks and nobody
#: watches a dashboard, so the periodic bookkeeping that would take CPU from them (a
#: statistical profiler every 10 ms, event-loop checks every 20 ms, memory checks every
#: 100 ms, system samples every 500 ms) runs rarely or not at all.
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    # each worker, as it starts, leaves Ctrl-C to the calling process like a pool worker
    "distributed.worker.preload": ["sfc_pin.campaign.worker_start"],
}

#: ``sink(rows)``: called in the calling process with each finished batch's rows.
RowSink = Callable[[list[dict[str, str]]], None]


def batches(keys: Sequence[RunKey], workers: int) -> list[list[RunKey]]:
    """``keys`` cut into consecutive batches that shrink towards the end.

    Each batch takes 1 / (BATCHES_PER_WORKER x ``workers``) of the runs still to cut, at
    most MAX_BATCH and at least one: the first batches are large (little per-task overhead)
    and the last hold a run or two, so that no worker sits idle for long while another
    finishes a large batch.
    """
    parts: list[list[RunKey]] = []
    share = BATCHES_PER_WORKER * max(workers, 1)
    start = 0
    while start < len(keys):
        size = max(1, min(MAX_BATCH, (len(keys) - start) // share))
        parts.append(list(keys[start:start + size]))
        start += size
    return parts


def check_engine(engine: str, jobs: int, scheduler: str | None = None) -> None:
    """Refuse an unknown ``engine``, ``jobs`` < 1 or a ``scheduler`` without Dask.

    Raises:
        CampaignError: naming the option (``--engine``, ``--jobs``, ``--scheduler``).
    """
    if engine not in ENGINES:
        raise CampaignError(f"--engine: unknown engine {engine!r}; engines are: "
                            f"{', '.join(ENGINES)}", field="engine", value=engine)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise CampaignError(f"--jobs: expected an integer >= 1, got {jobs!r}", field="jobs",
                            value=jobs)
    if scheduler is not None and engine != "dask":
        raise CampaignError("--scheduler: only with --engine dask", field="scheduler")


def require_dask() -> None:
    """Refuse the Dask engine unless ``dask[distributed]`` is installed; it is looked up,
    not imported (the import, about 0.3 s, overlaps with the start of the local cluster's
    fork server).

    Raises:
        MissingDependencyError: naming the extra ``cluster``.
    """
    if importlib.util.find_spec("distributed") is None:
        raise MissingDependencyError("dask[distributed]", "cluster")


def run_campaign(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, *,
                 engine: str = "process", jobs: int = 1,
                 scheduler: str | None = None) -> None:
    """Run ``keys`` on ``engine`` with ``jobs`` workers and give the rows to ``sink``.

    Raises:
        CampaignError: an unknown engine, ``jobs`` < 1, a scheduler that cannot be reached.
        MissingDependencyError: the Dask engine without ``dask[distributed]``.
    """
    check_engine(engine, jobs, scheduler)
    if engine == "dask":
        _dask(spec, keys, sink, jobs, scheduler)
    elif jobs == 1:
        for batch in batches(keys, 1):
            sink(run_batch(spec, batch))
    else:
        _pool(spec, keys, sink, jobs)


def worker_signals() -> None:
    """A worker's signals: Ctrl-C (SIGINT) is left to the calling process, which stops the
    workers; SIGTERM, with which it stops them, ends a worker at once and quietly (a forked
    worker would otherwise inherit the command's handler, which raises an interrupt)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _pool(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, jobs: int) -> None:
    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else None)
    pool = context.Pool(jobs, initializer=worker_signals)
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
    require_dask()
    # started before Dask is imported here, so that its imports and this one overlap
    method = _start_fork_server() if scheduler is None else None
    try:
        import dask
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as exc:
        raise MissingDependencyError("dask[distributed]", "cluster") from exc
    cluster = None
    try:
        if scheduler is None:
            with dask.config.set({**LOCAL_CLUSTER_CONFIG,
                                  "distributed.worker.multiprocessing-method": method}):
                # failures reach the caller as exceptions; workers stopped on an interrupt
                # are not worth Dask's log lines
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       silence_logs=logging.CRITICAL)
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


def _start_fork_server() -> str:
    """Start the fork server local Dask workers are forked from, with this package's run
    code and Dask imported in it; returns the start method for them ("spawn" where there is
    no fork server)."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    from multiprocessing import forkserver

    # the list takes effect only if this process has no fork server yet
    multiprocessing.get_context("forkserver").set_forkserver_preload(list(FORK_SERVER_PRELOAD))
    forkserver.ensure_running()  # returns at once; the server imports in the background
    return "forkserver"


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
