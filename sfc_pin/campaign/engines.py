"""Where the runs execute: this process, a process pool or a Dask cluster (docs/campaigns.md)."""

from __future__ import annotations

import asyncio
import concurrent.futures
import contextlib
import functools
import importlib.util
import logging
import multiprocessing
import os
import re
import signal
import socket
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from sfc_pin.campaign.row import CampaignRow
from sfc_pin.campaign.run import (
    RunKey,
    adopt_contexts,
    planned_factors,
    prepared_contexts,
    run_batch,
)
from sfc_pin.campaign.spec import CampaignSpec
from sfc_pin.errors import MissingDependencyError, SettingsError
from sfc_pin.fork_server import STARTER_VARIABLE
from sfc_pin.stops import held_stops
from sfc_pin.values import integer

__all__ = ["BATCHES_PER_WORKER", "DASK_RESUBMITS", "ENGINES", "FORK_SERVER_PRELOAD",
           "JOBS_PER_CPU", "LOCAL_CLUSTER_CONFIG", "MAX_BATCH", "SCHEDULER_SCHEMES", "Engine",
           "RowSink", "batches", "check_engine", "check_scheduler", "failed_row", "max_jobs",
           "open_engine", "require_dask", "run_campaign", "start_method", "worker_signals"]

ENGINES = ("process", "dask")
#: A batch holds 1 / (BATCHES_PER_WORKER x workers) of the runs still to cut.
BATCHES_PER_WORKER = 2
#: Largest number of runs in one batch (rows reach the file at least this often).
MAX_BATCH = 32
#: Most workers per core of this machine ``jobs`` may ask for (:func:`max_jobs`).
JOBS_PER_CPU = 4
#: Seconds to wait for a Dask scheduler's connection, as long for its handshake, then the client's.
CONNECT_TIMEOUT = 10.0
SCHEDULER_SCHEMES = ("tcp",)
#: Seconds to wait for the first worker of a running cluster (or for one to run again).
WORKER_TIMEOUT = 60.0
#: Modules the fork server of the workers imports before it forks them.
FORK_SERVER_PRELOAD = ("sfc_pin.fork_server",)
#: Dask settings of the local cluster (why: docs/campaigns.md#engines).
LOCAL_CLUSTER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.admin.system-monitor.gil.enabled": False,
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.worker.preload": ["sfc_pin.campaign.worker_start"],
}

#: ``sink(rows)``: called in the calling process with each finished batch's rows.
RowSink = Callable[[list[CampaignRow]], None]
#: ``engine(keys, sink)``: run ``keys`` on a started engine (:func:`open_engine`).
Engine = Callable[[Sequence[RunKey], RowSink], None]


def batches(keys: Sequence[RunKey], workers: int) -> list[list[RunKey]]:
    """``keys`` in consecutive batches, shrinking towards the end (docs/campaigns.md#engines)."""
    parts: list[list[RunKey]] = []
    start, share = 0, BATCHES_PER_WORKER * max(workers, 1)
    while start < len(keys):
        size = max(1, min(MAX_BATCH, (len(keys) - start) // share))
        parts.append(list(keys[start:start + size]))
        start += size
    return parts


def max_jobs() -> int:
    """The most workers ``jobs`` may ask for: JOBS_PER_CPU x this machine's cores."""
    return JOBS_PER_CPU * (os.cpu_count() or 1)


def check_scheduler(scheduler: str) -> str:
    """``scheduler`` as ``tcp://HOST:PORT`` (a bare ``HOST:PORT`` is tcp), else a SettingsError."""
    text = scheduler.strip() if isinstance(scheduler, str) else ""
    match = re.fullmatch(r"(?:([A-Za-z][A-Za-z0-9+.-]*)://)?(.*)", text)
    scheme, rest = ((match.group(1) or "tcp").lower(), match.group(2)) if match else ("", "")
    if scheme not in SCHEDULER_SCHEMES:
        raise _scheduler_error(f"the {scheme}:// scheme is not supported; give tcp://HOST:PORT",
                               scheduler)
    # HOST:PORT or [IPV6]:PORT
    port = re.fullmatch(r"\[[0-9A-Fa-f:.]+\]:(\d{1,5})|[^\s/:\[\]]+:(\d{1,5})", rest)
    if not port or not 0 < int(port.group(1) or port.group(2)) < 65536:
        raise _scheduler_error(f"expected tcp://HOST:PORT, got {scheduler!r}", scheduler)
    return f"tcp://{rest}"


def _scheduler_error(text: str, value: Any) -> SettingsError:
    return SettingsError(f"--scheduler: {text}", field="scheduler", value=value)


def check_engine(engine: str, jobs: int, scheduler: str | None = None) -> str | None:
    """Refuse a bad ``engine``, ``jobs`` or ``scheduler``; the scheduler's address or None."""
    if engine not in ENGINES:
        raise SettingsError(f"--engine: unknown engine {engine!r}; engines are: "
                            f"{', '.join(ENGINES)}", field="engine", value=engine)
    if integer("--jobs", jobs, low=1, field="jobs") > max_jobs():
        raise SettingsError(f"--jobs: at most {max_jobs()} ({JOBS_PER_CPU} per core of the "
                            f"{os.cpu_count() or 1} of this machine), got {jobs}",
                            field="jobs", value=jobs)
    if scheduler is None:
        return None
    if engine != "dask":
        raise SettingsError("--scheduler: only with --engine dask", field="scheduler")
    return check_scheduler(scheduler)


def require_dask() -> None:
    """A MissingDependencyError (extra ``cluster``) unless ``dask[distributed]`` is installed."""
    if importlib.util.find_spec("distributed") is None:
        raise MissingDependencyError("dask[distributed]", "cluster")


def run_campaign(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, *,
                 engine: str = "process", jobs: int = 1, scheduler: str | None = None) -> None:
    """Run ``keys`` on ``engine`` with ``jobs`` workers, the rows to ``sink``."""
    with open_engine(spec, engine=engine, jobs=jobs, scheduler=scheduler) as run:
        run(keys, sink)


@contextlib.contextmanager
def open_engine(spec: CampaignSpec, *, engine: str = "process", jobs: int = 1,
                scheduler: str | None = None) -> Iterator[Engine]:
    """Start ``engine`` and yield the function that runs keys on it, stopped on leaving."""
    address = check_engine(engine, jobs, scheduler)
    if engine == "dask":
        with _dask(spec, jobs, address) as run:
            yield run
    elif jobs == 1:
        def serial(keys: Sequence[RunKey], sink: RowSink) -> None:
            for batch in batches(keys, 1):
                sink(run_batch(spec, batch))

        yield serial
    else:
        yield functools.partial(_pool, spec, jobs=jobs)


def worker_signals() -> None:
    """A worker's signals: SIGINT and SIGHUP left to the caller, SIGTERM ends it at once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if hasattr(signal, "SIGHUP"):
        signal.signal(signal.SIGHUP, signal.SIG_IGN)


def failed_row(spec: CampaignSpec, key: RunKey, message: str, wall: float = 0.0) -> CampaignRow:
    """The ``failed`` row of a run whose worker died (planned factors if drawable, ``wall`` [s])."""
    row = key.row("failed", message, wall)
    try:
        return row.with_factors(planned_factors(spec, key.robot, key.sample))
    except Exception:  # the row says failed either way
        return row


def _pool_worker_start(contexts: dict[Any, Any]) -> None:
    worker_signals()
    adopt_contexts(contexts)


class _Lane:
    """One worker process, one batch at a time (an executor of one: a dead worker names it)."""

    def __init__(self, spec: CampaignSpec, contexts: dict[Any, Any]) -> None:
        self.spec = spec
        self.executor = concurrent.futures.ProcessPoolExecutor(
            1, mp_context=multiprocessing.get_context(start_method()),
            initializer=_pool_worker_start, initargs=(contexts,))
        self.process: multiprocessing.process.BaseProcess | None = None

    def submit(self, batch: list[RunKey]) -> concurrent.futures.Future[list[CampaignRow]]:
        """Run ``batch`` (the first starts the worker); BrokenProcessPool if the worker died."""
        if self.process is not None:
            return self.executor.submit(run_batch, self.spec, batch)
        with held_stops():
            before = set(multiprocessing.active_children())
            future = self.executor.submit(run_batch, self.spec, batch)
            self.process = next(iter(set(multiprocessing.active_children()) - before), None)
        return future

    def cause(self) -> str:
        """Why the worker died, from its exit code (read as docs/campaigns.md#engines says)."""
        exitcode = None
        if self.process is not None:
            self.executor.shutdown(wait=True, cancel_futures=True)
            self.process.join(timeout=10)
            exitcode = self.process.exitcode
        if exitcode is not None and exitcode < 0:
            name = signal.Signals(-exitcode).name if -exitcode in signal.valid_signals() else ""
            why = " (the out-of-memory killer, or another process, killed it)" \
                if -exitcode == signal.SIGKILL else ""
            return f"its worker process died by signal {-exitcode} {name}{why}".replace("  ", " ")
        return "its worker process died" if exitcode is None else \
            f"its worker process exited with status {exitcode}"

    def stop(self) -> None:
        """End the worker at once (SIGTERM) and wait for it."""
        if self.process is not None and self.process.is_alive():
            with contextlib.suppress(OSError, ValueError):
                self.process.terminate()
        self.executor.shutdown(wait=True, cancel_futures=True)


#: Workers dead in a row (no batch finishing in between), per worker, that stop the campaign.
POOL_BREAKS = 3


def _pool(spec: CampaignSpec, keys: Sequence[RunKey], sink: RowSink, *, jobs: int) -> None:
    """Run ``keys`` on ``jobs`` workers, a dead worker's batch again a run at a time."""
    contexts = prepared_contexts(spec)
    # (batch, run alone), popped from the end
    queue: list[tuple[list[RunKey], bool]] = [(b, False) for b in reversed(batches(keys, jobs))]
    lanes: list[_Lane] = []
    running: dict[concurrent.futures.Future[list[CampaignRow]],
                  tuple[_Lane, list[RunKey], bool, float]] = {}
    breaks = 0

    def broke(lane: _Lane) -> _Lane:
        nonlocal breaks
        breaks += 1
        if breaks >= POOL_BREAKS * max(len(lanes), 1):
            raise SettingsError(f"--jobs: the workers of the process pool were killed {breaks} "
                                "times in a row before they finished a run; the rows written "
                                "are kept and --resume completes the campaign", field="jobs",
                                value=jobs)
        lane.stop()
        fresh = _Lane(spec, contexts)
        lanes[lanes.index(lane)] = fresh
        return fresh

    def feed(lane: _Lane) -> None:
        while queue:
            batch, alone = queue[-1]
            try:
                future = lane.submit(batch)
            except BrokenProcessPool:  # its worker died idle: nothing of the batch ran
                lane = broke(lane)
                continue
            queue.pop()
            running[future] = (lane, batch, alone, time.perf_counter())
            return

    try:
        lanes.extend(_Lane(spec, contexts) for _ in range(min(jobs, len(queue))))
        for lane in list(lanes):
            feed(lane)
        while running:
            done, _ = concurrent.futures.wait(running, return_when="FIRST_COMPLETED")
            for future in done:
                lane, batch, alone, began = running.pop(future)
                error = future.exception()
                if error is None:
                    breaks = 0
                    sink(future.result())
                elif not isinstance(error, BrokenProcessPool):
                    raise error
                elif alone:
                    sink([failed_row(spec, batch[0], f"the run was lost twice: {lane.cause()} "
                                     "while it ran (retried once, alone)",
                                     time.perf_counter() - began)])
                    lane = broke(lane)
                else:
                    queue.extend(([key], True) for key in reversed(batch))
                    lane = broke(lane)
                feed(lane)
    finally:
        for lane in lanes:
            lane.stop()


def _probe_scheduler(address: str, timeout: float) -> None:
    """Refuse ``address`` unless it answers Dask's handshake in time (``timeout`` [s])."""
    from distributed.comm import CommClosedError, connect, resolve_address

    async def handshake() -> None:
        comm = await asyncio.wait_for(connect(address, timeout=timeout), 2 * timeout)
        await comm.close()

    where = f"cannot reach a Dask scheduler at {address}"
    try:
        resolve_address(address)  # a name that does not resolve: now, not after the retries
        with concurrent.futures.ThreadPoolExecutor(1) as thread:  # this one may run a loop
            thread.submit(asyncio.run, handshake()).result()
    except (TimeoutError, asyncio.TimeoutError) as exc:  # connected, no handshake (3.10: two)
        raise _scheduler_error(f"{where}: no Dask handshake within {timeout:g} s (is it a "
                               "Dask scheduler?)", address) from exc
    except socket.gaierror as exc:
        raise _scheduler_error(f"{where}: {exc.strerror or exc}", address) from exc
    except OSError as exc:  # closed once connected, or Dask's retries ran out
        if isinstance(exc, CommClosedError) or _closed_by_peer(exc.__cause__):
            raise _scheduler_error(f"{where}: the server closed the connection without a "
                                   "Dask handshake", address) from exc
        raise _scheduler_error(f"{where}: nothing accepted a connection within {timeout:g} s",
                               address) from exc
    except Exception as exc:  # an HTTP reply read as frame lengths: a MemoryError...
        raise _scheduler_error(f"{where}: the server does not speak Dask's protocol",
                               address) from exc


def _closed_by_peer(exc: BaseException | None) -> bool:
    """Whether ``exc`` is a ``CommClosedError`` no refused connection caused."""
    from distributed.comm import CommClosedError

    if not isinstance(exc, CommClosedError):
        return False
    while exc is not None:
        if isinstance(exc, ConnectionRefusedError):
            return False
        exc = exc.__cause__ or exc.__context__
    return True


@contextlib.contextmanager
def _dask(spec: CampaignSpec, jobs: int, address: str | None) -> Iterator[Engine]:
    """The Dask engine on a local cluster (``address`` None) or the scheduler at ``address``."""
    require_dask()
    method = start_method("distributed") if address is None else None  # overlaps Dask's import
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError as exc:
        raise MissingDependencyError("dask[distributed]", "cluster") from exc
    cluster = None
    # a running cluster's client-side loggers off (what goes wrong reaches the caller)
    quieted = [] if address is None else [(logger, logger.disabled) for logger in map(
        logging.getLogger, [n for n in logging.root.manager.loggerDict
                            if n.split(".")[0] == "distributed"])]
    for logger, _ in quieted:
        logger.disabled = True
    try:
        if address is None:
            with dask.config.set({**LOCAL_CLUSTER_CONFIG,
                                  "distributed.worker.multiprocessing-method": method}):
                # no log lines (failures reach the caller), no dashboard, HTTP on a free port
                cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                       silence_logs=logging.CRITICAL)
            client = Client(cluster, timeout=CONNECT_TIMEOUT)
        else:
            _probe_scheduler(address, CONNECT_TIMEOUT)
            try:
                with dask.config.set({"distributed.comm.timeouts.connect":
                                      f"{CONNECT_TIMEOUT:g}s"}):
                    client = Client(address, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:  # Dask's words, on one line
                raise _scheduler_error(f"cannot reach a Dask scheduler at {address} within "
                                       f"{CONNECT_TIMEOUT:g} s: {exc}", address) from exc
        try:
            workers = jobs
            if address is not None:  # a running cluster's, once at least one has joined
                try:
                    client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
                except (TimeoutError, asyncio.TimeoutError) as exc:
                    raise _scheduler_error(f"no Dask worker joined {address} within "
                                           f"{WORKER_TIMEOUT:g} s", address) from exc
                workers = max(1, len(client.scheduler_info().get("workers", {})))
            # the robots prepared here, sent once to every worker
            [contexts] = client.scatter([prepared_contexts(spec)], broadcast=True)
            yield functools.partial(_dask_run, client, spec, contexts, workers=workers,
                                    scheduler=address)
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=CONNECT_TIMEOUT)
    finally:
        if cluster is not None:
            cluster.close()
        for logger, disabled in quieted:
            logger.disabled = disabled


#: Resubmissions of a Dask task lost with a dead worker (or its robots) before it fails.
DASK_RESUBMITS = 2


def _dask_run(client: Any, spec: CampaignSpec, contexts: Any, keys: Sequence[RunKey],
              sink: RowSink, workers: int, scheduler: str | None) -> None:
    from dask.distributed import as_completed
    from distributed import KilledWorker

    scattered = [contexts]

    def submit(batch: list[RunKey]) -> Any:
        if getattr(scattered[0], "status", "finished") != "finished":  # lost with workers
            # sent again once a worker runs: the nannies may still be restarting them all
            [scattered[0]] = client.scatter([prepared_contexts(spec)], broadcast=True,
                                            timeout=WORKER_TIMEOUT)
        return client.submit(run_batch, spec, batch, scattered[0], pure=False)

    futures = {submit(batch): batch for batch in batches(keys, workers)}
    tries: dict[int, int] = {}
    done = 0
    try:
        queue = as_completed(list(futures))
        for future in queue:
            batch = futures.pop(future)
            try:
                rows = future.result()
            except KilledWorker as exc:  # Dask retried the task and gave up
                rows = [failed_row(spec, key, f"the run's Dask worker died each time Dask "
                                              f"ran it: {exc}") for key in batch]
            except Exception as exc:
                lost = str(getattr(client, "status", "")) not in ("running", "Status.running")
                if lost and scheduler is not None:
                    raise _scheduler_error(
                        f"the Dask scheduler at {scheduler} went away ({done} of the "
                        f"{len(keys)} runs to do were written); the rows written are kept and "
                        "--resume completes the campaign", scheduler) from exc
                if lost:
                    raise
                # its worker, or the robots sent to the workers, went with a dead worker
                count = tries[id(batch)] = tries.get(id(batch), 0) + 1
                if count > DASK_RESUBMITS:
                    rows = [failed_row(spec, key, f"the run's Dask task failed {count} times: "
                                                  f"{type(exc).__name__}: {exc}") for key in batch]
                else:
                    again = submit(batch)
                    futures[again] = batch
                    queue.add(again)
                    continue
            done += len(rows)
            sink(rows)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        raise


def start_method(*extra: str) -> str:
    """Start the workers' fork server once (docs/campaigns.md#engines); the start method."""
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    from multiprocessing import forkserver

    # the preload takes effect only if this process has no fork server yet
    multiprocessing.get_context("forkserver").set_forkserver_preload([*FORK_SERVER_PRELOAD, *extra])
    hup = {signal.SIGHUP} if hasattr(signal, "SIGHUP") else set()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, hup)
    # the server ends when this process is gone, even while it imports (sfc_pin.fork_server)
    before = os.environ.get(STARTER_VARIABLE)
    os.environ[STARTER_VARIABLE] = str(os.getpid())
    try:
        forkserver.ensure_running()  # returns at once; the server imports in the background
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        if before is None:
            os.environ.pop(STARTER_VARIABLE, None)
        else:
            os.environ[STARTER_VARIABLE] = before
    return "forkserver"
