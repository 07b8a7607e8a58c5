"""The identification model ``tau = Y(q, v, a) p``: ten columns per moving body, then per joint
viscous, Coulomb and offset columns (docs/identify.md#the-steps-sfc_pinidentify)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot

__all__ = ["INERTIAL_NAMES", "ParameterLayout", "layout_of", "nominal_parameters", "regressor"]

#: The ten inertial parameters of a body, in ``pin.Inertia.toDynamicParameters`` order.
INERTIAL_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


@dataclass(frozen=True)
class ParameterLayout:
    """Where each parameter sits in the full parameter vector."""

    joints: tuple[str, ...]  # in velocity order (one moving body per joint)
    names: tuple[str, ...]  # <joint>.<name>: m, mcx ... Izz, viscous, coulomb, offset

    @property
    def nv(self) -> int:
        """Number of joints."""
        return len(self.joints)

    @property
    def n_inertial(self) -> int:
        """Number of inertial parameters (ten per body)."""
        return 10 * self.nv

    @property
    def viscous(self) -> slice:
        """The viscous coefficients [N m s/rad]."""
        return slice(self.n_inertial, self.n_inertial + self.nv)

    @property
    def coulomb(self) -> slice:
        """The Coulomb coefficients [N m]."""
        return slice(self.n_inertial + self.nv, self.n_inertial + 2 * self.nv)

    @property
    def offset(self) -> slice:
        """The torque offsets [N m]."""
        return slice(self.n_inertial + 2 * self.nv, self.n_inertial + 3 * self.nv)

    @property
    def size(self) -> int:
        """Length of the full parameter vector."""
        return self.n_inertial + 3 * self.nv


def layout_of(robot: Robot) -> ParameterLayout:
    """The parameter layout of ``robot`` (whose every joint moves one body)."""
    if robot.model.njoints - 1 != robot.nv:
        raise SettingsError(f"robot {robot.name!r}: expected one degree of freedom per joint",
                            field="robot", value=robot.name)
    joints = robot.joint_names
    names = [f"{j}.{p}" for j in joints for p in INERTIAL_NAMES]
    names += [f"{j}.{kind}" for kind in ("viscous", "coulomb", "offset") for j in joints]
    return ParameterLayout(joints=joints, names=tuple(names))


def nominal_parameters(robot: Robot, friction: Friction | None = None) -> np.ndarray:
    """The full parameters of ``robot`` as its URDF gives them: ten per moving body [kg], [kg m],
    [kg m^2], viscous, Coulomb ``friction`` (default the robot's) [N m s/rad], [N m], offsets 0."""
    fr = Friction.of(robot) if friction is None else friction
    bodies = [robot.model.inertias[j].toDynamicParameters() for j in range(1, robot.model.njoints)]
    return np.concatenate([np.concatenate(bodies), fr.viscous, fr.coulomb, np.zeros(robot.nv)])


def regressor(robot: Robot, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike,
              data: pin.Data | None = None, coulomb: npt.ArrayLike | None = None) -> np.ndarray:
    """The stacked regressor (T nv, size), row ``k nv + i`` joint ``i`` at sample ``k``, of joint
    positions ``q`` [rad] or [m], velocities ``v`` [rad/s] and accelerations ``a`` [rad/s^2],
    each (T, nv); ``coulomb`` (T, nv) replaces the Coulomb columns ``sign(v)`` when given."""
    qa, va, aa = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, a))
    nv = robot.nv
    if qa.shape[1:] != (nv,) or va.shape != qa.shape or aa.shape != qa.shape:
        raise SettingsError(f"q, v, a: expected shapes (T, {nv}) each, got {qa.shape}, "
                            f"{va.shape}, {aa.shape}", field="q")
    dat = robot.model.createData() if data is None else data
    config = robot.configuration(qa)
    samples = qa.shape[0]
    out = np.zeros((samples, nv, 13 * nv))
    for k in range(samples):
        out[k, :, :10 * nv] = pin.computeJointTorqueRegressor(robot.model, dat, config[k],
                                                              va[k], aa[k])
    eye = np.eye(nv)
    out[:, :, 10 * nv:11 * nv] = va[:, :, None] * eye
    dry = np.sign(va) if coulomb is None else np.asarray(coulomb, dtype=float).reshape(va.shape)
    out[:, :, 11 * nv:12 * nv] = dry[:, :, None] * eye
    out[:, :, 12 * nv:] = eye
    return out.reshape(samples * nv, 13 * nv)
