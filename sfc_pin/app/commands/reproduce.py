"""``sfc-pin reproduce``: the paper's experiment, its table, figures and JSON summary."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sfc_pin.app.arguments import add_timing

__all__ = ["PAPER_FIGURES", "add_parser", "run"]

EPILOG = """examples:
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


def add_parser(sub: Any) -> None:
    """Declare ``reproduce`` on the subparsers ``sub``."""
    rep = sub.add_parser(
        "reproduce", help="reproduce the paper's experiment (both controllers, figures)",
        description="Simulate the paper's reference run on the CICESE arm: sectorial fuzzy "
                    "control against fixed-gain computed torque at the largest gains that "
                    "stay inside the torque limits, with friction, saturation and 1 ms "
                    "sampling; print the comparison, write figures and a JSON summary.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    rep.add_argument("--out", default="out/paper", metavar="DIR",
                     help="folder of the figures and summary.json (default: out/paper)")
    add_timing(rep)
    rep.add_argument("--json", metavar="PATH", help="also write the summary JSON here")
    rep.add_argument("--no-plots", action="store_true", help="write no figures")
    rep.add_argument("--quiet", action="store_true", help="no progress and file list")
    rep.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the experiment, print the comparison, write figures and summaries."""
    from sfc_pin import outputs
    from sfc_pin.app.experiment import TRANSIENT, run_paper_experiment
    from sfc_pin.app.report import metrics_table
    from sfc_pin.simulation.simulator import SimulationSettings

    SimulationSettings(duration=args.duration, dt=args.dt)  # validate before any work
    if not args.no_plots:
        from sfc_pin.viz.plots import pyplot

        pyplot()  # fail early when matplotlib is missing
    outcome = run_paper_experiment(args.duration, args.dt, progress=not args.quiet)
    summary = outcome.to_dict()
    print(metrics_table([outcome.sfc, outcome.ctc], TRANSIENT))
    gains = ", ".join(f"{j}: kp = {p:.1f} 1/s^2, kv = {v:.2f} 1/s" for j, p, v in
                      zip(outcome.sfc.joint_names, outcome.kp, outcome.kv, strict=True))
    print(f"computed-torque gains (largest inside the limits): {gains}")
    print(f"wall time {outcome.wall_time:.2f} s, {outcome.search_runs} gain-search runs")
    out = Path(args.out)
    written = []
    if not args.no_plots:
        from sfc_pin.fuzzy.lyapunov import LyapunovFunction
        from sfc_pin.viz.plots import plot_errors, plot_phase, plot_torque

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
