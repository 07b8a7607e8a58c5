"""The ``sfc-pin`` parser and :func:`main`, which runs a subcommand: bad input is one ``error:``
line, a warning one ``warning:`` line, a stop unwinds it like Ctrl-C (docs/reliability.md)."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import warnings
from collections.abc import Sequence
from typing import NoReturn, TextIO

from sfc_pin.app.needs import needs
from sfc_pin.errors import SfcPinError
from sfc_pin.stops import Terminated, handled_stops, held_stops, import_quietly

__all__ = ["EXIT_BAD_INPUT", "EXIT_BROKEN_PIPE", "build_parser", "main", "version_text"]

#: Exit statuses: bad input (argparse's), standard output closed by its reader (128 + SIGPIPE).
EXIT_BAD_INPUT = 2
EXIT_BROKEN_PIPE = 128 + 13


def _one_line(message: Warning | str, category: type[Warning], filename: str, lineno: int,
              file: TextIO | None = None, line: str | None = None) -> None:
    """``warnings.showwarning`` for the command line: ``warning: <message>``."""
    from sfc_pin.app.arguments import warn

    warn(_flat(str(message)), file)


def _flat(text: str) -> str:
    """``text`` on one line."""
    return "; ".join(part.strip() for part in text.strip().splitlines() if part.strip())


def version_text() -> str:
    """``sfc-pin --version``: the version and which hot path runs."""
    from sfc_pin import __version__
    from sfc_pin.kernels import describe

    return f"sfc-pin {__version__}, hot path: {describe()}"


class _Parser(argparse.ArgumentParser):
    """argparse's parser refusing bad arguments with one ``error:`` line and status 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"error: {self.prog}: {_flat(message)} (see {self.prog} "
                                  "--help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``sfc-pin`` with all its subcommands."""
    from sfc_pin.app.commands import COMMANDS

    parser = _Parser(
        prog="sfc-pin",
        description="Sectorial fuzzy motion-tracking control (Santibanez, Kelly & Llama) for "
                    "any fixed-base robot, on Pinocchio.")
    parser.add_argument("--version", action="version", version=version_text())
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin``; returns the exit status (0, 2 bad input, 128 + N for signal N)."""
    try:
        with handled_stops(), warnings.catch_warnings():
            warnings.showwarning = _one_line
            with held_stops():
                args = build_parser().parse_args(argv)
                import_quietly(needs(args))
            status = int(args.func(args))
            sys.stdout.flush()
            return status
    except BrokenPipeError:  # stdout to /dev/null: the final flush of the pipe fails no more
        with contextlib.suppress(OSError, ValueError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        return EXIT_BROKEN_PIPE
    except (SfcPinError, OSError, MemoryError) as exc:  # a file; more than the machine has
        print(f"error: {_flat(str(exc)) or type(exc).__name__}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Terminated as exc:
        print(f"terminated ({signal.Signals(exc.signum).name})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
