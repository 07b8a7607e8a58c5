"""``sfc-pin identify``: a robot's link inertias and joint friction (:mod:`sfc_pin.identify`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from sfc_pin.app import arguments
from sfc_pin.app.arguments import warn
from sfc_pin.app.needs import DRAWING, RUNNING
from sfc_pin.control.registry import controller_names
from sfc_pin.errors import SettingsError

__all__ = ["EPILOG", "NEEDS", "add_parser", "run"]

EPILOG = """examples:
  sfc-pin identify cicese_arm2 --truth truth.urdf --out out/identified
  sfc-pin identify ur5 --truth ur5_truth.urdf --encoder 65536 --torque-noise 0.05
  sfc-pin identify panda --log run.npz --validate held_out.npz --out out/panda
  sfc-pin track truth.urdf --model out/identified/identified.urdf --controller ctc

Writes identified.urdf (the input URDF with the fitted inertias and friction: the whole
model track reads), excitation.csv (with --truth: a track --trajectory file), torques.png
and report.json in --out, all or none.
"""

#: The imperfection options of ``track`` that identify takes for its closed loop.
SHARED_OPTIONS = ("--encoder", "--extra-friction")

NEEDS = ("sfc_pin.identify.pipeline", "sfc_pin.identify.files", "sfc_pin.identify.plot",
         "sfc_pin.app.report", *DRAWING, *RUNNING)


def add_parser(sub: Any) -> None:
    """Declare ``identify`` on the subparsers ``sub``."""
    parser = sub.add_parser(
        "identify", help="identify a robot's link inertias and joint friction",
        description="Design an exciting trajectory (a Fourier series inside the joint limits, "
                    "conditioned for the base regressor), take data on a robot given as the truth "
                    "(closed loop, with an encoder, extra friction and torque noise) or read a "
                    "log, fit the base parameters by weighted least squares, make every link "
                    "physically consistent, and validate the torque prediction on held-out data.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    arguments.add_robot(parser)
    data = parser.add_argument_group("data", "give --truth or --log")
    data.add_argument("--truth", metavar="TRUTH.urdf",
                      help="a URDF of the robot's joints to take data on (the real robot)")
    data.add_argument("--exact", action="store_true",
                      help="with --truth, record its inverse dynamics along the excitation (no "
                           "simulation: noise-free data up to --encoder and --torque-noise)")
    data.add_argument("--log", metavar="FILE",
                      help="a recording: the NPZ of `track --npz`, or a CSV t,q_<joint>..., "
                           "tau_<joint>... (v_<joint> optional)")
    data.add_argument("--sampled-torques", action="store_true",
                      help="with --log, its torques are measured at their sample times (a "
                           "torque sensor), not commands held over each sample period")
    data.add_argument("--validate", metavar="FILE",
                      help="with --log, a held-out recording (default: the log's last quarter)")
    for flag, metavar, text in arguments.IMPERFECTION_OPTIONS:  # track's own, on the truth
        if flag in SHARED_OPTIONS:
            data.add_argument(flag, metavar=metavar, help=f"with --truth: {text}")
    data.add_argument("--torque-noise", type=float, default=0.0, metavar="NM",
                      help="with --truth, standard deviation of the measured torques' white "
                           "noise [N m] (default 0)")
    data.add_argument("--controller", default="ctc", choices=controller_names(),
                      help="with --truth, the law that tracks the excitation (default ctc)")
    data.add_argument("--seed", type=int, default=0, metavar="N",
                      help="seed of the excitation (the held-out one: N + 1) and the noise "
                           "(default 0)")
    parser.add_argument("--duration", type=arguments.positive, default=20.0, metavar="S",
                        help="length of the data on the truth [s] (default 20; the "
                             "held-out run is as long)")
    parser.add_argument("--period", type=arguments.positive, default=10.0, metavar="S",
                        help="period of the excitation [s] (default 10)")
    parser.add_argument("--harmonics", type=arguments.count, default=5, metavar="L",
                        help="harmonics of the excitation per joint (default 5)")
    parser.add_argument("--evaluations", type=arguments.count, default=500, metavar="N",
                        help="objective evaluations per optimisation of the excitation "
                             "(default 500)")
    parser.add_argument("--cutoff", type=arguments.positive, default=10.0, metavar="HZ",
                        help="cut-off of the zero-phase low-pass on positions and torques "
                             "[Hz] (default 10)")
    parser.add_argument("--out", metavar="DIR", default="out/identify",
                        help="output folder (default out/identify)")
    parser.add_argument("--no-plot", action="store_true", help="write no torques.png")
    arguments.add_quiet(parser, "no progress and no table")
    parser.set_defaults(func=run, needs=NEEDS)


def _measurement(args: argparse.Namespace) -> Any:
    from sfc_pin.identify.acquisition import Measurement

    given = [flag for flag, value in (("--encoder", args.encoder),
                                      ("--extra-friction", args.extra_friction),
                                      ("--exact", args.exact or None),
                                      ("--torque-noise", args.torque_noise or None))
             if value is not None]
    if args.truth is None and given:
        raise SettingsError(f"{', '.join(given)}: give them with --truth (a log brings its "
                            "own data)", field="truth")
    return Measurement(imperfections=arguments.imperfections_from_args(args),
                       torque_noise=args.torque_noise, controller=args.controller,
                       exact=args.exact)


def _table(result: Any) -> str:
    v = result.validation
    lines = [f"{result.robot.name}: {result.base.count} base parameters, condition number "
             f"{result.fit.condition:.3g}, {result.samples} samples over {result.duration:.3g} s",
             f"{'joint':<24} {'viscous':>10} {'coulomb':>10} {'rms [N m]':>11} {'URDF rms':>11}"]
    lay, p = result.layout, result.parameters
    for i, joint in enumerate(lay.joints):
        lines.append(f"{joint:<24} {p[lay.viscous][i]:>10.4g} {p[lay.coulomb][i]:>10.4g} "
                     f"{v.rms_torque[i]:>11.4g} {v.nominal_rms_torque[i]:>11.4g}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Identify, print the table, write the files."""
    from sfc_pin.app.report import StderrProgress
    from sfc_pin.identify.files import output_set, write_files
    from sfc_pin.identify.pipeline import identify
    from sfc_pin.identify.processing import ProcessingSettings

    if (args.truth is None) == (args.log is None):
        raise SettingsError("identify: give --truth TRUTH.urdf or --log FILE (one of them)",
                            field="truth")
    for flag, given in (("--validate", args.validate is not None),
                        ("--sampled-torques", args.sampled_torques)):
        if given and args.log is None:
            raise SettingsError(f"{flag}: give it with --log", field=flag[2:])
    if args.torque_noise < 0 or args.torque_noise != args.torque_noise:
        raise SettingsError(f"--torque-noise: expected a standard deviation >= 0 [N m], got "
                            f"{args.torque_noise}", field="torque_noise")
    measurement = _measurement(args)
    # checked before the work
    out = output_set(args.out, plot=not args.no_plot, excitation=args.truth is not None)
    live = not args.quiet and sys.stderr.isatty()  # a progress line only on a terminal

    def step(name: str) -> None:
        if live:
            print(f"\r  identify: {name:<24}", end="", file=sys.stderr, flush=True)

    try:
        result = identify(args.robot, truth=args.truth, log=args.log,
                          validation_log=args.validate, held_torques=not args.sampled_torques,
                          measurement=measurement, duration=args.duration, period=args.period,
                          harmonics=args.harmonics, seed=args.seed, evaluations=args.evaluations,
                          processing=ProcessingSettings(cutoff_hz=args.cutoff),
                          lock=None if args.lock is None else tuple(args.lock),
                          fixed_base=args.fixed_base, step=step,
                          progress=None if args.quiet else StderrProgress())
    finally:
        if live:
            print("\r" + " " * 40 + "\r", end="", file=sys.stderr, flush=True)
    if not args.quiet:
        print(_table(result))
    if result.consistent.base_residual > 1e-3:
        warn(f"the physically consistent parameters differ from the fitted base parameters "
             f"by {result.consistent.base_residual:.3g} (relative): the data ask for a body "
             "no physical one matches")
    write_files(result, out, args.out, plot=not args.no_plot)
    if not args.quiet:
        print(f"wrote {args.out}")
    return 0
