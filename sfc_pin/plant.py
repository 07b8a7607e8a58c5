"""The simulated robot: rigid-body dynamics by ABA plus friction, one step at a time.

A step of length ``h`` [s] under a held torque integrates the smooth dynamics
``M(q) q'' + C q' + g = tau - fv q'`` with classical Runge-Kutta 4 (configurations advanced
with ``pin.integrate``, so continuous joints work), then applies the dry friction as an
impulse over the step: for each joint the friction is the value in
``[-fs_neg, fs_pos]`` that stops the joint if one exists (stick), otherwise the sliding
bound (slip), solved jointly for coupled joints by projected Gauss-Seidel on ``M^-1``
(a time-stepping scheme for set-valued friction, first order in ``h``: a joint sliding
under a constant torque settles 0.07 % below its exact speed at ``h`` = 1 ms). Without dry
friction the step is plain RK4.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from .friction import Friction
from .robot import Robot

PGS_ITERATIONS = 30
PGS_TOLERANCE = 1e-12  # [N m]


class Plant:
    """Forward dynamics of a robot with friction.

    Args:
        robot: The plant's own model (it may differ from the controller's).
        friction: Friction of its joints; None for none.
    """

    def __init__(self, robot: Robot, friction: Friction | None = None) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.friction = friction if friction is not None else Friction.none(robot.nv)
        if self.friction.n != robot.nv:
            from .errors import SettingsError

            raise SettingsError(f"friction has {self.friction.n} joints, the robot "
                                f"{robot.name!r} has {robot.nv}")
        self._fv = np.asarray(self.friction.viscous)
        self._dry = self.friction.has_dry
        self._euclidean = robot.nq == robot.nv

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations [rad/s^2] under torque ``tau`` and viscous friction (ABA)."""
        return pin.aba(self.model, self.data, q, v, tau - self._fv * v).copy()

    def _advance(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq if self._euclidean else pin.integrate(self.model, q, dq)

    def step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
             h: float) -> tuple[np.ndarray, np.ndarray]:
        """State (q, v) after ``h`` [s] under the held torque ``tau`` [N m]."""
        a1 = self.acceleration(q, v, tau)
        v2 = v + 0.5 * h * a1
        a2 = self.acceleration(self._advance(q, 0.5 * h * v), v2, tau)
        v3 = v + 0.5 * h * a2
        a3 = self.acceleration(self._advance(q, 0.5 * h * v2), v3, tau)
        v4 = v + h * a3
        a4 = self.acceleration(self._advance(q, h * v3), v4, tau)
        v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        dq = (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        if self._dry:
            dv, stuck = self._dry_friction_impulse(q, v, v_new, h)
            v_new = v_new + dv
            dq = dq + 0.5 * h * dv
            if stuck is not None:
                dq[stuck] = 0.5 * h * v[stuck]  # decelerates to rest within the step
        return self._advance(q, dq), v_new

    def _dry_friction_impulse(self, q: np.ndarray, v_start: np.ndarray, v_free: np.ndarray,
                              h: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Velocity change [rad/s] from dry friction over a step, and the mask of the joints
        that stick (None when all slide)."""
        pos, neg = self.friction.sliding_bound(v_start)
        f = np.where(v_free > 0, pos, np.where(v_free < 0, -neg, 0.0))
        minv = pin.computeMinverse(self.model, self.data, q)  # full, symmetric in Python
        dv = -h * (minv @ f)
        v_new = v_free + dv
        if np.all(v_new * v_free > 0):
            return dv, None  # every joint keeps sliding the same way
        g = h * minv
        for _ in range(PGS_ITERATIONS):
            change = 0.0
            for i in range(f.size):
                # velocity of joint i with every friction but its own
                w = v_free[i] - (g[i] @ f - g[i, i] * f[i])
                fi = min(max(w / g[i, i], -neg[i]), pos[i])
                change = max(change, abs(fi - f[i]))
                f[i] = fi
            if change < PGS_TOLERANCE:
                break
        dv = -(g @ f)
        stuck = (f > -neg) & (f < pos)
        dv[stuck] = -v_free[stuck]  # a sticking joint is exactly at rest
        return dv, stuck
