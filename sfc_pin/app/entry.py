"""The console script: stop signals held from its first line (docs/command-line.md#held-imports)."""

from sfc_pin.stops import hold_from_start

hold_from_start()

from sfc_pin.app.cli import main  # noqa: E402  (after the hold, on purpose)

__all__ = ["main"]
