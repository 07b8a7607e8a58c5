#!/usr/bin/env python3
"""Track a trajectory on any robot; the options are those of ``sfc-pin track``.

Example: ``python scripts/track.py panda --duration 2 --html /tmp/panda.html`` for a short
run with a replay page.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sfc_pin.app.cli import main as cli_main


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin track`` with these arguments; returns the exit status."""
    return cli_main(["track", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
