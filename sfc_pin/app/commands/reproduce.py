"""``sfc-pin reproduce``: the paper's experiment, its table, figures and JSON summary."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from sfc_pin.app import arguments
from sfc_pin.app.arguments import warn
from sfc_pin.app.needs import DRAWING
from sfc_pin.simulation.plants import plant_names

__all__ = ["PAPER_FIGURES", "add_parser", "comparison_table", "run"]

EPILOG = """examples:
  sfc-pin reproduce                          10 s reference run, figures in out/paper
  sfc-pin reproduce --duration 4 --no-plots --json summary.json
  sfc-pin reproduce --payload 0.5 --encoder 4096 --delay 2    the same on an imperfect arm
"""

#: Figures of ``reproduce``: file name -> (law, what, joint).
PAPER_FIGURES = {
    "fig4_ctc_errors.png": ("ctc", "errors", None),
    "fig5_ctc_torque_shoulder.png": ("ctc", "torque", 0),
    "fig6_ctc_torque_elbow.png": ("ctc", "torque", 1),
    "fig7_sfc_errors.png": ("sfc", "errors", None),
    "fig8_sfc_torque_shoulder.png": ("sfc", "torque", 0),
    "fig9_sfc_torque_elbow.png": ("sfc", "torque", 1),
    "phase_sfc.png": ("sfc", "phase", None),
    "phase_ctc.png": ("ctc", "phase", None),
    "phase_sfc_ideal.png": ("ideal", "phase", None),
    "lyapunov.png": ("sfc", "lyapunov", None),
    "comparison.png": ("all", "comparison", None),
}

PHASE_CAPTION = {
    "sfc": ("Error against error rate along the run. The plant has friction and the torques "
            "are clipped, so V of eq. (5) is not a Lyapunov function here and its level sets "
            "are not drawn; see phase_sfc_ideal.png and lyapunov.png."),
    "ctc": ("Error against error rate along the run. V of eq. (5) belongs to the sectorial fuzzy "
            "controller's closed loop and says nothing about this one, so it is not drawn."),
    "ideal": ("The SFC on the ideal closed loop (no friction, no torque clipping, exact "
              "measurement), where V of eq. (5) is a Lyapunov function. Axes: per joint, its part "
              "of V, V_i = e'^2/2 + P(e) with P(e) = int_0^e phi_i(xi, 0) d xi, in energy "
              "coordinates: horizontally x = sign(e) sqrt(2 P(e)), the error written as the speed "
              "whose kinetic energy equals its potential, vertically the error rate e', both in "
              "deg/s on equal scales; the top axis reads the error e itself in degrees. There V_i "
              "= (x^2 + e'^2)/2, so its level sets are the grey circles (equally spaced radii up "
              "to the start's), and the path crosses them inwards. In the plane (e, e') they would "
              "reach rates far beyond the run's and read as vertical lines."),
}
LYAPUNOV_CAPTION = ("V of eq. (5) along the SFC's runs. On the ideal closed loop (no friction, "
                    "no clipping; only the 1 ms sample-and-hold differs from eq. (4)) it "
                    "falls by several decades to the floor the sampling leaves, and "
                    "oscillates there. On the reference plant, with friction (never "
                    "compensated) and torque clipping, the proof does not apply: V settles "
                    "at a level the friction sustains, rising and falling with it.")

NEEDS = ("sfc_pin.runs.paper", "sfc_pin.app.report", *DRAWING)


def add_parser(sub: Any) -> None:
    """Declare ``reproduce`` on the subparsers ``sub``."""
    rep = sub.add_parser(
        "reproduce", help="reproduce the paper's experiment (every law, figures)",
        description="Simulate the paper's reference run on the CICESE arm: sectorial fuzzy "
                    "control against computed torque at gains searched under the rule that "
                    "no sample saturates (and at the largest critically damped ones), and "
                    "against computed torque with the fuzzy bank's own gains, bounded and "
                    "unbounded; friction, saturation and 1 ms sampling; print the "
                    "comparison, write figures and a JSON summary.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    rep.add_argument("--out", default="out/paper", metavar="DIR",
                     help="folder of the figures and summary.json (default: out/paper)")
    arguments.add_timing(rep)
    rep.add_argument("--json", metavar="PATH", help="also write the summary JSON here")
    rep.add_argument("--no-plots", action="store_true", help="write no figures")
    arguments.add_quiet(rep)
    rep.add_argument("--plant", choices=plant_names(), default="native",
                     help="the simulated physics (default: native, Pinocchio; mujoco needs "
                          "the mujoco extra)")
    arguments.add_imperfections(rep)
    rep.set_defaults(func=run, needs=NEEDS)


def _figures(outcome: Any, paths: dict[str, Path]) -> None:
    """Draw the figures named in ``paths`` (keys of PAPER_FIGURES) to their paths, closed."""
    from sfc_pin.fuzzy.lyapunov import LyapunovFunction
    from sfc_pin.runs.paper import TRANSIENT
    from sfc_pin.viz import plots

    lyap = LyapunovFunction(outcome.bank)
    for name, path in paths.items():
        which, what, joint = PAPER_FIGURES[name]
        res = outcome.ideal_sfc if which == "ideal" else outcome.runs.get(which)
        if what == "errors":
            fig = plots.plot_errors(res, path, transient=TRANSIENT)
        elif what == "torque":
            assert joint is not None
            fig = plots.plot_torque(res, joint, path)
        elif what == "phase":
            fig = plots.plot_phase(res, path, lyapunov=lyap if which == "ideal" else None,
                                   caption=PHASE_CAPTION[which])
        elif what == "lyapunov":
            fig = plots.plot_lyapunov([outcome.ideal_sfc, res], lyap, path,
                                      caption=LYAPUNOV_CAPTION)
        else:
            fig = plots.plot_comparison(outcome.runs, path, TRANSIENT,
                                        settled_from=outcome.settled_from)
        plots.pyplot().close(fig)


def comparison_table(outcome: Any) -> str:
    """The terminal report of ``outcome``: every law's metrics from TRANSIENT and from the
    settled window, gains [1/s^2], [1/s], bound [deg/s^2], verdicts."""
    from sfc_pin.app.report import metrics_table
    from sfc_pin.runs.paper import CONTROLLERS, TRANSIENT
    from sfc_pin.runs.spec import DEFAULT_TOLERANCE
    from sfc_pin.simulation.imperfections import Imperfections

    runs = list(outcome.runs.values())
    rows = [metrics_table(runs, TRANSIENT), "", metrics_table(runs, outcome.settled_from), ""]
    names = outcome.sfc.joint_names
    for key, (kp, kv) in outcome.gains.items():
        gains = ", ".join(f"{j}: kp = {p:.1f} 1/s^2, kv = {v:.2f} 1/s"
                          for j, p, v in zip(names, kp, kv, strict=True))
        rows.append(f"{CONTROLLERS[key]} gains: {gains}")
    rows.append("bound of CTC bounded (the bank's y2): " + ", ".join(
        f"{j}: {math.degrees(p.output[-1]):.0f} deg/s^2"
        for j, p in zip(names, outcome.bank.partitions, strict=True)))
    if outcome.verdicts:
        why = {k: outcome.outcomes[k].judgement.why for k in outcome.verdicts}  # "" when ok
        rows.append(f"verdicts (RMS and largest error over t >= "
                    f"{min(TRANSIENT, outcome.settled_from):g} s against "
                    f"{math.degrees(DEFAULT_TOLERANCE):g} deg per joint, saturated samples; "
                    "runs/verdict.py): " + ", ".join(
                        f"{CONTROLLERS[k]} {v}" + (f" ({why[k]})" if why[k] else "")
                        for k, v in outcome.verdicts.items()))
    rows.append(f"gain search: {outcome.search.runs} runs (budget {outcome.search.budget} beyond "
                f"the bisection), no sample saturating; wall time {outcome.wall_time:.1f} s")
    default = Imperfections().to_dict()
    sfc = outcome.outcomes["sfc"]
    record = sfc.spec.imperfections.to_dict(sfc.context.robot)
    changed = {k: v for k, v in record.items() if v != default[k]}
    if changed:
        rows.append("imperfections: " + ", ".join(f"{k} = {v}" for k, v in changed.items()))
    return "\n".join(rows)


def run(args: argparse.Namespace) -> int:
    """Run the experiment, print the comparison, write figures and summaries."""
    from sfc_pin import outputs
    from sfc_pin.app.report import StderrProgress
    from sfc_pin.runs.paper import CONTROLLERS, run_paper_experiment
    from sfc_pin.simulation.simulator import SimulationSettings

    SimulationSettings(duration=args.duration, dt=args.dt)  # validate before any work
    out_dir = Path(args.out)
    files = outputs.OutputSet()
    figures = {} if args.no_plots else {
        name: files.add(out_dir / name, field="--out", make_parents=True) for name in PAPER_FIGURES}
    summary_path = files.add(out_dir / "summary.json", field="--out", make_parents=True)
    if args.json is not None:
        files.add(args.json, field="--json")
    imperfections = arguments.imperfections_from_args(args)
    if imperfections.payload_frame is not None:  # an unknown frame, before any work
        from sfc_pin.model.loading import ARM_URDF, load_robot

        imperfections.apply_to_robot(load_robot(ARM_URDF))
    if not args.no_plots:
        from sfc_pin.viz.plots import pyplot

        pyplot()  # fail early when matplotlib is missing
    outcome = run_paper_experiment(args.duration, args.dt, imperfections=imperfections,
                                   plant=args.plant,
                                   progress=None if args.quiet else StderrProgress())
    summary = outcome.to_dict()
    if not args.quiet:
        print(comparison_table(outcome))
    for key, law in outcome.outcomes.items():
        if law.warning is not None:
            warn(f"{CONTROLLERS[key]}: {law.warning}")
    with files:
        _figures(outcome, {name: files.path(path) for name, path in figures.items()})
        files.write_json(summary_path, summary)
        if args.json is not None:
            files.write_json(args.json, summary)
    written = [*figures.values(), summary_path, *([] if args.json is None else [Path(args.json)])]
    if not args.quiet:
        print("wrote " + ", ".join(str(p) for p in written))
    return 0
