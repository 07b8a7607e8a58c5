"""The ``sfc-pin`` console script and ``python -m sfc_pin``: stop signals held from the first
line, before the command line's modules are imported (docs/command-line.md#held-imports).
Importing :mod:`sfc_pin.app.cli` from a program holds nothing."""

from sfc_pin.stops import hold_from_start

hold_from_start()

from sfc_pin.app.cli import main  # noqa: E402  (after the hold, on purpose)

__all__ = ["main"]
