"""``sfc-pin robots``: the robots ROBOT arguments accept, as a table."""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from sfc_pin.app.arguments import add_quiet, warn
from sfc_pin.errors import RobotError, SfcPinError

__all__ = ["add_parser", "robot_rows", "run"]

NEEDS = ("sfc_pin.model.loading", "sfc_pin.model.mismatch", "example_robot_data")


def add_parser(sub: Any) -> None:
    """Declare ``robots`` on the subparsers ``sub``."""
    robots = sub.add_parser(
        "robots", help="list the robots ROBOT accepts (joints, base, tip frame, source)",
        description="List the robot names that ROBOT arguments accept: the paper's arm and "
                    "the example-robot-data robots, each with its joints (after the default "
                    "locks), whether its base floats (then --fixed-base is needed), its tip "
                    "frame (where --payload goes) and its source.")
    robots.add_argument("--names", action="store_true",
                        help="print the names only, one per line (fast)")
    add_quiet(robots, "no table; a warning for each robot that does not load")
    robots.set_defaults(func=run, needs=NEEDS)


def robot_rows() -> list[tuple[str, str, str, str, str, str]]:
    """(name, joints, base, tip frame, source, note) per robot name: a robot that does not
    load has "-" for its joints and tip frame, and the reason in its note."""
    from sfc_pin.model.loading import BUILTIN_ROBOTS, load_robot, robot_names
    from sfc_pin.model.mismatch import tip_frame

    rows = []
    for name in robot_names():
        source = "sfc_pin" if name in BUILTIN_ROBOTS else "example-robot-data"
        base = "fixed"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                try:
                    robot = load_robot(name, geometry=False)
                except RobotError as exc:
                    if exc.field != "fixed_base":
                        raise
                    base = "floating"
                    robot = load_robot(name, geometry=False, fixed_base=True)
            except SfcPinError as exc:
                reason = str(exc).split(";")[0].split(": ", 1)[-1]
                rows.append((name, "-", base, "-", source, f"does not load: {reason}"))
                continue
        rows.append((name, str(robot.nv), base, tip_frame(robot), source, ""))
    return rows


def run(args: argparse.Namespace) -> int:
    """Print the table (or the names)."""
    if args.names:
        from sfc_pin.model.loading import robot_names

        print("\n".join(robot_names()))
        return 0
    rows = robot_rows()
    if args.quiet:
        for row in rows:
            if row[5]:
                warn(f"{row[0]}: {row[5]}")
        return 0
    header = ("robot", "joints", "base", "tip frame", "source", "note")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(5)]
    for row in [header, *rows]:
        print(("  ".join(cell.ljust(w) for cell, w in zip(row[:5], widths, strict=True))
               + "  " + row[5]).rstrip())
    return 0
