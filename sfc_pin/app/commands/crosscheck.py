"""``sfc-pin crosscheck``: Pinocchio against MuJoCo (:mod:`sfc_pin.simulation.crosscheck`)."""

from __future__ import annotations

import argparse
from typing import Any

from sfc_pin.app.arguments import add_quiet, add_robot, count, output_set, warn
from sfc_pin.simulation.crosscheck import crosscheck

__all__ = ["EPILOG", "add_parser", "run"]

EPILOG = """examples:
  sfc-pin crosscheck cicese_arm2
  sfc-pin crosscheck panda --samples 500            (fingers locked, as in track)
  sfc-pin crosscheck talos --fixed-base --json talos.json

exit status: 0 the engines agree, 1 they disagree (a finding), 2 bad input
"""

NEEDS = ("sfc_pin.simulation.crosscheck", "mujoco")


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``crosscheck`` subcommand to ``subparsers`` (of ``argparse``)."""
    parser: argparse.ArgumentParser = subparsers.add_parser(
        "crosscheck", help="compare Pinocchio's and MuJoCo's dynamics of a robot",
        description="Compare Pinocchio and MuJoCo at seeded random states inside the joint "
                    "limits: mass matrix, bias forces C v + g and forward dynamics (ABA "
                    "against MuJoCo's unconstrained qacc), as largest relative errors; print "
                    "a table and optionally write JSON. Needs the mujoco extra.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_robot(parser)
    parser.add_argument("--samples", type=count, default=100, metavar="N",
                        help="number of random states (default 100)")
    parser.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the random states (default 0)")
    parser.add_argument("--json", metavar="PATH", help="write the report as JSON")
    add_quiet(parser, "no report; a warning when the engines disagree")
    parser.set_defaults(func=run, needs=NEEDS)
    return parser


def run(args: argparse.Namespace) -> int:
    """Run ``crosscheck``: 0 when the engines agree, 1 when they disagree (bad input raises)."""
    from sfc_pin.model.loading import load_robot

    out = output_set(args, ("json",))  # checked before the run
    robot = load_robot(args.robot, lock_joints=args.lock, fixed_base=args.fixed_base)
    report = crosscheck(robot, args.samples, args.seed)
    if not args.quiet:
        print(report.format())
    elif not report.ok:
        warn(f"Pinocchio and MuJoCo disagree on {args.robot} (run without --quiet for the "
             "largest errors)")
    with out:
        if args.json is not None:
            out.write_json(args.json, report.to_dict())
    return 0 if report.ok else 1
