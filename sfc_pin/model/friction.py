"""Joint friction, the paper's "unmodelled dynamics": viscous, Coulomb and static.

Per joint: ``fv v`` plus, while sliding, ``fc + (fs - fc) exp(-(v / vs)^2)`` (Stribeck), while
sticking up to ``fs``; ``fs`` per direction (docs/models.md#friction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot

__all__ = ["Friction"]


@dataclass(frozen=True)
class Friction:
    """Friction parameters of n joints.

    Attributes:
        viscous: Viscous coefficients fv [N m s/rad] or [N s/m].
        coulomb: Coulomb (sliding) friction fc [N m] or [N].
        static_pos: Break-away friction fs for motion in the + direction [N m] or [N].
        static_neg: Break-away friction fs for motion in the - direction [N m] or [N].
        stribeck_velocity: Speed vs over which the friction falls from fs to fc [rad/s].
    """

    viscous: tuple[float, ...]
    coulomb: tuple[float, ...]
    static_pos: tuple[float, ...]
    static_neg: tuple[float, ...]
    stribeck_velocity: float = 0.05

    def __post_init__(self) -> None:
        n = len(self.viscous)
        for name in ("viscous", "coulomb", "static_pos", "static_neg"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (n,):
                raise SettingsError(f"friction {name}: expected {n} values, got "
                                    f"{value.tolist()}", field=name, value=value.tolist())
            if not np.all(np.isfinite(value)) or np.any(value < 0):
                raise SettingsError(f"friction {name}: expected finite values >= 0, got "
                                    f"{value.tolist()}", field=name, value=value.tolist())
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
        """The robot's own friction: the URDF's ``<dynamics damping= friction=>`` (viscous and
        Coulomb) and the break-away values of its friction sidecar file (Coulomb where it
        gives none)."""
        fc = tuple(j.friction for j in robot.joints)
        return cls(viscous=tuple(j.damping for j in robot.joints), coulomb=fc,
                   static_pos=tuple(c if j.static_pos is None else j.static_pos
                                    for c, j in zip(fc, robot.joints, strict=True)),
                   static_neg=tuple(c if j.static_neg is None else j.static_neg
                                    for c, j in zip(fc, robot.joints, strict=True)),
                   stribeck_velocity=robot.stribeck_velocity)

    def scaled(self, factor: float) -> Friction:
        """Every coefficient times ``factor`` (>= 0, finite); the Stribeck speed unchanged."""
        if isinstance(factor, bool) or not (np.isfinite(factor) and factor >= 0):
            raise SettingsError(f"friction scale: expected a finite number >= 0, got {factor}",
                                field="friction_scale", value=factor)
        def times(values: tuple[float, ...]) -> tuple[float, ...]:
            return tuple(factor * x for x in values)
        return Friction(times(self.viscous), times(self.coulomb), times(self.static_pos),
                        times(self.static_neg), self.stribeck_velocity)

    @property
    def is_zero(self) -> bool:
        """Whether no joint has any friction (viscous, Coulomb or break-away)."""
        return not (any(self.viscous) or self.has_dry)

    def plus(self, coulomb: float, viscous: float) -> Friction:
        """This friction and, on every joint, ``coulomb`` [N m] or [N] more of dry friction
        (added to the Coulomb and both break-away values, so the Stribeck rise is kept) and
        ``viscous`` [N m s/rad] or [N s/m] more of viscous friction; both finite, >= 0."""
        for name, x in (("coulomb", coulomb), ("viscous", viscous)):
            if isinstance(x, bool) or not (np.isfinite(x) and x >= 0):
                raise SettingsError(f"extra {name} friction: expected a finite number >= 0, "
                                    f"got {x}", field="extra_friction", value=x)

        def more(values: tuple[float, ...], extra: float) -> tuple[float, ...]:
            return tuple(x + extra for x in values)

        return Friction(more(self.viscous, viscous), more(self.coulomb, coulomb),
                        more(self.static_pos, coulomb), more(self.static_neg, coulomb),
                        self.stribeck_velocity)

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
