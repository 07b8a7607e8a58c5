"""The verdict of a run: ``ok``, ``degraded`` or ``lost``, against a stated tolerance.

Each joint's RMS position error over the metrics' window is compared with its tolerance
(:data:`~sfc_pin.runs.spec.DEFAULT_TOLERANCE` [rad] for a rotational joint,
:data:`~sfc_pin.runs.spec.DEFAULT_TOLERANCE_M` [m] for a prismatic one):

- ``ok``: every joint within its tolerance;
- ``degraded``: some joint beyond it, none beyond :data:`LOST_FACTOR` times it;
- ``lost``: some joint beyond :data:`LOST_FACTOR` (4) times its tolerance, or the run ended
  early (it diverged).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from sfc_pin.simulation.result import TrackingMetrics

__all__ = ["LOST_FACTOR", "Judgement", "Verdict", "judge"]

#: How many tolerances of RMS error make a run ``lost``.
LOST_FACTOR = 4.0


class Verdict(str, Enum):
    """How well a run tracked its motion."""

    OK = "ok"
    DEGRADED = "degraded"
    LOST = "lost"


@dataclass(frozen=True)
class Judgement:
    """A verdict and what it rests on.

    Attributes:
        verdict: ok, degraded or lost.
        tolerance: Each joint's tolerance on its RMS error [rad] or [m] (read-only).
        ratio: Each joint's RMS error over its tolerance (read-only).
        worst: Index of the joint with the largest ratio.
        completed: Whether the run reached its end.
    """

    verdict: Verdict
    tolerance: np.ndarray
    ratio: np.ndarray
    worst: int
    completed: bool

    def to_dict(self, joint_names: tuple[str, ...], units: tuple[str, ...]) -> dict[str, object]:
        """The JSON record: the verdict, each joint's tolerance (degrees for rotational
        joints, metres otherwise) and its error-to-tolerance ratio."""
        shown = [math.degrees(t) if u == "rad" else float(t)
                 for t, u in zip(self.tolerance, units, strict=True)]
        return {"verdict": self.verdict.value,
                "tolerance": dict(zip(joint_names, shown, strict=True)),
                "tolerance_unit": {"rad": "deg", "m": "m"},
                "error_to_tolerance": dict(zip(joint_names, map(float, self.ratio),
                                               strict=True))}

    def warning(self, joint_names: tuple[str, ...], units: tuple[str, ...],
                rms_error: np.ndarray, window_start: float) -> str | None:
        """One line naming the worst joint when the verdict is not ``ok`` (None when it
        is)."""
        if self.verdict is Verdict.OK:
            return None
        j = self.worst
        scale, unit = (180.0 / math.pi, "deg") if units[j] == "rad" else (1.0, "m")
        how = "lost the motion" if self.verdict is Verdict.LOST else "tracks beyond tolerance"
        early = "" if self.completed else "; the run ended early"
        return (f"joint {joint_names[j]!r} {how}: RMS error {rms_error[j] * scale:.3g} {unit} "
                f"over t >= {window_start:.3g} s against a tolerance of "
                f"{self.tolerance[j] * scale:.3g} {unit} (verdict {self.verdict.value}"
                f"{early})")


def judge(metrics: TrackingMetrics, units: tuple[str, ...], tolerance: float,
          tolerance_m: float, *, completed: bool = True) -> Judgement:
    """The verdict of a run's ``metrics``, with ``tolerance`` [rad] for rotational joints and
    ``tolerance_m`` [m] for prismatic ones (``units``: each joint's "rad" or "m")."""
    tol = np.array([tolerance if u == "rad" else tolerance_m for u in units], dtype=float)
    rms = np.asarray(metrics.rms_error, dtype=float)
    ratio = np.where(np.isfinite(rms), rms / tol, np.inf)
    worst = int(np.argmax(ratio)) if ratio.size else 0
    top = float(ratio[worst]) if ratio.size else 0.0
    if not completed or top > LOST_FACTOR:
        verdict = Verdict.LOST
    elif top > 1.0:
        verdict = Verdict.DEGRADED
    else:
        verdict = Verdict.OK
    for arr in (tol, ratio):
        arr.flags.writeable = False
    return Judgement(verdict=verdict, tolerance=tol, ratio=ratio, worst=worst,
                     completed=completed)
