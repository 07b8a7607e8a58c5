"""``python -m sfc_pin``: the same as the ``sfc-pin`` command."""

from __future__ import annotations

import sys

from sfc_pin.app.entry import main

if __name__ == "__main__":
    sys.exit(main())
