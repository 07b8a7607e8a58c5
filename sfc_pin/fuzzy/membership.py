"""Triangular memberships over a symmetric partition (paper Sec. 5.1): breakpoints 0 < p1 < ... < pK
give 2K + 1 sets centred at [-pK, ..., 0, ..., pK], zero at their neighbours', outer: shoulders."""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from sfc_pin.errors import SettingsError

__all__ = ["Cell", "NodeStack", "cell", "memberships", "symmetric_nodes", "validate_breakpoints"]


class Cell(NamedTuple):
    """Position of inputs on a node grid: ``value = (1 - weight) v[idx] + weight v[idx + 1]``."""

    idx: np.ndarray  # index of the left node of the cell holding each input, in [0, N - 2]
    weight: np.ndarray  # weight of the right node, in [0, 1]; 0 or 1 beyond the outer nodes


def validate_breakpoints(values: Sequence[float] | ArrayLike, *, joint: str | None = None,
                         field: str = "breakpoints", symbol: str = "p") -> tuple[float, ...]:
    """``values`` as floats, finite, > 0, strictly increasing; ``symbol`` names them in messages."""

    def fail(message: str) -> SettingsError:
        return SettingsError(f"field {field!r}: {message}", joint=joint, field=field, value=values)

    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise fail(f"expected a sequence of numbers, received {values!r}") from exc
    if array.ndim != 1 or array.size == 0:
        raise fail(f"expected a non-empty 1-D sequence ({symbol}1, {symbol}2, ...), "
                   f"received {values!r}")
    if not np.all(np.isfinite(array)):
        raise fail(f"expected finite values, received {tuple(array.tolist())}")
    if array[0] <= 0.0 or np.any(np.diff(array) <= 0.0):
        raise fail(f"expected 0 < {symbol}1 < {symbol}2 < ... (strictly increasing, positive), "
                   f"received {tuple(array.tolist())}")
    return tuple(float(v) for v in array)


def symmetric_nodes(breakpoints: Sequence[float] | ArrayLike) -> np.ndarray:
    """Nodes ``[-pK, ..., 0, ..., pK]`` of breakpoints ``p``, in their units ([rad], [rad/s])."""
    p = np.asarray(validate_breakpoints(breakpoints), dtype=float)
    return np.concatenate((-p[::-1], [0.0], p))


def _check_nodes(nodes: ArrayLike) -> np.ndarray:
    n = np.asarray(nodes, dtype=float)
    if n.ndim != 1 or n.size < 2 or not np.all(np.isfinite(n)) or not np.all(np.diff(n) > 0.0):
        raise SettingsError("nodes: expected at least two finite, strictly increasing values, "
                            f"received {n.tolist()}", field="nodes", value=n.tolist())
    return n


def memberships(x: ArrayLike, nodes: ArrayLike) -> np.ndarray:
    """Degrees, shape ``x.shape + (N,)``, of ``x`` (the units of ``nodes``) in each set centred at
    ``nodes``, literally ``max(0, min(rise, fall))``, the outer sets one beyond the outer nodes."""
    n = _check_nodes(nodes)
    xa = np.asarray(x, dtype=float)[..., np.newaxis]
    width = np.diff(n)
    rise, fall = np.ones((2, *xa.shape[:-1], n.size))
    rise[..., 1:] = (xa - n[:-1]) / width
    fall[..., :-1] = (n[1:] - xa) / width
    return np.clip(np.minimum(rise, fall), 0.0, 1.0)


class NodeStack:
    """The nodes of n inputs, validated once, to locate many inputs at once: row k holds input k's
    nodes, shorter rows padded by repeating their last node (which :meth:`cell` never selects)."""

    __slots__ = ("_base", "_first", "_flat", "_inner", "_last", "_nodes")

    def __init__(self, rows: Sequence[ArrayLike]) -> None:
        checked = [_check_nodes(r) for r in rows]
        if not checked:
            raise SettingsError("nodes: expected at least one input's nodes, received none",
                                field="nodes", value=list(rows))
        size = max(r.size for r in checked)
        nodes = np.stack([np.pad(r, (0, size - r.size), mode="edge") for r in checked])
        nodes.setflags(write=False)
        self._nodes = nodes
        self._first = nodes[:, 0].copy()
        self._last = nodes[:, -1].copy()
        self._inner = nodes[:, 1:-1].copy()
        self._flat = nodes.ravel()
        self._base = np.arange(len(checked)) * size  # row k starts at flat index k * size

    @property
    def nodes(self) -> np.ndarray:
        """The padded nodes, shape (n, N) (read-only)."""
        return self._nodes

    def cell(self, x: ArrayLike) -> Cell:
        """Cell index and weight of ``x`` (shape (..., n), input k in column k) on each input's
        nodes, clamped; the index counts interior nodes strictly below x (NaN: 0, weight NaN)."""
        xc = np.minimum(np.maximum(np.asarray(x, dtype=float), self._first), self._last)
        index = (xc[..., np.newaxis] > self._inner).sum(axis=-1)
        at = self._base + index
        left = self._flat.take(at)
        return Cell(idx=index, weight=(xc - left) / (self._flat.take(at + 1) - left))


def cell(x: ArrayLike, nodes: ArrayLike) -> Cell:
    """Cell index and weight of ``x`` (any shape, the units of ``nodes``) on ``nodes``, clamped
    to the outer nodes: ``memberships(x)[idx] == 1 - weight``, ``[idx + 1] == weight``."""
    index, weight = NodeStack([nodes]).cell(np.asarray(x, dtype=float)[..., np.newaxis])
    return Cell(idx=index[..., 0], weight=weight[..., 0])
