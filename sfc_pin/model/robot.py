"""A fixed-base robot on Pinocchio: its joints and rigid-body terms (docs/models.md#robots)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import FrameNotFound, RobotError, SettingsError
from sfc_pin.model.frames import frame_id as _frame_id

__all__ = ["SINGULAR_INERTIA", "JointInfo", "JointKind", "Robot"]

#: Smallest eigenvalue of M(q) relative to its largest below which M counts as singular.
SINGULAR_INERTIA = 1e-12
JointKind = Literal["revolute", "prismatic", "continuous"]


@dataclass(frozen=True)
class JointInfo:
    """One actuated joint: ``name`` (as in the URDF), ``kind`` (:data:`JointKind`); first index
    ``idx_q`` in configurations, ``idx_v`` in velocities; ``effort_limit`` [N m] or [N],
    ``velocity_limit`` [rad/s] or [m/s] (None if the URDF has none); position limits ``lower``,
    ``upper`` [rad] or [m] (None for a continuous or unlimited joint); viscous ``damping``
    [N m s/rad] or [N s/m], Coulomb ``friction`` [N m] or [N]; break-away friction
    against + and - motion ``static_pos``, ``static_neg`` [N m] or [N] (None: Coulomb)."""

    name: str
    kind: JointKind
    idx_q: int
    idx_v: int
    effort_limit: float | None
    lower: float | None
    upper: float | None
    velocity_limit: float | None
    damping: float
    friction: float
    static_pos: float | None = None
    static_neg: float | None = None

    @property
    def unit(self) -> str:
        """Unit of the joint's position: ``"rad"`` or ``"m"``."""
        return "m" if self.kind == "prismatic" else "rad"

    @property
    def is_rotational(self) -> bool:
        """Whether the joint's position is an angle."""
        return self.kind != "prismatic"


@dataclass(frozen=True, eq=False)
class Robot:
    """A fixed-base robot, frozen, its model shared, not copied (docs/models.md#robots):
    ``name`` (URDF ``<robot name>`` or example-robot-data), ``source`` (its URDF path), the
    Pinocchio ``model`` (one degree of freedom per joint), ``visual_model`` and
    ``collision_model`` (or None), the actuated ``joints`` in velocity order, a ``reference``
    posture [rad] or [m] (an example robot's SRDF one) or None, and ``stribeck_velocity``
    [rad/s] or [m/s], over which dry friction falls to Coulomb."""

    name: str
    model: pin.Model
    visual_model: pin.GeometryModel | None
    collision_model: pin.GeometryModel | None
    joints: tuple[JointInfo, ...]
    source: str = ""
    reference: np.ndarray | None = field(default=None, repr=False)
    stribeck_velocity: float = 0.05
    data: pin.Data = field(init=False, repr=False)
    _continuous: np.ndarray = field(init=False, repr=False)
    _idx_q: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "joints", tuple(self.joints))
        if self.reference is not None:
            reference = np.array(self.reference, dtype=float)  # a copy: the caller's stays
            reference.setflags(write=False)
            set_(self, "reference", reference)
        set_(self, "data", self.model.createData())
        set_(self, "_continuous", np.array([j.kind == "continuous" for j in self.joints], bool))
        set_(self, "_idx_q", np.array([j.idx_q for j in self.joints], dtype=int))

    @property
    def nq(self) -> int:
        """Size of a configuration vector."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of actuated joints (size of velocity vectors)."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in velocity order."""
        return tuple(j.name for j in self.joints)

    @property
    def effort_limit(self) -> np.ndarray:
        """Actuator limits [N m] or [N]; inf where the URDF gives none."""
        return np.array([np.inf if j.effort_limit is None else j.effort_limit for j in self.joints])

    @cached_property
    def tip_frame(self) -> str:
        """The last frame of the longest chain (docs/models.md#robots); SettingsError if none."""
        model = self.model
        if model.njoints < 2:
            raise SettingsError(f"robot {self.name!r} has no moving joint to carry a payload",
                                field="payload_frame", value=None)
        deepest = max(range(1, model.njoints), key=lambda j: (len(model.supports[j]), -j))
        carried = [fid for fid, f in enumerate(model.frames) if f.parentJoint == deepest]
        best = max(carried, key=lambda fid: (
            round(float(np.linalg.norm(model.frames[fid].placement.translation)), 9),
            model.frames[fid].type == pin.FrameType.BODY, fid))
        return str(model.frames[best].name)

    def frame_names(self, *, moving: bool = False) -> tuple[str, ...]:
        """Frame names, once each, but ``universe``; ``moving``: those a moving joint carries."""
        frames = self.model.frames
        return tuple(dict.fromkeys(
            f.name for f in frames if (f.parentJoint > 0 if moving else f.name != "universe")))

    def frame_id(self, name: str, *, moving: bool = False, what: str = "frame",
                 field: str = "frame") -> int:
        """The index of frame ``name`` (:func:`sfc_pin.model.frames.frame_id`), with ``moving``
        one a moving joint carries; FrameNotFound naming ``what`` and ``field`` if none."""
        frames = self.frame_names(moving=moving)
        if not isinstance(name, str) or name not in frames:
            raise FrameNotFound(name, frames, robot=self.name, what=what, field=field)
        return _frame_id(self.model, name)

    def neutral(self) -> np.ndarray:
        """The neutral configuration (all joint positions zero)."""
        return np.asarray(pin.neutral(self.model)).copy()

    def configuration(self, positions: npt.ArrayLike) -> np.ndarray:
        """Configuration(s) ``q`` [..., nq] from joint positions [..., nv] in [rad] or [m]."""
        theta = np.asarray(positions, dtype=float)
        if theta.shape[-1] != self.nv:
            raise SettingsError(f"positions: expected {self.nv} joint positions, got shape "
                                f"{theta.shape}", field="positions", value=theta.shape)
        c, idx = self._continuous, self._idx_q
        q = np.zeros((*theta.shape[:-1], self.nq))
        q[..., idx[~c]] = theta[..., ~c]
        q[..., idx[c]] = np.cos(theta[..., c])
        q[..., idx[c] + 1] = np.sin(theta[..., c])
        return q

    def joint_positions(self, q: npt.ArrayLike) -> np.ndarray:
        """Joint positions [..., nv] in [rad] or [m] from configuration(s) ``q`` [..., nq]."""
        qa = np.asarray(q, dtype=float)
        c, idx = self._continuous, self._idx_q
        out = qa[..., idx]
        out[..., c] = np.arctan2(qa[..., idx[c] + 1], qa[..., idx[c]])
        return out

    def difference(self, q: npt.ArrayLike, q_d: npt.ArrayLike) -> np.ndarray:
        """Configuration error ``q_d - q`` [nv] in [rad] or [m], through ``pin.difference``."""
        return np.asarray(pin.difference(self.model, np.asarray(q, float), np.asarray(q_d, float)))

    def mass_matrix(self, q: npt.ArrayLike) -> np.ndarray:
        """Inertia matrix M(q) [kg m^2] (CRBA), symmetric (both triangles), shape (nv, nv)."""
        return np.array(pin.crba(self.model, self.data, np.asarray(q, float)))

    def coriolis_matrix(self, q: npt.ArrayLike, v: npt.ArrayLike) -> np.ndarray:
        """Coriolis matrix C(q, v) [kg m^2 / s], the factorisation with M' - 2C skew."""
        return np.array(pin.computeCoriolisMatrix(self.model, self.data,
                                                  np.asarray(q, float), np.asarray(v, float)))

    def gravity(self, q: npt.ArrayLike) -> np.ndarray:
        """Generalised gravity g(q) [N m] or [N]."""
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)))

    def inverse_dynamics(self, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike) -> np.ndarray:
        """Joint torques M(q) a + C(q, v) v + g(q) [N m] by RNEA (no friction)."""
        return np.array(pin.rnea(self.model, self.data, np.asarray(q, float),
                                 np.asarray(v, float), np.asarray(a, float)))

    def check_inertia(self, q: npt.ArrayLike | None = None) -> None:
        """Raise RobotError (``field="inertia"``, ``value`` the joints, named) when M(q) is
        singular at configuration ``q`` (default neutral): some joints move no mass."""
        m = self.mass_matrix(self.neutral() if q is None else np.asarray(q, dtype=float))
        if not np.all(np.isfinite(m)):
            raise RobotError(f"the inertia matrix of robot {self.name!r} is not finite: its "
                             "masses or inertias are beyond double precision",
                             field="inertia", value=[])
        w, vec = np.linalg.eigh(m)
        tiny = SINGULAR_INERTIA * max(w[-1], 1e-300)
        if w[0] > tiny:
            return
        weak = np.abs(vec[:, w <= tiny]).max(axis=1)
        names = [self.joint_names[i] for i in np.flatnonzero(weak > 0.1)]
        raise RobotError(
            f"the inertia matrix of robot {self.name!r} is singular (smallest eigenvalue "
            f"{w[0]:.3g} kg m^2): joints {', '.join(names)} move (almost) no mass; lock them "
            "(lock_joints / --lock)", field="inertia", value=names)
