"""The decoupled bank Phi(e, de) = [phi_1(e_1, de_1), ..., phi_n(e_n, de_n)] of paper eq. (3).

A single (n,) evaluation, the controller's hot path, runs in the compiled kernel
(``sfc_pin.kernels``) when it is built; the NumPy evaluation below is its reference and
serves batches: all joints are evaluated together with a few NumPy operations. Each input
is expanded on the clamped ramp basis ``r_0 = 1``,
``r_a(x) = clip((x - x_{a-1}) / (x_a - x_{a-1}), 0, 1)``, in which a piecewise-linear
function with node values f is ``f_0 + sum_a (f_a - f_{a-1}) r_a``; the bilinear phi of a
joint is then ``r(e)^T D r(de)`` with D the two-way differences of its singleton table.
Joints with fewer fuzzy sets are padded with zero ramps, so one stacked evaluation serves
any mix of table shapes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sfc_pin.errors import PartitionError
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, SectorialFuzzyController
from sfc_pin.kernels import native, pack_tables

__all__ = ["PAPER_PARTITIONS_DEG", "SectorialFuzzyBank"]

PAPER_PARTITIONS_DEG: tuple[JointPartition, JointPartition] = (
    JointPartition(
        error=(7.0, 180.0), error_rate=(45.0, 180.0), output=(2800.0, 7000.0),
        rules=TABLE_1, name="shoulder",
    ),
    JointPartition(
        error=(0.5, 90.0), error_rate=(90.0, 180.0), output=(3000.0, 6000.0),
        rules=TABLE_1, name="elbow",
    ),
)
"""Partitions of paper Sec. 6 as printed: [deg], [deg/s], [deg/s^2]."""


def _ramp_rows(nodes: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray]:
    """Slopes and offsets of the ramps ``r_a = clip(x * s_a + c_a, 0, 1)``, padded to size."""
    slope = np.zeros(size)
    offset = np.zeros(size)
    offset[0] = 1.0
    width = np.diff(nodes)
    slope[1 : nodes.size] = 1.0 / width
    offset[1 : nodes.size] = -nodes[:-1] / width
    return slope, offset


class SectorialFuzzyBank:
    """n decoupled sectorial fuzzy controllers, one per joint, in the robot's joint order."""

    __slots__ = (
        "_blocks",
        "_controllers",
        "_names",
        "_ones",
        "_packed",
        "_partitions",
        "_ramps",
        "_shape",
        "_size",
        "_sums",
        "_tiny",
        "_zeros",
    )

    def __init__(self, partitions: Sequence[JointPartition]) -> None:
        parts = tuple(partitions)
        if len(parts) == 0:
            raise PartitionError(
                "a bank needs at least one joint partition, received none",
                field="partitions", value=parts,
            )
        for k, part in enumerate(parts):
            if not isinstance(part, JointPartition):
                raise PartitionError(
                    f"partition {k}: expected a JointPartition, received {type(part).__name__}",
                    field="partitions", value=part,
                )
        names = tuple(p.name for p in parts)
        if any(not name for name in names):
            raise PartitionError(
                f"every partition of a bank needs a name, received names {list(names)}",
                field="name", value=names,
            )
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise PartitionError(
                f"joint names must be unique, received {list(names)} "
                f"(repeated: {', '.join(duplicates)})",
                field="name", value=names,
            )
        self._partitions = parts
        self._names = names
        self._controllers = tuple(SectorialFuzzyController(p) for p in parts)
        self._build()

    def _build(self) -> None:
        n = len(self._partitions)
        size = max(max(p.shape) for p in self._partitions)
        # Z = ramps @ [e, de, 1]: rows a*size..(a+1)*size hold the ramps of input a, with
        # inputs ordered e_1..e_n, de_1..de_n (ramp 0 is the constant 1).
        ramps = np.zeros((2 * n * size, 2 * n + 1))
        blocks = np.zeros((n * size, n * size))
        for k, ctrl in enumerate(self._controllers):
            for a, nodes in ((k, ctrl.error_nodes), (n + k, ctrl.error_rate_nodes)):
                slope, offset = _ramp_rows(nodes, size)
                ramps[a * size : (a + 1) * size, a] = slope
                ramps[a * size : (a + 1) * size, 2 * n] = offset
            table = ctrl.table
            block = np.zeros((size, size))
            block[: table.shape[0], : table.shape[1]] = np.diff(
                np.diff(table, axis=0, prepend=0.0), axis=1, prepend=0.0
            )
            blocks[k * size : (k + 1) * size, k * size : (k + 1) * size] = block
        self._size = size
        self._ramps = ramps
        self._blocks = blocks
        self._sums = np.kron(np.eye(n), np.ones(size))  # per-joint sums of n blocks of size
        self._ones = np.ones(2 * n * size)
        self._zeros = np.zeros(2 * n * size)
        self._tiny = np.full(2 * n + 1, 1e-300)
        for constant in (ramps, blocks, self._sums, self._ones, self._zeros, self._tiny):
            constant.setflags(write=False)
        self._shape = (n,)
        self._packed = pack_tables([(c.error_nodes, c.error_rate_nodes, c.table)
                                    for c in self._controllers])

    @classmethod
    def paper(cls, names: Sequence[str] = ("shoulder", "elbow")) -> SectorialFuzzyBank:
        """The bank of paper Sec. 6 in SI units: every breakpoint and singleton in radians."""
        if len(names) != len(PAPER_PARTITIONS_DEG):
            raise PartitionError(
                f"the paper's bank has {len(PAPER_PARTITIONS_DEG)} joints, "
                f"received {len(names)} names: {list(names)}",
                field="names", value=tuple(names),
            )
        return cls(
            [
                JointPartition(
                    error=tuple(np.deg2rad(p.error).tolist()),
                    error_rate=tuple(np.deg2rad(p.error_rate).tolist()),
                    output=tuple(np.deg2rad(p.output).tolist()),
                    rules=p.rules,
                    name=name,
                )
                for p, name in zip(PAPER_PARTITIONS_DEG, names, strict=True)
            ]
        )

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self._partitions)

    @property
    def names(self) -> tuple[str, ...]:
        """Joint names, in order."""
        return self._names

    @property
    def partitions(self) -> tuple[JointPartition, ...]:
        """Joint partitions, in order."""
        return self._partitions

    @property
    def controllers(self) -> tuple[SectorialFuzzyController, ...]:
        """One controller per joint, in order."""
        return self._controllers

    def __len__(self) -> int:
        return len(self._partitions)

    def __repr__(self) -> str:
        return f"SectorialFuzzyBank(names={list(self._names)})"

    def with_names(self, names: Sequence[str]) -> SectorialFuzzyBank:
        """The same partitions under new joint names (one per joint, unique)."""
        names = tuple(names)
        if len(names) != self.n:
            raise PartitionError(
                f"expected {self.n} names (one per joint), received {len(names)}: {list(names)}",
                field="names", value=names,
            )
        return SectorialFuzzyBank(
            [
                JointPartition(p.error, p.error_rate, p.output, p.rules, name)
                for p, name in zip(self._partitions, names, strict=True)
            ]
        )

    def __call__(self, e: ArrayLike, de: ArrayLike) -> np.ndarray:
        """Phi(e, de) [rad/s^2] for errors e [rad] and rates de [rad/s] of shape (n,) or (T, n).

        Returns an array of the same shape. Prismatic joints use [m], [m/s], [m/s^2].
        """
        x = np.asarray(e, dtype=float)
        y = np.asarray(de, dtype=float)
        n = len(self._partitions)
        if native is not None and x.shape == self._shape and y.shape == self._shape:
            out = np.empty(n)
            native.bank_eval(self._packed, np.ascontiguousarray(x), np.ascontiguousarray(y),
                             out)
            return out
        if x.shape == self._shape and y.shape == self._shape:
            z_in = np.empty(2 * n + 1)
            z_in[:n] = x
            z_in[n : 2 * n] = y
            z_in[2 * n] = 1.0
            # finiteness test that cannot overflow: tiny weights keep every product finite
            if not math.isfinite(np.dot(z_in, self._tiny)):
                return self._loop(x, y)
            z = np.dot(self._ramps, z_in)
            np.minimum(z, self._ones, out=z)
            np.maximum(z, self._zeros, out=z)
            split = n * self._size
            return np.dot(self._sums, z[:split] * np.dot(self._blocks, z[split:]))
        if x.shape != y.shape or x.ndim < 2 or x.shape[-1] != n:
            raise PartitionError(
                f"bank inputs: expected e and de of the same shape (n,) or (T, n) with "
                f"n = {n}, received shapes {x.shape} and {y.shape}",
                field="inputs", value=(x.shape, y.shape),
            )
        if not np.all(np.isfinite(x)) or not np.all(np.isfinite(y)):
            return self._loop(x, y)
        z = np.concatenate((x, y, np.ones((*x.shape[:-1], 1))), axis=-1) @ self._ramps.T
        np.clip(z, 0.0, 1.0, out=z)
        split = n * self._size
        return (z[..., :split] * (z[..., split:] @ self._blocks.T)) @ self._sums.T

    @property
    def packed(self) -> np.ndarray:
        """The bank's tables packed for the compiled kernels (read-only)."""
        return self._packed

    def _loop(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Joint-by-joint evaluation; exact for non-finite inputs (which mix in the fast path)."""
        out = np.empty(x.shape)
        for k, ctrl in enumerate(self._controllers):
            out[..., k] = ctrl(x[..., k], y[..., k])
        return out
