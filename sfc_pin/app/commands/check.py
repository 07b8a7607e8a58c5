"""``sfc-pin check``: the sectorial properties of a fuzzy bank."""

from __future__ import annotations

import argparse
from typing import Any

from sfc_pin.app.arguments import add_quiet, output_set, warn

__all__ = ["add_parser", "run"]

EPILOG = """examples:
  sfc-pin check                       the paper's bank (Sec. 6 partitions, Table 1)
  sfc-pin check my_bank.toml --json report.json
  sfc-pin check --plot bank.png       phi of each joint as a heat map, failures hatched
"""

NEEDS = ("sfc_pin.fuzzy.config", "sfc_pin.fuzzy.sectorial")


def add_parser(sub: Any) -> None:
    """Declare ``check`` on the subparsers ``sub``."""
    check = sub.add_parser(
        "check", help="check the sectorial properties of a fuzzy bank",
        description="Decide exactly, over the whole plane, whether each joint's fuzzy "
                    "controller has Properties 1-4 of the paper, where each fails, and "
                    "whether the conditions its stability proof uses hold.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    check.add_argument("config", nargs="?", help="TOML file of partitions (default: the "
                       "paper's bank)")
    check.add_argument("--json", metavar="PATH", help="write the report as JSON")
    add_quiet(check, "no report; a warning when the proof's conditions fail")
    check.add_argument("--si", action="store_true", help="print rad-based units, not degrees")
    check.add_argument("--plot", metavar="FILE.png",
                       help="draw each joint's phi(e, e') over the plane with its breakpoints "
                            "and the regions where a property fails")
    check.set_defaults(func=run, needs=NEEDS)


def run(args: argparse.Namespace) -> int:
    """Check the bank and print (and write) the report."""
    from sfc_pin.fuzzy.bank import SectorialFuzzyBank
    from sfc_pin.fuzzy.config import load_bank_toml, toml_joint_names
    from sfc_pin.fuzzy.sectorial import check_bank

    out = output_set(args, ("json", "plot"))
    if args.plot:
        from sfc_pin.viz.plots import pyplot

        pyplot()  # fail early when matplotlib is missing
    bank = (SectorialFuzzyBank.paper() if args.config is None
            else load_bank_toml(args.config, toml_joint_names(args.config)))
    report = check_bank(bank)
    with out:
        if args.json is not None:
            out.write_json(args.json, report.to_dict())
        if args.plot is not None:
            from sfc_pin.viz.bank_plot import plot_bank

            plot_bank(bank, out.path(args.plot), degrees=not args.si)
    if not args.quiet:
        print(report.format(degrees=not args.si))
    elif not report.stability_conditions_hold:
        failing = [j.name for j in report.joints if not j.stability_conditions_hold]
        warn(f"the bank fails the conditions of the stability proof on {', '.join(failing)} "
             "(run without --quiet for where)")
    return 0
