"""What a campaign found: ``summary.json``, a terminal table and the figures.

Everything is computed from the rows of ``runs.csv`` sorted by run id, so it is the same
whichever engine ran them. Errors are the rows' ``rms_error_rel`` (the largest joint's RMS
error over its position range) and ``rms_error`` (the largest joint's RMS error in its
unit, [rad] or [m]); the table shows angles in degrees. matplotlib is imported only by
:func:`write_figures`.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.campaign.run import factor_text
from sfc_pin.campaign.spec import CampaignSpec

__all__ = ["format_table", "summarize", "write_figures"]

_Row = dict[str, str]
#: Axis units of the factors.
_UNITS = {"payload": "[kg]", "initial_error": "[rad or m]", "encoder": "[counts/rev]",
          "delay": "[samples]"}


def _number(text: str) -> float:
    return float(text) if text not in ("", "ideal") else math.nan


def _stat(values: Sequence[float], q: float) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.percentile(finite, q)) if finite else None


#: Statuses of runs that reached their end and were judged (their metrics exist).
JUDGED = ("ok", "degraded", "lost")


def _cell(rows: Sequence[_Row]) -> dict[str, Any]:
    ok = [r for r in rows if r["status"] in JUDGED]
    rel = [_number(r["rms_error_rel"]) for r in ok]
    return {"runs": len(rows), "ok": sum(r["status"] == "ok" for r in rows),
            "degraded": sum(r["status"] == "degraded" for r in rows),
            "lost": sum(r["status"] == "lost" for r in rows),
            "diverged": sum(r["status"] == "diverged" for r in rows),
            "failed": sum(r["status"] == "failed" for r in rows),
            "median_rms_error_rel": _stat(rel, 50), "p95_rms_error_rel": _stat(rel, 95),
            "median_rms_error": _stat([_number(r["rms_error"]) for r in ok], 50),
            "error_unit": ok[0]["error_unit"] if ok else None,
            "median_peak_torque_ratio": _stat([_number(r["peak_torque_ratio"]) for r in ok],
                                              50),
            "saturated_runs": sum(_number(r["saturated_fraction"]) > 0 for r in ok)}


def _paired(rows: Sequence[_Row], a: str, b: str) -> dict[str, Any]:
    """Samples where both controllers ran ok: who has the smaller rms_error_rel."""
    by = {(r["controller"], r["sample"]): _number(r["rms_error_rel"]) for r in rows
          if r["status"] in JUDGED}
    samples = sorted({s for (c, s) in by if c == a} & {s for (c, s) in by if c == b}, key=int)
    diff = [by[(a, s)] - by[(b, s)] for s in samples]
    return {"a": a, "b": b, "pairs": len(samples), "a_wins": sum(d < 0 for d in diff),
            "b_wins": sum(d > 0 for d in diff), "ties": sum(d == 0 for d in diff),
            "median_difference": _stat(diff, 50)}


def summarize(spec: CampaignSpec, rows: Sequence[_Row]) -> dict[str, Any]:
    """The campaign summary (plain data, JSON-ready).

    ``robots``: per robot and controller the counts and statistics of
    :func:`_cell`; ``paired``: per robot each pair of controllers compared sample by sample
    (``median_difference`` of rms_error_rel, a minus b); ``by_level``: for each factor
    given as levels, the same statistics per level.
    """
    ordered = sorted(rows, key=lambda r: r["run_id"])
    out: dict[str, Any] = {"campaign": spec.name, "seed": spec.seed,
                           "planned_runs": spec.runs * len(spec.robots) * len(spec.controllers),
                           "rows": len(ordered), "robots": {}, "paired": {}, "by_level": {}}
    for entry in spec.robots:
        mine = [r for r in ordered if r["robot"] == entry.name]
        out["robots"][entry.name] = {c: _cell([r for r in mine if r["controller"] == c])
                                     for c in spec.controllers}
        out["paired"][entry.name] = [_paired(mine, a, b) for a, b in
                                     itertools.combinations(spec.controllers, 2)]
    for factor in spec.factors:
        if factor.kind != "levels":
            continue
        table: dict[str, Any] = {}
        for entry in spec.robots:
            table[entry.name] = {}
            for c in spec.controllers:
                mine = [r for r in ordered if r["robot"] == entry.name and r["controller"] == c]
                texts = [factor_text(factor.name, level) for level in factor.levels]
                table[entry.name][c] = {
                    text: _cell([r for r in mine if r[factor.name] == text]) for text in texts}
        out["by_level"][factor.name] = table
    return out


def _error_text(value: float | None, unit: str | None) -> str:
    if value is None:
        return "-"
    return f"{value * 180 / math.pi:.3g} deg" if unit == "rad" else f"{value:.3g} {unit}"


def format_table(summary: dict[str, Any]) -> str:
    """The summary for the terminal: per robot and controller, then the paired comparisons
    and the tables by level."""
    lines = [f"{'robot':16s}{'controller':14s}{'ok/runs':>9s}{'degr':>5s}{'lost':>5s}"
             f"{'div':>5s}{'fail':>5s}"
             f"{'med rel':>10s}{'p95 rel':>10s}{'med rms':>12s}{'peak/lim':>9s}{'sat':>5s}"]

    def rel(x: float | None) -> str:
        return "-" if x is None else f"{x:.3g}"

    for robot, cells in summary["robots"].items():
        for c, s in cells.items():
            peak = s["median_peak_torque_ratio"]
            lines.append(f"{robot[-15:]:16s}{c:14s}{s['ok']:>4d}/{s['runs']:<4d}"
                         f"{s['degraded']:>5d}{s['lost']:>5d}"
                         f"{s['diverged']:>5d}{s['failed']:>5d}"
                         f"{rel(s['median_rms_error_rel']):>10s}"
                         f"{rel(s['p95_rms_error_rel']):>10s}"
                         f"{_error_text(s['median_rms_error'], s['error_unit']):>12s}"
                         f"{rel(peak):>9s}{s['saturated_runs']:>5d}")
    for robot, pairs in summary["paired"].items():
        for p in pairs:
            lines.append(f"{robot}: {p['a']} vs {p['b']} over {p['pairs']} paired samples: "
                         f"{p['a']} better in {p['a_wins']}, {p['b']} in {p['b_wins']}, "
                         f"median difference of rel. RMS {rel(p['median_difference'])}")
    for factor, table in summary["by_level"].items():
        for robot, cells in table.items():
            levels = list(next(iter(cells.values())))
            lines.append(f"{robot}, median RMS error by {factor}: " + " | ".join(levels))
            for c, by in cells.items():
                lines.append(f"  {c:14s}" + " | ".join(
                    _error_text(by[level]["median_rms_error"], by[level]["error_unit"]) +
                    f" ({by[level]['saturated_runs']} sat)" for level in levels))
    return "\n".join(lines)


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(text).stem if "/" in text else text)


def write_figures(spec: CampaignSpec, rows: Sequence[_Row],
                  folder: str | Path) -> list[Path]:
    """``errors.png`` (rms_error_rel per controller, one box plot per robot) and
    ``error_vs_<factor>.png`` for each varied factor; returns the files written."""
    from sfc_pin.viz.plots import pyplot

    plt = pyplot()
    out = Path(folder)
    ok = sorted((r for r in rows if r["status"] in JUDGED), key=lambda r: r["run_id"])
    robots = [e.name for e in spec.robots]
    written = []
    fig, axes = plt.subplots(1, len(robots), figsize=(4 + 2.2 * len(robots), 4),
                             squeeze=False)
    for ax, robot in zip(axes[0], robots, strict=True):
        data = [[_number(r["rms_error_rel"]) for r in ok
                 if r["robot"] == robot and r["controller"] == c] for c in spec.controllers]
        ax.boxplot([d if d else [math.nan] for d in data])
        ax.set_xticks(range(1, len(data) + 1), list(spec.controllers))
        if all(v > 0 for d in data for v in d) and any(data):
            ax.set_yscale("log")
        ax.set_title(robot if len(robot) < 30 else _slug(robot))
        ax.set_ylabel("RMS error / joint range (largest joint)")
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{spec.name}: {spec.runs} samples per robot")
    fig.tight_layout()
    written.append(_save(fig, out / "errors.png"))
    plt.close(fig)
    for factor in spec.factors:
        if factor.kind == "fixed":
            continue
        fig, axes = plt.subplots(1, len(robots), figsize=(4 + 2.2 * len(robots), 4),
                                 squeeze=False)
        levels = [factor_text(factor.name, v) for v in factor.levels]
        for ax, robot in zip(axes[0], robots, strict=True):
            for k, c in enumerate(spec.controllers):
                mine = [r for r in ok if r["robot"] == robot and r["controller"] == c]
                y = [_number(r["rms_error_rel"]) for r in mine]
                if factor.kind == "levels":
                    shift = 0.08 * (k - 0.5 * (len(spec.controllers) - 1))
                    x = [levels.index(r[factor.name]) + shift for r in mine]
                else:
                    x = [_number(r[factor.name]) for r in mine]
                ax.scatter(x, y, s=12, alpha=0.7, label=c)
            if factor.kind == "levels":
                ax.set_xticks(range(len(levels)), levels)
            if ok and all(_number(r["rms_error_rel"]) > 0 for r in ok):
                ax.set_yscale("log")
            ax.set_xlabel(f"{factor.name} {_UNITS.get(factor.name, '')}".strip())
            ax.set_ylabel("RMS error / joint range")
            ax.set_title(robot if len(robot) < 30 else _slug(robot))
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=8)
        fig.tight_layout()
        written.append(_save(fig, out / f"error_vs_{factor.name}.png"))
        plt.close(fig)
    return written


def _save(fig: Any, path: Path) -> Path:
    def write(tmp: Any) -> None:
        fig.savefig(tmp, dpi=110, format="png")

    outputs.write_with(path, write)
    return path
