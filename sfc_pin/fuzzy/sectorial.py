"""Exact check of each joint's sectorial properties (paper Sec. 3) on its node grid extended to inf
(docs/method.md#deciding-the-properties-exactly); re-exports the report objects."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np

from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.fuzzy.sectorial_report import (
    JointReport,
    PropertyCheck,
    Region,
    SectorialReport,
    StabilityCondition,
)

__all__ = ["JointReport", "PropertyCheck", "Region", "SectorialReport", "StabilityCondition",
           "check_bank", "check_partition"]

Mode = Literal["positive", "nonnegative", "zero"]
Label = Literal["all", "part"]
Piece = tuple[Label | None, list[float]]


@dataclass
class _Grid:
    """Extended node grid of one joint: nodes with +-inf, table padded with its edges."""

    a: np.ndarray  # error nodes with -inf, +inf [rad]
    b: np.ndarray  # rate nodes with -inf, +inf [rad/s]
    t: np.ndarray  # phi at (a_i, b_j), shape (len(a), len(b)) [rad/s^2]
    ca: int  # index of e = 0 in a
    cb: int  # index of de = 0 in b

    @classmethod
    def of(cls, partition: JointPartition) -> _Grid:
        a = np.concatenate(([-math.inf], partition.error_nodes, [math.inf]))
        b = np.concatenate(([-math.inf], partition.error_rate_nodes, [math.inf]))
        t = np.pad(partition.table, 1, mode="edge")
        return cls(a=a, b=b, t=t, ca=len(partition.error) + 1, cb=len(partition.error_rate) + 1)


def _classify(c: np.ndarray, mode: Mode) -> tuple[Label | None, list[tuple[int, int]]]:
    """Failure of ``f > 0`` / ``f >= 0`` / ``f == 0`` on a cell of 2x2 corner values c: label
    (None: holds on the closed cell, "all": fails everywhere, "part": on a subset with interior)
    and, when f > 0 fails only on the boundary, its zero corners."""
    if mode == "zero":
        holds, everywhere = np.all(c == 0.0), np.all(c > 0.0) or np.all(c < 0.0)
    elif mode == "nonnegative":
        holds, everywhere = np.all(c >= 0.0), np.all(c < 0.0)
    else:
        holds, everywhere = np.all(c > 0.0), np.all(c <= 0.0)
    if holds or everywhere:
        return (None if holds else "all"), []
    if mode != "positive" or np.any(c < 0.0):
        return "part", []
    return None, [(int(i), int(j)) for i, j in zip(*np.nonzero(c == 0.0), strict=True)]


@dataclass
class _Failures:
    """Failure set of one property on the extended grid, cell by cell."""

    labels: dict[tuple[int, int], Label] = field(default_factory=dict)
    e_edges: set[tuple[int, int]] = field(default_factory=set)  # (i, jj): e-span, de = b[jj]
    de_edges: set[tuple[int, int]] = field(default_factory=set)  # (ii, j): e = a[ii], de-span
    points: set[tuple[int, int]] = field(default_factory=set)  # (ii, jj)


def _scan(grid: _Grid, corners: Callable[[int, int], np.ndarray], mode: Mode) -> _Failures:
    """Classify every cell of the extended grid with the corner values ``corners(i, j)``."""
    out = _Failures()
    for i in range(len(grid.a) - 1):
        for j in range(len(grid.b) - 1):
            label, zeros = _classify(corners(i, j), mode)
            if label is not None:
                out.labels[(i, j)] = label
                continue
            zero = set(zeros)
            on_edge: set[tuple[int, int]] = set()
            for d in (0, 1):
                if (0, d) in zero and (1, d) in zero:
                    out.e_edges.add((i, j + d))
                    on_edge |= {(0, d), (1, d)}
                if (d, 0) in zero and (d, 1) in zero:
                    out.de_edges.add((i + d, j))
                    on_edge |= {(d, 0), (d, 1)}
            out.points |= {(i + di, j + dj) for di, dj in zero - on_edge}
    return out


def _merge_areas(grid: _Grid, labels: Mapping[tuple[int, int], Label]) -> list[Region]:
    """Greedy merge of labelled cells into rectangles: runs in de, then equal runs in e."""
    n_i, n_j = len(grid.a) - 1, len(grid.b) - 1
    open_rects: dict[tuple[int, int, Label], int] = {}  # (j0, j1, label) -> first row
    rects: list[tuple[int, int, int, int, Label]] = []
    for i in range(n_i + 1):
        runs: list[tuple[int, int, Label]] = []
        row = [labels.get((i, j)) for j in range(n_j)] if i < n_i else []
        for label, group in itertools.groupby(range(len(row)), key=row.__getitem__):
            js = list(group)
            if label is not None:
                runs.append((js[0], js[-1], label))
        current = set(runs)
        for key in list(open_rects):
            if key not in current:
                rects.append((open_rects.pop(key), i - 1, key[0], key[1], key[2]))
        for key in runs:
            open_rects.setdefault(key, i)
    rects.sort()
    return [Region(e=(float(grid.a[i0]), float(grid.a[i1 + 1])),
                   de=(float(grid.b[j0]), float(grid.b[j1 + 1])), everywhere=label == "all")
            for i0, i1, j0, j1, label in rects]


def _runs(indices: list[int]) -> list[tuple[int, int]]:
    """(first, last) of each run of consecutive integers among distinct ``indices``."""
    groups = itertools.groupby(enumerate(sorted(indices)), key=lambda pair: pair[1] - pair[0])
    return [(run[0][1], run[-1][1]) for run in (list(group) for _, group in groups)]


def _regions(grid: _Grid, failures: _Failures) -> list[Region]:
    """Failure regions: merged areas, then the segments and points no full area covers."""
    regions = _merge_areas(grid, failures.labels)
    full = {key for key, label in failures.labels.items() if label == "all"}
    a, b = grid.a, grid.b
    e_edges = {(i, jj) for i, jj in failures.e_edges
               if math.isfinite(b[jj]) and not ({(i, jj - 1), (i, jj)} & full)}
    de_edges = {(ii, j) for ii, j in failures.de_edges
                if math.isfinite(a[ii]) and not ({(ii - 1, j), (ii, j)} & full)}
    segments = [Region(e=(float(a[i0]), float(a[i1 + 1])), de=(float(b[jj]),) * 2, everywhere=True)
                for jj in sorted({jj for _, jj in e_edges})
                for i0, i1 in _runs([i for i, k in e_edges if k == jj])]
    segments += [Region(e=(float(a[ii]),) * 2, de=(float(b[j0]), float(b[j1 + 1])), everywhere=True)
                 for ii in sorted({ii for ii, _ in de_edges})
                 for j0, j1 in _runs([j for k, j in de_edges if k == ii])]
    points = [Region(e=(float(a[ii]),) * 2, de=(float(b[jj]),) * 2, everywhere=True)
              for ii, jj in sorted(failures.points)
              if math.isfinite(a[ii]) and math.isfinite(b[jj])
              and not {(ii - 1, jj - 1), (ii - 1, jj), (ii, jj - 1), (ii, jj)} & full
              and not any(bool(s.contains(a[ii], b[jj])) for s in segments)]
    return regions + segments + points


def _check(name: str, statement: str, regions: Sequence[Region], **bounds: Any) -> PropertyCheck:
    return PropertyCheck(name=name, statement=statement, holds=not regions,
                         violations=tuple(regions), **bounds)


def _p3_failures(grid: _Grid, axis: str, mode: Mode) -> _Failures:
    """P3a (axis "e") or P3b (axis "de"): sign(x) [phi - phi(x = 0)] checked cell by cell."""
    on_e = axis == "e"
    diff = grid.t - (grid.t[grid.ca, :][None, :] if on_e else grid.t[:, grid.cb][:, None])
    nodes, centre = (grid.a, grid.ca) if on_e else (grid.b, grid.cb)

    def corners(i: int, j: int) -> np.ndarray:
        c = diff[i : i + 2, j : j + 2].copy()
        k, along = (i, c) if on_e else (j, c.T)  # along: the corners, checked axis first
        # touching the axis, diff = x * (linear in the other input): take the far corners
        if k == centre:
            along[0] = along[1]
        elif k + 1 == centre:
            along[1] = along[0]
        return (1.0 if nodes[k] >= 0.0 else -1.0) * c

    return _scan(grid, corners, mode)


_P3: dict[str, tuple[str, str, Mode]] = {
    "e": ("P3a", "0 < e [phi(e, de) - phi(0, de)] <= lambda e^2", "positive"),
    "de": ("P3b", "0 <= de [phi(e, de) - phi(e, 0)] <= gamma de^2", "nonnegative"),
}


def _p3(grid: _Grid, axis: str) -> PropertyCheck:
    """P3a (axis "e") or P3b ("de"): ``bound`` the largest |slope|, ``smallest_bound`` the least."""
    name, statement, mode = _P3[axis]
    inner = grid.t[1:-1, 1:-1]
    nodes = grid.a[1:-1] if axis == "e" else grid.b[1:-1]
    table = inner if axis == "e" else inner.T
    centre = (len(nodes) - 1) // 2
    slopes = np.abs(np.diff(table, axis=0)) / np.diff(nodes)[:, np.newaxis]
    mask = np.arange(len(nodes)) != centre
    ratios = (table[mask] - table[centre][np.newaxis, :]) / nodes[mask][:, np.newaxis]
    return _check(name, statement, _regions(grid, _p3_failures(grid, axis, mode)),
                  excluded_axis=axis, bound=float(slopes.max()),
                  smallest_bound=max(0.0, float(ratios.max())))


def _on_axis(grid: _Grid, piece: Callable[[float, float, float, float], Piece]) -> list[Region]:
    """Failure regions on de = 0 of a property of phi(., 0) at e != 0: ``piece(lo, hi, phi(lo, 0),
    phi(hi, 0))`` labels each piece and names its failing points; alike pieces merged."""
    a, z = grid.a, grid.t[:, grid.cb]
    merged: list[tuple[float, float, bool]] = []
    points: list[float] = []
    for k in range(len(a) - 1):
        lo, hi = float(a[k]), float(a[k + 1])
        label, at = piece(lo, hi, float(z[k]), float(z[k + 1]))
        points += at
        if label is None:
            continue
        every = label == "all"
        if merged and merged[-1][1] == lo and merged[-1][2] == every:
            merged[-1] = (merged[-1][0], hi, every)
        else:
            merged.append((lo, hi, every))
    out = [Region((lo, hi), (0.0, 0.0), every) for lo, hi, every in merged]
    for x in sorted(set(points)):
        covered = any(lo <= x <= hi and every for lo, hi, every in merged)
        if math.isfinite(x) and x != 0.0 and not covered:
            out.append(Region((x, x), (0.0, 0.0), True))
    return out


def _zero_piece(lo: float, hi: float, zl: float, zh: float) -> Piece:
    """P4: phi(., 0) = 0 on all the piece, at an end, or where it changes sign."""
    if zl == 0.0 and zh == 0.0:
        return "all", []
    if zl * zh < 0.0:  # finite piece: linear sign change
        return None, [lo + (hi - lo) * zl / (zl - zh)]
    return None, [x for x, z in ((lo, zl), (hi, zh)) if z == 0.0]


def _sector_piece(lo: float, hi: float, zl: float, zh: float) -> Piece:
    """The sector condition: e phi(e, 0) > 0 fails."""
    sign = 1.0 if lo >= 0.0 else -1.0
    label, zeros = _classify(sign * np.array([[zl], [zh]]), "positive")
    return label, [(lo, hi)[i] for i, _ in zeros]


def check_partition(partition: JointPartition) -> JointReport:
    """Properties 1-4 and the Sec. 4 stability conditions of one joint, decided exactly."""
    grid = _Grid.of(partition)
    odd = grid.t + grid.t[::-1, ::-1]  # phi(e, de) + phi(-e, -de) at the nodes
    origin = [Region((0.0, 0.0), (0.0, 0.0), True)] if grid.t[grid.ca, grid.cb] != 0.0 else []
    p1 = _check("P1", "phi(0, 0) = 0", origin)
    p3a, p3b = _p3(grid, "e"), _p3(grid, "de")
    p4 = _check("P4", "phi(e, 0) = 0  =>  e = 0", _on_axis(grid, _zero_piece), excluded_axis="e")
    p2 = _check("P2", "phi(e, de) = -phi(-e, -de)", _regions(
        grid, _scan(grid, lambda i, j: odd[i : i + 2, j : j + 2], "zero")))
    properties = {"P1": p1, "P2": p2, "P3a": p3a, "P3b": p3b, "P4": p4}
    conditions = tuple(StabilityCondition(n, s, u, not r, tuple(r), req) for n, s, u, r, req in (
        ("P1", p1.statement, "the origin is an equilibrium of the closed loop, eq. (4)",
         p1.violations, True),
        ("sector", "e phi(e, 0) > 0 for all e != 0, phi(e, 0) not tending to 0 as |e| -> inf",
         "V of eq. (5) positive definite and radially unbounded; the paper takes it from P1 "
         "and P3a at de = 0", _on_axis(grid, _sector_piece), True),
        ("P3b-lower", "de [phi(e, de) - phi(e, 0)] >= 0 for all (e, de)",
         "dV/dt <= 0 along the closed loop, eq. (6)", p3b.violations, True),
        ("P4", p4.statement,
         "Krasovskii-LaSalle: the origin is the only invariant set in {de = 0}", p4.violations,
         True),
        ("P3b-strict", "de [phi(e, de) - phi(e, 0)] > 0 for all de != 0",
         "the paper's identification {dV/dt = 0} = {de = 0}; without it LaSalle needs no "
         "closed orbit of e'' = -phi(e, 0) to lie in {dV/dt = 0}",
         _regions(grid, _p3_failures(grid, "de", "positive")), False)))
    return JointReport(
        name=partition.name, properties=MappingProxyType(properties), conditions=conditions,
        lam=float(p3a.bound or 0.0), gamma=float(p3b.bound or 0.0))


def check_bank(bank: SectorialFuzzyBank) -> SectorialReport:
    """The exact sectorial check of every joint of ``bank``."""
    return SectorialReport(joints=tuple(check_partition(p) for p in bank.partitions))
