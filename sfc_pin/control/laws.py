"""Motion-tracking control laws with full rigid-body compensation.

Both laws have the form ``tau = M(q) [a_d + u(e, e')] + C(q, v) v + g(q)`` with
``e = q_d - q`` (through ``pin.difference``) and ``e' = v_d - v``, which is one RNEA call at
the acceleration ``a_d + u``:

- :class:`SFCTrackingController`, the paper's eq. (2), ``u = Phi(e, e')`` from a bank of
  sectorial fuzzy controllers;
- :class:`ComputedTorqueController`, the fixed-gain baseline, ``u = Kp e + Kv e'``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from functools import partial

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.kernels import native
from sfc_pin.model.robot import Robot

__all__ = [
    "ComputedTorqueController", "SFCTrackingController", "TrackingController"
]


class TrackingController(ABC):
    """Feedback linearising tracking law; subclasses give the outer-loop term ``u(e, e')``.

    The controller keeps its own Pinocchio data, so it never disturbs another user of the
    same model (a simulated plant, a viewer).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()

    @abstractmethod
    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Outer-loop acceleration u(e, e') [rad/s^2] from errors [rad] and [rad/s]."""

    def acceleration(self, q: npt.ArrayLike, v: npt.ArrayLike, q_d: npt.ArrayLike,
                     v_d: npt.ArrayLike, a_d: npt.ArrayLike) -> np.ndarray:
        """Commanded acceleration ``a_d + u(e, e')`` [rad/s^2] (size nv)."""
        e = pin.difference(self.model, np.asarray(q, dtype=float), np.asarray(q_d, dtype=float))
        return np.asarray(a_d, dtype=float) + self.feedback(e, np.subtract(v_d, v))

    #: ``a_d + u(e, v_d - v)`` by a compiled kernel, called as ``f(e, v, v_d, a_d)``; set by
    #: subclasses whose law has one (None: the NumPy path).
    _kernel: Callable[..., np.ndarray] | None = None

    def torque(self, q: npt.ArrayLike, v: npt.ArrayLike, q_d: npt.ArrayLike,
               v_d: npt.ArrayLike, a_d: npt.ArrayLike) -> np.ndarray:
        """Joint torques [N m] (or [N]) of the law, size nv.

        Args:
            q: Measured configuration (size nq).
            v: Measured velocity [rad/s] (size nv).
            q_d: Desired configuration (size nq).
            v_d: Desired velocity [rad/s] (size nv).
            a_d: Desired acceleration [rad/s^2] (size nv).
        """
        kernel = self._kernel
        if kernel is not None:
            try:  # float64 C-contiguous arrays of the right size; otherwise the NumPy path
                a = kernel(pin.difference(self.model, q, q_d), v, v_d, a_d)
                return pin.rnea(self.model, self.data, q, v, a)  # a new array
            except (TypeError, ValueError):
                pass
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        a = self.acceleration(q, v, q_d, v_d, a_d)
        return pin.rnea(self.model, self.data, q, v, a)


class SFCTrackingController(TrackingController):
    """The sectorial fuzzy tracking controller, eq. (2) of Santibanez, Kelly & Llama.

    Args:
        robot: The robot model the law compensates.
        bank: One sectorial fuzzy controller per joint, in the robot's joint order.
    """

    def __init__(self, robot: Robot, bank: SectorialFuzzyBank) -> None:
        if bank.n != robot.nv:
            raise SettingsError(f"the fuzzy bank has {bank.n} joints, the robot {robot.name!r} "
                                f"has {robot.nv}: {', '.join(robot.joint_names)}")
        super().__init__(robot)
        self.bank = bank
        if native is not None:
            self._kernel = partial(native.sfc_accel, bank.packed, np.empty(robot.nv))

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Phi(e, e') of eq. (3) [rad/s^2]."""
        return self.bank(e, de)



class ComputedTorqueController(TrackingController):
    """Computed torque with fixed gains, ``u = Kp e + Kv e'``.

    Args:
        robot: The robot model the law compensates.
        kp: Position gains [1/s^2], a scalar or one per joint, positive.
        kv: Velocity gains [1/s], a scalar or one per joint, positive.
    """

    def __init__(self, robot: Robot, kp: npt.ArrayLike, kv: npt.ArrayLike) -> None:
        super().__init__(robot)
        self.kp = _gains("kp", kp, robot)
        self.kv = _gains("kv", kv, robot)
        if native is not None:
            self._kernel = partial(native.pd_accel, self.kp, self.kv, np.empty(robot.nv))

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """Kp e + Kv e' [rad/s^2]."""
        return self.kp * e + self.kv * de



def _gains(name: str, value: npt.ArrayLike, robot: Robot) -> np.ndarray:
    """Validated gain vector of size nv, read-only."""
    g = np.broadcast_to(np.asarray(value, dtype=float), (robot.nv,)).copy() \
        if np.ndim(value) == 0 else np.array(value, dtype=float)
    if g.shape != (robot.nv,):
        raise SettingsError(f"{name}: expected a scalar or {robot.nv} values, got shape "
                            f"{g.shape}")
    if not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise SettingsError(f"{name}: expected positive finite gains, got {g.tolist()}")
    g.flags.writeable = False
    return g
