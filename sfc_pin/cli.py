"""The ``sfc-pin`` command line.

Every subcommand prints a one-line ``error: ...`` and exits with status 2 on bad input, and
writes its output files only when it succeeds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .errors import SfcPinError

EPILOG_CHECK = """examples:
  sfc-pin check                       the paper's bank (Sec. 6 partitions, Table 1)
  sfc-pin check my_bank.toml --json report.json
"""


def _cmd_check(args: argparse.Namespace) -> int:
    from . import outputs
    from .bank import SectorialFuzzyBank
    from .fuzzy_config import load_bank_toml, toml_joint_names
    from .sectorial import check_bank

    if args.config is None:
        bank = SectorialFuzzyBank.paper()
    else:
        bank = load_bank_toml(args.config, toml_joint_names(args.config))
    report = check_bank(bank)
    if args.json:
        outputs.write_json(args.json, report.to_dict())
    print(report.format(degrees=not args.si))
    return 0


EPILOG_REPRODUCE = """examples:
  sfc-pin reproduce                          10 s reference run, figures in out/paper
  sfc-pin reproduce --duration 4 --no-plots --json summary.json
"""

#: Figures of ``reproduce``: file name -> (controller, what, joint).
PAPER_FIGURES = {
    "fig4_ctc_errors.png": ("ctc", "errors", None),
    "fig5_ctc_torque_shoulder.png": ("ctc", "torque", 0),
    "fig6_ctc_torque_elbow.png": ("ctc", "torque", 1),
    "fig7_sfc_errors.png": ("sfc", "errors", None),
    "fig8_sfc_torque_shoulder.png": ("sfc", "torque", 0),
    "fig9_sfc_torque_elbow.png": ("sfc", "torque", 1),
    "phase_sfc.png": ("sfc", "phase", None),
    "phase_ctc.png": ("ctc", "phase", None),
}


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from pathlib import Path

    from . import outputs
    from .experiment import comparison_table, run_paper_experiment
    from .simulator import SimulationSettings

    SimulationSettings(duration=args.duration, dt=args.dt)  # validate before any work
    if not args.no_plots:
        from .plots import _pyplot

        _pyplot()  # fail early when matplotlib is missing
    outcome = run_paper_experiment(args.duration, args.dt, progress=not args.quiet)
    summary = outcome.to_dict()
    print(comparison_table(outcome))
    out = Path(args.out)
    written = []
    if not args.no_plots:
        from .lyapunov import LyapunovFunction
        from .plots import plot_errors, plot_phase, plot_torque

        lyap = LyapunovFunction(outcome.bank)
        runs = {"sfc": outcome.sfc, "ctc": outcome.ctc}
        for name, (which, what, joint) in PAPER_FIGURES.items():
            res = runs[which]
            path = out / name
            if what == "errors":
                plot_errors(res, path)
            elif what == "torque":
                assert joint is not None
                plot_torque(res, joint, path)
            else:
                plot_phase(res, lyap, path)
            written.append(path)
    outputs.write_json(out / "summary.json", summary)
    written.append(out / "summary.json")
    if args.json:
        outputs.write_json(args.json, summary)
        written.append(Path(args.json))
    if not args.quiet:
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from .loading import robot_names

    print("\n".join(robot_names()))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sfc-pin`` with all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="sfc-pin",
        description="Sectorial fuzzy motion-tracking control (Santibanez, Kelly & Llama) for "
                    "any fixed-base robot, on Pinocchio.")
    from . import __version__
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    check = sub.add_parser(
        "check", help="check the sectorial properties of a fuzzy bank",
        description="Decide exactly, over the whole plane, whether each joint's fuzzy "
                    "controller has Properties 1-4 of the paper, where each fails, and "
                    "whether the conditions its stability proof uses hold.",
        epilog=EPILOG_CHECK, formatter_class=argparse.RawDescriptionHelpFormatter)
    check.add_argument("config", nargs="?", help="TOML file of partitions (default: the "
                       "paper's bank)")
    check.add_argument("--json", metavar="PATH", help="write the report as JSON")
    check.add_argument("--si", action="store_true", help="print rad-based units, not degrees")
    check.set_defaults(func=_cmd_check)

    rep = sub.add_parser(
        "reproduce", help="reproduce the paper's experiment (both controllers, figures)",
        description="Simulate the paper's reference run on the CICESE arm: sectorial fuzzy "
                    "control against fixed-gain computed torque at the largest gains that "
                    "stay inside the torque limits, with friction, saturation and 1 ms "
                    "sampling; print the comparison, write figures and a JSON summary.",
        epilog=EPILOG_REPRODUCE, formatter_class=argparse.RawDescriptionHelpFormatter)
    rep.add_argument("--out", default="out/paper", metavar="DIR",
                     help="folder of the figures and summary.json (default: out/paper)")
    rep.add_argument("--duration", type=float, default=10.0, metavar="S",
                     help="length of the run [s] (default 10)")
    rep.add_argument("--dt", type=float, default=1e-3, metavar="S",
                     help="control sample period [s] (default 0.001)")
    rep.add_argument("--json", metavar="PATH", help="also write the summary JSON here")
    rep.add_argument("--no-plots", action="store_true", help="write no figures")
    rep.add_argument("--quiet", action="store_true", help="no progress and file list")
    rep.set_defaults(func=_cmd_reproduce)

    robots = sub.add_parser("robots", help="list the robot names ROBOT accepts",
                            description="List the robot names that ROBOT arguments accept: the paper's arm "
                            "and the example-robot-data robots.")
    robots.set_defaults(func=_cmd_robots)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin``; returns the exit status (0 success, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except SfcPinError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
