"""What a campaign found: ``summary.json``, a terminal table (angles in degrees) and figures."""

from __future__ import annotations

import functools
import itertools
import math
import re
import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.campaign.row import STATUSES, CampaignRow, FactorValue, factor_value, format_value
from sfc_pin.campaign.spec import CampaignSpec, Factor

__all__ = ["format_table", "summarize", "write_figures"]


def _number(value: FactorValue) -> float:
    """A factor value on an axis (its unit); NaN where absent or no number (an ideal encoder)."""
    return float(value) if isinstance(value, (int, float)) else math.nan


def _finite(values: Sequence[float]) -> list[float]:
    return [v for v in values if math.isfinite(v)]


def _stat(values: Sequence[float], q: float) -> float | None:
    finite = _finite(values)
    return float(np.percentile(finite, q)) if finite else None


def _cell(rows: Sequence[CampaignRow]) -> dict[str, Any]:
    ok = [r for r in rows if r.judged]
    rel = [r.rms_error_rel for r in ok]
    return {"runs": len(rows), **{s: sum(r.status == s for r in rows) for s in STATUSES},
            "median_rms_error_rel": _stat(rel, 50), "p95_rms_error_rel": _stat(rel, 95),
            "median_rms_error": _stat([r.rms_error for r in ok], 50),
            "error_unit": ok[0].error_unit if ok else None,
            "median_peak_torque_ratio": _stat([r.peak_torque_ratio for r in ok], 50),
            "saturated_runs": sum(_saturated(r) for r in ok)}


def _paired(rows: Sequence[CampaignRow], a: str, b: str) -> dict[str, Any]:
    """Samples where both controllers ran ok: who has the smaller rms_error_rel."""
    by = {(r.controller, r.sample): r.rms_error_rel for r in rows if r.judged}
    samples = sorted({s for (c, s) in by if c == a} & {s for (c, s) in by if c == b})
    diff = [by[(a, s)] - by[(b, s)] for s in samples]
    return {"a": a, "b": b, "pairs": len(samples), "a_wins": sum(d < 0 for d in diff),
            "b_wins": sum(d > 0 for d in diff), "ties": sum(d == 0 for d in diff),
            "median_difference": _stat(diff, 50)}


def summarize(spec: CampaignSpec, rows: Sequence[CampaignRow]) -> dict[str, Any]:
    """The summary (JSON-ready): per robot and controller, per pair (a minus b), per level."""
    ordered = sorted(rows, key=lambda r: r.run_id)
    robots, laws = [e.name for e in spec.robots], spec.controllers
    cells = {(robot, c): [r for r in ordered if r.robot == robot and r.controller == c]
             for robot in robots for c in laws}

    def by_level(name: str, levels: Sequence[Any]) -> dict[str, Any]:
        return {robot: {c: {format_value(factor_value(name, level)): _cell(
            [r for r in cells[robot, c] if r.factor(name) == factor_value(name, level)])
            for level in levels} for c in laws} for robot in robots}

    return {"campaign": spec.name, "seed": spec.seed,
            "planned_runs": spec.runs * len(robots) * len(laws), "rows": len(ordered),
            "robots": {robot: {c: _cell(cells[robot, c]) for c in laws} for robot in robots},
            "paired": {robot: [_paired([r for r in ordered if r.robot == robot], a, b)
                               for a, b in itertools.combinations(laws, 2)] for robot in robots},
            "by_level": {f.name: by_level(f.name, f.levels) for f in spec.factors
                         if f.kind == "levels"}}


def _error_text(value: float | None, unit: str | None) -> str:
    if value is None:
        return "-"
    return f"{value * 180 / math.pi:.3g} deg" if unit == "rad" else f"{value:.3g} {unit}"


def _rel(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def format_table(summary: dict[str, Any]) -> str:
    """The summary for the terminal: per robot and law, then the pairs and the tables by level."""
    names = list(summary["robots"]) or [""]
    laws = [c for cells in summary["robots"].values() for c in cells] or [""]
    rw, cw = max(7, *map(len, names)) + 2, max(12, *map(len, laws)) + 2
    lines = ["runs: ok / all, then degraded, lost, diverged, failed; errors of the judged "
             "runs: rel. RMS = the largest joint's RMS error / its range, RMS error in deg "
             "(rotational) or m; peak torque / limit (median); runs that saturated",
             f"{'robot':{rw}s}{'controller':{cw}s}{'ok / all':>11s}{'degraded':>9s}"
             f"{'lost':>6s}{'diverged':>9s}{'failed':>7s}{'median rel. RMS':>16s}"
             f"{'p95 rel. RMS':>13s}{'median RMS error':>17s}{'peak / limit':>13s}"
             f"{'saturated':>10s}"]
    for robot, cells in summary["robots"].items():
        for c, s in cells.items():
            lines.append(f"{robot:{rw}s}{c:{cw}s}{s['ok']:>5d} / {s['runs']:<4d}"
                         f"{s['degraded']:>9d}{s['lost']:>6d}{s['diverged']:>9d}{s['failed']:>7d}"
                         f"{_rel(s['median_rms_error_rel']):>16s}"
                         f"{_rel(s['p95_rms_error_rel']):>13s}"
                         f"{_error_text(s['median_rms_error'], s['error_unit']):>17s}"
                         f"{_rel(s['median_peak_torque_ratio']):>13s}{s['saturated_runs']:>10d}")
    for robot, pairs in summary["paired"].items():
        lines += [f"{robot}: {p['a']} vs {p['b']} over {p['pairs']} paired samples: {p['a']} "
                  f"better in {p['a_wins']}, {p['b']} in {p['b_wins']}, median difference of "
                  f"rel. RMS {_rel(p['median_difference'])}" for p in pairs]
    for factor, table in summary["by_level"].items():
        for robot, cells in table.items():
            levels = list(next(iter(cells.values())))
            lines.append(f"{robot}, median RMS error by {factor}: " + " | ".join(levels))
            lines += [f"  {c:14s}" + " | ".join(
                _error_text(by[level]["median_rms_error"], by[level]["error_unit"]) +
                f" ({by[level]['saturated_runs']} sat)" for level in levels)
                for c, by in cells.items()]
    return "\n".join(lines)


def _short(robot: str) -> str:
    """A robot's name for a title: a long one (a path) as a slug of its stem."""
    return robot if len(robot) < 30 else re.sub(r"[^A-Za-z0-9_.-]+", "_",
                                                Path(robot).stem if "/" in robot else robot)


#: The factors on a figure's axis, in words and units.
_AXIS_LABELS = {"payload": "payload [kg]", "mass_scale": "mass scale",
                "friction_scale": "friction scale", "initial_error": "initial error [rad]",
                "encoder": "encoder [counts/rev]", "delay": "delay [samples]"}
#: The error every campaign figure shows (a row's rms_error_rel).
_ERROR_LABEL = "RMS error / joint range (largest joint)"
#: At most this many groups along an axis: beyond, consecutive levels share a bin.
_MAX_GROUPS = 12
#: Bins of a range factor when its share of the error's spread is estimated.
_RANGE_BINS = 10
#: How a judged run not plainly ok is marked beside a box (under it): status or "saturated".
_MARKS: dict[str, dict[str, Any]] = {
    "saturated": {"marker": "^", "facecolors": "none", "edgecolors": "tab:red", "s": 20,
                  "label": "saturated (some torque over its limit)"},
    "degraded": {"marker": "s", "facecolors": "none", "edgecolors": "tab:orange", "s": 16,
                 "label": "degraded (error over the tolerance)"},
    "lost": {"marker": "x", "c": "k", "s": 20, "label": "lost (error over 4 x the tolerance)"},
}
#: Colours of the controllers' boxes (none red, orange or black: the marks' colours).
_LAW_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:brown", "tab:pink", "tab:olive",
                "tab:cyan", "tab:gray")
#: The marker of a point of the scatter plots per status (colour shows a factor there).
_SHAPES = {"ok": ("o", "ok"), "degraded": ("s", "degraded (error over the tolerance)"),
           "lost": ("X", "lost (error over 4 x the tolerance)")}


def _axis_label(name: str, rows: Sequence[CampaignRow]) -> str:
    if name == "initial_error" and any("m" in r.error_unit.split("|") for r in rows):
        return "initial error [rad or m]"
    return _AXIS_LABELS.get(name, name.replace("_", " "))


def _level_groups(factor: Factor) -> tuple[list[str], dict[FactorValue, int]]:
    """The group labels of ``factor``'s levels on an axis and each level's (binned beyond 12)."""
    unique = list(dict.fromkeys(factor_value(factor.name, v) for v in factor.levels))
    if len(unique) <= _MAX_GROUPS:
        return [format_value(t) for t in unique], {t: k for k, t in enumerate(unique)}
    values = {t: _number(t) for t in unique}
    numeric = sorted((t for t in unique if math.isfinite(values[t])), key=values.__getitem__)
    others = [t for t in unique if not math.isfinite(values[t])]
    labels: list[str] = []
    index: dict[FactorValue, int] = {}
    for chunk in np.array_split(np.array(numeric, dtype=object), max(1, _MAX_GROUPS - len(others))):
        if len(chunk):
            lo, hi = values[chunk[0]], values[chunk[-1]]
            index.update({t: len(labels) for t in chunk})
            labels.append(f"{lo:.3g}" if lo == hi else f"{lo:.3g}–{hi:.3g}")
    for t in others:
        index[t] = len(labels)
        labels.append(format_value(t))
    return labels, index


def _judged(rows: Sequence[CampaignRow]) -> list[CampaignRow]:
    return sorted((r for r in rows if r.judged), key=lambda r: r.run_id)


def _saturated(row: CampaignRow) -> bool:
    return row.saturated_fraction > 0  # False for NaN


def _counts_text(rows: Sequence[CampaignRow]) -> str:
    """``3 sat., 1 lost, 2 div.``: the runs of a cell that are not plainly ok."""
    words = {"degraded": "degr.", "lost": "lost", "diverged": "div.", "failed": "fail."}
    counts = [(sum(_saturated(r) for r in rows if r.judged), "sat."),
              *((sum(r.status == s for r in rows), word) for s, word in words.items())]
    return ", ".join(f"{n} {word}" for n, word in counts if n)


def _level_ticks(ax: Any, labels: Sequence[str]) -> None:
    ax.set_xticks(range(len(labels)), labels, fontsize=8, rotation=30 if len(labels) > 6 else 0)


def _log_scale_if_positive(ax: Any, values: Sequence[float]) -> None:
    from sfc_pin.viz.plots import plain_log_ticks

    finite = _finite(values)
    if finite and min(finite) > 0:
        ax.set_yscale("log")
        plain_log_ticks(ax.yaxis)


def _explained(spec: CampaignSpec, rows: Sequence[CampaignRow]) -> dict[str, float]:
    """Per factor, its share of the error's spread (docs/campaigns.md#the-summary-and-figures)."""
    judged = [r for r in _judged(rows) if r.rms_error_rel > 0]
    varied = [f for f in spec.factors if f.kind != "fixed"]
    if len(judged) < 3:
        return {f.name: 0.0 for f in varied}
    y = np.log10([r.rms_error_rel for r in judged])
    cells = np.unique([f"{r.robot}\0{r.controller}" for r in judged], return_inverse=True)[1]

    def within(ids: np.ndarray) -> tuple[float, int]:
        """Sum of squares about the groups' means, and the number of groups."""
        ids = np.unique(ids, return_inverse=True)[1]
        counts = np.bincount(ids)
        means = np.bincount(ids, weights=y)[ids] / counts[ids]
        return float(np.sum((y - means) ** 2)), counts.size

    total, n_cells = within(cells)
    n = len(judged)
    bins = int(min(_RANGE_BINS, max(2, n // (5 * n_cells))))
    out: dict[str, float] = {}
    for factor in varied:
        if factor.kind == "levels":
            _, index = _level_groups(factor)
            group = np.array([index.get(r.factor(factor.name), -1) for r in judged]) + 1
        else:
            x = np.array([_number(r.factor(factor.name)) for r in judged])
            edges = np.nanquantile(x, np.linspace(0, 1, bins + 1)[1:-1]) \
                if np.isfinite(x).any() else np.array([])
            group = np.searchsorted(edges, x)
        spread, groups = within(cells * (int(group.max()) + 1) + group)
        share = 1.0 - (spread / (n - groups)) / (total / (n - n_cells)) \
            if total > 0 and n > groups else 0.0
        out[factor.name] = max(0.0, min(1.0, share))
    return out


def _subplots(rows: int, columns: int, width: float, height: float, **options: Any) -> Any:
    """A figure of ``rows`` x ``columns`` panels (an array), ``width`` x ``height`` [in]."""
    from sfc_pin.viz.plots import pyplot

    return pyplot().subplots(rows, columns, figsize=(width, height), squeeze=False,
                             layout="constrained", **options)


def _errors_figure(spec: CampaignSpec, rows: Sequence[CampaignRow]) -> Any:
    """``errors.png``: boxes of rms_error_rel per robot, factor level and controller."""
    ordered = sorted(rows, key=lambda r: r.run_id)
    robots = [e.name for e in spec.robots]
    split: list[Factor | None] = [f for f in spec.factors if f.kind == "levels"] or [None]
    controllers = list(spec.controllers)
    width = 0.8 / len(controllers)
    groups = [_level_groups(f) if f is not None else (["all samples"], {}) for f in split]
    boxes = max(len(g[0]) for g in groups) * len(controllers)
    fig, axes = _subplots(len(split), len(robots),
                          2.4 + max(4.0, 0.42 * boxes + 1.2) * len(robots), 1.2 + 3.4 * len(split))
    for row_axes, factor, (labels, index) in zip(axes, split, groups, strict=True):
        for ax, robot in zip(row_axes, robots, strict=True):
            mine = [r for r in ordered if r.robot == robot]
            values: list[float] = []
            marked_x: list[float] = []
            marked: list[CampaignRow] = []
            for k, c in enumerate(controllers):
                by: list[list[CampaignRow]] = [[] for _ in labels]
                for r in (r for r in mine if r.controller == c):
                    g = 0 if factor is None else index.get(r.factor(factor.name), -1)
                    if g >= 0:
                        by[g].append(r)
                colour = _LAW_COLOURS[k % len(_LAW_COLOURS)]
                slots = [g + (k - 0.5 * (len(controllers) - 1)) * width for g in range(len(labels))]
                data = [[r.rms_error_rel for r in b if r.judged] for b in by]
                values += [v for d in data for v in d]
                ax.boxplot([d if d else [math.nan] for d in data],
                           positions=[x - 0.2 * width for x in slots],  # the marks to the right
                           widths=0.5 * width, whis=(5, 95), patch_artist=True, zorder=3,
                           showfliers=False, manage_ticks=False,
                           boxprops={"facecolor": colour, "alpha": 0.35, "edgecolor": colour},
                           medianprops={"color": colour, "lw": 1.5})
                for pos, b in zip(slots, by, strict=True):
                    judged = [r for r in b if r.judged]
                    marked_x += [pos + 0.25 * width] * len(judged)
                    marked += judged
                    text = _counts_text(b)
                    if text:
                        ax.annotate(text.replace(", ", "\n"), (pos + 0.05 * width, 1.0),
                                    xycoords=("data", "axes fraction"), xytext=(0, -2),
                                    textcoords="offset points", ha="center", va="top",
                                    fontsize=6, color="0.2")
                ax.plot([], [], "s", color=colour, alpha=0.5, label=c)
            # the marks (_MARKS), spread along x (deterministically) so that none hides another
            y = [r.rms_error_rel for r in marked]
            marked_x = [v + 0.15 * width * (((7919 * k) % 101) / 50.0 - 1.0)
                        for k, v in enumerate(marked_x)]
            for kind, style in _MARKS.items():
                pick = [k for k, r in enumerate(marked) if
                        (_saturated(r) if kind == "saturated" else r.status == kind)]
                if pick:
                    ax.scatter([marked_x[k] for k in pick], [y[k] for k in pick], zorder=1.5,
                               alpha=0.7, linewidths=0.8, **style)
            _level_ticks(ax, labels)
            ax.set_xlim(-0.6, len(labels) - 0.4)
            _log_scale_if_positive(ax, values)
            lo, hi = ax.get_ylim()  # room for the counts above the boxes
            ax.set_ylim(lo, hi * 3.0 if ax.get_yscale() == "log" else hi + 0.25 * (hi - lo))
            ax.set_xlabel("all samples" if factor is None else _axis_label(factor.name, rows))
            ax.set_ylabel(_ERROR_LABEL, fontsize=8)
            total = _counts_text(mine)
            ax.set_title(f"{_short(robot)}: {len(mine)} runs"
                         + (f"\n{total}" if total else ""), fontsize=9)
            ax.grid(True, alpha=0.3, axis="y")
    # one entry a label (the controllers' and the marks' look the same in every panel)
    legend = {text: handle for ax in axes.flat
              for handle, text in zip(*ax.get_legend_handles_labels(), strict=True)}
    fig.legend(list(legend.values()), list(legend), loc="outside lower center",
               ncol=min(len(legend), 4), fontsize=8, frameon=False)
    note = ("boxes: quartiles, whiskers 5 to 95 % of the judged runs; beside each box its "
            "marked runs, above it the counts of its runs not plainly ok (diverged and failed "
            "runs have no error to draw)")
    fig.suptitle(f"{spec.name}: {spec.runs} samples per robot\n"
                 + textwrap.fill(note, int(14 * fig.get_figwidth())), fontsize=8)
    return fig


def _factor_figure(spec: CampaignSpec, rows: Sequence[CampaignRow], factor: Factor,
                   shares: dict[str, float] | None = None) -> Any:
    """``error_vs_<factor>.png``: rms_error_rel against ``factor`` per robot and controller."""
    from matplotlib.colors import BoundaryNorm, Normalize
    from matplotlib.lines import Line2D

    shares = _explained(spec, rows) if shares is None else shares
    judged = _judged(rows)
    robots, controllers = [e.name for e in spec.robots], list(spec.controllers)
    labels, index = _level_groups(factor) if factor.kind == "levels" else ([], {})
    categorical = factor.kind == "levels" and not (
        len(dict.fromkeys(index)) > _MAX_GROUPS and all(math.isfinite(_number(t)) for t in index))
    others = [f for f in spec.factors if f.kind != "fixed" and f.name != factor.name]
    colour = max(others, key=lambda f: shares.get(f.name, 0.0)) if others else None
    norm: Any = None
    colour_labels: list[str] = []
    colour_index: dict[FactorValue, int] = {}
    if colour is not None and colour.kind == "levels":
        colour_labels, colour_index = _level_groups(colour)
        norm = BoundaryNorm(np.arange(len(colour_labels) + 1) - 0.5, 256)
    elif colour is not None:
        finite = _finite([_number(r.factor(colour.name)) for r in judged])
        norm = Normalize(min(finite, default=0.0), max(finite, default=1.0))
    fig, axes = _subplots(len(robots), len(controllers), 2.6 + 3.8 * len(controllers),
                          1.4 + 3.0 * len(robots), sharex=True, sharey=True)
    jitter = np.random.default_rng(0)
    mappable = None
    for row_axes, robot in zip(axes, robots, strict=True):
        for ax, c in zip(row_axes, controllers, strict=True):
            mine = [r for r in judged if r.robot == robot and r.controller == c]
            if categorical:
                x = np.array([index.get(r.factor(factor.name), -1) for r in mine], dtype=float)
                x += jitter.uniform(-0.25, 0.25, x.size)
            else:
                x = np.array([_number(r.factor(factor.name)) for r in mine], dtype=float)
            keep = np.isfinite(x) & (x > -0.5)
            mine, x = [r for r, k in zip(mine, keep, strict=True) if k], x[keep]
            y = np.array([r.rms_error_rel for r in mine], dtype=float)
            col = None if colour is None else np.array(
                [colour_index.get(r.factor(colour.name), math.nan) if colour_labels
                 else _number(r.factor(colour.name)) for r in mine], dtype=float)
            status = np.array([r.status for r in mine])
            saturated = np.array([_saturated(r) for r in mine], dtype=bool)
            dense = min(1.0, math.sqrt(1000 / max(len(mine), 1)))  # smaller when many
            size = max(3.0, 16 * dense)
            for kind, (marker, _) in _SHAPES.items():
                pick = status == kind
                if not pick.any():
                    continue
                style: dict[str, Any] = {"color": "C0"} if col is None else {
                    "c": col[pick], "cmap": "viridis", "norm": norm, "plotnonfinite": True}
                mappable = ax.scatter(x[pick], y[pick], marker=marker, s=size, alpha=0.8,
                                      edgecolors="none", **style)
                ring = pick & saturated
                if ring.any():
                    ax.scatter(x[ring], y[ring], marker=marker, s=size, facecolors="none",
                               edgecolors="tab:red", linewidths=max(0.3, 0.9 * dense))
            cell = [r for r in rows if r.robot == robot and r.controller == c]
            counts = _counts_text(cell)
            ax.annotate(f"{len(cell)} runs" + (f": {counts}" if counts else ""),
                        (0.01, 0.99), xycoords="axes fraction", ha="left", va="top",
                        fontsize=7, bbox={"fc": "white", "ec": "none", "alpha": 0.8})
            ax.set_title(f"{_short(robot)}, {c}", fontsize=9)
            ax.grid(True, alpha=0.3)
            if categorical:
                _level_ticks(ax, labels)
    for ax in axes[-1]:
        ax.set_xlabel(_axis_label(factor.name, rows))
    for ax in axes[:, 0]:
        ax.set_ylabel(_ERROR_LABEL, fontsize=8)
    _log_scale_if_positive(axes[0][0], [r.rms_error_rel for r in judged])
    if not categorical:
        finite = _finite([_number(r.factor(factor.name)) for r in judged])
        if finite and min(finite) > 0 and max(finite) > 50 * min(finite):
            axes[0][0].set_xscale("log")
    if mappable is not None and colour is not None:
        bar = fig.colorbar(mappable, ax=axes, shrink=0.8, pad=0.02)
        bar.set_label(f"colour: {_axis_label(colour.name, rows)}")
        if colour_labels:
            step = max(1, len(colour_labels) // _MAX_GROUPS)
            bar.set_ticks(range(0, len(colour_labels), step), labels=colour_labels[::step])
    handles = [Line2D([], [], marker=m, ls="none", color="0.5", label=text)
               for m, text in _SHAPES.values()]
    handles.append(Line2D([], [], marker="o", ls="none", color="0.5", mec="tab:red",
                          label="red edge: saturated (some torque over its limit)"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8,
               frameon=False)
    spread = ", ".join(f"{_AXIS_LABELS.get(k, k).split(' [')[0]} {100 * v:.0f} %"
                       for k, v in sorted(shares.items(), key=lambda kv: -kv[1]))
    shares_text = textwrap.fill(
        "share of the spread of log error each factor explains within each robot and law "
        f"(adjusted correlation ratio): {spread}", int(13 * fig.get_figwidth()))
    fig.suptitle(f"{spec.name}: error against {_axis_label(factor.name, rows)}"
                 + (f"; colour: {_axis_label(colour.name, rows)}, the other factor that "
                    "explains most" if colour else "") + "\n" + shares_text, fontsize=9)
    return fig


def write_figures(spec: CampaignSpec, rows: Sequence[CampaignRow], folder: str | Path, *,
                  into: outputs.OutputSet | None = None) -> list[Path]:
    """Write ``errors.png`` and ``error_vs_<factor>.png``, staged in ``into``; the files."""
    if into is None:
        with outputs.OutputSet() as own:
            return write_figures(spec, rows, folder, into=own)
    from sfc_pin.viz.plots import pyplot

    shares = _explained(spec, rows)
    figures: list[tuple[str, Callable[[], Any]]] = [
        ("errors.png", functools.partial(_errors_figure, spec, rows))]
    figures += [(f"error_vs_{f.name}.png", functools.partial(_factor_figure, spec, rows, f, shares))
                for f in spec.factors if f.kind != "fixed"]
    written = []
    for name, draw in figures:
        fig = draw()
        try:
            path = Path(folder) / name
            into.add(path, field="figure")
            into.write_with(path, functools.partial(fig.savefig, dpi=110, format="png"))
            written.append(path)
        finally:
            pyplot().close(fig)
    return written
