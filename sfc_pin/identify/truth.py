"""A seeded "real robot" to identify: a robot's URDF with its inertias and friction changed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.identify.regressor import layout_of, nominal_parameters
from sfc_pin.identify.urdf import urdf_with_parameters
from sfc_pin.model.robot import Robot
from sfc_pin.values import number

__all__ = ["TruthPerturbation", "truth_urdf"]


@dataclass(frozen=True)
class TruthPerturbation:
    """How far a truth is from its URDF."""

    mass: float = 0.3  # largest relative change of a body's mass
    com: float = 0.03  # largest displacement of a body's centre of mass [m]
    inertia: float = 0.3  # largest relative change of a principal moment of inertia
    coulomb: tuple[float, float] = (0.5, 3.0)  # range of the Coulomb friction added [N m]
    viscous: tuple[float, float] = (0.2, 2.0)  # range of the viscous friction added [N m s/rad]

    def __post_init__(self) -> None:
        for name in ("mass", "inertia"):
            if not 0 <= getattr(self, name) < 1:
                raise SettingsError(f"truth {name}: expected a share in [0, 1), got "
                                    f"{getattr(self, name)!r}", field=name)
        number("truth com", self.com, low=0, unit="[m]", field="com")
        for name in ("coulomb", "viscous"):
            lo, hi = getattr(self, name)
            if not 0 <= lo <= hi:
                raise SettingsError(f"truth {name}: expected 0 <= low <= high, got "
                                    f"{(lo, hi)!r}", field=name)


def truth_urdf(robot: Robot, seed: int = 0, change: TruthPerturbation | None = None
               ) -> tuple[str, np.ndarray]:
    """The URDF text of a truth drawn from ``robot`` with ``seed``, and its full parameters (zero
    offsets): bodies and friction [N m], [N m s/rad] changed as ``change`` says (by default
    TruthPerturbation())."""
    c = change if change is not None else TruthPerturbation()
    rng = np.random.default_rng(seed)
    layout = layout_of(robot)
    p = nominal_parameters(robot)
    for j in range(1, robot.model.njoints):
        inertia = robot.model.inertias[j]
        mass = inertia.mass * (1.0 + rng.uniform(-c.mass, c.mass))
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        lever = np.asarray(inertia.lever) + c.com * rng.uniform() * direction
        moments, axes = np.linalg.eigh(np.asarray(inertia.inertia))
        for _ in range(100):
            new = moments * (1.0 + rng.uniform(-c.inertia, c.inertia, 3))
            if all(new[i] <= new[(i + 1) % 3] + new[(i + 2) % 3] for i in range(3)):
                break
        else:
            new = moments  # no draw kept the triangle inequality: the moments unchanged
        about_com = axes @ np.diag(new) @ axes.T
        p[10 * (j - 1):10 * j] = pin.Inertia(mass, lever, about_com).toDynamicParameters()
    p[layout.coulomb] += rng.uniform(*c.coulomb, robot.nv)
    p[layout.viscous] += rng.uniform(*c.viscous, robot.nv)
    return urdf_with_parameters(robot, p), p
