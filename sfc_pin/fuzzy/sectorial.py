"""Exact check of the sectorial properties (paper Sec. 3) of each joint's phi, decided by the
corners of the cells of its node grid extended to +-inf
(docs/method.md#deciding-the-properties-exactly). The report objects of
:mod:`sfc_pin.fuzzy.sectorial_report` are re-exported here.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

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


# --- the cell calculus -------------------------------------------------------------------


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
    """Failure of ``f > 0`` / ``f >= 0`` / ``f == 0`` on a cell with 2x2 corner values c.

    Returns the label (None: holds on the closed cell; "all": fails everywhere; "part": fails
    on a subset with interior) and, when f > 0 fails only on the boundary, its zero corners.
    """
    if mode == "zero":
        if np.all(c == 0.0):
            return None, []
        return ("all" if np.all(c > 0.0) or np.all(c < 0.0) else "part"), []
    if mode == "nonnegative":
        if np.all(c >= 0.0):
            return None, []
        return ("all" if np.all(c < 0.0) else "part"), []
    if np.all(c > 0.0):
        return None, []
    if np.all(c <= 0.0):
        return "all", []
    if np.any(c < 0.0):
        return "part", []
    zeros = [(int(i), int(j)) for i, j in zip(*np.nonzero(c == 0.0), strict=True)]
    return None, zeros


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
    return [
        Region(e=(float(grid.a[i0]), float(grid.a[i1 + 1])),
               de=(float(grid.b[j0]), float(grid.b[j1 + 1])), everywhere=label == "all")
        for i0, i1, j0, j1, label in rects
    ]


def _runs(indices: list[int]) -> list[tuple[int, int]]:
    runs: list[tuple[int, int]] = []
    for k in sorted(indices):
        if runs and k == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


def _regions(grid: _Grid, failures: _Failures) -> list[Region]:
    """Failure regions: merged areas, then the segments and points no full area covers."""
    regions = _merge_areas(grid, failures.labels)
    full = {key for key, label in failures.labels.items() if label == "all"}
    a, b = grid.a, grid.b
    e_edges = {
        (i, jj) for i, jj in failures.e_edges
        if math.isfinite(b[jj]) and not ({(i, jj - 1), (i, jj)} & full)
    }
    de_edges = {
        (ii, j) for ii, j in failures.de_edges
        if math.isfinite(a[ii]) and not ({(ii - 1, j), (ii, j)} & full)
    }
    segments: list[Region] = []
    for jj in sorted({jj for _, jj in e_edges}):
        for i0, i1 in _runs([i for i, k in e_edges if k == jj]):
            segments.append(Region(e=(float(a[i0]), float(a[i1 + 1])),
                                   de=(float(b[jj]), float(b[jj])), everywhere=True))
    for ii in sorted({ii for ii, _ in de_edges}):
        for j0, j1 in _runs([j for k, j in de_edges if k == ii]):
            segments.append(Region(e=(float(a[ii]), float(a[ii])),
                                   de=(float(b[j0]), float(b[j1 + 1])), everywhere=True))
    points: list[Region] = []
    for ii, jj in sorted(failures.points):
        if not (math.isfinite(a[ii]) and math.isfinite(b[jj])):
            continue
        around = {(ii - 1, jj - 1), (ii - 1, jj), (ii, jj - 1), (ii, jj)}
        if around & full or any(bool(s.contains(a[ii], b[jj])) for s in segments):
            continue
        points.append(Region(e=(float(a[ii]),) * 2, de=(float(b[jj]),) * 2, everywhere=True))
    return regions + segments + points


# --- the properties ----------------------------------------------------------------------


def _p1(grid: _Grid) -> PropertyCheck:
    value = grid.t[grid.ca, grid.cb]
    return PropertyCheck(name="P1", statement="phi(0, 0) = 0", holds=bool(value == 0.0),
                         violations=() if value == 0.0 else (Region((0.0, 0.0), (0.0, 0.0), True),))


def _p2(grid: _Grid) -> PropertyCheck:
    odd = grid.t + grid.t[::-1, ::-1]  # phi(e, de) + phi(-e, -de) at the nodes

    def corners(i: int, j: int) -> np.ndarray:
        return odd[i : i + 2, j : j + 2]

    regions = _regions(grid, _scan(grid, corners, "zero"))
    return PropertyCheck(name="P2", statement="phi(e, de) = -phi(-e, -de)", holds=not regions,
                         violations=tuple(regions))


def _p3_failures(grid: _Grid, axis: str, mode: Mode) -> _Failures:
    """P3a (axis "e") or P3b (axis "de"): sign(x) [phi - phi(x = 0)] checked cell by cell."""
    if axis == "e":
        diff = grid.t - grid.t[grid.ca, :][np.newaxis, :]
        nodes, centre = grid.a, grid.ca
    else:
        diff = (grid.t - grid.t[:, grid.cb][:, np.newaxis]).T
        nodes, centre = grid.b, grid.cb

    def corners(i: int, j: int) -> np.ndarray:
        c = diff[i : i + 2, j : j + 2].copy()
        sign = 1.0 if nodes[i] >= 0.0 else -1.0
        # on a cell touching the axis, diff = x * (linear in the other input): the
        # corners on the axis take the far corners' values
        if i == centre:
            c[0] = c[1]
        elif i + 1 == centre:
            c[1] = c[0]
        return sign * c

    if axis == "e":
        return _scan(grid, corners, mode)
    swapped = _Grid(a=grid.b, b=grid.a, t=grid.t.T, ca=grid.cb, cb=grid.ca)
    flipped = _scan(swapped, corners, mode)
    return _Failures(labels={(j, i): label for (i, j), label in flipped.labels.items()},
                     e_edges={(j, i) for i, j in flipped.de_edges},
                     de_edges={(j, i) for i, j in flipped.e_edges},
                     points={(j, i) for i, j in flipped.points})


def _bounds(grid: _Grid, axis: str) -> tuple[float, float]:
    """(largest |slope|, smallest valid constant) for P3a (axis "e") or P3b (axis "de")."""
    inner = grid.t[1:-1, 1:-1]
    nodes = grid.a[1:-1] if axis == "e" else grid.b[1:-1]
    table = inner if axis == "e" else inner.T
    centre = (len(nodes) - 1) // 2
    slopes = np.abs(np.diff(table, axis=0)) / np.diff(nodes)[:, np.newaxis]
    mask = np.arange(len(nodes)) != centre
    ratios = (table[mask] - table[centre][np.newaxis, :]) / nodes[mask][:, np.newaxis]
    return float(slopes.max()), max(0.0, float(ratios.max()))


def _p3(grid: _Grid, axis: str) -> PropertyCheck:
    if axis == "e":
        statement = "0 < e [phi(e, de) - phi(0, de)] <= lambda e^2"
        failures = _p3_failures(grid, "e", "positive")
    else:
        statement = "0 <= de [phi(e, de) - phi(e, 0)] <= gamma de^2"
        failures = _p3_failures(grid, "de", "nonnegative")
    regions = _regions(grid, failures)
    bound, smallest = _bounds(grid, axis)
    return PropertyCheck(
        name="P3a" if axis == "e" else "P3b", statement=statement, holds=not regions,
        violations=tuple(regions), excluded_axis=axis, bound=bound, smallest_bound=smallest)


def _axis_zeros(grid: _Grid) -> list[Region]:
    """Zeros of the piecewise-linear phi(., 0) at e != 0: points and intervals."""
    a, z = grid.a, grid.t[:, grid.cb]
    intervals: list[tuple[float, float]] = []
    points: list[float] = []
    for k in range(len(a) - 1):
        lo, hi, zl, zh = float(a[k]), float(a[k + 1]), float(z[k]), float(z[k + 1])
        if zl == 0.0 and zh == 0.0:
            if intervals and intervals[-1][1] == lo:
                intervals[-1] = (intervals[-1][0], hi)
            else:
                intervals.append((lo, hi))
        elif zl == 0.0 and math.isfinite(lo):
            points.append(lo)
        elif zh == 0.0 and math.isfinite(hi):
            points.append(hi)
        elif zl * zh < 0.0:  # finite piece: linear sign change
            points.append(lo + (hi - lo) * zl / (zl - zh))
    out = [Region((lo, hi), (0.0, 0.0), True) for lo, hi in intervals]
    for x in sorted(set(points)):
        if x != 0.0 and not any(lo <= x <= hi for lo, hi in intervals):
            out.append(Region((x, x), (0.0, 0.0), True))
    return out


def _p4(grid: _Grid) -> PropertyCheck:
    regions = _axis_zeros(grid)
    return PropertyCheck(name="P4", statement="phi(e, 0) = 0  =>  e = 0", holds=not regions,
                         violations=tuple(regions), excluded_axis="e")


def _sector(grid: _Grid) -> list[Region]:
    """Where e phi(e, 0) > 0 fails at e != 0 (phi(., 0) piecewise linear, constant outside)."""
    a, z = grid.a, grid.t[:, grid.cb]
    labels: list[tuple[float, float, bool]] = []
    points: list[float] = []
    for k in range(len(a) - 1):
        sign = 1.0 if a[k] >= 0.0 else -1.0
        fl, fh = sign * float(z[k]), sign * float(z[k + 1])
        if fl > 0.0 and fh > 0.0:
            continue
        if fl <= 0.0 and fh <= 0.0:
            labels.append((float(a[k]), float(a[k + 1]), True))
        elif fl < 0.0 or fh < 0.0:
            labels.append((float(a[k]), float(a[k + 1]), False))
        else:
            points.append(float(a[k] if fl == 0.0 else a[k + 1]))
    merged: list[tuple[float, float, bool]] = []
    for lo, hi, every in labels:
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


def check_partition(partition: JointPartition) -> JointReport:
    """Properties 1-4 and the Sec. 4 stability conditions of one joint, decided exactly."""
    grid = _Grid.of(partition)
    p1, p2, p3a, p3b, p4 = _p1(grid), _p2(grid), _p3(grid, "e"), _p3(grid, "de"), _p4(grid)
    sector = tuple(_sector(grid))
    strict = tuple(_regions(grid, _p3_failures(grid, "de", "positive")))
    conditions = (
        StabilityCondition(name="P1", statement="phi(0, 0) = 0",
                           used_for="the origin is an equilibrium of the closed loop, eq. (4)",
                           holds=p1.holds, violations=p1.violations),
        StabilityCondition(
            name="sector",
            statement="e phi(e, 0) > 0 for all e != 0, phi(e, 0) not tending to 0 as |e| -> inf",
            used_for="V of eq. (5) positive definite and radially unbounded; the paper takes "
                     "it from P1 and P3a at de = 0",
            holds=not sector, violations=sector,
        ),
        StabilityCondition(
            name="P3b-lower", statement="de [phi(e, de) - phi(e, 0)] >= 0 for all (e, de)",
            used_for="dV/dt <= 0 along the closed loop, eq. (6)",
            holds=p3b.holds, violations=p3b.violations),
        StabilityCondition(
            name="P4", statement="phi(e, 0) = 0  =>  e = 0",
            used_for="Krasovskii-LaSalle: the origin is the only invariant set in {de = 0}",
            holds=p4.holds, violations=p4.violations),
        StabilityCondition(
            name="P3b-strict", statement="de [phi(e, de) - phi(e, 0)] > 0 for all de != 0",
            used_for="the paper's identification {dV/dt = 0} = {de = 0}; without it LaSalle "
                     "needs no closed orbit of e'' = -phi(e, 0) to lie in {dV/dt = 0}",
            holds=not strict, violations=strict, required=False,
        ),
    )
    properties = {"P1": p1, "P2": p2, "P3a": p3a, "P3b": p3b, "P4": p4}
    return JointReport(
        name=partition.name, properties=MappingProxyType(properties), conditions=conditions,
        lam=float(p3a.bound or 0.0), gamma=float(p3b.bound or 0.0))


def check_bank(bank: SectorialFuzzyBank) -> SectorialReport:
    """The exact sectorial check of every joint of ``bank``."""
    return SectorialReport(joints=tuple(check_partition(p) for p in bank.partitions))
