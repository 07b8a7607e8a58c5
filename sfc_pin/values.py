"""Plain values checked in one place: a ``float``, ``int`` or tuple of floats, else SettingsError
``"{name}: expected {what}, got {value!r}"``; a bool is not a number; ``unit`` names units."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError

__all__ = ["describe", "flag", "integer", "is_number", "number", "numbers"]


def is_number(x: Any) -> bool:
    """Whether ``x`` is an int, a float or a NumPy scalar of either (not a bool; nan too)."""
    return not isinstance(x, (bool, np.bool_)) and isinstance(
        x, (int, float, np.integer, np.floating))


def describe(*, low: float | None = None, above: bool = False, high: float | None = None,
             unit: str = "", many: bool = False) -> str:
    """What a number must be, in words: ``"a finite number > 0 [s]"``, ``"finite numbers >= 0"``."""
    what = "finite numbers" if many else "a finite number"
    if low is not None and high is not None:
        what += f" between {low:g} and {high:g}"
    elif low is not None:
        what += f" {'>' if above else '>='} {low:g}"
    elif high is not None:
        what += f" <= {high:g}"
    return f"{what} {unit}" if unit else what


def _inside(x: float, low: float | None, above: bool, high: float | None) -> bool:
    if not math.isfinite(x):
        return False
    if low is not None and (x <= low if above else x < low):
        return False
    return high is None or x <= high


def number(name: str, value: Any, *, low: float | None = None, above: bool = False,
           high: float | None = None, unit: str = "", field: str | None = None) -> float:
    """``value`` as a float: finite, ``>= low`` (``> low`` with ``above``), ``<= high``."""
    if not is_number(value) or not _inside(float(value), low, above, high):
        what = describe(low=low, above=above, high=high, unit=unit)
        raise SettingsError(f"{name}: expected {what}, got {value!r}", field=field or name,
                            value=value)
    return float(value)


def numbers(name: str, values: Any, *, low: float | None = None, above: bool = False,
            unit: str = "", field: str | None = None) -> tuple[float, ...]:
    """``values`` (a number, list, tuple or 1-D array) as floats, each as in :func:`number`."""
    items = values if isinstance(values, (list, tuple, np.ndarray)) else (values,)
    if not all(is_number(x) and _inside(float(x), low, above, None) for x in items):
        what = describe(low=low, above=above, unit=unit, many=True)
        raise SettingsError(f"{name}: expected {what}, got {values!r}", field=field or name,
                            value=values)
    return tuple(float(x) for x in items)


def flag(name: str, value: Any, *, numpy: bool = False) -> bool:
    """``value`` as a bool: ``True`` or ``False`` (or a NumPy bool, with ``numpy``)."""
    if not isinstance(value, (bool, np.bool_) if numpy else bool):
        raise SettingsError(f"{name}: expected true or false, got {value!r}", field=name,
                            value=value)
    return bool(value)


def integer(name: str, value: Any, *, low: int | None = None, field: str | None = None) -> int:
    """``value`` as an int: a Python or NumPy integer (not a float), ``>= low``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) \
            or (low is not None and value < low):
        what = "an integer" if low is None else f"an integer >= {low}"
        raise SettingsError(f"{name}: expected {what}, got {value!r}", field=field or name,
                            value=value)
    return int(value)
