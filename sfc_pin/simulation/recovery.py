"""How a run recovers from events (a payload picked up or put down): per event, the largest
error until the next one and the time until the error is back within a bound for good
(measured on a run's record; ``scripts/payload_events.py`` prints it)."""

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
    """The run's error after one event, until the next event (or the end of the run).

    Attributes:
        time: The event's time [s].
        peak_error: The largest |error| of any joint in that span [rad] or [m].
        recovery: The time from the event [s] after which every joint's |error| stays
            below the bound up to the end of the span; None when the span ends above it.
    """

    time: float
    peak_error: float
    recovery: float | None


def event_recovery(t: npt.ArrayLike, error: npt.ArrayLike, times: Sequence[float],
                   bound: float) -> tuple[EventRecovery, ...]:
    """Per event time of ``times`` [s] (increasing), the recovery under ``bound`` ([rad] or
    [m], > 0) of the run sampled at ``t`` [s] (increasing, shape (N,)) with position errors
    ``error`` (shape (N, nv)), over the samples from the event to the next one.

    Raises:
        SettingsError: shapes that do not match, times not increasing, a bound not > 0.
    """
    ts = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(error, dtype=float))
    if e.ndim == 1:
        e = e[:, None]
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
