#!/usr/bin/env python3
"""Run the benchmarks; the options are those of ``sfc-pin bench``.

Example: ``python scripts/bench.py --quick`` for a run of a few seconds.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sfc_pin.app.cli import main as cli_main


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin bench`` with these arguments; returns the exit status."""
    return cli_main(["bench", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
