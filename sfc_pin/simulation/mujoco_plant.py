"""The MuJoCo plant: each sample ``substeps`` MuJoCo steps (docs/simulation.md#the-mujoco-plant)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.model.friction import Friction
from sfc_pin.model.mujoco_model import inertia_floor, mujoco, mujoco_model, principal_inertial
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.plant import Plant, on_stop

__all__ = ["MujocoPlant"]

_BODY = ("body_mass", "body_ipos", "body_iquat", "body_inertia")  #: ``mjModel``'s inertia.


class MujocoPlant(Plant):
    """MuJoCo's plant: ``friction`` viscous as damping, Coulomb as frictionloss; ``substeps`` steps
    of ``dt / substeps`` [s] a sample by ``integrator`` (rk4, implicitfast, euler), soft stops."""

    name = "mujoco"

    def __init__(self, robot: Robot, friction: Friction | None = None, *, substeps: int = 1,
                 integrator: str = "rk4", limits: bool = True) -> None:
        super().__init__(robot, friction, substeps=substeps, limits=limits)
        self.integrator, self.friction = integrator, friction
        self.model = mujoco_model(robot, friction, integrator=integrator, limits=limits)
        self.data = mujoco.MjData(self.model)
        self._euclidean = robot.nq == robot.nv
        self._dt, self._steps = -1.0, 0
        self._qpos, self._qvel, self._ctrl = self.data.qpos, self.data.qvel, self.data.ctrl
        limited = np.flatnonzero(self.limited)
        self._stops = self._stop_bounds(limited) if limited.size else None
        self._floor: tuple[float, float] | None = None  # at the first inertia change
        self._built_bodies: dict[int, tuple[np.ndarray, ...]] = {}  # _BODY as built, for reset

    def set_link_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """:meth:`Plant.set_link_inertia`, above the inertia floor; :meth:`reset` undoes it."""
        self.check_link(joint, inertia)
        body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY,
                                 self.robot.model.names[joint])
        if self._floor is None:
            self._floor = inertia_floor(self.robot)
        self._built_bodies.setdefault(body, tuple(np.copy(getattr(self.model, name)[body])
                                                  for name in _BODY))
        self._set_body(body, *principal_inertial(inertia, self._floor))

    def _set_body(self, body: int, *values: float | np.ndarray) -> None:
        """Set ``body``'s :data:`_BODY` ([kg], [m], quaternion, [kg m^2]), then ``mj_setConst``."""
        for name, value in zip(_BODY, values, strict=True):
            getattr(self.model, name)[body] = value
        mujoco.mj_setConst(self.model, mujoco.MjData(self.model))

    @property
    def description(self) -> str:
        fr = self.friction
        dry = ("Coulomb friction as frictionloss (no break-away, no Stribeck)"
               if fr is not None and any(fr.coulomb) else "no dry friction")
        stops = (f", soft limits at the position limits of {len(self._stops)} joint(s)"
                 if self._stops is not None else ", no position limits")
        return (f"MuJoCo {mujoco.__version__}, {self.integrator} with {self.substeps} step(s) "
                f"per sample, viscous damping, {dry}{stops}")

    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """:meth:`Plant.reset`, every body as built; SettingsError as :meth:`checked_state`."""
        qa, va = self.checked_state(q, v)
        for body, built in self._built_bodies.items():
            self._set_body(body, *built)
        self._built_bodies.clear()
        mujoco.mj_resetData(self.model, self.data)
        self._qpos[:] = qa if self._euclidean else self.robot.joint_positions(qa)
        self._qvel[:] = va
        self._steps = 0
        self._limit_hits.fill(0)

    def advance(self, tau: np.ndarray, dt: float) -> None:
        """:meth:`Plant.advance`, counting the joints the sample ends at or beyond a limit."""
        if dt != self._dt:
            self.model.opt.timestep, self._dt = dt / self.substeps, dt
        np.copyto(self._ctrl, tau)
        mujoco.mj_step(self.model, self.data, self.substeps)
        self._steps += self.substeps
        stops = self._stops
        if stops is not None and on_stop(self._qpos, stops):
            qpos, hits = self._qpos, self._limit_hits
            for i, lo, hi in stops:
                if qpos[i] >= hi or qpos[i] <= lo:
                    hits[i] += 1

    @property
    def speed(self) -> float:
        """Largest |v| [rad/s] of the current state; inf when it is not finite."""
        v = self._qvel.tolist()  # plain floats: cheaper than NumPy for a few joints
        total = sum(v)
        if total != total or abs(total) == math.inf:  # a NaN or an infinite velocity
            return math.inf
        return max(map(abs, v), default=0.0)

    @property
    def q(self) -> np.ndarray:
        """Current configuration (size nq; MuJoCo's ``qpos`` buffer without continuous joints)."""
        return self._qpos if self._euclidean else self.robot.configuration(self._qpos)

    @property
    def v(self) -> np.ndarray:
        """Current velocity [rad/s] (MuJoCo's ``qvel`` buffer, valid until the next advance)."""
        return self._qvel

    @property
    def timestep(self) -> float:
        """MuJoCo's current step [s]."""
        return float(self.model.opt.timestep)

    def stats(self) -> dict[str, int]:
        """Since the last reset: MuJoCo ``steps`` and, with limits, ``limit_hits`` (summed)."""
        hits = {} if self._stops is None else {"limit_hits": int(self._limit_hits.sum())}
        return {"steps": self._steps, **hits}

