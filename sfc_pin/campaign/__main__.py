"""``python -m sfc_pin.campaign FILE.toml ...``: the ``sfc-pin campaign`` command alone."""

from __future__ import annotations

import sys

from sfc_pin.app.commands.campaign import main

__all__: list[str] = []

if __name__ == "__main__":
    sys.exit(main())
