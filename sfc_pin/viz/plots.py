"""Figures of closed-loop runs (matplotlib, imported only here; extra ``viz``).

Angles are drawn in degrees, the paper's unit; torques in [N m] with the limit drawn.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from sfc_pin import outputs
from sfc_pin.errors import MissingDependencyError
from sfc_pin.fuzzy.lyapunov import LyapunovFunction
from sfc_pin.simulation.result import SimulationResult

__all__ = [
    "plot_errors", "plot_phase", "plot_torque", "plot_tracking", "pyplot"
]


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


def _save(fig: Any, path: str | os.PathLike[str]) -> None:
    def write(tmp: Any) -> None:
        fig.savefig(tmp, dpi=110, format="png")

    outputs.write_with(path, write)
    pyplot().close(fig)


def plot_errors(result: SimulationResult, path: str | os.PathLike[str],
                title: str = "") -> None:
    """All joints' position errors against time (the paper's Figs. 4 and 7)."""
    plt = pyplot()
    scale, units = _scale(result)
    fig, ax = plt.subplots(figsize=(7, 3.6), layout="constrained")
    for i, name in enumerate(result.joint_names):
        ax.plot(result.t, result.error[:, i] * scale[i], lw=1.0,
                label=f"{name} [{units[i]}]")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position error q_d - q")
    ax.set_title(title or f"{result.controller}: position errors")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    _save(fig, path)


def plot_torque(result: SimulationResult, joint: int, path: str | os.PathLike[str],
                title: str = "") -> None:
    """One joint's applied torque against time with its limit (Figs. 5, 6, 8, 9)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.2), layout="constrained")
    ax.plot(result.t, result.tau[:, joint], lw=0.8, label="applied")
    limit = result.torque_limit[joint]
    if np.isfinite(limit):
        for s in (-1, 1):
            ax.axhline(s * limit, color="r", ls="--", lw=1.0,
                       label="limit" if s > 0 else None)
    unit = "N m" if result.units[joint] == "rad" else "N"
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"torque [{unit}]")
    ax.set_title(title or f"{result.controller}: torque of {result.joint_names[joint]}")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    _save(fig, path)


def plot_phase(result: SimulationResult, lyapunov: LyapunovFunction,
               path: str | os.PathLike[str], title: str = "") -> None:
    """Per joint, e against e' over level sets of that joint's part of V, eq. (5): the
    level sets through the state at log-spaced times of the run."""
    plt = pyplot()
    scale, units = _scale(result)
    n = len(result.joint_names)
    fig, axes = plt.subplots(1, n, figsize=(5.2 * n, 4.4), layout="constrained",
                             squeeze=False)
    e, de = result.error, result.error_rate
    for i, ax in enumerate(axes[0]):
        span_e = np.abs(e[:, i]).max() * 1.15 + 1e-9
        span_d = np.abs(de[:, i]).max() * 1.15 + 1e-9
        ge, gd = np.meshgrid(np.linspace(-span_e, span_e, 201),
                             np.linspace(-span_d, span_d, 201))
        grid_e = np.zeros((*ge.shape, n))
        grid_e[..., i] = ge
        v = 0.5 * gd**2 + lyapunov.joint_potential(grid_e)[..., i]
        # the level sets through the run's state at a few times, log-spaced
        along = 0.5 * de[:, i] ** 2 + lyapunov.joint_potential(e)[:, i]
        picks = np.unique(np.geomspace(1, len(along), 10).astype(int) - 1)
        levels = np.unique(along[picks][along[picks] > 0])
        if levels.size:
            ax.contour(ge * scale[i], gd * scale[i], v, levels=levels, colors="0.55",
                       linewidths=0.8)
        ax.plot(e[:, i] * scale[i], de[:, i] * scale[i], lw=0.7, color="C0")
        ax.plot(e[0, i] * scale[i], de[0, i] * scale[i], "o", color="C3", label="start")
        ax.set_xlabel(f"e [{units[i]}]")
        ax.set_ylabel(f"e' [{units[i]}/s]")
        ax.set_title(f"{result.joint_names[i]}")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right")
    fig.suptitle(title or f"{result.controller}: phase portrait over level sets of V")
    _save(fig, path)


def plot_tracking(result: SimulationResult, path: str | os.PathLike[str],
                  joints: Sequence[int] | None = None) -> None:
    """Per joint, position error and torque with its limit, one row per joint."""
    plt = pyplot()
    scale, units = _scale(result)
    idx = list(range(len(result.joint_names))) if joints is None else list(joints)
    fig, axes = plt.subplots(len(idx), 2, figsize=(11, 2.0 * len(idx) + 0.8),
                             layout="constrained", squeeze=False, sharex=True)
    for row, i in enumerate(idx):
        ax_e, ax_t = axes[row]
        ax_e.plot(result.t, result.error[:, i] * scale[i], lw=0.8)
        ax_e.set_ylabel(f"{result.joint_names[i]}\nerror [{units[i]}]", fontsize=8)
        ax_t.plot(result.t, result.tau[:, i], lw=0.8)
        limit = result.torque_limit[i]
        if np.isfinite(limit):
            ax_t.axhline(limit, color="r", ls="--", lw=0.8)
            ax_t.axhline(-limit, color="r", ls="--", lw=0.8)
        ax_t.set_ylabel("torque", fontsize=8)
        for ax in (ax_e, ax_t):
            ax.grid(alpha=0.3)
    axes[-1][0].set_xlabel("time [s]")
    axes[-1][1].set_xlabel("time [s]")
    fig.suptitle(f"{result.robot}: {result.controller}")
    _save(fig, path)
