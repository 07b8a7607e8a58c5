"""Access to the compiled hot-path kernels (``sfc_pin._kernels``), when they were built.

The kernels are an optional C extension built at install time. Without them (no compiler,
or ``SFC_PIN_PURE=1`` in the environment) every caller uses its NumPy reference code; the
tests run both and compare them to round-off.
"""

from __future__ import annotations

import os
from types import ModuleType

import numpy as np

__all__ = [
    "pack_tables"
]


def _load() -> ModuleType | None:
    if os.environ.get("SFC_PIN_PURE", "") not in ("", "0"):
        return None
    try:
        from sfc_pin import _kernels  # type: ignore[attr-defined]
    except ImportError:
        return None
    return _kernels


#: The compiled module, or None when the NumPy reference code is used.
native: ModuleType | None = _load()


def pack_tables(tables: list[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> np.ndarray:
    """Pack per-joint (error nodes, rate nodes, value table) for ``bank_eval``:
    ``[n, then per joint N1, N2, nodes_e, nodes_r, table row-major]``."""
    parts: list[np.ndarray] = [np.array([len(tables)], dtype=float)]
    for ne, nr, table in tables:
        parts.append(np.array([ne.size, nr.size], dtype=float))
        parts.extend([np.asarray(ne, float), np.asarray(nr, float),
                      np.asarray(table, float).ravel()])
    packed = np.concatenate(parts)
    packed.flags.writeable = False
    return packed
