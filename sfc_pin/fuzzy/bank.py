"""The decoupled bank Phi(e, de) = [phi_1(e_1, de_1), ..., phi_n(e_n, de_n)] of paper eq. (3):
one (n,) evaluation by the compiled kernel when it runs, batches (T, n) by the NumPy grid."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.rules import TABLE_1, JointPartition, RuleGrid, SectorialFuzzyController
from sfc_pin.kernels import native

__all__ = ["PAPER_PARTITIONS_DEG", "SectorialFuzzyBank"]

PAPER_PARTITIONS_DEG: tuple[JointPartition, JointPartition] = (
    JointPartition(error=(7.0, 180.0), error_rate=(45.0, 180.0), output=(2800.0, 7000.0),
                   rules=TABLE_1, name="shoulder"),
    JointPartition(error=(0.5, 90.0), error_rate=(90.0, 180.0), output=(3000.0, 6000.0),
                   rules=TABLE_1, name="elbow"),
)
"""Partitions of paper Sec. 6 as printed: [deg], [deg/s], [deg/s^2]."""


class SectorialFuzzyBank:
    """n decoupled sectorial fuzzy controllers, one per joint, in the robot's joint order."""

    __slots__ = ("_controllers", "_grid", "_names", "_partitions")

    def __init__(self, partitions: Sequence[JointPartition]) -> None:
        parts = tuple(partitions)
        if len(parts) == 0:
            raise SettingsError("a bank needs at least one joint partition, received none",
                                field="partitions", value=parts)
        for k, part in enumerate(parts):
            if not isinstance(part, JointPartition):
                raise SettingsError(f"partition {k}: expected a JointPartition, received "
                                    f"{type(part).__name__}", field="partitions", value=part)
        names = tuple(p.name for p in parts)
        if any(not name for name in names):
            raise SettingsError(f"every partition of a bank needs a name, received names "
                                f"{list(names)}", field="name", value=names)
        duplicates = sorted({name for name in names if names.count(name) > 1})
        if duplicates:
            raise SettingsError(f"joint names must be unique, received {list(names)} "
                                f"(repeated: {', '.join(duplicates)})", field="name", value=names)
        self._partitions = parts
        self._names = names
        self._controllers = tuple(SectorialFuzzyController(p) for p in parts)
        self._grid = RuleGrid([(c.error_nodes, c.error_rate_nodes, c.table)
                               for c in self._controllers])

    @classmethod
    def paper(cls, names: Sequence[str] = ("shoulder", "elbow")) -> SectorialFuzzyBank:
        """The bank of paper Sec. 6 in SI units: every breakpoint and singleton in radians."""
        if len(names) != len(PAPER_PARTITIONS_DEG):
            raise SettingsError(f"the paper's bank has {len(PAPER_PARTITIONS_DEG)} joints, "
                                f"received {len(names)} names: {list(names)}",
                                field="names", value=tuple(names))
        return cls([replace(p, name=name, **{f: tuple(np.deg2rad(getattr(p, f)).tolist())
                                             for f in ("error", "error_rate", "output")})
                    for p, name in zip(PAPER_PARTITIONS_DEG, names, strict=True)])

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
            raise SettingsError(f"expected {self.n} names (one per joint), received "
                                f"{len(names)}: {list(names)}", field="names", value=names)
        return SectorialFuzzyBank([replace(p, name=name)
                                   for p, name in zip(self._partitions, names, strict=True)])

    @property
    def grid(self) -> RuleGrid:
        """The joints' tables, for the NumPy evaluation and the compiled kernels."""
        return self._grid

    def __call__(self, e: ArrayLike, de: ArrayLike) -> np.ndarray:
        """Phi(e, de) [rad/s^2] ([m/s^2]) of errors e [rad] ([m]) and rates de [rad/s] ([m/s]),
        shape (n,) or (T, n): NaN in a joint gives NaN there, infinite inputs are clamped."""
        x, y = np.asarray(e, dtype=float), np.asarray(de, dtype=float)
        n = len(self._partitions)
        if x.shape != y.shape or x.ndim < 1 or x.shape[-1] != n:
            raise SettingsError(f"bank inputs: expected e and de of the same shape (n,) or (T, n) "
                                f"with n = {n}, received shapes {x.shape} and {y.shape}",
                                field="inputs", value=(x.shape, y.shape))
        handle = self._grid.compiled
        if handle is not None and x.ndim == 1:
            return native.bank_eval(  # type: ignore[union-attr]
                handle, np.ascontiguousarray(x), np.ascontiguousarray(y), np.empty(n))
        return self._grid.interpolate(x, y)
