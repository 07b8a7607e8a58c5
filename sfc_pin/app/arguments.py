"""Argument types and shared options of the ``sfc-pin`` subcommands."""

from __future__ import annotations

import argparse
import math
import select
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from sfc_pin.errors import SettingsError
from sfc_pin.values import describe

if TYPE_CHECKING:
    from sfc_pin.outputs import OutputSet
    from sfc_pin.simulation.imperfections import Imperfections

__all__ = ["IMPERFECTION_OPTIONS", "OUTPUT_SUFFIXES", "add_imperfections", "add_quiet",
           "add_robot", "add_timing", "converted", "count", "imperfections_from_args",
           "numbers", "output_set", "positive", "wait_for_enter", "warn"]

QUIET_HELP = "print nothing but warnings and errors"


def add_quiet(parser: argparse.ArgumentParser, detail: str = "") -> None:
    """The ``--quiet`` option, worded alike on every command (``detail``: what it omits)."""
    parser.add_argument("--quiet", action="store_true",
                        help=QUIET_HELP + (f" ({detail})" if detail else ""))


def warn(message: str, file: Any = None) -> None:
    """One ``warning:`` line on ``file`` (default stderr), ``--quiet`` or not."""
    print(f"warning: {message}", file=sys.stderr if file is None else file)


def converted(text: str, kind: Callable[[str], Any], what: str) -> Any:
    """``kind(text)`` for an argparse type; a ValueError becomes "expected ``what``"."""
    try:
        return kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}") from None


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = converted(text, float, "a number")
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected {describe(low=0, above=True)}, got {text}")
    return value


def count(text: str) -> int:
    """argparse type: an integer >= 1."""
    value = converted(text, int, "an integer")
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {value}")
    return value


#: The file name endings an output option's writer can make.
OUTPUT_SUFFIXES = {"plot": (".png",)}


def output_set(args: argparse.Namespace, options: tuple[str, ...]) -> OutputSet:
    """The output set of the output ``options`` given in ``args``, checked as ``--OPTION``."""
    from sfc_pin.outputs import OutputSet

    out = OutputSet()
    for option in options:
        if getattr(args, option) is not None:
            out.add(getattr(args, option), field=f"--{option}",
                    suffixes=OUTPUT_SUFFIXES.get(option, ()))
    return out


def add_robot(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    """ROBOT (may be left out when ``optional``), --lock and --fixed-base."""
    parser.add_argument("robot", metavar="ROBOT", nargs="?" if optional else None,
                        help="URDF path or robot name")
    parser.add_argument("--lock", nargs="+", metavar="JOINT",
                        help="joints held fixed (default: the robot's default locks)")
    parser.add_argument("--fixed-base", action="store_true",
                        help="weld a floating root to the world")


def add_timing(parser: argparse.ArgumentParser, *, defaults: bool = True) -> None:
    """--duration and --dt [s] (None when not given, without ``defaults``)."""
    parser.add_argument("--duration", type=float, default=10.0 if defaults else None,
                        metavar="S", help="length of the run [s] (default 10)")
    parser.add_argument("--dt", type=float, default=1e-3 if defaults else None, metavar="S",
                        help="control sample period [s] (default 0.001)")


def wait_for_enter(prompt: str) -> None:
    """Wait for a line (or end of input) on stdin, polling: a signal to any thread acts at once."""
    print(prompt, end="", flush=True)
    stream = sys.stdin
    if stream is None or stream.closed:
        return
    while True:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            stream.readline()
            return


#: The imperfection options: (flag, metavar, help).
IMPERFECTION_OPTIONS = (
    ("--payload", "KG", "point mass [kg] at the tip frame (the end of the longest chain) or "
                        "at --payload-frame"),
    ("--payload-frame", "NAME", "frame that carries the payload (default: the tip frame)"),
    ("--payload-com", "X,Y,Z", "the payload's centre of mass in the payload frame [m] "
                               "(default 0,0,0)"),
    ("--payload-radius", "M", "the payload is a solid sphere of this radius [m] (rotational "
                              "inertia 2/5 m r^2; default 0, a point mass)"),
    ("--payload-inertia", "IXX,IYY,IZZ[,IXY,IXZ,IYZ]",
     "or its rotational inertia about its centre of mass, payload frame axes [kg m^2], at its "
     "largest mass (scaled with the mass held)"),
    ("--payload-schedule", "T:KG[,T:KG...]",
     "the payload's mass from each time on [s]:[kg] (0:0,3:5,8:0 picks up 5 kg at 3 s and "
     "puts it down at 8 s; --payload before the first event); the controller is not told"),
    ("--mass-scale", "X", "every link's mass and rotational inertia times X (> 0)"),
    ("--friction-scale", "X", "every friction coefficient times X (>= 0)"),
    ("--extra-friction", "COULOMB[,VISCOUS]|FILE.toml",
     "friction the model does not know on every joint, Coulomb [N m] and viscous [N m s/rad] (>= "
     "0), or per joint from a TOML file (coulomb, viscous and [joints.NAME] tables): the "
     "plant's alone, never the controller's or --compensate-friction's"),
    ("--encoder", "CPR", "quantised positions, CPR counts per revolution (>= 2), and the "
                         "state estimated from them (--velocity-estimator)"),
    ("--velocity-estimator", "NAME", "how the encoder's positions become the measured state: "
                                     "observer (a Kalman filter per joint told the "
                                     "model's response to the commanded torque, the "
                                     "default), kalman (the same filter, not told) or "
                                     "difference (a filtered backward difference)"),
    ("--velocity-cutoff", "HZ", "cut-off of the difference's velocity filter [Hz] (default "
                                "200; implies --velocity-estimator difference)"),
    ("--delay", "N", "the controller sees each measurement N samples late (>= 0)"),
    ("--jitter", "S", "each torque takes effect a random time in [0, S] [s] after its sample "
                      "(S below --dt)"),
    ("--drop-rate", "P", "each sample's torque is missed with probability P in [0, 1): the "
                         "robot keeps the previous torque"),
    ("--seed", "N", "seed of the --jitter and --drop-rate draws (default 0)"),
)


def add_imperfections(parser: argparse.ArgumentParser) -> None:
    """The imperfection options, read by :func:`imperfections_from_args`."""
    group = parser.add_argument_group(
        "imperfections", "what the real robot has and the controller's model does not")
    for flag, metavar, text in IMPERFECTION_OPTIONS:
        group.add_argument(flag, metavar=metavar, help=text)


def numbers(text: str) -> tuple[float, ...]:
    """A comma-separated list of numbers (how many is checked where it is used)."""
    return tuple(float(x) for x in text.split(","))


#: How each imperfection option given is read, and what a bad one must be (else a name).
_READ: dict[str, tuple[Callable[[str], Any], str]] = {
    "payload": (float, "a mass in kg"), "payload_com": (numbers, "X,Y,Z in m"),
    "payload_radius": (float, "a length in m"),
    "payload_inertia": (numbers, "IXX,IYY,IZZ[,IXY,IXZ,IYZ] in kg m^2"),
    "mass_scale": (float, "a number"),
    "friction_scale": (float, "a number"),
    "extra_friction": (numbers, "COULOMB[,VISCOUS] in N m and N m s/rad, or a FILE.toml"),
    "encoder": (int, "a whole number of counts"), "velocity_cutoff": (float, "a frequency in Hz"),
    "delay": (int, "a whole number of samples"), "jitter": (float, "a time in s"),
    "drop_rate": (float, "a probability"), "seed": (int, "a whole number")}


def imperfections_from_args(args: argparse.Namespace) -> Imperfections:
    """The :class:`Imperfections` the options of :func:`add_imperfections` given name."""
    from sfc_pin.simulation.extra_friction import is_friction_file, read_extra_friction
    from sfc_pin.simulation.imperfections import Imperfections
    from sfc_pin.simulation.payload_schedule import parse_schedule

    given: dict[str, Any] = {}
    for flag, _, _ in IMPERFECTION_OPTIONS:
        name = flag[2:].replace("-", "_")
        text = getattr(args, name, None)
        kind, what = _READ.get(name, (str, "a name"))
        if text is not None and name == "payload_schedule":
            given[name] = parse_schedule(text)
        elif text is not None and name == "extra_friction" and is_friction_file(text):
            given[name], given["extra_friction_joints"] = read_extra_friction(text)
        elif text is not None:
            try:
                given[name] = kind(text)
            except ValueError:
                raise SettingsError(f"{flag}: expected {what}, got {text!r}", field=name,
                                    value=text) from None
    return Imperfections(**given)
