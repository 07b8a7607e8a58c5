"""A robot's MuJoCo model: a body per joint, no geometry (docs/models.md#the-mujoco-model)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sfc_pin.errors import MissingDependencyError, RobotError, SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.values import number

try:
    import mujoco
except ImportError as exc:  # an optional extra
    raise MissingDependencyError("mujoco", "mujoco") from exc

__all__ = ["FRICTION_SOLIMP", "FRICTION_SOLREF", "INERTIA_FLOOR", "INTEGRATORS",
           "LIMIT_SOLIMP", "LIMIT_SOLREF", "MINIMUM_INERTIA", "InertiaChange",
           "InertiaFloorWarning", "describe_changes", "inertia_changes", "inertia_floor",
           "mujoco_model", "mujoco_spec", "principal_inertial"]

#: Impedance of the friction constraint, the stiffest: (dmin, dmax, width [rad], midpoint, power).
FRICTION_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)
#: Reference of the friction constraint: (time constant [s], damping ratio), two steps (refsafe).
FRICTION_SOLREF = (1e-9, 1.0)
#: Impedance of the joint-limit constraint (as :data:`FRICTION_SOLIMP`): the stiffest.
LIMIT_SOLIMP = FRICTION_SOLIMP
#: Reference of the joint-limit constraint: two steps, critically damped (no rebound).
LIMIT_SOLREF = FRICTION_SOLREF
#: Smallest mass and principal moment of a body relative to the largest (MuJoCo refuses zero).
INERTIA_FLOOR = 1e-15
#: Absolute lower bound of that floor [kg] and [kg m^2]: ten times MuJoCo's mjMINVAL.
MINIMUM_INERTIA = 1e-14
#: Robots (name, changes) whose changed MuJoCo model has been warned about in this process.
_WARNED: set[tuple[str, tuple[InertiaChange, ...]]] = set()
#: The integrators the plant offers, by name.
INTEGRATORS = {"rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "euler": mujoco.mjtIntegrator.mjINT_EULER}


class InertiaFloorWarning(UserWarning):
    """The MuJoCo model raised a body's mass or principal moments to the inertia floor."""


@dataclass(frozen=True)
class InertiaChange:
    """A body (named after its joint) whose ``quantity``, ``"mass"`` [kg] or ``"principal
    moments"`` [kg m^2], the MuJoCo model raised from ``given`` (the smallest) to ``used``."""

    body: str
    quantity: str
    given: float
    used: float


def inertia_floor(robot: Robot) -> tuple[float, float]:
    """The (mass [kg], principal moment [kg m^2]) floor of ``robot``'s MuJoCo bodies."""
    inertias = list(robot.model.inertias)[1:]
    return (max(INERTIA_FLOOR * max(i.mass for i in inertias), MINIMUM_INERTIA),
            max(INERTIA_FLOOR * max(float(np.linalg.eigvalsh(i.inertia).max())
                                    for i in inertias), MINIMUM_INERTIA))


def inertia_changes(robot: Robot) -> tuple[InertiaChange, ...]:
    """Each body, in joint order, whose mass or smallest principal moment is below the floor."""
    model = robot.model
    if model.njoints < 2:
        return ()
    mass, moment = inertia_floor(robot)
    changes: list[InertiaChange] = []
    for jid in range(1, model.njoints):
        inertia = model.inertias[jid]
        if float(inertia.mass) < mass:
            changes.append(InertiaChange(model.names[jid], "mass", float(inertia.mass), mass))
        smallest = float(np.linalg.eigvalsh(np.asarray(inertia.inertia, dtype=float)).min())
        if not smallest > moment:
            changes.append(InertiaChange(model.names[jid], "principal moments", smallest, moment))
    return tuple(changes)


def describe_changes(changes: tuple[InertiaChange, ...], most: int = 4) -> str:
    """The first ``most`` changes on one line (``body 'elbow' mass 0 -> 2.4e-14 kg; ...``)."""
    units = {"mass": "kg", "principal moments": "kg m^2"}
    text = "; ".join(f"body {c.body!r} {c.quantity} {c.given:.3g} -> {c.used:.3g} "
                     f"{units[c.quantity]}" for c in changes[:most])
    more = len(changes) - most
    return text + (f"; and {more} more on {len({c.body for c in changes[most:]})} bodies"
                   if more > 0 else "")


def principal_inertial(inertia: pin.Inertia, floor: tuple[float, float]
                       ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """What a compiled MuJoCo body holds of ``inertia``: mass [kg], centre of mass [m],
    principal axes (quaternion w, x, y, z) and moments [kg m^2], raised to ``floor``."""
    rot = np.asarray(inertia.inertia, dtype=float)
    moments, axes = np.linalg.eigh(0.5 * (rot + rot.T))
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quat = pin.Quaternion(axes)
    return (max(float(inertia.mass), floor[0]), np.asarray(inertia.lever, dtype=float).copy(),
            np.array([quat.w, quat.x, quat.y, quat.z]), np.maximum(moments, floor[1]))


def mujoco_spec(robot: Robot, friction: Friction | None = None, *, timestep: float = 1e-3,
                integrator: str = "rk4", limits: bool = True) -> mujoco.MjSpec:
    """The MuJoCo specification of ``robot`` (its ``model.inertias`` as they are) with ``friction``
    (viscous and Coulomb; or None), ``timestep`` [s] > 0, ``integrator`` of :data:`INTEGRATORS`,
    finite position limits as ``range`` if ``limits``; SettingsError for bad arguments."""
    if integrator not in INTEGRATORS:
        raise SettingsError(f"unknown integrator {integrator!r}; integrators are: "
                            f"{', '.join(INTEGRATORS)}", field="integrator", value=integrator)
    number("timestep", timestep, low=0, above=True, unit="[s]")
    if friction is not None and friction.n != robot.nv:
        raise SettingsError(f"friction has {friction.n} joints, the robot {robot.name!r} has "
                            f"{robot.nv}", field="friction", value=friction.n)
    model = robot.model
    spec = mujoco.MjSpec()
    spec.modelname = robot.name or "robot"
    spec.compiler.autolimits = False
    spec.compiler.degree = False  # joint ranges in radians, as Pinocchio's
    spec.option.timestep = float(timestep)
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.gravity = np.asarray(model.gravity.linear, dtype=float)
    spec.option.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT
                                    | mujoco.mjtDisableBit.mjDSBL_AUTORESET
                                    | mujoco.mjtDisableBit.mjDSBL_ISLAND)
    bodies = {0: spec.worldbody}
    floor = inertia_floor(robot)
    data = model.createData()  # each joint's axis: its column of its LOCAL Jacobian at neutral
    pin.computeJointJacobians(model, data, pin.neutral(model))
    for jid in range(1, model.njoints):
        name = model.names[jid]
        placement = model.jointPlacements[jid]
        quat = pin.Quaternion(placement.rotation)
        mass, lever, iquat, moments = principal_inertial(model.inertias[jid], floor)
        body = bodies[model.parents[jid]].add_body(
            name=name, pos=np.asarray(placement.translation, dtype=float),
            quat=[quat.w, quat.x, quat.y, quat.z], explicitinertial=True, mass=mass, ipos=lever)
        if moments.min() > floor[1]:  # none floored: the full inertia
            rot = np.asarray(model.inertias[jid].inertia, dtype=float)
            body.fullinertia = [rot[0, 0], rot[1, 1], rot[2, 2], rot[0, 1], rot[0, 2], rot[1, 2]]
        else:
            body.iquat = iquat
            body.inertia = moments
        bodies[jid] = body
        iv = model.joints[jid].idx_v
        # reshaped: Pinocchio gives a robot of one joint a flat Jacobian of 6
        jac = np.reshape(pin.getJointJacobian(model, data, jid, pin.LOCAL), (6, model.nv))
        s = np.array(jac[:, iv], dtype=float)
        rotates = bool(np.linalg.norm(s[3:]) > 0.0)
        axis = s[3:] if rotates else s[:3]
        kind = mujoco.mjtJoint.mjJNT_HINGE if rotates else mujoco.mjtJoint.mjJNT_SLIDE
        joint = body.add_joint(name=name, axis=axis / np.linalg.norm(axis), type=kind)
        lower, upper = robot.joints[iv].lower, robot.joints[iv].upper  # finite, lower < upper
        if limits and lower is not None and upper is not None:
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [lower, upper]
            joint.solref_limit = LIMIT_SOLREF
            joint.solimp_limit = LIMIT_SOLIMP
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.armature = float(model.armature[iv])
        if friction is not None:
            joint.damping = [friction.viscous[iv], 0.0, 0.0]  # linear, no polynomial terms
            joint.frictionloss = friction.coulomb[iv]
            joint.solref_friction = FRICTION_SOLREF
            joint.solimp_friction = FRICTION_SOLIMP
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_motor()
        limit = robot.effort_limit[iv]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        actuator.forcelimited = mujoco.mjtLimited(int(np.isfinite(limit)))  # false or true
        if np.isfinite(limit):
            actuator.forcerange = [-limit, limit]
    return spec


def mujoco_model(robot: Robot, friction: Friction | None = None, *, timestep: float = 1e-3,
                 integrator: str = "rk4", limits: bool = True, warn: bool = True) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``robot`` (arguments of :func:`mujoco_spec`), with ``warn``
    an :class:`InertiaFloorWarning` once per robot and process; RobotError if MuJoCo refuses."""
    spec = mujoco_spec(robot, friction, timestep=timestep, integrator=integrator, limits=limits)
    try:
        compiled = spec.compile()
    except ValueError as exc:
        raise RobotError(f"MuJoCo cannot compile robot {robot.name!r}: "
                        f"{str(exc).strip().splitlines()[0]}") from exc
    changes = inertia_changes(robot) if warn else ()
    if changes and (key := (robot.name, changes)) not in _WARNED:
        _WARNED.add(key)
        warnings.warn(f"MuJoCo simulates a changed robot {robot.name!r}: MuJoCo needs every "
                      "body to have a positive mass and principal moments, so the inertia "
                      f"floor raised {describe_changes(changes)}", InertiaFloorWarning,
                      stacklevel=2)
    return compiled
