"""Joint friction, the paper's "unmodelled dynamics": viscous, Coulomb and static.

Per joint ``i`` the friction torque opposing the motion is ``fv_i v_i`` (smooth, integrated
with the rigid body) plus a dry part: while the joint slides it is
``fc + (fs - fc) exp(-(v / vs)^2)`` (Coulomb with a Stribeck rise to the break-away value
``fs`` at low speed); while it sticks it takes any value up to ``fs`` needed to hold the joint
at rest (stick/slip, resolved by :mod:`sfc_pin.plant`). The break-away value may differ with
the direction of motion, and it may be below the Coulomb value (the CICESE arm's elbow was
identified so); the formula holds either way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .errors import SettingsError
from .robot import Robot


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
                                    f"{value.tolist()}")
            if not np.all(np.isfinite(value)) or np.any(value < 0):
                raise SettingsError(f"friction {name}: expected finite values >= 0, got "
                                    f"{value.tolist()}")
            object.__setattr__(self, name, tuple(float(x) for x in value))
        if not self.stribeck_velocity > 0:
            raise SettingsError(f"friction stribeck_velocity: expected > 0, got "
                                f"{self.stribeck_velocity}")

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
    def from_robot(cls, robot: Robot) -> Friction:
        """The URDF's ``<dynamics damping= friction=>``: viscous and Coulomb, fs = fc."""
        fv = tuple(j.damping for j in robot.joints)
        fc = tuple(j.friction for j in robot.joints)
        return cls(fv, fc, fc, fc)

    @classmethod
    def cicese_arm(cls) -> Friction:
        """The CICESE arm's identified friction (design reference setup), joints 1 and 2."""
        return cls(viscous=(2.288, 0.175), coulomb=(7.17, 1.734), static_pos=(10.75, 1.49),
                   static_neg=(12.00, 1.45))

    @classmethod
    def for_robot(cls, robot: Robot) -> Friction:
        """The reference values for the paper's arm, the URDF's values for any other robot."""
        if robot.name == "cicese_arm2" and robot.nv == 2:
            return cls.cicese_arm()
        return cls.from_robot(robot)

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
