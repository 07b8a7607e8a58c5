"""Rule base and inference of one joint: the two-input map phi(x1, x2) of paper eq. (8), x1 the
position error and x2 its rate. Rule levels: level k selects ``sign(k) * y_|k|``."""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.membership import NodeStack, memberships, symmetric_nodes, validate_breakpoints
from sfc_pin.kernels import native

__all__ = ["TABLE_1", "JointPartition", "RuleGrid", "SectorialFuzzyController"]

TABLE_1: tuple[tuple[int, ...], ...] = (
    (-2, -2, -1, 0, 0),
    (-2, -2, -1, 0, 1),
    (-1, -1, 0, 1, 1),
    (-1, 0, 1, 2, 2),
    (0, 0, 1, 2, 2),
)
"""Paper Table 1 as levels: rows l1 = -2..2 (position error), columns l2 = -2..2 (its rate)."""


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


def _validate_rules(rules: Any, n_rows: int, n_cols: int, n_levels: int,
                    joint: str | None) -> tuple[tuple[int, ...], ...]:
    def fail(message: str) -> SettingsError:
        return SettingsError(f"field 'rules': {message}", joint=joint, field="rules", value=rules)

    if isinstance(rules, (str, bytes)) or not isinstance(rules, (Sequence, np.ndarray)):
        raise fail(f"expected a table (sequence of rows) of integer levels, received {rules!r}")
    table: list[tuple[int, ...]] = []
    for r, row in enumerate(rules):
        if isinstance(row, (str, bytes)) or not isinstance(row, (Sequence, np.ndarray)):
            raise fail(f"row {r}: expected a sequence of integer levels, received {row!r}")
        for c, level in enumerate(row):
            if isinstance(level, (bool, np.bool_)) or not isinstance(level, numbers.Integral):
                raise fail(f"row {r}, column {c}: expected an integer level, received {level!r}")
        table.append(tuple(int(level) for level in row))
    if len(table) == 0 or len(table) % 2 == 0:
        raise fail(f"expected an odd number of rows, received {len(table)}")
    widths = sorted({len(row) for row in table})
    if len(widths) != 1:
        raise fail(f"expected a rectangular table, received rows of lengths {widths}")
    if widths[0] % 2 == 0:
        raise fail(f"expected an odd number of columns, received {widths[0]}")
    if len(table) != n_rows:
        raise fail(f"expected {n_rows} rows (2 * len(error) + 1), received {len(table)}")
    if widths[0] != n_cols:
        raise fail(f"expected {n_cols} columns (2 * len(error_rate) + 1), received {widths[0]}")
    for r, row in enumerate(table):
        for c, level in enumerate(row):
            if abs(level) > n_levels:
                raise fail(f"row {r}, column {c}: expected a level in [-{n_levels}, {n_levels}] "
                           f"(len(output) = {n_levels}), received {level}")
    return tuple(table)


@dataclass(frozen=True)
class JointPartition:
    """One joint's partitions and rules (paper Sec. 5)."""

    error: tuple[float, ...]  # breakpoints [rad] ([m] if prismatic)
    error_rate: tuple[float, ...]  # breakpoints [rad/s] ([m/s])
    output: tuple[float, ...]  # singletons [rad/s^2] ([m/s^2])
    rules: tuple[tuple[int, ...], ...] = TABLE_1  # levels; rows: error sets, columns: rate sets
    name: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise SettingsError(f"field 'name': expected a string, received {self.name!r}",
                                field="name", value=self.name)
        joint = self.name or None
        for field, symbol in (("error", "p"), ("error_rate", "p"), ("output", "y")):
            object.__setattr__(self, field, validate_breakpoints(
                getattr(self, field), joint=joint, field=field, symbol=symbol))
        rules = _validate_rules(self.rules, *self.shape, len(self.output), joint)
        object.__setattr__(self, "rules", rules)

    @property
    def shape(self) -> tuple[int, int]:
        """Number of fuzzy sets ``(N1, N2)`` of the error and of its rate."""
        return 2 * len(self.error) + 1, 2 * len(self.error_rate) + 1

    @property
    def error_nodes(self) -> np.ndarray:
        """Nodes ``[-pK, ..., 0, ..., pK]`` of the error sets [rad] or [m]."""
        return symmetric_nodes(self.error)

    @property
    def error_rate_nodes(self) -> np.ndarray:
        """Nodes of the error-rate sets [rad/s] or [m/s]."""
        return symmetric_nodes(self.error_rate)

    @property
    def table(self) -> np.ndarray:
        """Rule consequents, of singletons ``[-yK, ..., 0, ..., yK]``, shape (N1, N2) [rad/s^2]."""
        levels = np.asarray(self.rules, dtype=int)
        return symmetric_nodes(self.output)[levels + len(self.output)]


class RuleGrid:
    """n joints' phi, eq. (8), by bilinear interpolation in NumPy or compiled; ``tables``: per joint
    (error nodes (N1,) [rad], rate nodes (N2,) [rad/s], singletons (N1, N2) [rad/s^2])."""

    __slots__ = ("_base", "_compiled", "_error", "_flat", "_rate", "_stride", "_tables")

    def __init__(self, tables: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]]) -> None:
        self._tables = tuple(tuple(np.array(a, dtype=float) for a in t) for t in tables)
        self._error = NodeStack([t[0] for t in self._tables])
        self._rate = NodeStack([t[1] for t in self._tables])
        n1, n2 = self._error.nodes.shape[1], self._rate.nodes.shape[1]
        # shorter tables padded like their nodes, with rows and columns never selected
        stack = np.stack([np.pad(t, ((0, n1 - t.shape[0]), (0, n2 - t.shape[1])), mode="edge")
                          for _, _, t in self._tables])
        self._flat = _readonly(stack.ravel())
        self._stride = n2
        self._base = np.arange(len(tables)) * (n1 * n2)
        self._compiled = native.bank_new(list(self._tables)) if native is not None else None

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickled as its tables (the compiled copy is rebuilt where it is unpickled)."""
        return (RuleGrid, (self._tables,))

    @property
    def compiled(self) -> Any:
        """The compiled kernel's copy of the tables, or None without compiled kernels."""
        return self._compiled

    def interpolate(self, e: ArrayLike, de: ArrayLike) -> np.ndarray:
        """phi of every joint [rad/s^2] at errors ``e`` [rad] and rates ``de`` [rad/s] of
        shape (..., n) (joint k in column k); NaN in an input gives NaN in that joint only."""
        i, u = self._error.cell(e)
        j, w = self._rate.cell(de)
        at = self._base + i * self._stride + j
        t, down = self._flat, self._stride
        s0 = (1.0 - w) * t.take(at) + w * t.take(at + 1)
        s1 = (1.0 - w) * t.take(at + down) + w * t.take(at + down + 1)
        return np.asarray((1.0 - u) * s0 + u * s1)


class SectorialFuzzyController:
    """One joint's phi(x1, x2), eq. (8), by :class:`RuleGrid` or :meth:`evaluate_eq8` literally."""

    __slots__ = ("_grid", "_nodes1", "_nodes2", "_partition", "_table")

    def __init__(self, partition: JointPartition) -> None:
        if not isinstance(partition, JointPartition):
            raise SettingsError(f"expected a JointPartition, received {type(partition).__name__}",
                                field="partition", value=partition)
        self._partition = partition
        self._nodes1 = _readonly(partition.error_nodes)
        self._nodes2 = _readonly(partition.error_rate_nodes)
        self._table = _readonly(partition.table)
        self._grid = RuleGrid([(self._nodes1, self._nodes2, self._table)])

    @property
    def partition(self) -> JointPartition:
        """The partition this controller was built from."""
        return self._partition

    @property
    def name(self) -> str:
        """Joint name."""
        return self._partition.name

    @property
    def error_nodes(self) -> np.ndarray:
        """Error nodes [rad] or [m] (read-only)."""
        return self._nodes1

    @property
    def error_rate_nodes(self) -> np.ndarray:
        """Error-rate nodes [rad/s] or [m/s] (read-only)."""
        return self._nodes2

    @property
    def table(self) -> np.ndarray:
        """Singleton table, shape ``(N1, N2)`` [rad/s^2] or [m/s^2] (read-only)."""
        return self._table

    def __repr__(self) -> str:
        return f"SectorialFuzzyController({self._partition!r})"

    @overload
    def __call__(self, e: float, de: float) -> float: ...

    @overload
    def __call__(self, e: ArrayLike, de: ArrayLike) -> np.ndarray: ...

    def __call__(self, e: ArrayLike, de: ArrayLike) -> np.ndarray | float:
        """phi(e, de) [rad/s^2] of error e [rad], rate de [rad/s]: float of scalars, else array."""
        if isinstance(e, (float, int)) and isinstance(de, (float, int)):
            handle = self._grid.compiled
            if handle is not None:
                return float(native.phi(handle, 0, e, de))
            return float(self._grid.interpolate([float(e)], [float(de)])[0])
        x, y = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(de, dtype=float))
        return self._grid.interpolate(x[..., np.newaxis], y[..., np.newaxis])[..., 0]

    def evaluate_eq8(self, e: ArrayLike, de: ArrayLike) -> np.ndarray:
        """phi(e, de) [rad/s^2] by eq. (8) literally: sum of y * mu1 * mu2 over sum of mu1 * mu2."""
        x, y = np.broadcast_arrays(np.asarray(e, dtype=float), np.asarray(de, dtype=float))
        mu1 = memberships(x, self._nodes1)
        mu2 = memberships(y, self._nodes2)
        firing = mu1[..., :, np.newaxis] * mu2[..., np.newaxis, :]  # product premise, eq. (8)
        return np.asarray((firing * self._table).sum(axis=(-2, -1)) / firing.sum(axis=(-2, -1)))
