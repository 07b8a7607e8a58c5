"""``sfc-pin campaign``: run a campaign file, resumable, on a process pool or Dask."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from importlib import resources
from pathlib import Path
from typing import Any

from sfc_pin.app.arguments import add_quiet, count
from sfc_pin.app.needs import DRAWING, RUNNING
from sfc_pin.errors import SettingsError
from sfc_pin.stops import Terminated

__all__ = ["EPILOG", "add_parser", "example_names", "example_path", "run"]

#: Most --jobs per core (``sfc_pin.campaign.engines.JOBS_PER_CPU``, not imported here).
JOBS_PER_CPU = 4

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
        raise SettingsError(f"--example: unknown example {name!r}; examples are: "
                            f"{', '.join(example_names())}", field="example", value=name)
    return Path(str(resources.files("sfc_pin.campaign") / "examples" / f"{name}.toml"))


NEEDS = ("sfc_pin.campaign.folder", "sfc_pin.campaign.summary", *DRAWING, *RUNNING, "tqdm")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``campaign`` to the subparsers of ``sfc-pin``; returns its parser."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "campaign", help="paired Monte Carlo robustness campaign (process pool or Dask)",
        description="Run every controller of a campaign file on the same randomly perturbed "
                    "plants (payload, mass and friction errors, unknown friction, starting "
                    "error, encoders, delay, late and missed samples) for each robot; write "
                    "one row per run as it finishes, resumable after any interruption, then "
                    "the summary and figures.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("file", nargs="?", metavar="FILE.toml", help="the campaign file")
    parser.add_argument("--example", metavar="NAME",
                        help="a campaign shipped with the package instead of FILE "
                             f"({', '.join(example_names())})")
    parser.add_argument("--out", metavar="DIR", help="output folder (default: out/<campaign name>)")
    parser.add_argument("--jobs", type=count, default=None, metavar="N",
                        help="worker processes (default: the machine's cores; at most "
                             f"{JOBS_PER_CPU} per core, "
                             f"{JOBS_PER_CPU * (os.cpu_count() or 1)} here)")
    parser.add_argument("--engine", choices=("process", "dask"), default=None,
                        help="local process pool (default) or Dask")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on a running Dask cluster at tcp://HOST:PORT, e.g. "
                             "tcp://HOST:8786 (implies --engine dask; only tcp:// addresses)")
    parser.add_argument("--resume", action="store_true",
                        help="complete the campaign DIR holds (kept rows stay byte for byte)")
    parser.add_argument("--no-plots", action="store_true",
                        help="write no figures (runs.csv, campaign.json and summary.json only)")
    add_quiet(parser, "no progress bar, table or file list")
    parser.set_defaults(func=run, needs=NEEDS)
    return parser


class _Bar:
    """Progress as a tqdm bar on stderr, if not quiet, on a terminal and with tqdm."""

    def __init__(self, quiet: bool) -> None:
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self.bar is not None:
            self.bar.update(done - self.bar.n)
        elif self.enabled:
            try:
                from tqdm import tqdm
            except ImportError:
                self.enabled = False
                return
            self.bar = tqdm(total=total, initial=done, unit="run", file=sys.stderr,
                            smoothing=0.1, dynamic_ncols=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    """Execute ``sfc-pin campaign``: 0, or 128 + the signal number when stopped (rows kept)."""
    from sfc_pin.campaign.folder import run_campaign_folder
    from sfc_pin.campaign.run import plan
    from sfc_pin.campaign.spec import load_campaign
    from sfc_pin.campaign.store import RUNS_FILE, read_rows
    from sfc_pin.campaign.summary import format_table

    if (args.file is None) == (args.example is None):
        raise SettingsError("give a campaign FILE.toml or --example NAME (one of them)",
                            field="file")
    engine = args.engine or ("dask" if args.scheduler else "process")
    spec = load_campaign(example_path(args.example) if args.example else args.file)
    out = Path(args.out) if args.out else Path("out") / spec.name
    bar = _Bar(args.quiet)
    try:
        outcome = run_campaign_folder(spec, out, engine=engine, jobs=args.jobs,
                                      scheduler=args.scheduler, resume=args.resume,
                                      progress=bar, plots=not args.no_plots)
    except KeyboardInterrupt as exc:
        bar.close()
        signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
        what = "interrupted" if signum == signal.SIGINT else \
            f"terminated ({signal.Signals(signum).name})"
        runs = out / RUNS_FILE
        if not runs.is_file():  # before the folder was opened
            print(f"{what} before the first run", file=sys.stderr)
        else:  # counted on disk: the rows that are there, whatever the moment
            print(f"{what}: {len(read_rows(runs))} of {len(plan(spec))} runs are in "
                  f"{runs}; --resume completes the campaign", file=sys.stderr)
        return 128 + signum
    bar.close()
    if not args.quiet:
        if outcome.repaired:
            print(f"note: {out / RUNS_FILE}: a torn last line was cut; that run was redone",
                  file=sys.stderr)
        if outcome.figures_skipped and not args.no_plots:
            print(f"note: no figures: {outcome.figures_skipped}", file=sys.stderr)
        print(format_table(outcome.summary))
        print("wrote " + ", ".join(str(p) for p in outcome.written))
    return 0
