"""Report of the sectorial check (paper Sec. 3 and 4): frozen results, their JSON and text; which
axis each property excludes: docs/method.md#deciding-the-properties-exactly."""

from __future__ import annotations

import math
import textwrap
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sfc_pin.errors import UnknownNameError

__all__ = ["JointReport", "PropertyCheck", "Region", "SectorialReport", "StabilityCondition"]


@dataclass(frozen=True)
class Region:
    """Closed rectangle ``e in [e[0], e[1]]``, ``de in [de[0], de[1]]``; sides may be infinite."""

    e: tuple[float, float]  # [rad] or [m]
    de: tuple[float, float]  # [rad/s] or [m/s]
    everywhere: bool  # True: the property fails at every point of the region; False: on a part

    @property
    def kind(self) -> str:
        """``"area"``, ``"segment"`` or ``"point"``."""
        flat = (self.e[0] == self.e[1]) + (self.de[0] == self.de[1])
        return ("area", "segment", "point")[flat]

    def contains(self, e: ArrayLike, de: ArrayLike) -> np.ndarray:
        """Whether the points (e, de) lie in the closed region."""
        x, y = np.asarray(e, dtype=float), np.asarray(de, dtype=float)
        (e0, e1), (d0, d1) = self.e, self.de
        return np.asarray((x >= e0) & (x <= e1) & (y >= d0) & (y <= d1))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form; infinite bounds as ``"-inf"`` / ``"inf"``."""
        e, de = ([str(float(x)) if math.isinf(x) else float(x) for x in side]
                 for side in (self.e, self.de))
        return {"e": e, "de": de, "everywhere": self.everywhere, "kind": self.kind}


@dataclass(frozen=True)
class PropertyCheck:
    """Outcome of one property for one joint."""

    name: str
    statement: str
    holds: bool
    violations: tuple[Region, ...] = ()
    excluded_axis: str | None = None  # "e" or "de": the axis (e = 0 or de = 0) not asserted
    bound: float | None = None  # P3a: lambda [1/s^2], P3b: gamma [1/s]: largest |slope| of phi
    smallest_bound: float | None = None  # the smallest one for which the upper inequality holds

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        out: dict[str, Any] = {"holds": self.holds,
                               "violations": [r.to_dict() for r in self.violations],
                               "statement": self.statement}
        if self.excluded_axis is not None:
            out["excluded"] = f"{self.excluded_axis} = 0"
        if self.bound is not None:
            out["bound"] = self.bound
            out["smallest_bound"] = self.smallest_bound
        return out


@dataclass(frozen=True)
class StabilityCondition:
    """A condition that the stability proof of paper Sec. 4 uses, and its outcome."""

    name: str
    statement: str
    used_for: str
    holds: bool
    violations: tuple[Region, ...] = ()
    required: bool = True  # False: reported for information, not needed by the proof

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        keys = ("name", "statement", "used_for", "holds", "required")
        return {**{k: getattr(self, k) for k in keys},
                "violations": [r.to_dict() for r in self.violations]}


@dataclass(frozen=True)
class JointReport:
    """Properties 1-4 and the stability conditions of one joint."""

    name: str
    properties: Mapping[str, PropertyCheck]
    conditions: tuple[StabilityCondition, ...]
    lam: float = math.nan  # lambda of Property 3 [1/s^2]: largest |d phi / d e| over the cells
    gamma: float = math.nan  # gamma of Property 3 [1/s]: largest |d phi / d de| over the cells

    @property
    def stability_conditions_hold(self) -> bool:
        """Whether every condition the Sec. 4 proof needs holds for this joint."""
        return all(c.holds for c in self.conditions if c.required)

    @property
    def all_properties_hold(self) -> bool:
        """Whether Properties 1, 2, 3 (both inequalities) and 4 all hold."""
        return all(p.holds for p in self.properties.values())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {"name": self.name,
                "properties": {key: p.to_dict() for key, p in self.properties.items()},
                "stability_conditions_hold": self.stability_conditions_hold,
                "stability_conditions": [c.to_dict() for c in self.conditions],
                "all_properties_hold": self.all_properties_hold, "lambda": self.lam,
                "gamma": self.gamma}


@dataclass(frozen=True)
class SectorialReport:
    """The sectorial check of every joint of a bank."""

    joints: tuple[JointReport, ...]

    @property
    def stability_conditions_hold(self) -> bool:
        """Whether the Sec. 4 proof's conditions hold for every joint."""
        return all(j.stability_conditions_hold for j in self.joints)

    @property
    def all_properties_hold(self) -> bool:
        """Whether Properties 1-4 hold for every joint."""
        return all(j.all_properties_hold for j in self.joints)

    def __getitem__(self, name: str) -> JointReport:
        for joint in self.joints:
            if joint.name == name:
                return joint
        known = [j.name for j in self.joints]
        raise UnknownNameError(f"joint {name!r} not found (sectorial report); joints are: "
                               f"{', '.join(known)}", value=name, known=known)

    def to_dict(self) -> dict[str, Any]:
        """``{"joints": [{"name", "properties": {"P1": {"holds", "violations"}, ...}, ...}]}``."""
        return {"joints": [j.to_dict() for j in self.joints],
                "stability_conditions_hold": self.stability_conditions_hold,
                "all_properties_hold": self.all_properties_hold,
                "units": "joint units: rad, rad/s (m, m/s for prismatic joints); "
                         "infinite bounds as '-inf'/'inf'"}

    def format(self, degrees: bool = True, prismatic: Collection[str] = ()) -> str:
        """A readable report; e, de in [deg], [deg/s] if ``degrees`` (``prismatic``: [m], [m/s])."""
        lines: list[str] = ["Sectorial properties of the fuzzy bank (paper Sec. 3 and 4)"]
        for joint in self.joints:
            in_degrees = degrees and joint.name not in prismatic
            scale = 180.0 / math.pi if in_degrees else 1.0
            units = ("e in deg, de in deg/s" if in_degrees else "e in m, de in m/s"
                     if joint.name in prismatic else "e in rad, de in rad/s")
            lines += ["", f"joint {joint.name!r} ({units})"]
            for key, prop in joint.properties.items():
                verdict = "holds" if prop.holds else "FAILS"
                line = f"  {key:<4} {prop.statement:<52} {verdict}"
                if prop.bound is not None:
                    symbol, unit = ("lambda", "1/s^2") if key == "P3a" else ("gamma", "1/s")
                    line += (f"   {symbol} = {prop.bound:.6g} {unit} "
                             f"(smallest: {prop.smallest_bound:.6g})")
                lines.append(line)
                lines += ["         " + _describe(region, scale, prop.excluded_axis)
                          for region in prop.violations]
            verdict = "HOLD" if joint.stability_conditions_hold else "DO NOT HOLD"
            lines.append(f"  conditions used by the stability proof (Sec. 4): {verdict}")
            for cond in joint.conditions:
                mark = "ok  " if cond.holds else "FAIL"
                note = "" if cond.required else "  [not required]"
                lines.append(f"    {mark} {cond.name:<10} {cond.statement}{note}")
                lines.extend(textwrap.wrap(f"({cond.used_for})", width=96,
                                           initial_indent=" " * 20, subsequent_indent=" " * 21))
                axis = "e" if cond.name in ("sector", "P4") else "de"
                lines += [" " * 20 + _describe(region, scale, axis) for region in cond.violations]
        failing = [j.name for j in self.joints if not j.stability_conditions_hold]
        verdict = f"do NOT hold for: {', '.join(failing)}" if failing else "hold for every joint"
        lines += ["", f"the conditions of the Sec. 4 stability proof {verdict}"]
        return "\n".join(lines)


def _interval(name: str, lo: float, hi: float, scale: float, exclude_zero: bool) -> str:
    def num(v: float) -> str:
        return f"{v * scale:.6g}"

    if lo == hi:
        return f"{name} = {num(lo)}"
    left = "<" if exclude_zero and lo == 0.0 else "<="
    right = "<" if exclude_zero and hi == 0.0 else "<="
    if math.isinf(lo) and math.isinf(hi):
        return f"any {name}" + (" != 0" if exclude_zero else "")
    if math.isinf(lo):
        return f"{name} {right} {num(hi)}"
    if math.isinf(hi):
        return f"{name} {'>' if left == '<' else '>='} {num(lo)}"
    text = f"{num(lo)} {left} {name} {right} {num(hi)}"
    if exclude_zero and lo < 0.0 < hi:
        text += f", {name} != 0"
    return text


def _describe(region: Region, scale: float, axis: str | None) -> str:
    how = "everywhere on" if region.everywhere else "in part of"
    e = _interval("e", region.e[0], region.e[1], scale, axis == "e")
    de = _interval("de", region.de[0], region.de[1], scale, axis == "de")
    return f"fails {how} {e}, {de}"
