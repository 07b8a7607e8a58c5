"""Pinocchio against MuJoCo (``sfc-pin crosscheck``): M(q), the bias and the forward dynamics at
seeded random states in the joint limits. Tolerances: docs/simulation.md#the-cross-check."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from sfc_pin.errors import RobotError, SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.values import integer

__all__ = ["CONDITION_FACTOR", "MAX_CONDITION", "MAX_SAMPLES", "TOLERANCE", "CrosscheckReport",
           "crosscheck", "random_states"]

#: Largest relative error at which the engines agree; the constant of the forward-dynamics
#: allowance ``CONDITION_FACTOR cond(M) eps``; the largest cond(M) compared.
TOLERANCE, CONDITION_FACTOR, MAX_CONDITION = 1e-8, 1000.0, 1e10
EPS = float(np.finfo(float).eps)
#: Ranges without a URDF limit: +-angle [rad], travel [m], speed [rad/s] or [m/s], torque [N m].
FREE_ANGLE, FREE_TRAVEL, FREE_SPEED, FREE_EFFORT = np.pi, 1.0, 1.0, 10.0
MAX_SAMPLES = 1_000_000  #: Most random states a cross-check compares.


@dataclass(frozen=True)
class CrosscheckReport:
    """The engines' largest relative errors [1] on ``robot`` over ``samples`` random states."""

    robot: str
    samples: int
    seed: int
    mass_matrix: float  # of M(q)
    bias: float  # of C(q, v) v + g(q)
    forward_dynamics: float  # of the joint accelerations
    forward_dynamics_ok: bool  # each state's within max(tolerance, CONDITION_FACTOR cond(M) eps)
    condition: float  # the largest cond(M)
    tolerance: float = TOLERANCE
    model_changes: str = ""  # the bodies MuJoCo's model raised to the inertia floor, one line

    @property
    def forward_dynamics_tolerance(self) -> float:
        """The forward-dynamics tolerance at the worst-conditioned state."""
        return max(self.tolerance, CONDITION_FACTOR * self.condition * EPS)

    @property
    def ok(self) -> bool:
        """Whether every error is within its tolerance."""
        return max(self.mass_matrix, self.bias) <= self.tolerance and self.forward_dynamics_ok

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary."""
        return {"robot": self.robot, "samples": self.samples, "seed": self.seed,
                "mass_matrix": self.mass_matrix, "bias": self.bias,
                "forward_dynamics": self.forward_dynamics, "tolerance": self.tolerance,
                "forward_dynamics_tolerance": self.forward_dynamics_tolerance,
                "condition": self.condition, "mujoco_model_changes": self.model_changes,
                "ok": self.ok}

    def format(self) -> str:
        """A table of the errors against the tolerance, and the verdict."""
        fd_tol, tol = self.forward_dynamics_tolerance, self.tolerance
        lines = [f"Pinocchio vs MuJoCo on {self.robot!r}, {self.samples} random states "
                 f"(seed {self.seed})"]
        if self.model_changes:
            lines.append(f"the MuJoCo model differs from the robot (inertia floor): "
                         f"{self.model_changes}")
        lines.append(f"{'quantity':32s} {'max rel. error':>14s} {'tolerance':>10s}")
        for label, err, bound, ok in (
                ("mass matrix M(q)", self.mass_matrix, tol, self.mass_matrix <= tol),
                ("bias C(q, v) v + g(q)", self.bias, tol, self.bias <= tol),
                ("forward dynamics (ABA vs qacc)", self.forward_dynamics, fd_tol,
                 self.forward_dynamics_ok)):
            lines.append(f"{label:32s} {err:14.3e} {bound:10.1e}" + ("" if ok else "  DISAGREE"))
        if fd_tol > self.tolerance:
            lines.append(f"M(q) reaches cond {self.condition:.3g}: the forward-dynamics tolerance "
                         f"of such states is {CONDITION_FACTOR:g} cond(M) eps (up to {fd_tol:.1e})")
        lines.append("the engines agree" if self.ok else
                     "finding: the engines disagree beyond the tolerance")
        return "\n".join(lines)


def random_states(robot: Robot, samples: int,
                  seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` seeded random states uniform within the limits (else the FREE_* ranges): joint
    positions [rad] or [m], velocities [rad/s] and torques [N m], each (samples, nv)."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) \
            or not 1 <= samples <= MAX_SAMPLES:
        raise SettingsError(f"samples: expected an integer >= 1 and <= {MAX_SAMPLES:,}, got "
                            f"{samples!r}", field="samples", value=samples)
    n = int(samples)
    rng = np.random.default_rng(integer("seed", seed, low=0))
    joints = [(j, FREE_ANGLE if j.is_rotational else FREE_TRAVEL) for j in robot.joints]
    lo = [-free if j.lower is None else j.lower for j, free in joints]
    hi = [free if j.upper is None else j.upper for j, free in joints]
    vmax = [FREE_SPEED if j.velocity_limit is None else j.velocity_limit for j in robot.joints]
    effort = np.where(np.isfinite(robot.effort_limit), robot.effort_limit, FREE_EFFORT)
    positions = rng.uniform(lo, hi, (n, robot.nv))
    v = rng.uniform(-1.0, 1.0, (n, robot.nv)) * np.array(vmax)
    tau = rng.uniform(-1.0, 1.0, (n, robot.nv)) * effort
    return positions, v, tau


def _relative(x: np.ndarray, ref: np.ndarray) -> float:
    scale = float(np.abs(ref).max(initial=0.0))
    err = float(np.abs(x - ref).max(initial=0.0))
    return err / scale if scale > 0 else err


def crosscheck(robot: Robot, samples: int = 100, seed: int = 0,
               tolerance: float = TOLERANCE) -> CrosscheckReport:
    """Compare the engines on ``robot`` at ``samples`` random states; SettingsError for bad
    ``samples`` or ``seed``, MissingDependencyError without MuJoCo, RobotError where MuJoCo cannot
    compile it, M(q) is singular or cond(M) > MAX_CONDITION (``field="inertia"``, weak joints)."""
    from sfc_pin.model.mujoco_model import describe_changes, inertia_changes, mujoco, mujoco_model
    positions, velocities, torques = random_states(robot, samples, seed)
    robot.check_inertia()
    mj = mujoco_model(robot, None, warn=False)  # the changes are in the report
    data, model, pdata = mujoco.MjData(mj), robot.model, robot.model.createData()
    m_mj, worst, worst_m = np.zeros((robot.nv, robot.nv)), np.zeros(2), None
    fd_worst, condition, fd_ok = 0.0, 0.0, True
    for theta, v, tau in zip(positions, velocities, torques, strict=True):
        q = robot.configuration(theta)
        data.qpos[:], data.qvel[:], data.ctrl[:] = theta, v, tau
        mujoco.mj_forward(mj, data)
        mujoco.mj_fullM(mj, data, m_mj)
        m_pin = np.array(pin.crba(model, pdata, q))
        bias = np.array(pin.rnea(model, pdata, q, v, np.zeros(robot.nv)))
        worst = np.maximum(worst, (_relative(m_mj, m_pin), _relative(data.qfrc_bias, bias)))
        fd = _relative(data.qacc_smooth, np.array(pin.aba(model, pdata, q, v, tau)))
        cond = float(np.linalg.cond(m_pin))
        if not cond <= condition:  # a NaN or infinite cond counts as the worst
            worst_m = m_pin
        fd_ok = fd_ok and fd <= max(tolerance, CONDITION_FACTOR * cond * EPS)
        fd_worst, condition = max(fd_worst, fd), max(condition, cond)
    if not condition <= MAX_CONDITION:
        joints = _weak_joints(robot, worst_m)
        which = (f"; joints {', '.join(joints)} move almost no mass there: lock them (--lock)"
                 if joints else "")
        raise RobotError(
            f"robot {robot.name!r} is too ill-conditioned to compare the engines: cond(M) "
            f"reaches {condition:.3g} at a state inside its limits, above {MAX_CONDITION:.0e}, "
            f"where two correct engines' accelerations may differ by up to cond(M) eps{which}",
            field="inertia", value=joints)
    return CrosscheckReport(robot=robot.name, samples=int(samples), seed=int(seed),
                            mass_matrix=float(worst[0]), bias=float(worst[1]),
                            forward_dynamics=fd_worst, forward_dynamics_ok=bool(fd_ok),
                            condition=condition, tolerance=tolerance,
                            model_changes=describe_changes(inertia_changes(robot)))


def _weak_joints(robot: Robot, m: np.ndarray | None) -> list[str]:
    """The joints along M's eigenvectors of smallest eigenvalues (moving almost no mass)."""
    if m is None or not np.all(np.isfinite(m)):
        return []
    w, vec = np.linalg.eigh(m)
    small = w <= max(w[-1], 1e-300) / MAX_CONDITION
    if not small.any():
        small = w <= w[0]
    weak = np.abs(vec[:, small]).max(axis=1)
    return [robot.joint_names[i] for i in np.flatnonzero(weak > 0.1)]

