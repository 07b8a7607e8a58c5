"""One line of ``runs.csv`` as a typed value (:class:`CampaignRow`) and its text form."""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any, Final, Literal, get_args

from sfc_pin.campaign.design import SampleFactors
from sfc_pin.campaign.spec import FACTORS, ROBOT_ITSELF, RUN_FIELDS
from sfc_pin.errors import SettingsError

__all__ = ["COLUMNS", "IDEAL", "JUDGED", "NO_EVENTS", "STATUSES", "CampaignRow", "FactorValue",
           "Status", "columns", "factor_value", "factor_values", "format_value"]

#: A run's verdict: judged (ok, degraded, lost), or ended without metrics.
Status = Literal["ok", "degraded", "lost", "diverged", "failed"]
STATUSES: tuple[Status, ...] = get_args(Status)
#: Statuses of runs that reached their end and were judged (their metrics exist).
JUDGED: tuple[Status, ...] = ("ok", "degraded", "lost")
#: The encoder value of a run with ideal sensing (no encoder).
IDEAL: Final = "ideal"
#: The payload schedule of a run without payload events.
NO_EVENTS: Final = "none"
#: What a row holds for a factor the sample does not have (None in the design).
_ABSENT = {"encoder": IDEAL, "payload_schedule": NO_EVENTS, "model": ROBOT_ITSELF,
           "velocity_estimator": IDEAL}
#: A factor value as a row holds it (None: not known, in a ``failed`` row).
FactorValue = float | int | str | None


@dataclass(frozen=True, kw_only=True)
class CampaignRow:
    """One run's result, a line of ``runs.csv`` (columns: docs/campaigns.md); a factor None
    when not known (a ``failed`` run), a metric NaN where the run gave none. Units: payload
    [kg]; initial_error, rms_error, max_error [rad] or [m] (``error_unit``); delay [samples];
    jitter, wall_s [s]; extra_friction ``C,V`` ([N m], [N m s/rad]); payload_schedule
    ``T:KG[,...]`` ([s]:[kg]) or :data:`NO_EVENTS`; encoder [counts/rev] or :data:`IDEAL`; the
    scales and ratios [1]; ``varied``: (name, value) of the other varied fields."""

    run_id: str
    robot: str
    controller: str
    sample: int
    payload: float | None = None
    mass_scale: float | None = None
    friction_scale: float | None = None
    initial_error: float | None = None
    encoder: int | Literal["ideal"] | None = None
    delay: int | None = None
    payload_schedule: str | None = None
    model: str | None = None
    extra_friction: str | None = None
    jitter: float | None = None
    drop_rate: float | None = None
    velocity_estimator: str | None = None
    status: Status
    message: str = ""
    rms_error_rel: float = math.nan
    rms_error: float = math.nan
    max_error: float = math.nan
    error_unit: str = ""
    peak_torque_ratio: float = math.nan
    saturated_fraction: float = math.nan
    wall_s: float = 0.0
    varied: tuple[tuple[str, FactorValue], ...] = ()

    def __post_init__(self) -> None:
        """The message on one line, the wall time to 0.1 ms [s]: what runs.csv holds."""
        object.__setattr__(self, "message", " ".join(self.message.split()))
        object.__setattr__(self, "wall_s", round(self.wall_s, 4))

    def _values(self) -> tuple[object, ...]:
        """The fields in column order, NaN as None (a row equals itself read back)."""
        return tuple(None if isinstance(v, float) and math.isnan(v) else v
                     for v in (getattr(self, c) for c in COLUMNS)) + self.varied

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CampaignRow):
            return NotImplemented
        return self._values() == other._values()

    def __hash__(self) -> int:
        return hash(self._values())

    @property
    def judged(self) -> bool:
        """Whether the run reached its end and was judged (its metrics exist)."""
        return self.status in JUDGED

    def factor(self, name: str) -> FactorValue:
        """The value of the factor or varied field ``name`` (its unit: FACTORS), or None."""
        if name in RUN_FIELDS and name not in FACTORS:
            return dict(self.varied).get(name)
        if name not in FACTORS:
            raise SettingsError(f"unknown factor {name!r}; factors are: {', '.join(FACTORS)} "
                                "and the fields of the run", field="factor", value=name)
        return getattr(self, name)

    def with_factors(self, factors: SampleFactors) -> CampaignRow:
        """This row with the factor values of ``factors`` (not the starting error's signs)."""
        values: dict[str, Any] = factor_values(factors)
        varied = tuple((name, values.pop(name)) for name, _ in factors.varied)
        return replace(self, **values, varied=varied)

    def to_csv(self, names: Sequence[str] | None = None) -> dict[str, str]:
        """The cells of the columns ``names`` (:data:`COLUMNS`); ``wall_s`` [s] to 0.1 ms."""
        cells = {c: format_value(self.factor(c) if c not in COLUMNS else getattr(self, c))
                 for c in (COLUMNS if names is None else names)}
        cells["wall_s"] = "" if math.isnan(self.wall_s) else f"{self.wall_s:.4f}"
        return cells

    @classmethod
    def from_csv(cls, cells: Mapping[str, str]) -> CampaignRow:
        """The row of ``cells`` (as :meth:`to_csv` gives them); a SettingsError naming a column."""
        for column in COLUMNS:
            if cells.get(column) is None:
                raise SettingsError(f"{column}: no such cell in the row", field=column)
        extra = [str(c) for c in cells if c not in COLUMNS and c not in RUN_FIELDS]
        if extra:
            raise SettingsError(f"{extra[0]}: not a column of runs.csv", field=extra[0])
        status = cells["status"]
        if status not in STATUSES:
            raise SettingsError(f"status {status!r} is none of {', '.join(STATUSES)}",
                                field="status", value=status)

        values: dict[str, Any] = {}
        for column, kind in _KINDS.items():  # each read by its field's type
            text = cells[column]
            if kind in ("str", "Status") or (column == "encoder" and text == IDEAL):
                values[column] = text
            elif kind == "str | None" or (not text and kind.endswith("None")):
                values[column] = text or None
            elif not text and kind == "float":
                values[column] = math.nan
            else:
                integer = kind.startswith("int")
                try:
                    values[column] = int(text) if integer else float(text)
                except ValueError:
                    raise SettingsError(f"{column} is {text!r}, not "
                                        f"{'an integer' if integer else 'a number'}",
                                        field=column, value=text) from None
        return cls(**values, varied=tuple((str(c), _field_cell(v)) for c, v in cells.items()
                                          if c not in COLUMNS))


#: The columns of ``runs.csv``, in order: the fields of :class:`CampaignRow`.
COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(CampaignRow) if f.name != "varied")
_KINDS = {f.name: str(f.type) for f in fields(CampaignRow) if f.name in COLUMNS}


def columns(varied: Sequence[str] = ()) -> tuple[str, ...]:
    """A campaign's columns: :data:`COLUMNS`, the ``varied`` fields' after the named factors'."""
    at = COLUMNS.index("status")
    return (*COLUMNS[:at], *varied, *COLUMNS[at:])


def _field_cell(text: str) -> FactorValue:
    """A varied field's cell read back: an integer, a number, true or false, a name."""
    if text in ("true", "false"):
        return text == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text or None


def format_value(value: float | int | str | None) -> str:
    """A value as a cell holds it: a float's ``repr``, true or false, None and NaN as ``""``."""
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    x = float(value)
    return "" if math.isnan(x) else repr(x)


def factor_value(name: str, value: float | int | str | None) -> FactorValue:
    """A factor value of the design as a row holds it (None: :data:`IDEAL`, :data:`NO_EVENTS`)."""
    return _ABSENT.get(name) if value is None else value


def factor_values(factors: SampleFactors) -> dict[str, FactorValue]:
    """A sample's factor values as a row holds them, by column (not the starting error's signs)."""
    return {name: factor_value(name, value) for name, value in factors.values().items()}
