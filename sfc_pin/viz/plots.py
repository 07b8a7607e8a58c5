"""Figures of closed-loop runs (extra ``viz``; docs/viewer.md#figures) in [deg], [m], [N m] or
[N]; each returns its figure, written as a PNG to ``path`` and closed if one is given."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.errors import MissingDependencyError
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.sensing import DEFAULT_VELOCITY_ESTIMATOR

__all__ = ["EnergyCoordinate", "FigurePath", "describe_imperfections", "plain_log_ticks",
           "plot_comparison", "plot_errors", "plot_lyapunov", "plot_phase", "plot_torque",
           "plot_tracking", "pyplot", "save_figure"]

#: Where a figure goes: a PNG file, or None to keep the figure open.
FigurePath = str | os.PathLike[str] | None
#: Level sets of V drawn per joint on the ideal phase portrait (equally spaced radii).
LEVEL_SETS = 6
#: Imperfections' JSON keys, how a title names them and their unit.
_IMPERFECTION_TEXT = {"payload_kg": ("payload", "kg"), "mass_scale": ("mass x", ""),
                      "friction_scale": ("friction x", ""), "velocity_estimator": ("velocity", ""),
                      "encoder_cpr": ("encoder", "counts/rev"),
                      "velocity_cutoff_hz": ("velocity filter", "Hz"),
                      "delay_samples": ("delay", "samples")}
#: Keyword arguments that put a legend to the right of its axes.
OUTSIDE = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0, "fontsize": 8}


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend, or MissingDependencyError naming the extra."""
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingDependencyError("matplotlib", "viz") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plain_log_ticks(axis: Any) -> None:
    """Ticks at 1, 2, 5 per decade of a log axis, written as plain numbers (0.002, 5, 10)."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullLocator

    axis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_locator(NullLocator())  # the 1, 2, 5 ticks are enough; minor ones cost


def _scale(result: SimulationResult) -> tuple[np.ndarray, list[str]]:
    """Per-joint factor to display positions, and its unit label."""
    rot = np.array([u == "rad" for u in result.units])
    return np.where(rot, 180.0 / np.pi, 1.0), ["deg" if r else "m" for r in rot]


def _torque_panel(ax: Any, result: SimulationResult, joint: int, limit_lw: float,
                  **label: Any) -> None:
    """A joint's torque [N m] or [N] against time [s] with its limits; ``label``: y label's."""
    ax.plot(result.t, result.tau[:, joint], lw=0.8, color="C0", label="applied")
    limit = result.torque_limit[joint]
    if np.isfinite(limit):
        for s in (1, -1):
            ax.axhline(s * limit, color="r", ls="--", lw=limit_lw, label="limit" if s > 0 else None)
    unit = "N m" if result.units[joint] == "rad" else "N"
    ax.set_ylabel(f"torque [{unit}]", **label)


def save_figure(fig: Any, path: FigurePath, caption: str = "") -> Any:
    """``fig`` with ``caption``; with a ``path`` written there atomically as a PNG and closed."""
    if caption:
        fig.supxlabel("\n".join(textwrap.wrap(caption, 120)), fontsize=8, x=0.01,
                      ha="left", color="0.25")
    if path is None:
        return fig
    try:
        outputs.write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:  # closed even when the write fails
        pyplot().close(fig)
    return fig


def plot_errors(result: SimulationResult, path: FigurePath = None, title: str = "",
                transient: float | None = None) -> Any:
    """All joints' position errors against time (the paper's Figs. 4 and 7): the whole run,
    and below those after ``transient`` [s] (default the second half) on their own scale."""
    plt = pyplot()
    scale, units = _scale(result)
    start = 0.5 * (result.t[0] + result.t[-1]) if transient is None else float(transient)
    window = result.t >= start
    fig, (ax, late) = plt.subplots(2, 1, figsize=(8, 5.6), layout="constrained")
    unit = " or ".join(sorted(set(units)))
    for i, name in enumerate(result.joint_names):
        ax.plot(result.t, result.error[:, i] * scale[i], lw=1.0, label=name)
        late.plot(result.t[window], result.error[window, i] * scale[i], lw=1.0, label=name)
    ax.axvspan(start, result.t[-1], color="0.9", zorder=0, label=f"t >= {start:g} s")
    ax.set(ylabel=f"error q_d - q [{unit}]", title=title or f"{result.controller}: position errors")
    late.set_ylabel(f"error, t >= {start:g} s [{unit}]")
    for a in (ax, late):
        a.axhline(0.0, color="k", lw=0.5)
        a.set_xlabel("time [s]")
        a.grid(alpha=0.3)
        a.legend(**OUTSIDE)
    return save_figure(fig, path)


def plot_torque(result: SimulationResult, joint: int, path: FigurePath = None,
                title: str = "") -> Any:
    """One joint's applied torque against time with its limit (Figs. 5, 6, 8, 9)."""
    fig, ax = pyplot().subplots(figsize=(8, 3.2), layout="constrained")
    _torque_panel(ax, result, joint, 1.0)
    limit = result.torque_limit[joint]
    if np.isfinite(limit):
        ax.set_ylim(-1.12 * limit, 1.12 * limit)
    ax.set(xlabel="time [s]",
           title=title or f"{result.controller}: torque of {result.joint_names[joint]}")
    ax.grid(alpha=0.3)
    ax.legend(**OUTSIDE)
    return save_figure(fig, path)


class EnergyCoordinate:
    """One joint's error as ``x(e) = sign(e) sqrt(2 P(e))`` [rad/s] or [m/s] (docs/viewer.md): a
    table of x over e reaching ``|x| >= reach``, read either way by interpolation."""

    def __init__(self, lyapunov: LyapunovFunction, joint: int, reach: float) -> None:
        self.lyapunov, self.joint = lyapunov, joint
        part = lyapunov.bank.partitions[joint]
        inner, outer = float(part.error[0]), float(part.error[-1])
        for _ in range(64):  # beyond p2 P grows linearly, so this ends
            ends = self.of(np.array([-outer, outer]))
            if min(-ends[0], ends[1]) >= reach:
                break
            outer *= 2.0
        half = np.union1d(np.geomspace(inner * 1e-4, inner, 400), np.linspace(inner, outer, 4000))
        e = np.concatenate([-half[::-1], [0.0], half])
        x = self.of(e)
        keep = np.concatenate([[True], np.diff(x) > 0])  # strictly increasing for interp
        self.e, self.x = e[keep], x[keep]

    def _potential(self, e: np.ndarray) -> np.ndarray:
        """P(e), the joint's potential in V (e in [rad] or [m])."""
        grid = np.zeros((*np.shape(e), self.lyapunov.bank.n))
        grid[..., self.joint] = e
        return self.lyapunov.joint_potential(grid)[..., self.joint]

    def of(self, e: np.ndarray) -> np.ndarray:
        """x(e) exactly, from V's potential (e in [rad] or [m])."""
        return np.sign(e) * np.sqrt(2.0 * np.maximum(self._potential(e), 0.0))

    def error(self, x: np.ndarray) -> np.ndarray:
        """e(x), the inverse, by interpolation in the table."""
        return np.interp(x, self.x, self.e)


def _energy_panel(ax: Any, result: SimulationResult, i: int, lyapunov: LyapunovFunction,
                  scale: float, unit: str) -> None:
    """One joint's path in the plane (x(e), e') with the level sets of its part of V."""
    e, de = result.error[:, i], result.error_rate[:, i]
    path_x = EnergyCoordinate(lyapunov, i, 0.0).of(e)
    radius = float(np.sqrt(path_x**2 + de**2).max()) + 1e-12
    reach = 1.15 * radius
    coord = EnergyCoordinate(lyapunov, i, reach)
    gx, gy = np.meshgrid(np.linspace(-reach, reach, 301), np.linspace(-reach, reach, 301))
    v = 0.5 * gy**2 + coord._potential(coord.error(gx))  # V_i itself, not x^2/2
    radii = radius * np.arange(1, LEVEL_SETS + 1) / LEVEL_SETS
    ax.contour(gx * scale, gy * scale, v, levels=0.5 * radii**2, colors="0.6", linewidths=0.8)
    ax.plot([], [], color="0.6", lw=0.8, label="level sets of V_i (circles)")
    ax.plot(path_x * scale, de * scale, lw=0.8, color="C0", label="run")
    ax.plot(path_x[0] * scale, de[0] * scale, "o", color="C3", label="start")
    ax.plot(path_x[-1] * scale, de[-1] * scale, "s", color="k", ms=4, label="end")
    lim = (-reach * scale, reach * scale)
    ax.set(xlim=lim, ylim=lim, xlabel=f"x = sign(e) sqrt(2 P(e)) [{unit}/s]",
           ylabel=f"e' [{unit}/s]")
    ax.set_aspect("equal", adjustable="box")
    top = ax.secondary_xaxis("top", functions=(lambda x: coord.error(x / scale) * scale,
                                               lambda e: coord.of(e / scale) * scale))
    # the error at evenly spaced x (P grows like e^2 near 0 and like |e| beyond p2)
    at = coord.error(np.linspace(-1.0, 1.0, 7) * radius) * scale
    top.set_xticks([float(f"{v:.2g}") for v in at])
    top.set_xlabel(f"e [{unit}] at that x", fontsize=8)
    top.tick_params(labelsize=7)


def plot_phase(result: SimulationResult, path: FigurePath = None, title: str = "",
               lyapunov: LyapunovFunction | None = None, caption: str = "") -> Any:
    """Per joint, the error e against its rate e'; with ``lyapunov`` (the SFC on the ideal
    closed loop) in the plane (x, e') of :class:`EnergyCoordinate`, V's level sets drawn."""
    plt = pyplot()
    scale, units = _scale(result)
    n = len(result.joint_names)
    size = (4.6 * n + 2.0, 5.6) if lyapunov is not None else (4.6 * n + 1.4, 4.4)
    fig, axes = plt.subplots(1, n, figsize=size, layout="constrained", squeeze=False)
    e, de = result.error, result.error_rate
    for i, ax in enumerate(axes[0]):
        if lyapunov is not None:
            _energy_panel(ax, result, i, lyapunov, float(scale[i]), units[i])
        else:
            ax.plot(e[:, i] * scale[i], de[:, i] * scale[i], lw=0.7, color="C0", label="run")
            ax.plot(e[0, i] * scale[i], de[0, i] * scale[i], "o", color="C3", label="start")
            ax.set(xlabel=f"e [{units[i]}]", ylabel=f"e' [{units[i]}/s]")
        ax.set_title(f"{result.joint_names[i]}")
        ax.grid(alpha=0.3)
    axes[0][-1].legend(**OUTSIDE)
    fig.suptitle(title or f"{result.controller}: phase portrait")
    return save_figure(fig, path, caption)


def plot_lyapunov(results: Sequence[SimulationResult], lyapunov: LyapunovFunction,
                  path: FigurePath = None, title: str = "", caption: str = "") -> Any:
    """V(e, e') of eq. (5) [rad^2/s^2] along each run, on a log scale."""
    fig, ax = pyplot().subplots(figsize=(8, 3.8), layout="constrained")
    for res in results:
        v = lyapunov(res.error, res.error_rate)
        ax.semilogy(res.t, np.maximum(v, 1e-16), lw=0.9, label=res.controller)
    ax.set(xlabel="time [s]", ylabel="V(e, e') of eq. (5) [rad^2/s^2]",
           title=title or "Lyapunov function of the SFC along the runs")
    ax.grid(alpha=0.3, which="both")
    ax.legend(**OUTSIDE)
    return save_figure(fig, path, caption)


def plot_comparison(runs: Mapping[str, SimulationResult], path: FigurePath = None,
                    transient: float = 2.0, *, settled_from: float | None = None,
                    title: str = "") -> Any:
    """Per joint every run's RMS and largest position error over ``t >= transient`` and ``t >=
    settled_from`` [s] (default half the run), and its share of samples over the torque limit."""
    plt = pyplot()
    first = next(iter(runs.values()))
    scale, units = _scale(first)
    names = first.joint_names
    labels = list(runs)
    settled = 0.5 * float(first.t[-1] + first.dt) if settled_from is None else float(settled_from)
    if abs(settled - float(transient)) > 0.5 * first.dt:
        windows = [(float(transient), False, "C0", 0.17), (settled, True, "C1", -0.17)]
    else:
        windows = [(float(transient), True, "C0", 0.0)]
    metrics = {start: [runs[k].metrics(start) for k in labels] for start, *_ in windows}
    rows = np.arange(len(labels))[::-1]  # the first run on top
    n = len(names)
    fig, axes = plt.subplots(1, n, figsize=(5.4 * n + 2.6, 0.75 * len(labels) + 2.4),
                             layout="constrained", squeeze=False)
    for i, (ax, joint) in enumerate(zip(axes[0], names, strict=True)):
        top = 0.0
        for start, is_settled, color, offset in windows:
            window = f"t >= {start:g} s" + (" (settled: second half)" if is_settled else "")
            rms = np.array([m.rms_error[i] * scale[i] for m in metrics[start]])
            peak = np.array([m.max_error[i] * scale[i] for m in metrics[start]])
            y = rows + offset
            ax.hlines(y, rms, peak, color=color, lw=1.0, alpha=0.6)
            ax.plot(rms, y, "o", color=color, ms=6, ls="none", label=f"RMS, {window}")
            ax.plot(peak, y, "D", mfc="none", mec=color, ms=6, ls="none", label=f"max, {window}")
            for yi, r, p in zip(y, rms, peak, strict=True):
                ax.annotate(f"{r:.2g} / {p:.2g}", (p, yi), xytext=(6, 0),
                            textcoords="offset points", va="center", fontsize=7, color=color)
            top = max(top, float(np.nanmax(peak)) if peak.size else 0.0)
        ax.set(xlim=(0.0, 1.3 * top if top > 0 else 1.0), ylim=(-0.6, len(labels) - 0.4),
               xlabel=f"position error [{units[i]}] (RMS / max written beside)", title=joint)
        ax.set_yticks(rows, [runs[k].controller for k in labels], fontsize=8)
        ax.grid(alpha=0.3, axis="x")
        shares = [100 * m.saturated_fraction[i] for m in metrics[windows[0][0]]]
        right = ax.twinx()
        right.set_ylim(ax.get_ylim())
        right.set_yticks(rows, [f"{s:.2g} %" for s in shares], fontsize=8)
        right.set_ylabel("samples over the torque limit, whole run", fontsize=8)
    handles, texts = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, texts, loc="outside lower center", ncol=len(texts), fontsize=8,
               frameon=False)
    fig.suptitle(title or "Position error per law over two windows (linear axes), and torque "
                          "saturation")
    return save_figure(fig, path)


def describe_imperfections(record: Mapping[str, Any] | None) -> str:
    """A JSON record's imperfections in words (``payload 0.5 kg at tool0``, ...)."""
    if not record:
        return "no imperfections"
    default = Imperfections().to_dict()
    parts = []
    for key, value in record.items():
        # the encoder's default filter and estimator are no news
        if (key == "payload_frame" or value == default.get(key) or value is None
                or (key == "velocity_cutoff_hz" and record.get("encoder_cpr") is not None)
                or (key == "velocity_estimator" and value == DEFAULT_VELOCITY_ESTIMATOR)):
            continue
        word, unit = _IMPERFECTION_TEXT.get(key, (key, ""))
        text = f"{word} {value:g}" if isinstance(value, (int, float)) else f"{word} {value}"
        if key == "payload_kg" and record.get("payload_frame"):
            text += f" {unit} at {record['payload_frame']}"
        elif unit:
            text += f" {unit}"
        parts.append(text)
    return ", ".join(parts) if parts else "no imperfections"


def plot_tracking(result: SimulationResult, path: FigurePath = None,
                  joints: Sequence[int] | None = None, *, title_details: str = "",
                  imperfections: Mapping[str, Any] | None = None,
                  window_start: float | None = None) -> Any:
    """Per joint: desired and actual position, error, torque and limit; the title names robot, law,
    plant, ``imperfections`` (JSON), ``title_details``, the window ``t >= window_start`` [s]."""
    plt = pyplot()
    scale, units = _scale(result)
    idx = list(range(len(result.joint_names))) if joints is None else list(joints)
    start = 0.5 * float(result.t[0] + result.t[-1]) if window_start is None else float(window_start)
    window = result.t >= start
    fig, axes = plt.subplots(len(idx), 3, figsize=(14, 2.0 * len(idx) + 1.4),
                             layout="constrained", squeeze=False, sharex=True)
    for row, i in enumerate(idx):
        ax_q, ax_e, ax_t = axes[row]
        ax_q.plot(result.t, result.q_d[:, i] * scale[i], lw=1.0, ls="--", color="0.4",
                  label="desired")
        ax_q.plot(result.t, result.positions[:, i] * scale[i], lw=0.8, color="C0", label="actual")
        ax_q.set_ylabel(f"{result.joint_names[i]}\nposition [{units[i]}]", fontsize=8)
        ax_e.axvspan(start, result.t[-1], color="0.92", zorder=0,
                     label=f"metrics' window t >= {start:g} s")
        ax_e.plot(result.t, result.error[:, i] * scale[i], lw=0.8, color="C0")
        if window.any():
            rms = float(np.sqrt(np.mean(result.error[window, i] ** 2))) * scale[i]
            ax_e.annotate(f"RMS over the window {rms:.3g} {units[i]}", (0.99, 0.95),
                          xycoords="axes fraction", ha="right", va="top", fontsize=7,
                          bbox={"fc": "white", "ec": "none", "alpha": 0.8})
        ax_e.set_ylabel(f"error [{units[i]}]", fontsize=8)
        _torque_panel(ax_t, result, i, 0.8, fontsize=8)
        for ax in (ax_q, ax_e, ax_t):
            ax.grid(alpha=0.3)
            if row == 0:
                ax.legend(fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=2,
                          borderaxespad=0.0, frameon=False)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    details = [describe_imperfections(imperfections)] if imperfections is not None else []
    details += [title_details] if title_details else []
    details.append(f"metrics over t >= {start:g} s")
    fig.suptitle(f"{result.robot}: {result.controller} on the {result.plant} plant\n"
                 + "; ".join(details), fontsize=10)
    return save_figure(fig, path)
