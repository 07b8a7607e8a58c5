"""``sfc-pin bench``: the benchmarks, as ratios to baselines timed in the same run."""

from __future__ import annotations

import argparse
from typing import Any

from sfc_pin.app.arguments import add_quiet, output_set

__all__ = ["add_parser", "run"]

NEEDS = ("sfc_pin.app.bench", "sfc_pin.campaign.bench", "mujoco", "distributed")


def add_parser(sub: Any) -> None:
    """Declare ``bench`` on the subparsers ``sub``."""
    bench = sub.add_parser(
        "bench", help="measure the controller step and the simulator",
        description="Time the fuzzy evaluation against simpful, the controller step against "
                    "a bare RNEA, the reference simulation against a bare loop of the same "
                    "Pinocchio calls, and the step on chains of 2 to 64 joints; all as ratios "
                    "to baselines measured in the same run.",
        epilog="examples:\n  sfc-pin bench --json bench.json\n  sfc-pin bench --quick",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    bench.add_argument("--json", metavar="PATH", help="write the results as JSON")
    add_quiet(bench, "no table")
    bench.add_argument("--quick", action="store_true",
                       help="fewer repeats, 2 s simulations and a 40-run campaign of 0.25 s "
                            "runs (30-60 s on two cores); the goals are for the full benchmark")
    bench.set_defaults(func=run, needs=NEEDS)


def run(args: argparse.Namespace) -> int:
    """Run the benchmarks, print the table, write the JSON."""
    from sfc_pin.app.bench import format_table, run_benchmarks

    out = output_set(args, ("json",))
    results = run_benchmarks(quick=args.quick)
    if not args.quiet:
        print(format_table(results))
    with out:
        if args.json is not None:
            out.write_json(args.json, results)
    return 0
