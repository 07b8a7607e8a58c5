#!/usr/bin/env python3
"""Reproduce the paper's experiment; the options are those of ``sfc-pin reproduce``.

Example: ``python scripts/reproduce_paper.py --duration 2 --no-plots`` for a short run.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from sfc_pin.app.cli import main as cli_main


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``sfc-pin reproduce`` with these arguments; returns the exit status."""
    return cli_main(["reproduce", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
