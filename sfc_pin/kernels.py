"""The hot path, chosen at import: the C extension ``sfc_pin._kernels`` unless ``SFC_PIN_PURE=1``
or not built, else its NumPy twins (docs/performance.md#the-compiled-kernels)."""

from __future__ import annotations

import os
from types import ModuleType
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError

__all__ = ["COMPILED", "clip", "clip_numpy", "clip_verdict", "describe", "native", "vector"]


def _load() -> tuple[ModuleType | None, str]:
    if os.environ.get("SFC_PIN_PURE", "") not in ("", "0"):
        return None, "SFC_PIN_PURE is set"
    try:
        from sfc_pin import _kernels
    except ImportError as exc:
        return None, f"sfc_pin._kernels is not built ({exc})"
    return _kernels, ""


native, _reason = _load()

#: Whether the compiled kernels run (decided at import; see :func:`describe`).
COMPILED: bool = native is not None


def describe() -> str:
    """One line saying which implementation of the hot path runs, and why."""
    if COMPILED:
        return "compiled kernels (sfc_pin._kernels, C)"
    return f"NumPy reference (no compiled kernels: {_reason})"


_FLOAT64 = np.dtype(np.float64)


def vector(function: str, argument: str, x: Any, n: int) -> np.ndarray:
    """``x`` if it is a float64 array of shape (n,), else SettingsError worded as in C."""
    if not isinstance(x, np.ndarray) or (x.dtype is not _FLOAT64 and x.dtype != _FLOAT64):
        kind = x.dtype if isinstance(x, np.ndarray) else type(x).__name__
        raise SettingsError(f"{function}: {argument}: expected a float64 array, received {kind}",
                         field=argument, value=x)
    if x.shape != (n,):
        raise SettingsError(f"{function}: {argument}: expected shape ({n},), received shape "
                         f"{x.shape}", field=argument, value=x.shape)
    return x


def clip_numpy(out: np.ndarray, cmd: np.ndarray, x: np.ndarray, limit: np.ndarray) -> int:
    """NumPy twin of the compiled ``clip``: ``cmd = x``, ``out = clip(x, -limit, limit)`` [N m];
    returns :func:`clip_verdict` (``out`` holds x on -1). A limit < 0 or NaN: SettingsError."""
    n = np.shape(out)[0] if np.ndim(out) == 1 else -1
    for name, a in (("out", out), ("cmd", cmd), ("x", x), ("limit", limit)):
        vector("clip", name, a, n)
    if not np.all(limit >= 0):
        bad = limit[~(limit >= 0)][0]
        raise SettingsError(f"clip: limit: expected limits >= 0 (inf allowed), received {bad!r}",
                         field="limit", value=float(bad))
    cmd[:] = x
    verdict = clip_verdict(x, limit)
    if verdict < 0:
        out[:] = x
        return -1
    np.clip(x, -limit, limit, out=out)
    return verdict


def clip_verdict(x: np.ndarray, limit: np.ndarray) -> int:
    """1 when some ``|x| > limit`` [N m], 0 when none, -1 when some x is NaN."""
    return -1 if np.isnan(x).any() else int(bool(np.any(np.abs(x) > limit)))


#: ``clip(out, cmd, x, limit) -> int``: the compiled clip, or its NumPy twin.
clip = native.clip if native is not None else clip_numpy
