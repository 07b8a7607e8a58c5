"""How runs are reported: the JSON summary of a run and the terminal table of runs.

One path for every command: ``track`` reports one run, ``reproduce`` several controllers on
the same robot. Errors are shown in degrees for rotational joints and in metres for
prismatic ones; JSON keeps SI units unless asked for degrees (keys then end in ``_deg``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from sfc_pin.simulation.result import SimulationResult

__all__ = ["metrics_table", "run_summary"]


def _rotational(result: SimulationResult) -> np.ndarray:
    return np.array([u == "rad" for u in result.units], dtype=bool)


def run_summary(result: SimulationResult, transient: float | None = None, *,
                degrees: bool = False) -> dict[str, Any]:
    """The JSON summary of a run: its identity and its metrics over ``t >= transient`` [s]
    (default the second half), errors in joint units or, with ``degrees``, in degrees for
    rotational joints."""
    metrics = result.metrics(transient).to_dict(
        degrees=_rotational(result) if degrees else None)
    return {"robot": result.robot, "joints": list(result.joint_names),
            "units": list(result.units), "controller": result.controller,
            "plant": result.plant, "duration_s": float(result.t[-1] + result.dt),
            "dt_s": result.dt, **metrics}


def metrics_table(results: Sequence[SimulationResult], transient: float | None = None) -> str:
    """A table of the runs' metrics, one row per run and joint, for the terminal."""
    first = results[0].metrics(transient)
    lines = [f"{results[0].robot} on the {results[0].plant} plant, errors over "
             f"t >= {first.transient:.3g} s",
             f"{'controller':26s}{'joint':16s}{'rms err':>12s}{'rel rms':>9s}{'max err':>12s}"
             f"{'peak tau':>10s}{'limit':>8s}{'sat %':>7s}"]
    saturated = []
    for result in results:
        m = result.metrics(transient)
        for i, name in enumerate(result.joint_names):
            scale, unit = (180 / np.pi, "deg") if result.units[i] == "rad" else (1.0, "m")
            lim = m.torque_limit[i]
            lines.append(f"{result.controller[:25]:26s}{name[:15]:16s}"
                         f"{m.rms_error[i] * scale:>8.4f} {unit:3s}"
                         f"{m.relative_rms_error[i]:>9.4f}{m.max_error[i] * scale:>8.4f} "
                         f"{unit:3s}{m.peak_torque[i]:>10.3f}"
                         f"{(f'{lim:.1f}' if np.isfinite(lim) else 'none'):>8s}"
                         f"{100 * m.saturated_fraction[i]:>7.2f}")
            if m.saturated_fraction[i] > 0:
                saturated.append(f"{result.controller} {name} "
                                 f"({100 * m.saturated_fraction[i]:.1f} % of samples)")
    if saturated:
        lines.append("torque limits reached by: " + ", ".join(saturated))
    return "\n".join(lines)
