"""Argument types and shared options of the ``sfc-pin`` subcommands."""

from __future__ import annotations

import argparse
import select
import sys

__all__ = ["add_timing", "positive", "wait_for_enter"]


def positive(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text}")
    return value


def add_timing(parser: argparse.ArgumentParser) -> None:
    """--duration and --dt [s], validated by the simulation settings."""
    parser.add_argument("--duration", type=float, default=10.0, metavar="S",
                        help="length of the run [s] (default 10)")
    parser.add_argument("--dt", type=float, default=1e-3, metavar="S",
                        help="control sample period [s] (default 0.001)")


def wait_for_enter(prompt: str) -> None:
    """Wait for a line (or end of input) on stdin, polling so that signals (Ctrl-C,
    SIGTERM) are handled at once even when the kernel delivers them to another thread."""
    print(prompt, end="", flush=True)
    stream = sys.stdin
    if stream is None or stream.closed:
        return
    while True:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            stream.readline()
            return
