"""``sfc-pin robots``: the robot names ROBOT arguments accept."""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(sub: Any) -> None:
    """Declare ``robots`` on the subparsers ``sub``."""
    robots = sub.add_parser(
        "robots", help="list the robot names ROBOT accepts",
        description="List the robot names that ROBOT arguments accept: the paper's arm and "
                    "the example-robot-data robots.")
    robots.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the names, one per line."""
    from sfc_pin.model.loading import robot_names

    print("\n".join(robot_names()))
    return 0
