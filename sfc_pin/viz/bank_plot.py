"""``check --plot``: a bank's phi(e, e') per joint, where it fails (docs/viewer.md#figures)."""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

import numpy as np

from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.sectorial import Region, check_bank
from sfc_pin.viz.plots import OUTSIDE, FigurePath, pyplot, save_figure

__all__ = ["plot_bank"]

MARGIN = 1.4  #: plot range beyond the outer breakpoints (factor)
_HATCHES = ("////", "\\\\\\\\", "xx", "..", "++", "oo")


def _axis(p: tuple[float, ...]) -> np.ndarray:
    """Sample points of one axis [rad] or [rad/s]: linear inside p1, geometric beyond."""
    far = np.geomspace(p[0], MARGIN * p[-1], 120)
    return np.unique(np.concatenate([-far[::-1], np.linspace(-p[0], p[0], 41), far]))


def _draw(ax: Any, region: Region, scale: float, lim_e: float, lim_d: float,
          style: dict[str, Any]) -> None:
    """A failure region in display units (``scale`` times), its infinite sides at the limits."""
    from matplotlib.patches import Rectangle

    e0, e1 = np.clip(np.multiply(region.e, scale), -lim_e, lim_e)
    d0, d1 = np.clip(np.multiply(region.de, scale), -lim_d, lim_d)
    if region.kind == "area":
        ax.add_patch(Rectangle((e0, d0), e1 - e0, d1 - d0, fill=False, lw=1.2,
                               hatch=style["hatch"], edgecolor=style["color"]))
    elif region.kind == "segment":
        ax.plot([e0, e1], [d0, d1], color=style["color"], lw=2.5)
    else:
        ax.plot([e0], [d0], "o", color=style["color"], ms=6)


def plot_bank(bank: SectorialFuzzyBank, path: FigurePath = None, *,
              degrees: bool = True, prismatic: Collection[str] = ()) -> Any:
    """The heat maps of each joint's phi of ``bank`` (written to the PNG ``path`` and closed, or
    open) in [deg], [deg/s], [deg/s^2] if ``degrees`` (else [rad]...), ``prismatic`` ones in [m]."""
    plt = pyplot()
    report = check_bank(bank)
    n = bank.n
    fig, axes = plt.subplots(1, n, figsize=(5.6 * n + 2.2, 4.8), layout="constrained",
                             squeeze=False)
    for ax, ctrl, part, joint in zip(axes[0], bank.controllers, bank.partitions,
                                     report.joints, strict=True):
        deg = degrees and part.name not in prismatic
        s = 180.0 / math.pi if deg else 1.0
        unit = "deg" if deg else ("m" if part.name in prismatic else "rad")
        e, d = _axis(part.error), _axis(part.error_rate)
        ge, gd = np.meshgrid(e, d)
        phi = np.asarray(ctrl(ge, gd)) * s
        bound = float(part.output[-1]) * s
        mesh = ax.pcolormesh(ge * s, gd * s, phi, shading="auto", cmap="RdBu_r",
                             vmin=-bound, vmax=bound, rasterized=True)
        lim_e, lim_d = e[-1] * s, d[-1] * s
        for axis, p, nodes, lim, line in (("x", part.error, part.error_nodes, lim_e, ax.axvline),
                                          ("y", part.error_rate, part.error_rate_nodes, lim_d,
                                           ax.axhline)):
            getattr(ax, f"set_{axis}scale")("symlog", linthresh=p[0] * s, linscale=1.0)
            getattr(ax, f"set_{axis}lim")(-lim, lim)
            for v in nodes * s:
                line(v, color="k", ls="--", lw=0.6, alpha=0.7)
            getattr(ax, f"set_{axis}ticks")(nodes * s, [f"{v:.3g}" for v in nodes * s], fontsize=8)
        ax.minorticks_off()
        ax.plot([], [], color="k", ls="--", lw=0.6, label="breakpoints")
        failing = [(k, p.violations) for k, p in joint.properties.items() if not p.holds]
        failing += [(c.name, c.violations) for c in joint.conditions
                    if not c.holds and c.name not in joint.properties]
        for k, (name, regions) in enumerate(failing):
            style = {"hatch": _HATCHES[k % len(_HATCHES)], "color": f"C{(k + 2) % 10}"}
            for region in regions:
                _draw(ax, region, s, lim_e, lim_d, style)
            ax.plot([], [], color=style["color"], lw=2.5, label=f"{name} fails")
        ax.set_xlabel(f"error e [{unit}] (ticks at the breakpoints; linear inside p1, "
                      "log beyond)", fontsize=8)
        ax.set_ylabel(f"error rate e' [{unit}/s] (ticks at the breakpoints)", fontsize=8)
        verdict = "all properties hold" if joint.all_properties_hold else \
            f"fails: {', '.join(k for k, _ in failing)}"
        ax.set_title(f"{part.name}: phi(e, e')  ({verdict})", fontsize=9)
        fig.colorbar(mesh, ax=ax, label=f"phi [{unit}/s^2]", shrink=0.9)
        ax.legend(**OUTSIDE)
    proof = "hold" if report.stability_conditions_hold else "do NOT hold"
    fig.suptitle(f"The fuzzy bank's phi per joint; the conditions of the Sec. 4 stability "
                 f"proof {proof}", fontsize=10)
    return save_figure(fig, path)
