"""What the commands show on the terminal: the table of runs and a long simulation's progress."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

import numpy as np

from sfc_pin.simulation.result import SimulationResult

__all__ = ["StderrProgress", "metrics_table"]


def _cell(value: float, width: int) -> str:
    """``value`` in ``width`` characters, four significant digits, always after a space."""
    return " " + f"{value:.4g}".rjust(width - 1)


def metrics_table(results: Sequence[SimulationResult], transient: float | None = None) -> str:
    """The runs' metrics from ``transient`` [s], a row per run and joint: RMS and largest error
    [deg] or [m], RMS error / range, peak torque and limit [N m] or [N], saturated samples [%]."""
    first = results[0].metrics(transient)
    label = max(12, *(len(r.controller) + 2 for r in results))
    joint = max(7, *(len(j) + 2 for r in results for j in r.joint_names))
    lines = [f"{results[0].robot} on the {results[0].plant} plant, errors over "
             f"t >= {first.transient:.3g} s (rel. RMS: RMS error / joint range)",
             f"{'controller':{label}s}{'joint':{joint}s}{'RMS error':>15s}{'rel. RMS':>10s}"
             f"{'max error':>15s}{'peak torque':>13s}{'limit':>9s}{'saturated':>11s}"]
    saturated = []
    for result in results:
        m = result.metrics(transient)
        for i, name in enumerate(result.joint_names):
            scale, unit, torque_unit = ((180 / np.pi, "deg", "N m") if result.units[i] == "rad"
                                        else (1.0, "m", "N"))
            lim, rel = m.torque_limit[i], m.relative_rms_error[i]
            lines.append(f"{result.controller:{label}s}{name:{joint}s}"
                         f"{_cell(m.rms_error[i] * scale, 11)} {unit:3s}"
                         f"{(_cell(rel, 10) if np.isfinite(rel) else '         -')}"
                         f"{_cell(m.max_error[i] * scale, 11)} {unit:3s}"
                         f"{_cell(m.peak_torque[i], 9)} {torque_unit:3s}"
                         f"{(_cell(lim, 9) if np.isfinite(lim) else '     none')}"
                         f"{_cell(100 * m.saturated_fraction[i], 9)} %")
            if m.saturated_fraction[i] > 0:
                saturated.append(f"{result.controller} {name} "
                                 f"({100 * m.saturated_fraction[i]:.1f} % of samples)")
    if saturated:
        lines.append("torque limits reached by: " + ", ".join(saturated))
    return "\n".join(lines)


class StderrProgress:
    """``progress(done, total)`` printing a percentage on stderr once a run lasts over 1 s."""

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.shown = False
        self.last = self.start

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if done >= total:
            if self.shown:
                print(f"\r  simulated in {now - self.start:.1f} s   ", file=sys.stderr, flush=True)
            self.start, self.shown = now, False  # ready for the next run
            return
        if now - self.start > 1.0 and now - self.last > 0.5:
            self.last = now
            self.shown = True
            print(f"\r  simulating {100.0 * done / total:5.1f} %", end="", file=sys.stderr,
                  flush=True)
