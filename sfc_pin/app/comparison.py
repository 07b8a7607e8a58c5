"""The terminal report of the paper's experiment (:mod:`sfc_pin.runs.paper`): every law's
metrics in both windows, the gains, the bound, the search and the verdicts."""

from __future__ import annotations

import math

import numpy as np

from sfc_pin.app.report import metrics_table
from sfc_pin.runs.paper import CONTROLLERS, TRANSIENT, ExperimentOutcome
from sfc_pin.runs.spec import DEFAULT_TOLERANCE
from sfc_pin.simulation.imperfections import Imperfections

__all__ = ["comparison_table"]


def comparison_table(outcome: ExperimentOutcome) -> str:
    """The terminal report: every law's metrics over ``t >= TRANSIENT`` and over the settled
    window (the shared run table), then the gains, the bound and the search."""
    runs = list(outcome.runs.values())
    rows = [metrics_table(runs, TRANSIENT), "", metrics_table(runs, outcome.settled_from), ""]
    names = outcome.sfc.joint_names
    for key, (kp, kv) in outcome.gains.items():
        gains = ", ".join(f"{j}: kp = {p:.1f} 1/s^2, kv = {v:.2f} 1/s"
                          for j, p, v in zip(names, kp, kv, strict=True))
        rows.append(f"{CONTROLLERS[key]} gains: {gains}")
    rows.append("bound of CTC bounded (the bank's y2): " + ", ".join(
        f"{j}: {np.rad2deg(p.output[-1]):.0f} deg/s^2"
        for j, p in zip(names, outcome.bank.partitions, strict=True)))
    if outcome.verdicts:
        why = {k: outcome.outcomes[k].judgement.why for k in outcome.verdicts}  # "" when ok
        rows.append(f"verdicts (RMS and largest error over t >= "
                    f"{min(TRANSIENT, outcome.settled_from):g} s against "
                    f"{math.degrees(DEFAULT_TOLERANCE):g} deg per joint, saturated samples; "
                    "runs/verdict.py): " + ", ".join(
                        f"{CONTROLLERS[k]} {v}" + (f" ({why[k]})" if why[k] else "")
                        for k, v in outcome.verdicts.items()))
    rows.append(f"gain search: {outcome.search.runs} runs (budget {outcome.search.budget} "
                f"beyond the bisection), no sample saturating; wall time "
                f"{outcome.wall_time:.1f} s")
    default = Imperfections().to_dict()
    sfc = outcome.outcomes["sfc"]
    record = sfc.spec.imperfections.to_dict(sfc.context.robot)
    changed = {k: v for k, v in record.items() if v != default[k]}
    if changed:
        rows.append("imperfections: " + ", ".join(f"{k} = {v}" for k, v in changed.items()))
    return "\n".join(rows)
