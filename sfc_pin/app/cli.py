"""The ``sfc-pin`` command line.

Every subcommand prints a one-line ``error: ...`` and exits with status 2 on bad input, and
writes its output files only when it succeeds. Each subcommand lives in its own module of
:mod:`sfc_pin.app.commands`; this module assembles the parser and runs the chosen one.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sfc_pin.errors import SfcPinError

__all__ = ["build_parser", "main", "version_text"]


def version_text() -> str:
    """``sfc-pin --version``: the version and which hot path runs."""
    from sfc_pin import __version__
    from sfc_pin.kernels import describe

    return f"sfc-pin {__version__}, hot path: {describe()}"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sfc-pin`` with all its subcommands."""
    from sfc_pin.app.commands import COMMANDS

    parser = argparse.ArgumentParser(
        prog="sfc-pin",
        description="Sectorial fuzzy motion-tracking control (Santibanez, Kelly & Llama) for "
                    "any fixed-base robot, on Pinocchio.")
    parser.add_argument("--version", action="version", version=version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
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
