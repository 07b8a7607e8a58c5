"""Figures of closed-loop runs (matplotlib, imported only here; extra ``viz``).

Angles are drawn in degrees, the paper's unit, prismatic positions in [m]; torques in [N m]
(forces in [N]) with the limits drawn. Legends sit outside the axes, so they hide no data
and no limit line. Each function writes a PNG and returns the (closed) matplotlib figure,
whose axes can still be read.
"""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.errors import MissingDependencyError
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.simulation.result import SimulationResult

__all__ = ["plot_comparison", "plot_errors", "plot_lyapunov", "plot_phase", "plot_torque",
           "plot_tracking", "pyplot", "save_figure"]

#: Keyword arguments that put a legend to the right of its axes.
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
           "fontsize": 8}


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend, or MissingDependencyError naming the extra."""
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingDependencyError("matplotlib", "viz") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _scale(result: SimulationResult) -> tuple[np.ndarray, list[str]]:
    """Per-joint factor to display positions, and its unit label."""
    rot = np.array([u == "rad" for u in result.units])
    return np.where(rot, 180.0 / np.pi, 1.0), ["deg" if r else "m" for r in rot]


def _unit_label(units: Sequence[str]) -> str:
    shown = sorted(set(units))
    return shown[0] if len(shown) == 1 else " or ".join(shown)


def _effort_unit(result: SimulationResult, joint: int | None = None) -> str:
    units = result.units if joint is None else (result.units[joint],)
    return _unit_label(["N m" if u == "rad" else "N" for u in units])


def save_figure(fig: Any, path: str | os.PathLike[str], caption: str = "") -> Any:
    """Write ``fig`` as a PNG (atomically, usual permissions), with ``caption`` wrapped
    under it; close it and return it."""
    if caption:
        fig.supxlabel("\n".join(textwrap.wrap(caption, 120)), fontsize=8, x=0.01,
                      ha="left", color="0.25")

    def write(tmp: Any) -> None:
        fig.savefig(tmp, dpi=110, format="png")

    outputs.write_with(path, write)
    pyplot().close(fig)
    return fig


def plot_errors(result: SimulationResult, path: str | os.PathLike[str], title: str = "",
                transient: float | None = None) -> Any:
    """All joints' position errors against time (the paper's Figs. 4 and 7): the whole run
    above, and below the errors after ``transient`` [s] (default the second half) on their
    own scale, where a fraction of a degree is visible."""
    plt = pyplot()
    scale, units = _scale(result)
    start = 0.5 * (result.t[0] + result.t[-1]) if transient is None else float(transient)
    window = result.t >= start
    fig, (ax, late) = plt.subplots(2, 1, figsize=(8, 5.6), layout="constrained")
    unit = _unit_label(units)
    for i, name in enumerate(result.joint_names):
        ax.plot(result.t, result.error[:, i] * scale[i], lw=1.0, label=name)
        late.plot(result.t[window], result.error[window, i] * scale[i], lw=1.0, label=name)
    for a in (ax, late):
        a.axhline(0.0, color="k", lw=0.5)
        a.set_xlabel("time [s]")
        a.grid(alpha=0.3)
    ax.axvspan(start, result.t[-1], color="0.9", zorder=0, label=f"t >= {start:g} s")
    ax.set_ylabel(f"error q_d - q [{unit}]")
    late.set_ylabel(f"error, t >= {start:g} s [{unit}]")
    ax.set_title(title or f"{result.controller}: position errors")
    ax.legend(**OUTSIDE)
    late.legend(**OUTSIDE)
    return save_figure(fig, path)


def plot_torque(result: SimulationResult, joint: int, path: str | os.PathLike[str],
                title: str = "") -> Any:
    """One joint's applied torque against time with its limit (Figs. 5, 6, 8, 9)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.2), layout="constrained")
    ax.plot(result.t, result.tau[:, joint], lw=0.8, label="applied")
    limit = result.torque_limit[joint]
    if np.isfinite(limit):
        for s in (-1, 1):
            ax.axhline(s * limit, color="r", ls="--", lw=1.0,
                       label="limit" if s > 0 else None)
        ax.set_ylim(-1.12 * limit, 1.12 * limit)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"torque [{_effort_unit(result, joint)}]")
    ax.set_title(title or f"{result.controller}: torque of {result.joint_names[joint]}")
    ax.grid(alpha=0.3)
    ax.legend(**OUTSIDE)
    return save_figure(fig, path)


def plot_phase(result: SimulationResult, path: str | os.PathLike[str], title: str = "",
               lyapunov: LyapunovFunction | None = None, caption: str = "") -> Any:
    """Per joint, the error e against its rate e'. With ``lyapunov`` (only for a run where
    V of eq. (5) is a Lyapunov function: the SFC on the ideal closed loop, no friction, no
    clipping) the level sets of that joint's part of V through the state at log-spaced
    times are drawn under the path."""
    plt = pyplot()
    scale, units = _scale(result)
    n = len(result.joint_names)
    fig, axes = plt.subplots(1, n, figsize=(4.6 * n + 1.4, 4.4), layout="constrained",
                             squeeze=False)
    e, de = result.error, result.error_rate
    for i, ax in enumerate(axes[0]):
        if lyapunov is not None:
            span_e = np.abs(e[:, i]).max() * 1.15 + 1e-9
            span_d = np.abs(de[:, i]).max() * 1.15 + 1e-9
            ge, gd = np.meshgrid(np.linspace(-span_e, span_e, 201),
                                 np.linspace(-span_d, span_d, 201))
            grid_e = np.zeros((*ge.shape, n))
            grid_e[..., i] = ge
            v = 0.5 * gd**2 + lyapunov.joint_potential(grid_e)[..., i]
            along = 0.5 * de[:, i] ** 2 + lyapunov.joint_potential(e)[:, i]
            picks = np.unique(np.geomspace(1, len(along), 10).astype(int) - 1)
            levels = np.unique(along[picks][along[picks] > 0])
            if levels.size:
                ax.contour(ge * scale[i], gd * scale[i], v, levels=levels, colors="0.6",
                           linewidths=0.8)
            ax.plot([], [], color="0.6", lw=0.8, label="level sets of V")
        ax.plot(e[:, i] * scale[i], de[:, i] * scale[i], lw=0.7, color="C0", label="run")
        ax.plot(e[0, i] * scale[i], de[0, i] * scale[i], "o", color="C3", label="start")
        ax.set_xlabel(f"e [{units[i]}]")
        ax.set_ylabel(f"e' [{units[i]}/s]")
        ax.set_title(f"{result.joint_names[i]}")
        ax.grid(alpha=0.3)
    axes[0][-1].legend(**OUTSIDE)
    fig.suptitle(title or f"{result.controller}: phase portrait")
    return save_figure(fig, path, caption)


def plot_lyapunov(results: Sequence[SimulationResult], lyapunov: LyapunovFunction,
                  path: str | os.PathLike[str], title: str = "", caption: str = "") -> Any:
    """V(e, e') of eq. (5) [rad^2/s^2] along each run, log scale: on the ideal closed loop
    it never increases; with friction, clipping or other errors it need not."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 3.8), layout="constrained")
    for res in results:
        v = lyapunov(res.error, res.error_rate)
        ax.semilogy(res.t, np.maximum(v, 1e-16), lw=0.9, label=res.controller)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("V(e, e') of eq. (5) [rad^2/s^2]")
    ax.set_title(title or "Lyapunov function of the SFC along the runs")
    ax.grid(alpha=0.3, which="both")
    ax.legend(**OUTSIDE)
    return save_figure(fig, path, caption)


def plot_comparison(runs: Mapping[str, SimulationResult], path: str | os.PathLike[str],
                    transient: float, title: str = "") -> Any:
    """Per joint, every run's RMS and largest position error after ``transient`` [s] (log
    scale) and its share of samples whose commanded torque exceeds the limit."""
    plt = pyplot()
    first = next(iter(runs.values()))
    scale, units = _scale(first)
    names = first.joint_names
    labels = list(runs)
    metrics = [runs[k].metrics(transient) for k in labels]
    x = np.arange(len(labels))
    n = len(names)
    fig, axes = plt.subplots(2, n, figsize=(4.8 * n + 1.6, 6.4), layout="constrained",
                             squeeze=False, sharex=True)
    width = 0.38
    for i, joint in enumerate(names):
        ax, sat = axes[0][i], axes[1][i]
        rms = [m.rms_error[i] * scale[i] for m in metrics]
        peak = [m.max_error[i] * scale[i] for m in metrics]
        ax.bar(x - width / 2, rms, width, color="C0", label="RMS")
        ax.bar(x + width / 2, peak, width, color="C1", label="max")
        ax.set_yscale("log")
        _plain_log(ax.yaxis)
        ax.set_ylabel(f"error, t >= {transient:g} s [{units[i]}]")
        ax.set_title(joint)
        ax.grid(alpha=0.3, axis="y", which="both")
        for xi, r in zip(x, rms, strict=True):
            ax.annotate(f"{r:.2g}", (xi - width / 2, r), ha="center", va="bottom",
                        fontsize=7)
        shares = [100 * m.saturated_fraction[i] for m in metrics]
        sat.bar(x, shares, 0.6, color="C3")
        for xi, s in zip(x, shares, strict=True):
            sat.annotate(f"{s:.2f}", (xi, s), ha="center", va="bottom", fontsize=7)
        sat.set_ylabel("samples over the torque limit,\nwhole run [%]")
        sat.set_ylim(0, max(max(shares) * 1.25, 1.0))
        sat.set_xticks(x, [runs[k].controller for k in labels], rotation=30, ha="right",
                       fontsize=8)
        sat.grid(alpha=0.3, axis="y")
    axes[0][-1].legend(**OUTSIDE)
    fig.suptitle(title or "Tracking error after the transient, and torque saturation")
    return save_figure(fig, path)


def _plain_log(axis: Any) -> None:
    """Ticks at 1, 2, 5 per decade of a log axis, written as plain numbers (0.2, 5, 10)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def plot_tracking(result: SimulationResult, path: str | os.PathLike[str],
                  joints: Sequence[int] | None = None) -> Any:
    """Per joint (one row each): desired and actual position, position error, and torque
    with its limit."""
    plt = pyplot()
    scale, units = _scale(result)
    idx = list(range(len(result.joint_names))) if joints is None else list(joints)
    fig, axes = plt.subplots(len(idx), 3, figsize=(14, 2.0 * len(idx) + 1.0),
                             layout="constrained", squeeze=False, sharex=True)
    for row, i in enumerate(idx):
        ax_q, ax_e, ax_t = axes[row]
        ax_q.plot(result.t, result.q_d[:, i] * scale[i], lw=1.0, ls="--", color="0.4",
                  label="desired")
        ax_q.plot(result.t, result.positions[:, i] * scale[i], lw=0.8, color="C0",
                  label="actual")
        ax_q.set_ylabel(f"{result.joint_names[i]}\nposition [{units[i]}]", fontsize=8)
        ax_e.plot(result.t, result.error[:, i] * scale[i], lw=0.8, color="C0")
        ax_e.set_ylabel(f"error [{units[i]}]", fontsize=8)
        ax_t.plot(result.t, result.tau[:, i], lw=0.8, color="C0", label="applied")
        limit = result.torque_limit[i]
        if np.isfinite(limit):
            ax_t.axhline(limit, color="r", ls="--", lw=0.8, label="limit")
            ax_t.axhline(-limit, color="r", ls="--", lw=0.8)
        ax_t.set_ylabel(f"torque [{_effort_unit(result, i)}]", fontsize=8)
        for ax in (ax_q, ax_e, ax_t):
            ax.grid(alpha=0.3)
        if row == 0:
            ax_q.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2,
                        borderaxespad=0.0, frameon=False)
            ax_t.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2,
                        borderaxespad=0.0, frameon=False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{result.robot}: {result.controller}")
    return save_figure(fig, path)
