"""The ``sfc-pin`` command line.

Every subcommand prints a one-line ``error: ...`` and exits with status 2 on bad input, and
writes its output files only when it succeeds.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from sfc_pin.errors import SfcPinError

EPILOG_CHECK = """examples:
  sfc-pin check                       the paper's bank (Sec. 6 partitions, Table 1)
  sfc-pin check my_bank.toml --json report.json
"""


def _cmd_check(args: argparse.Namespace) -> int:
    from sfc_pin import outputs
    from sfc_pin.fuzzy.bank import SectorialFuzzyBank
    from sfc_pin.fuzzy.config import load_bank_toml, toml_joint_names
    from sfc_pin.fuzzy.sectorial import check_bank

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

    from sfc_pin import outputs
    from sfc_pin.app.experiment import comparison_table, run_paper_experiment
    from sfc_pin.simulation.simulator import SimulationSettings

    SimulationSettings(duration=args.duration, dt=args.dt)  # validate before any work
    if not args.no_plots:
        from sfc_pin.viz.plots import pyplot

        pyplot()  # fail early when matplotlib is missing
    outcome = run_paper_experiment(args.duration, args.dt, progress=not args.quiet)
    summary = outcome.to_dict()
    print(comparison_table(outcome))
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


EPILOG_TRACK = """examples:
  sfc-pin track panda --html /tmp/panda.html         replay page of the Panda (fingers locked)
  sfc-pin track urdf/cicese_arm2.urdf --meshcat      watch it live in the browser
  sfc-pin track ur5 --controller ctc --duration 5 --json ur5.json
  sfc-pin track cicese_arm2 --trajectory paper --sfc paper --plot arm.png
  sfc-pin track go1 --fixed-base --no-friction
  sfc-pin track my_robot.urdf --trajectory motion.csv --sfc my_bank.toml --npz run.npz

The Panda's finger joints are locked unless --lock is given. ROBOT is a URDF path,
cicese_arm2, or an example-robot-data name (sfc-pin robots lists them).
"""

#: Joints locked by default, per example-robot-data robot (grippers).
DEFAULT_LOCKS = {"panda": ("panda_finger_joint1", "panda_finger_joint2")}


def _cmd_track(args: argparse.Namespace) -> int:
    from sfc_pin import outputs
    from sfc_pin.app.track import prepare_run, run_tracking, summary_table, track_summary

    viewer: Any = None
    if args.meshcat or args.html:
        from sfc_pin.viz import viewer as viewer_module  # fail early when meshcat is missing

        viewer = viewer_module
    if args.plot:
        from sfc_pin.viz.plots import pyplot

        pyplot()
    lock = args.lock if args.lock is not None else DEFAULT_LOCKS.get(args.robot, ())
    setup = prepare_run(args.robot, lock=lock, fixed_base=args.fixed_base,
                        trajectory=args.trajectory, controller=args.controller,
                        sfc_config=args.sfc, kp=args.kp, kv=args.kv, duration=args.duration,
                        dt=args.dt, friction=not args.no_friction)
    if not args.quiet:
        for note in setup.notes:
            print(f"note: {note}")
    result = run_tracking(setup, progress=not args.quiet)
    summary = track_summary(result)
    if not args.quiet:
        print(summary_table(result))
    q_ghost = result.q_d_config
    if args.json:
        outputs.write_json(args.json, summary)
    if args.npz:
        result.save_npz(args.npz)
    if args.plot:
        from sfc_pin.viz.plots import plot_tracking

        plot_tracking(result, args.plot)
    if args.html:
        assert viewer is not None
        viewer.write_replay_html(args.html, setup.robot, result.t, result.q, q_ghost)
        if not args.quiet:
            print(f"wrote {args.html}")
    if args.meshcat:
        assert viewer is not None
        with viewer.start_meshcat() as server:
            print(f"meshcat: {server.url}", flush=True)
            viewer.show_motion(server, setup.robot, result.t, result.q, q_ghost,
                               speed=args.speed)
            if not args.no_wait:
                _wait_for_enter("press Enter to stop the viewer ")
    return 0


def _wait_for_enter(prompt: str) -> None:
    """Wait for a line (or end of input) on stdin, polling so that signals (Ctrl-C,
    SIGTERM) are handled at once even when the kernel delivers them to another thread."""
    import select

    print(prompt, end="", flush=True)
    stream = sys.stdin
    if stream is None or stream.closed:
        return
    while True:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            stream.readline()
            return


def _positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def _cmd_bench(args: argparse.Namespace) -> int:
    from sfc_pin import outputs
    from sfc_pin.app.bench import format_table, run_benchmarks

    results = run_benchmarks(quick=args.quick)
    print(format_table(results))
    if args.json:
        outputs.write_json(args.json, results)
    return 0


def _cmd_robots(args: argparse.Namespace) -> int:
    from sfc_pin.model.loading import robot_names

    print("\n".join(robot_names()))
    return 0


def _add_timing(parser: argparse.ArgumentParser) -> None:
    """--duration and --dt, validated by the simulation settings."""
    parser.add_argument("--duration", type=float, default=10.0, metavar="S",
                        help="length of the run [s] (default 10)")
    parser.add_argument("--dt", type=float, default=1e-3, metavar="S",
                        help="control sample period [s] (default 0.001)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sfc-pin`` with all its subcommands."""
    parser = argparse.ArgumentParser(
        prog="sfc-pin",
        description="Sectorial fuzzy motion-tracking control (Santibanez, Kelly & Llama) for "
                    "any fixed-base robot, on Pinocchio.")
    from sfc_pin import __version__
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
    _add_timing(rep)
    rep.add_argument("--json", metavar="PATH", help="also write the summary JSON here")
    rep.add_argument("--no-plots", action="store_true", help="write no figures")
    rep.add_argument("--quiet", action="store_true", help="no progress and file list")
    rep.set_defaults(func=_cmd_reproduce)

    tr = sub.add_parser(
        "track", help="track a trajectory on any fixed-base robot and show it",
        description="Load a robot, track a desired trajectory with the sectorial fuzzy "
                    "controller (or computed torque) in a simulation with friction, "
                    "saturation and sampled control, print per-joint metrics, and show the "
                    "motion in meshcat or write a replay page, a plot, JSON or NPZ.",
        epilog=EPILOG_TRACK, formatter_class=argparse.RawDescriptionHelpFormatter)
    tr.add_argument("robot", metavar="ROBOT", help="URDF path or robot name")
    tr.add_argument("--lock", nargs="+", metavar="JOINT", help="joints held fixed")
    tr.add_argument("--fixed-base", action="store_true",
                    help="weld a floating root to the world")
    tr.add_argument("--trajectory", default="default", metavar="default|paper|FILE.csv",
                    help="desired motion: the default step plus sinusoid inside the joint "
                         "limits, the paper's eq. (9), or a CSV t,<joint>,... (default: "
                         "default)")
    tr.add_argument("--controller", choices=("sfc", "ctc"), default="sfc",
                    help="sectorial fuzzy (default) or fixed-gain computed torque")
    tr.add_argument("--sfc", metavar="CONFIG.toml|paper",
                    help="fuzzy partitions from a TOML file (joints left out take the default "
                         "design), or 'paper' for the paper's bank")
    tr.add_argument("--kp", type=_positive, help="computed-torque kp [1/s^2]")
    tr.add_argument("--kv", type=_positive, help="computed-torque kv [1/s]")
    _add_timing(tr)
    tr.add_argument("--no-friction", action="store_true", help="a friction-free plant")
    tr.add_argument("--meshcat", action="store_true",
                    help="play the motion in meshcat (prints the URL; desired motion as a "
                         "translucent ghost)")
    tr.add_argument("--speed", type=_positive, default=1.0,
                    help="playback speed for --meshcat (default 1 = real time)")
    tr.add_argument("--no-wait", action="store_true",
                    help="with --meshcat, stop the viewer right after playing")
    tr.add_argument("--html", metavar="FILE", help="write a self-contained replay page")
    tr.add_argument("--plot", metavar="FILE.png", help="plot errors and torques")
    tr.add_argument("--json", metavar="PATH", help="write the summary JSON")
    tr.add_argument("--npz", metavar="PATH", help="write the whole run as NPZ")
    tr.add_argument("--quiet", action="store_true", help="print nothing but errors")
    tr.set_defaults(func=_cmd_track)

    bench = sub.add_parser(
        "bench", help="measure the controller step and the simulator",
        description="Time the fuzzy evaluation against simpful, the controller step against "
                    "a bare RNEA, the reference simulation against a bare loop of the same "
                    "Pinocchio calls, and the step on chains of 2 to 64 joints; all as ratios "
                    "to baselines measured in the same run.",
        epilog="examples:\n  sfc-pin bench --json bench.json\n  sfc-pin bench --quick",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    bench.add_argument("--json", metavar="PATH", help="write the results as JSON")
    bench.add_argument("--quick", action="store_true",
                       help="fewer repeats and a 2 s simulation (a few seconds)")
    bench.set_defaults(func=_cmd_bench)

    robots = sub.add_parser(
        "robots", help="list the robot names ROBOT accepts",
        description="List the robot names that ROBOT arguments accept: the paper's arm and "
                    "the example-robot-data robots.")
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
