"""Payload events: from time ``t`` [s] on, the payload has ``mass`` [kg], written
``T:KG[,T:KG...]`` on the command line (docs/simulation.md#payloads-a-body-and-events)."""

from __future__ import annotations

import math
from typing import Any

from sfc_pin.errors import SettingsError
from sfc_pin.values import is_number

__all__ = ["MAX_EVENTS", "PayloadSchedule", "check_schedule", "format_schedule",
           "mass_at", "parse_schedule"]

#: A schedule: ``((t [s], mass [kg]), ...)``, times increasing, at most MAX_EVENTS events.
PayloadSchedule = tuple[tuple[float, float], ...]
MAX_EVENTS = 10_000


def _fail(message: str, value: Any) -> SettingsError:
    return SettingsError(f"payload schedule: {message}", field="payload_schedule", value=value)


def check_schedule(value: Any, *, max_mass: float = math.inf) -> PayloadSchedule:
    """``value`` (pairs ``(t [s], mass [kg])``, lists too) as a schedule, times finite, >= 0
    and increasing, masses finite, in [0, ``max_mass``] [kg]; else SettingsError."""
    if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
        raise _fail(f"expected a list of (time [s], mass [kg]) pairs, got {value!r}", value)
    if len(value) > MAX_EVENTS:
        raise _fail(f"at most {MAX_EVENTS:,} events, got {len(value):,}", len(value))
    events: list[tuple[float, float]] = []
    for event in value:
        if isinstance(event, (str, bytes)) or not isinstance(event, (list, tuple)) \
                or len(event) != 2 or not all(is_number(x) for x in event):
            raise _fail(f"expected (time [s], mass [kg]) pairs of numbers, got {event!r}", value)
        t, mass = float(event[0]), float(event[1])
        if not (math.isfinite(t) and t >= 0):
            raise _fail(f"event time: expected a finite number >= 0 [s], got {event[0]!r}", value)
        if events and not t > events[-1][0]:
            raise _fail(f"event times must increase, got {t:g} s after {events[-1][0]:g} s", value)
        if not (math.isfinite(mass) and 0 <= mass <= max_mass):
            raise _fail(f"mass at {t:g} s: expected a finite number >= 0 and at most "
                        f"{max_mass:g} [kg], got {event[1]!r}", value)
        events.append((t, mass))
    return tuple(events)


def parse_schedule(text: str, *, max_mass: float = math.inf) -> PayloadSchedule:
    """The schedule written ``T:KG[,T:KG...]`` [s], [kg], checked as :func:`check_schedule`."""
    events = []
    for item in text.split(","):
        try:
            t, mass = item.split(":")
            events.append((float(t), float(mass)))
        except ValueError:
            raise _fail(f"expected T:KG[,T:KG...] (time [s]:mass [kg]), got {item.strip()!r} "
                        f"in {text!r}", text) from None
    return check_schedule(events, max_mass=max_mass)


def format_schedule(events: PayloadSchedule) -> str:
    """``events`` written as :func:`parse_schedule` reads them."""
    return ",".join(f"{t:g}:{m:g}" for t, m in events)


def mass_at(events: PayloadSchedule, t: float, before: float) -> float:
    """The payload's mass [kg] at ``t`` [s]: the last event's by then, else ``before`` [kg]."""
    return next((m for when, m in reversed(events) if when <= t), before)
