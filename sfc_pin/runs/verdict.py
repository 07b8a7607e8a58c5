"""A run's verdict, ``ok``, ``degraded`` or ``lost`` against a tolerance (docs/command-line.md)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from sfc_pin.simulation.result import TrackingMetrics

__all__ = ["LOST_FACTOR", "PEAK_FACTOR", "SATURATION_LIMIT", "Judgement", "Reason", "Verdict",
           "judge"]

#: How many tolerances of RMS error make a run ``lost``.
LOST_FACTOR = 4.0
#: How many tolerances the largest error over the window may reach in an ``ok`` run, and the
#: largest error before it beyond the start's.
PEAK_FACTOR = LOST_FACTOR
#: Largest share of samples (0 to 1) at which some joint's torque may pass its limit (ok).
SATURATION_LIMIT = 0.05


class Verdict(str, Enum):
    """How well a run tracked its motion."""

    OK = "ok"
    DEGRADED = "degraded"
    LOST = "lost"


@dataclass(frozen=True)
class Reason:
    """Why a run is not ``ok``: ``kind`` (``ended_early``, ``rms_error``, ``peak_error``,
    ``transient_error``, ``saturated``), ``verdict``, ``value``, ``limit`` (tolerances, or a
    0-1 share), ``joint``."""

    kind: str
    verdict: Verdict
    value: float
    limit: float
    joint: int | None = None

    def to_dict(self, joint_names: tuple[str, ...]) -> dict[str, object]:
        """The JSON form, the joint by name."""
        return {"reason": self.kind, "verdict": self.verdict.value,
                "joint": None if self.joint is None else joint_names[self.joint],
                "value": float(self.value) if math.isfinite(self.value) else None,
                "limit": self.limit}


@dataclass(frozen=True)
class Judgement:
    """A verdict and its grounds (arrays read-only): per joint ``tolerance`` [rad] or [m], RMS and
    largest error over it, ``worst`` joint, ``completed``, ``saturated`` share 0-1, ``reasons``."""

    verdict: Verdict
    tolerance: np.ndarray
    ratio: np.ndarray
    worst: int
    completed: bool
    peak_ratio: np.ndarray
    saturated: float
    reasons: tuple[Reason, ...] = ()
    #: Per joint the swing before the window beyond the start's, in tolerances (None: none
    #: measured).
    swing_ratio: np.ndarray | None = None

    def to_dict(self, joint_names: tuple[str, ...], units: tuple[str, ...]) -> dict[str, object]:
        """The JSON record: verdict, reasons, tolerances ([deg] or [m]), errors over them."""
        shown = [math.degrees(t) if u == "rad" else float(t)
                 for t, u in zip(self.tolerance, units, strict=True)]

        def per_joint(values: np.ndarray) -> dict[str, float | None]:
            return {name: float(x) if math.isfinite(x) else None
                    for name, x in zip(joint_names, values, strict=True)}

        return {"verdict": self.verdict.value,
                "reasons": [r.to_dict(joint_names) for r in self.reasons],
                "tolerance": dict(zip(joint_names, shown, strict=True)),
                "tolerance_unit": {"rad": "deg", "m": "m"},
                "error_to_tolerance": per_joint(self.ratio),
                "peak_error_to_tolerance": per_joint(self.peak_ratio),
                "swing_to_tolerance": None if self.swing_ratio is None
                else per_joint(self.swing_ratio)}

    @property
    def why(self) -> str:
        """The kinds of the reasons, in words ("rms error, saturated"); "" for ``ok``."""
        return ", ".join(r.kind.replace("_", " ") for r in self.reasons)

    def summary(self) -> str:
        """One line: verdict, worst RMS and largest errors, saturated share, and their limits."""
        rms = float(self.ratio.max(initial=0.0))
        peak = float(self.peak_ratio.max(initial=0.0))
        why = self.why
        swing = "" if self.swing_ratio is None else (
            f"worst swing before the window {float(self.swing_ratio.max(initial=0.0)):.3g} "
            f"tolerances (degraded beyond {PEAK_FACTOR:g}), ")
        return (f"verdict {self.verdict.value}{f' ({why})' if why else ''}: worst RMS error "
                f"{rms:.3g} tolerances (degraded beyond 1, lost beyond {LOST_FACTOR:g}), "
                f"worst largest error {peak:.3g} tolerances (degraded beyond "
                f"{PEAK_FACTOR:g}), {swing}saturated samples {100 * self.saturated:.3g} % "
                f"(degraded beyond {100 * SATURATION_LIMIT:g} %)")

    def warning(self, joint_names: tuple[str, ...], units: tuple[str, ...],
                metrics: TrackingMetrics) -> str | None:
        """Each reason on one line, errors in [deg] or [m] over ``metrics``' window (ok: None)."""
        if self.verdict is Verdict.OK:
            return None
        window = f"over t >= {metrics.transient:.3g} s"

        def shown(j: int, value: float) -> str:
            scale, unit = (180.0 / math.pi, "deg") if units[j] == "rad" else (1.0, "m")
            return f"{value * scale:.3g} {unit}"

        parts = []
        for r in self.reasons:
            j = r.joint
            if r.kind == "rms_error" and j is not None:
                how = ("lost the motion" if r.verdict is Verdict.LOST
                       else "tracks beyond tolerance")
                parts.append(f"joint {joint_names[j]!r} {how}: RMS error "
                             f"{shown(j, metrics.rms_error[j])} {window} against a tolerance "
                             f"of {shown(j, self.tolerance[j])}")
            elif r.kind == "peak_error" and j is not None:
                parts.append(f"joint {joint_names[j]!r} errs by up to "
                             f"{shown(j, metrics.max_error[j])}"
                             f"{'' if parts else ' ' + window}, beyond {PEAK_FACTOR:g} times "
                             f"its tolerance of {shown(j, self.tolerance[j])}")
            elif r.kind == "transient_error" and j is not None \
                    and metrics.transient_excess is not None:
                parts.append(f"joint {joint_names[j]!r} errs by up to "
                             f"{shown(j, metrics.transient_excess[j])} more than at the start "
                             f"before t = {metrics.transient:.3g} s, beyond {PEAK_FACTOR:g} "
                             f"times its tolerance of {shown(j, self.tolerance[j])}")
            elif r.kind == "saturated":
                parts.append(f"{100 * r.value:.3g} % of samples saturated (a joint's torque "
                             f"clipped to its limit), beyond {100 * r.limit:g} %")
        if not parts:
            return f"the run ended early (verdict {self.verdict.value})"
        early = "" if self.completed else "; the run ended early"
        return f"{'; '.join(parts)} (verdict {self.verdict.value}{early})"


def _ratio(error: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """``error / tol``, inf where the error is not finite (read-only)."""
    out = np.where(np.isfinite(error), error / tol, np.inf)
    out.flags.writeable = False
    return out


def judge(metrics: TrackingMetrics, units: tuple[str, ...], tolerance: float,
          tolerance_m: float, *, completed: bool = True) -> Judgement:
    """The verdict of a run's ``metrics`` with ``tolerance`` [rad] for rotational joints and
    ``tolerance_m`` [m] for prismatic ones (``units``: each joint's "rad" or "m")."""
    tol = np.array([tolerance if u == "rad" else tolerance_m for u in units], dtype=float)
    ratio = _ratio(np.asarray(metrics.rms_error, dtype=float), tol)
    peak = _ratio(np.asarray(metrics.max_error, dtype=float), tol)
    worst = int(np.argmax(ratio)) if ratio.size else 0
    top = float(ratio[worst]) if ratio.size else 0.0
    peak_worst = int(np.argmax(peak)) if peak.size else 0
    saturated = float(metrics.saturated_any)
    reasons = []
    if not completed:
        reasons.append(Reason("ended_early", Verdict.LOST, 0.0, 0.0))
    if top > 1.0:
        lost = top > LOST_FACTOR
        reasons.append(Reason("rms_error", Verdict.LOST if lost else Verdict.DEGRADED, top,
                              LOST_FACTOR if lost else 1.0, worst))
    if peak.size and peak[peak_worst] > PEAK_FACTOR:
        reasons.append(Reason("peak_error", Verdict.DEGRADED, float(peak[peak_worst]),
                              PEAK_FACTOR, peak_worst))
    swing = None if metrics.transient_excess is None else \
        _ratio(np.asarray(metrics.transient_excess, dtype=float), tol)
    if swing is not None and swing.size and swing[j := int(np.argmax(swing))] > PEAK_FACTOR:
        reasons.append(Reason("transient_error", Verdict.DEGRADED, float(swing[j]),
                              PEAK_FACTOR, j))
    if saturated > SATURATION_LIMIT:
        reasons.append(Reason("saturated", Verdict.DEGRADED, saturated, SATURATION_LIMIT))
    verdict = (Verdict.LOST if any(r.verdict is Verdict.LOST for r in reasons)
               else Verdict.DEGRADED if reasons else Verdict.OK)
    tol.flags.writeable = False
    return Judgement(verdict=verdict, tolerance=tol, ratio=ratio, worst=worst, completed=completed,
                     peak_ratio=peak, saturated=saturated, reasons=tuple(reasons),
                     swing_ratio=swing)
