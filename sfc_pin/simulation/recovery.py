"""How a run recovers from events (a payload picked up or put down), measured on its record."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SettingsError

__all__ = ["EventRecovery", "event_recovery"]


@dataclass(frozen=True)
class EventRecovery:
    """The error from the event at ``time`` [s] to the next."""

    time: float
    peak_error: float  # the largest |error| [rad] or [m]
    recovery: float | None  # the time [s] until all stay below the bound (None: never)


def event_recovery(t: npt.ArrayLike, error: npt.ArrayLike, times: Sequence[float],
                   bound: float) -> tuple[EventRecovery, ...]:
    """Per event time of ``times`` [s] (increasing), the recovery under ``bound`` [rad] or [m] (> 0)
    of the run sampled at ``t`` [s] (N,) with errors ``error`` (N, nv); else SettingsError."""
    ts, e = np.asarray(t, dtype=float), np.abs(np.asarray(error, dtype=float))
    e = e[:, None] if e.ndim == 1 else e
    if ts.ndim != 1 or e.shape[0] != ts.size:
        raise SettingsError(f"event recovery: expected errors of shape ({ts.size}, nv), got "
                            f"{e.shape}", field="error", value=e.shape)
    events = [float(x) for x in times]
    if any(b <= a for a, b in itertools.pairwise(events)):
        raise SettingsError(f"event recovery: event times must increase, got {events}",
                            field="times", value=events)
    if not (math.isfinite(bound) and bound > 0):
        raise SettingsError(f"event recovery: expected a bound > 0, got {bound!r}",
                            field="bound", value=bound)
    worst = e.max(axis=1, initial=0.0)
    out = []
    for when, end in zip(events, [*events[1:], math.inf], strict=True):
        span = np.flatnonzero((ts >= when) & (ts < end))
        if span.size == 0:
            out.append(EventRecovery(when, math.nan, None))
            continue
        above = np.flatnonzero(worst[span] >= bound)
        if above.size == 0:
            recovery: float | None = 0.0
        elif above[-1] == span.size - 1:
            recovery = None
        else:
            recovery = float(ts[span[above[-1] + 1]] - when)
        out.append(EventRecovery(when, float(worst[span].max()), recovery))
    return tuple(out)
