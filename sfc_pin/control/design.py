"""A default sectorial fuzzy design for any robot, from its inertia and effort limits.

Per joint ``j``, with Table 1 and two breakpoints per input:

- near the origin the controller acts as a critically damped PD of natural frequency
  ``omega`` [rad/s]: ``y1 / p1(error) = omega^2`` and ``y1 / p1(rate) = 2 omega``, with
  ``y1 = 0.4 y2`` (the paper's ratios are 0.4 and 0.5);
- the outer breakpoints are ``p2 = 8 p1`` for the error and ``p2 = 4 p1`` for its rate;
- the output bound ``y2`` is chosen so that the commanded torque stays inside the limits.
  Phi is bounded by y2, so along the trajectory (taking ``q = q_d``, ``v = v_d``)
  ``|tau_i| <= sum_j |M_ij| (|a_d,j| + y2_j) + |C v + g|_i``: the largest common y2 that
  keeps this within ``margin`` of every limit is taken, then each joint's y2 is raised as
  far as the others allow. When even ``y2 = 0`` breaks the bound (the feed-forward alone
  needs more than the limit) the design says so and falls back to ``FALLBACK_OUTPUT``.
- a joint without an effort limit gets ``y2 = UNLIMITED_OUTPUT`` and the note says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sfc_pin.errors import DesignError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import (
    Trajectory,
    default_start,
    default_trajectory,
    position_range,
)

__all__ = ["DEFAULT_MARGIN", "DEFAULT_OMEGA", "DEFAULT_SCALES", "MIN_OUTPUT", "BankDesign",
           "DefaultMotion", "default_motion", "design_bank", "low_gravity_posture"]

#: Near-origin natural frequency of the default design [rad/s].
DEFAULT_OMEGA = 30.0
#: Share of each effort limit the a-priori torque bound may use.
DEFAULT_MARGIN = 0.9
#: y1 / y2 of the default design.
INNER_OUTPUT_RATIO = 0.4
#: p2 / p1 of the error and of the error rate.
ERROR_SPREAD, RATE_SPREAD = 8.0, 4.0
#: y2 of a joint whose URDF gives no effort limit [rad/s^2] or [m/s^2].
UNLIMITED_OUTPUT = 50.0
#: y2 when the bound cannot be met [rad/s^2] or [m/s^2].
FALLBACK_OUTPUT = 5.0
#: Trajectory samples used for the bound.
BOUND_SAMPLES = 400


def low_gravity_posture(robot: Robot, start: np.ndarray) -> np.ndarray:
    """Joint positions [rad] or [m] near ``start``, inside the limits, that minimise
    ``sum_i (g_i(q) / limit_i)^2`` (analytic gravity derivatives): a posture the actuators
    can hold when ``start`` asks more than a limit for gravity alone."""
    from scipy.optimize import least_squares

    limit = robot.effort_limit
    rows = np.isfinite(limit)
    if not rows.any():
        return start.copy()
    lo, hi = position_range(robot)
    data = robot.model.createData()
    tangent = robot.nq == robot.nv

    def residual(x: np.ndarray) -> np.ndarray:
        g = pin.computeGeneralizedGravity(robot.model, data, robot.configuration(x))
        return np.asarray(g)[rows] / limit[rows]

    def jacobian(x: np.ndarray) -> np.ndarray:
        dg = pin.computeGeneralizedGravityDerivatives(robot.model, data,
                                                      robot.configuration(x))
        return np.asarray(dg)[rows] / limit[rows, None]

    x0 = np.clip(start, lo, hi)
    sol = least_squares(residual, x0, jac=jacobian if tangent else "2-point",
                        bounds=(lo, hi), x_scale=1.0, max_nfev=200)
    return np.asarray(sol.x)


@dataclass(frozen=True)
class BankDesign:
    """The outcome of :func:`design_bank`.

    Attributes:
        bank: The fuzzy bank, in the robot's joint order.
        output_bound: y2 per joint [rad/s^2] or [m/s^2].
        predicted_peak: The a-priori bound of |tau_i| along the trajectory [N m] or [N].
        bound_met: Whether the bound stays inside ``margin`` of every limit.
        unmet_joints: Joints whose bound exceeds its limit.
        notes: What the design assumed, one sentence each.
    """

    bank: SectorialFuzzyBank
    output_bound: np.ndarray
    predicted_peak: np.ndarray
    bound_met: bool
    unmet_joints: tuple[str, ...]
    notes: tuple[str, ...]

    def __post_init__(self) -> None:
        n = self.bank.n
        for name in ("output_bound", "predicted_peak"):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != (n,):
                raise DesignError(f"{name}: expected {n} values, got shape {value.shape}",
                                    field=name, value=value.shape)
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        object.__setattr__(self, "unmet_joints", tuple(self.unmet_joints))
        object.__setattr__(self, "notes", tuple(self.notes))
        unknown = set(self.unmet_joints) - set(self.bank.names)
        if unknown:
            raise DesignError(f"unmet_joints: {sorted(unknown)} are not joints of the bank",
                                field="unmet_joints", value=self.unmet_joints)


def design_bank(robot: Robot, trajectory: Trajectory, duration: float, *,
                omega: float = DEFAULT_OMEGA, margin: float = DEFAULT_MARGIN) -> BankDesign:
    """Default partitions for ``robot`` tracking ``trajectory`` over ``duration`` [s]."""
    if not (np.isfinite(omega) and omega > 0):
        raise DesignError(f"omega: expected > 0 [rad/s], got {omega}", field="omega",
                            value=omega)
    if not 0 < margin <= 1:
        raise DesignError(f"margin: expected 0 < margin <= 1, got {margin}", field="margin",
                            value=margin)
    n = robot.nv
    t = np.linspace(0.0, duration, BOUND_SAMPLES)
    desired = trajectory(t)
    q = robot.configuration(desired.q)
    data = robot.model.createData()
    abs_m = np.empty((t.size, n, n))
    base = np.empty((t.size, n))
    for k in range(t.size):
        m = pin.crba(robot.model, data, q[k])
        h = pin.nonLinearEffects(robot.model, data, q[k], desired.v[k])
        abs_m[k] = np.abs(m)
        base[k] = abs_m[k] @ np.abs(desired.a[k]) + np.abs(h)
    limit = robot.effort_limit
    limited = np.isfinite(limit)
    notes: list[str] = []
    y2 = np.full(n, UNLIMITED_OUTPUT)
    free = [robot.joint_names[i] for i in np.flatnonzero(~limited)]
    if free:
        notes.append(f"no effort limit in the URDF for {', '.join(free)}: output bound "
                     f"y2 = {UNLIMITED_OUTPUT:g} per s^2 (documented default)")
    bound_met = True
    if limited.any():
        rows = np.flatnonzero(limited)
        # slack of each limited row i at each sample, with unlimited joints' y2 fixed
        slack = margin * limit[rows] - base[:, rows] - abs_m[:, rows][:, :, ~limited] @ y2[
            ~limited]
        a = abs_m[:, rows][:, :, limited]  # (T, rows, limited joints)
        if np.any(slack < 0):
            bound_met = False
            y2[limited] = FALLBACK_OUTPUT
        else:
            with np.errstate(divide="ignore"):
                common = float(np.min(slack / a.sum(axis=-1)))
            y2[limited] = common if np.isfinite(common) else UNLIMITED_OUTPUT
            for j in range(int(limited.sum())):
                used = slack - a @ y2[limited]
                with np.errstate(divide="ignore", invalid="ignore"):
                    room = np.where(a[:, :, j] > 0, used / a[:, :, j], np.inf)
                y2[np.flatnonzero(limited)[j]] += max(float(np.min(room)), 0.0)
    peak = np.max(base + np.einsum("tij,j->ti", abs_m, y2), axis=0)
    unmet = tuple(robot.joint_names[i] for i in np.flatnonzero(limited & (peak > limit)))
    if not bound_met:
        notes.append("the a-priori torque bound cannot be met: the feed-forward alone "
                     f"exceeds {margin:.0%} of the limit of "
                     f"{', '.join(unmet) or 'some joint'}; output bound y2 = "
                     f"{FALLBACK_OUTPUT:g} per s^2, the run reports the joints that saturate")
    y1 = INNER_OUTPUT_RATIO * y2
    p1_e = y1 / omega**2
    p1_r = y1 / (2.0 * omega)
    parts = [JointPartition(error=(float(p1_e[j]), float(ERROR_SPREAD * p1_e[j])),
                            error_rate=(float(p1_r[j]), float(RATE_SPREAD * p1_r[j])),
                            output=(float(y1[j]), float(y2[j])), name=robot.joint_names[j])
             for j in range(n)]
    return BankDesign(bank=SectorialFuzzyBank(parts), output_bound=y2, predicted_peak=peak,
                      bound_met=bound_met, unmet_joints=unmet, notes=tuple(notes))


#: Successive shrink factors tried for the default trajectory until the torque bound fits.
DEFAULT_SCALES = (1.0, 0.5, 0.25, 0.125, 0.0625)
#: Smallest output bound y2 a fitted default design may have [rad/s^2] or [m/s^2]: the
#: authority left beyond the nominal motion, against sampling and model errors.
MIN_OUTPUT = 10.0


@dataclass(frozen=True)
class DefaultMotion:
    """The default trajectory of a robot and the default design that fits it.

    Attributes:
        trajectory: The default step-plus-sinusoid trajectory.
        start: Its start, joint positions [rad] or [m] (read-only).
        design: The default fuzzy design for it.
        scale: The shrink factor of the trajectory (1 = full size).
        notes: What was assumed or changed, one sentence each.
    """

    trajectory: Trajectory
    start: np.ndarray
    design: BankDesign
    scale: float
    notes: tuple[str, ...]

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=float)
        if start.shape != (self.trajectory.nv,) or not np.all(np.isfinite(start)):
            raise DesignError(f"start: expected {self.trajectory.nv} finite positions, got "
                                f"{start.tolist()}", field="start", value=start.tolist())
        start.flags.writeable = False
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "notes", tuple(self.notes))


def default_motion(robot: Robot, duration: float) -> DefaultMotion:
    """The largest default trajectory (scale from DEFAULT_SCALES) over ``duration`` [s] whose
    default design meets the a-priori torque bound with y2 >= MIN_OUTPUT; when none does from
    the robot's default start, the same from a low-gravity posture; else the smallest one."""
    first = default_start(robot)
    for start in (first, None):
        if start is None:  # computed only when the robot's own start does not fit
            start = low_gravity_posture(robot, first)
        for scale in DEFAULT_SCALES:
            traj = default_trajectory(robot, start, scale=scale)
            design = design_bank(robot, traj, duration)
            if design.bound_met and design.output_bound.min() >= MIN_OUTPUT:
                break
        else:
            continue
        break
    notes = list(design.notes)
    if scale < 1.0:
        notes.insert(0, f"default trajectory scaled by {scale:g} to fit the torque limits")
    return DefaultMotion(trajectory=traj, start=traj(0.0).q[0], design=design, scale=scale,
                         notes=tuple(notes))
