"""What a simulated robot is to the closed loop: the plant interface.

A plant owns its physics and its state. The simulator resets it to an initial state, then at
every control sample reads its state, and advances it over one sample period under the torque
the controller chose, held constant (zero-order hold). Implementations:

- :class:`sfc_pin.simulation.native_plant.PinocchioPlant`: Pinocchio's ABA, RK4, stick/slip
  friction with break-away and Stribeck parts;
- a MuJoCo plant (optional extra), an independent physics engine.

Configurations follow the package's conventions (those of :class:`sfc_pin.Robot`): ``q`` has
size ``nq`` (a continuous joint is (cos, sin)), velocities have size ``nv``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SimulationSettingsError
from sfc_pin.model.robot import Robot

__all__ = ["Plant"]


class Plant(ABC):
    """A simulated robot advanced one control sample at a time under a held torque.

    Attributes:
        robot: The plant's own model of the robot: its joints (in velocity order), effort
            limits and configuration conventions. Its inertial parameters may differ from the
            controller's model (a payload, a mass error).
    """

    #: Short name of the implementation, recorded in results ("native", "mujoco").
    name: str = "plant"

    def __init__(self, robot: Robot) -> None:
        self.robot = robot

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names, in velocity order."""
        return self.robot.joint_names

    @property
    def effort_limit(self) -> np.ndarray:
        """Actuator limits [N m] or [N]; inf where there is none."""
        return self.robot.effort_limit

    @property
    @abstractmethod
    def description(self) -> str:
        """One line saying what the plant models (engine, integrator, friction)."""

    @abstractmethod
    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """Start from configuration ``q`` (size nq) and velocity ``v`` [rad/s] (size nv)."""

    @abstractmethod
    def advance(self, tau: np.ndarray, dt: float) -> None:
        """Integrate over ``dt`` [s] under the torque ``tau`` [N m] (size nv), held constant."""

    def checked_state(self, q: npt.ArrayLike, v: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``q`` and ``v`` as new float arrays, refused unless of sizes nq and nv (for
        :meth:`reset`)."""
        qa = np.array(q, dtype=float)
        va = np.array(v, dtype=float)
        if qa.shape != (self.robot.nq,) or va.shape != (self.robot.nv,):
            raise SimulationSettingsError(
                f"initial state: expected q of {self.robot.nq} and v of {self.robot.nv} "
                f"values, got shapes {qa.shape} and {va.shape}", field="state",
                value=(qa.shape, va.shape))
        return qa, va

    @property
    @abstractmethod
    def q(self) -> np.ndarray:
        """Current configuration (size nq); may be the plant's own buffer: copy to keep it."""

    @property
    @abstractmethod
    def v(self) -> np.ndarray:
        """Current velocity [rad/s] (size nv); may be the plant's own buffer."""

    @property
    def speed(self) -> float:
        """Largest |v| [rad/s] or [m/s] of the current state; inf when it is not finite."""
        v = self.v
        return float(np.abs(v).max()) if np.all(np.isfinite(v)) and v.size else (
            0.0 if v.size == 0 else np.inf)

    def stats(self) -> Mapping[str, int]:
        """Counters of the work done since the last :meth:`reset` (implementation-defined)."""
        return {}
