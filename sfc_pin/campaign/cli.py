"""``sfc-pin campaign``: run a campaign file, resumable, on a process pool or Dask.

:func:`add_parser` adds the subcommand to an ``argparse`` subparsers object and
:func:`run` executes it; :func:`main` is the command on its own (``python -m
sfc_pin.campaign``), printing a one-line ``error: ...`` with exit status 2 on bad input.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from importlib import resources
from pathlib import Path
from typing import Any

from sfc_pin.app.arguments import count
from sfc_pin.errors import CampaignError, MissingDependencyError, SfcPinError

__all__ = ["EPILOG", "add_parser", "build_parser", "example_names", "example_path", "main",
           "run"]

EPILOG = """examples:
  sfc-pin campaign --example arm-payload                 the paper's arm under tip payloads
  sfc-pin campaign my.toml --out out/my --jobs 2
  sfc-pin campaign my.toml --out out/my --resume         complete an interrupted campaign
  sfc-pin campaign my.toml --engine dask                 a local Dask cluster of --jobs workers
  sfc-pin campaign my.toml --scheduler tcp://HOST:8786    a running Dask cluster

DIR receives runs.csv (one row per run, appended as runs finish), campaign.json,
summary.json, errors.png and error_vs_<factor>.png.
"""


def example_names() -> list[str]:
    """The campaign files shipped with the package, by name (``--example``)."""
    folder = resources.files("sfc_pin.campaign") / "examples"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def example_path(name: str) -> Path:
    """The path of the shipped campaign file ``name``."""
    if name not in example_names():
        raise CampaignError(f"--example: unknown example {name!r}; examples are: "
                            f"{', '.join(example_names())}", field="example", value=name)
    return Path(str(resources.files("sfc_pin.campaign") / "examples" / f"{name}.toml"))


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``campaign`` to the subparsers of ``sfc-pin``; returns its parser."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "campaign", help="paired Monte Carlo robustness campaign (process pool or Dask)",
        description="Run every controller of a campaign file on the same randomly perturbed "
                    "plants (payload, mass and friction errors, starting error, encoders, "
                    "delay) for each robot; write one row per run as it finishes, resumable "
                    "after any interruption, then the summary and figures.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", nargs="?", metavar="FILE.toml", help="the campaign file")
    parser.add_argument("--example", metavar="NAME",
                        help="a campaign shipped with the package instead of FILE "
                             "(arm-payload, panda-robustness)")
    parser.add_argument("--out", metavar="DIR",
                        help="output folder (default: out/<campaign name>)")
    parser.add_argument("--jobs", type=count, default=None, metavar="N",
                        help="worker processes (default: the machine's cores)")
    parser.add_argument("--engine", choices=("process", "dask"), default=None,
                        help="local process pool (default) or Dask")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on a running Dask cluster, e.g. tcp://HOST:8786 (implies "
                             "--engine dask)")
    parser.add_argument("--resume", action="store_true",
                        help="complete the campaign DIR holds (kept rows stay byte for byte)")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar, table or file list")
    parser.set_defaults(func=run)
    return parser


@contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM raises KeyboardInterrupt, so that workers are stopped as on Ctrl-C."""
    def handler(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, handler)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _progress(total: int, done: int, quiet: bool) -> Any:
    """A tqdm bar on stderr, or None when quiet, not a terminal, or tqdm is missing."""
    if quiet or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, initial=done, unit="run", file=sys.stderr, smoothing=0.1,
                dynamic_ncols=True)


def run(args: argparse.Namespace) -> int:
    """Execute ``sfc-pin campaign``; returns 0, or 130 when interrupted (rows kept)."""
    from sfc_pin import outputs
    from sfc_pin.campaign.engines import run_campaign
    from sfc_pin.campaign.run import COLUMNS, check_campaign, plan
    from sfc_pin.campaign.spec import load_campaign
    from sfc_pin.campaign.store import RUNS_FILE, open_store, read_rows
    from sfc_pin.campaign.summary import format_table, summarize, write_figures

    if (args.file is None) == (args.example is None):
        raise CampaignError("give a campaign FILE.toml or --example NAME (one of them)",
                            field="file")
    engine = args.engine or ("dask" if args.scheduler else "process")
    if args.scheduler is not None and engine != "dask":
        raise CampaignError("--scheduler: only with --engine dask", field="scheduler")
    if engine == "dask":
        try:
            import dask.distributed  # noqa: F401  (fail before anything runs)
        except ImportError as exc:
            raise MissingDependencyError("dask[distributed]", "cluster") from exc
    spec = load_campaign(example_path(args.example) if args.example else args.file)
    jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
    out = Path(args.out) if args.out else Path("out") / spec.name
    check_campaign(spec)
    keys = plan(spec)
    store = open_store(out, COLUMNS, spec.to_dict(), {k.run_id for k in keys},
                       resume=args.resume)
    pending = [k for k in keys if k.run_id not in store.done]
    if not args.quiet and store.repaired:
        print(f"note: {out / RUNS_FILE}: a torn last line was cut; that run is redone",
              file=sys.stderr)
    bar = _progress(len(keys), len(keys) - len(pending), args.quiet)

    def sink(rows: list[dict[str, str]]) -> None:
        store.append(rows)
        if bar is not None:
            bar.update(len(rows))

    try:
        with _terminate_as_interrupt():
            run_campaign(spec, pending, sink, engine=engine, jobs=jobs,
                         scheduler=args.scheduler)
    except KeyboardInterrupt:
        store.close()
        if bar is not None:
            bar.close()
        print(f"interrupted: {len(store.done)} of {len(keys)} runs are in {out / RUNS_FILE}; "
              "--resume completes the campaign", file=sys.stderr)
        return 130
    finally:
        store.close()
    if bar is not None:
        bar.close()
    rows = read_rows(out / RUNS_FILE)
    summary = summarize(spec, rows)
    outputs.write_json(out / "summary.json", summary)
    written = [out / RUNS_FILE, out / "summary.json"]
    try:
        written += write_figures(spec, rows, out)
    except MissingDependencyError as exc:
        if not args.quiet:
            print(f"note: no figures: {exc}", file=sys.stderr)
    if not args.quiet:
        print(format_table(summary))
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """A parser holding the ``campaign`` subcommand alone (``python -m sfc_pin.campaign``)."""
    parser = argparse.ArgumentParser(prog="sfc-pin")
    add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """``sfc-pin campaign ARGS``; returns the exit status (0, 2 bad input, 130 interrupted)."""
    args = build_parser().parse_args(["campaign", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args))
    except SfcPinError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
