"""Joint friction: viscous, Coulomb and static with a Stribeck curve (docs/models.md#friction)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.values import number

__all__ = ["Friction"]

_COEFFICIENTS = ("viscous", "coulomb", "static_pos", "static_neg")


@dataclass(frozen=True)
class Friction:
    """Friction of n joints: ``viscous`` fv [N m s/rad] or [N s/m], ``coulomb`` fc [N m] or
    [N], break-away ``static_pos``, ``static_neg`` fs against + and - motion [N m] or [N], and
    the speed ``stribeck_velocity`` vs [rad/s] over which the friction falls from fs to fc."""

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    static_pos: tuple[float, ...]
    static_neg: tuple[float, ...]
    stribeck_velocity: float = 0.05

    def __post_init__(self) -> None:
        n = len(self.viscous)
        for name in _COEFFICIENTS:
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)) or np.any(value < 0):
                want = f"{n} values" if value.shape != (n,) else "finite values >= 0"
                raise SettingsError(f"friction {name}: expected {want}, got {value.tolist()}",
                                    field=name, value=value.tolist())
            object.__setattr__(self, name, tuple(float(x) for x in value))
        if not self.stribeck_velocity > 0:
            raise SettingsError(f"friction stribeck_velocity: expected > 0, got "
                                f"{self.stribeck_velocity}", field="stribeck_velocity",
                                value=self.stribeck_velocity)

    @property
    def n(self) -> int:
        """Number of joints."""
        return len(self.viscous)

    @property
    def has_dry(self) -> bool:
        """Whether any joint has Coulomb or static friction."""
        return any(self.coulomb) or any(self.static_pos) or any(self.static_neg)

    @classmethod
    def none(cls, n: int) -> Friction:
        """No friction on n joints."""
        zero = (0.0,) * n
        return cls(zero, zero, zero, zero)

    @classmethod
    def of(cls, robot: Robot) -> Friction:
        """The robot's friction: URDF viscous and Coulomb, sidecar break-away (else Coulomb)."""
        joints = robot.joints
        return cls(tuple(j.damping for j in joints), tuple(j.friction for j in joints),
                   tuple(j.friction if j.static_pos is None else j.static_pos for j in joints),
                   tuple(j.friction if j.static_neg is None else j.static_neg for j in joints),
                   robot.stribeck_velocity)

    def scaled(self, factor: float) -> Friction:
        """Every coefficient times ``factor`` (>= 0, finite); the Stribeck speed unchanged."""
        number("friction scale", factor, low=0, field="friction_scale")
        changes: dict[str, Any] = {name: tuple(factor * x for x in getattr(self, name))
                                   for name in _COEFFICIENTS}
        return dataclasses.replace(self, **changes)

    @property
    def is_zero(self) -> bool:
        """Whether no joint has any friction (viscous, Coulomb or break-away)."""
        return not (any(self.viscous) or self.has_dry)

    def plus(self, coulomb: npt.ArrayLike, viscous: npt.ArrayLike) -> Friction:
        """This friction plus ``coulomb`` [N m] or [N] of dry friction (on Coulomb and
        break-away) and ``viscous`` [N m s/rad] or [N s/m]: each one number for every joint or
        one per joint, finite and >= 0."""
        extra: dict[str, np.ndarray] = {}
        for name, x in (("coulomb", coulomb), ("viscous", viscous)):
            values = np.broadcast_to(np.asarray(x, dtype=float), (self.n,)) \
                if np.ndim(x) == 0 else np.asarray(x, dtype=float)
            if values.shape != (self.n,):
                raise SettingsError(f"extra {name} friction: expected one value or {self.n}, "
                                    f"got {values.tolist()}", field="extra_friction",
                                    value=values.tolist())
            for value in values:
                number(f"extra {name} friction", float(value), low=0, field="extra_friction")
            extra[name] = values
        more = dict(zip(_COEFFICIENTS, (extra["viscous"], *[extra["coulomb"]] * 3), strict=True))
        changes: dict[str, Any] = {name: tuple(float(x) for x in np.add(getattr(self, name), add))
                                   for name, add in more.items()}
        return dataclasses.replace(self, **changes)

    def sliding_bound(self, v: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Largest dry friction against + and - motion at speed ``v`` [N m] (Stribeck)."""
        va = np.asarray(v, dtype=float)
        fc = np.asarray(self.coulomb)
        decay = np.exp(-(va / self.stribeck_velocity) ** 2)
        return (fc + (np.asarray(self.static_pos) - fc) * decay,
                fc + (np.asarray(self.static_neg) - fc) * decay)

    def torque(self, v: npt.ArrayLike) -> np.ndarray:
        """Friction torque of sliding joints at velocity ``v`` [N m] (sign(0) = 0)."""
        va = np.asarray(v, dtype=float)
        pos, neg = self.sliding_bound(va)
        dry = np.where(va > 0, pos, np.where(va < 0, -neg, 0.0))
        return np.asarray(self.viscous) * va + dry
