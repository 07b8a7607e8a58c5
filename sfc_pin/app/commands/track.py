"""``sfc-pin track``: track a trajectory on any fixed-base robot, report it and show it."""

from __future__ import annotations

import argparse
from typing import Any

from sfc_pin.app.arguments import (
    add_imperfections,
    add_robot,
    add_timing,
    imperfections_from_args,
    positive,
    wait_for_enter,
)
from sfc_pin.control.registry import controller_names
from sfc_pin.simulation.plants import plant_names

__all__ = ["CONTROLLER_LABELS", "OUTPUT_OPTIONS", "add_parser", "run"]

EPILOG = """examples:
  sfc-pin track panda --html /tmp/panda.html         replay page of the Panda (fingers locked)
  sfc-pin track urdf/cicese_arm2.urdf --meshcat      watch it live in the browser
  sfc-pin track ur5 --controller ctc --duration 5 --json ur5.json
  sfc-pin track cicese_arm2 --trajectory paper --sfc paper --plot arm.png
  sfc-pin track go1 --fixed-base --no-friction
  sfc-pin track my_robot.urdf --trajectory motion.csv --sfc my_bank.toml --npz run.npz
  sfc-pin track ur5 --payload 1.0 --mass-scale 1.1 --encoder 4096 --delay 1

The Panda's finger joints are locked unless --lock is given. ROBOT is a URDF path,
cicese_arm2, or an example-robot-data name (sfc-pin robots lists them).
"""

#: The options that name output files, all written together at the end of a run.
OUTPUT_OPTIONS = ("json", "npz", "plot", "html")

#: How each controller name is shown in tables and results.
CONTROLLER_LABELS = {"sfc": "sectorial fuzzy", "ctc": "computed torque",
                     "ctc-bounded": "computed torque, bounded",
                     "ctc-matched": "computed torque, matched"}


def add_parser(sub: Any) -> None:
    """Declare ``track`` on the subparsers ``sub``."""
    tr = sub.add_parser(
        "track", help="track a trajectory on any fixed-base robot and show it",
        description="Load a robot, track a desired trajectory with the sectorial fuzzy "
                    "controller (or a baseline) in a simulation with friction, saturation "
                    "and sampled control, print per-joint metrics, and show the motion in "
                    "meshcat or write a replay page, a plot, JSON or NPZ.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_robot(tr)
    tr.add_argument("--trajectory", default="default", metavar="default|paper|FILE.csv",
                    help="desired motion: the default step plus sinusoid inside the joint "
                         "limits, the paper's eq. (9), or a CSV t,<joint>,... (default: "
                         "default)")
    tr.add_argument("--controller", choices=controller_names(), default="sfc",
                    help="sectorial fuzzy (default), fixed-gain computed torque (ctc), or "
                         "computed torque with the fuzzy bank's near-origin gains, its outer "
                         "loop clipped to the bank's bound (ctc-bounded) or not "
                         "(ctc-matched)")
    tr.add_argument("--sfc", metavar="CONFIG.toml|paper",
                    help="fuzzy partitions from a TOML file (joints left out take the default "
                         "design), or 'paper' for the paper's bank")
    tr.add_argument("--allow-unstable", action="store_true",
                    help="run a --sfc bank that fails the conditions of the stability proof "
                         "(sfc-pin check shows where); it is refused otherwise")
    tr.add_argument("--kp", type=positive, help="computed-torque kp [1/s^2]")
    tr.add_argument("--kv", type=positive, help="computed-torque kv [1/s]")
    tr.add_argument("--plant", choices=plant_names(), default="native",
                    help="the simulated physics (default: native, Pinocchio)")
    add_timing(tr)
    tr.add_argument("--no-friction", action="store_true", help="a friction-free plant")
    tr.add_argument("--meshcat", action="store_true",
                    help="play the motion in meshcat (prints the URL; desired motion as a "
                         "translucent ghost)")
    tr.add_argument("--speed", type=positive, default=1.0,
                    help="playback speed for --meshcat (default 1 = real time)")
    tr.add_argument("--no-wait", action="store_true",
                    help="with --meshcat, stop the viewer right after playing")
    tr.add_argument("--html", metavar="FILE", help="write a self-contained replay page")
    tr.add_argument("--plot", metavar="FILE.png",
                    help="plot desired and actual positions, errors and torques")
    tr.add_argument("--json", metavar="PATH", help="write the summary JSON")
    tr.add_argument("--npz", metavar="PATH", help="write the whole run as NPZ")
    tr.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_imperfections(tr)
    tr.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the run from the arguments, simulate it, report it, show it."""
    from sfc_pin import outputs
    from sfc_pin.app.report import metrics_table, run_summary
    from sfc_pin.app.specs import bank_from_spec, motion_from_spec
    from sfc_pin.control.registry import make_controller
    from sfc_pin.model.loading import load_robot
    from sfc_pin.simulation.plants import make_plant
    from sfc_pin.simulation.simulator import SimulationSettings, simulate

    out = outputs.OutputSet()
    for option in OUTPUT_OPTIONS:
        if getattr(args, option) is not None:
            out.add(getattr(args, option), field=f"--{option}")
    viewer: Any = None
    if args.meshcat or args.html:
        from sfc_pin.viz import viewer  # fail early when meshcat is missing
    if args.plot:
        from sfc_pin.viz.plots import pyplot

        pyplot()
    settings = SimulationSettings(duration=args.duration, dt=args.dt)
    imperfections = imperfections_from_args(args)
    robot = load_robot(args.robot, lock_joints=args.lock, fixed_base=args.fixed_base)
    robot.check_inertia()
    plant_robot = imperfections.apply_to_robot(robot)  # the controller keeps ``robot``
    motion = motion_from_spec(robot, args.trajectory, args.duration)
    bank, notes = bank_from_spec(robot, args.sfc, motion, args.duration)
    if args.controller == "sfc" and args.sfc not in (None, "paper"):
        _check_stability(bank, args.sfc, args.allow_unstable)
    controller = make_controller(args.controller, robot, bank, kp=args.kp, kv=args.kv)
    plant = make_plant(args.plant, plant_robot,
                       None if args.no_friction else imperfections.friction(robot))
    if not args.quiet:
        for note in (*motion.notes, *(n for n in notes if n not in motion.notes)):
            print(f"note: {note}")
    result = simulate(plant, controller, motion.trajectory, settings, q0=motion.start,
                      sensor=imperfections.sensor(settings.dt),
                      label=CONTROLLER_LABELS.get(args.controller, args.controller),
                      progress=not args.quiet)
    if not args.quiet:
        print(metrics_table([result]))
    with out:
        if args.json is not None:
            out.write_json(args.json, run_summary(result) | {
                "imperfections": imperfections.to_dict(robot)})
        if args.npz is not None:
            result.save_npz(out.path(args.npz))
        if args.plot is not None:
            from sfc_pin.viz.plots import plot_tracking

            plot_tracking(result, out.path(args.plot))
        if args.html is not None:
            viewer.write_replay_html(out.path(args.html), robot, result.t, result.q,
                                     result.q_d_config)
    if args.html is not None and not args.quiet:
        print(f"wrote {args.html}")
    if args.meshcat:
        with viewer.start_meshcat() as server:
            print(f"meshcat: {server.url}", flush=True)
            viewer.show_motion(server, robot, result.t, result.q, result.q_d_config,
                               speed=args.speed)
            if not args.no_wait:
                wait_for_enter("press Enter to stop the viewer ")
    return 0


def _check_stability(bank: Any, source: str, allow: bool) -> None:
    """Refuse a bank from ``source`` that fails the Sec. 4 conditions, unless ``allow``; then
    warn instead."""
    import warnings

    from sfc_pin.errors import ConfigError
    from sfc_pin.fuzzy.sectorial import check_bank

    report = check_bank(bank)
    if report.stability_conditions_hold:
        return
    failing = ", ".join(j.name for j in report.joints if not j.stability_conditions_hold)
    message = (f"the bank in {source} fails the conditions of the stability proof for "
               f"joint(s) {failing} (sfc-pin check {source} shows where)")
    if not allow:
        raise ConfigError(f"{message}; pass --allow-unstable to run it anyway")
    warnings.warn(message, UserWarning, stacklevel=2)
