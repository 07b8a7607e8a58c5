"""A default sectorial fuzzy design for any robot from its inertia, effort and velocity
limits and the control period (docs/control.md#bank-design)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from sfc_pin.blas_threads import one_blas_thread
from sfc_pin.control.allocation import (
    FALLBACK_OUTPUT,
    UNLIMITED_OUTPUT,
    allocate_output_bounds,
    freeze_vectors,
    payload_torque,
)
from sfc_pin.control.noise import SensorNoise
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.fuzzy.rules import JointPartition
from sfc_pin.model.friction import Friction
from sfc_pin.model.mismatch import tip_frame
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import Trajectory, default_start, default_trajectory, position_range
from sfc_pin.values import number

__all__ = ["DEFAULT_MARGIN", "DEFAULT_OMEGA", "DEFAULT_SCALES", "MIN_OUTPUT", "BankDesign",
           "DefaultMotion", "carried_payload", "default_motion", "design_bank",
           "low_gravity_posture", "motion_payload"]

#: Natural frequency [rad/s] of the default fixed-gain computed-torque law (``ctc``).
DEFAULT_OMEGA = 30.0
#: omega dt of the design's near-origin gains (60 rad/s at 1 ms).
OMEGA_DT = 0.06
#: Largest and smallest near-origin natural frequency of the design [rad/s].
MAX_OMEGA, MIN_OMEGA = 60.0, 10.0
#: Largest omega dt of a light joint's stiffened gains (150 rad/s at 1 ms, spectral radius 0.89).
STIFF_OMEGA_DT = 0.15
#: The near-origin frequency's cap as a share of the velocity estimate's bandwidth [1]: a
#: quarter, the estimate four times faster than the loop (docs/control.md#bank-design).
ESTIMATOR_SHARE = 0.25
#: The same for a light joint stiffened against unknown loads [1], when its inner cell ends
#: within RING_COUNTS quantisation steps: beyond it the joint rings (docs/control.md#bank-design).
STIFF_ESTIMATOR_SHARE, RING_COUNTS = 0.5, 32.0
#: The error [rad] at which near-origin feedback reaches the margin's share of the limit.
STIFF_ERROR = np.radians(0.5)
#: ... or this many quantisation steps of the sensor, when more (docs/control.md#bank-design).
STIFF_COUNTS = 8.0
#: Smallest near-origin damping ratio of the design (1: critically damped).
MIN_DAMPING = 0.5
#: Closing speed [rad/s] or [m/s] kept by lowering the damping ratio, then omega.
MIN_CLOSING = 0.4
#: Share of each effort limit the a-priori torque bound may use.
DEFAULT_MARGIN = 0.9
#: Largest y1 / y2 of the design.
INNER_OUTPUT_MAX = 0.8
#: Share of the velocity limit a large error closes at; the speed [rad/s] or [m/s] without one.
CLOSING_SHARE, CLOSING_SPEED = 0.5, 1.0
#: How many times the payload's acceleration error the outer bound must be.
PAYLOAD_DEMAND_FACTOR = 1.5
#: p2 / p1 of the error and of the error rate.
ERROR_SPREAD, RATE_SPREAD = 8.0, 4.0
#: Trajectory samples used for the bound.
BOUND_SAMPLES = 400
#: Standard deviations of torque noise that must fit in the margin (tuned, docs/method.md).
NOISE_SIGMAS = 2.0
#: How the allocation's note on an unmet demand begins.
_UNMET_NOTE = "the demanded output bound is not met"


@one_blas_thread()
def low_gravity_posture(robot: Robot, start: np.ndarray) -> np.ndarray:
    """Positions [rad] or [m] near ``start`` minimising ``sum_i (g_i(q) / limit_i)^2``."""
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
        dg = pin.computeGeneralizedGravityDerivatives(robot.model, data, robot.configuration(x))
        return np.asarray(dg)[rows] / limit[rows, None]

    x0 = np.clip(start, lo, hi)
    sol = least_squares(residual, x0, jac=jacobian if tangent else "2-point",
                        bounds=(lo, hi), x_scale=1.0, max_nfev=200)
    return np.asarray(sol.x)


@dataclass(frozen=True)
class BankDesign:
    """The outcome of :func:`design_bank`: the ``bank``, per joint ``output_bound`` y2 [rad/s^2]
    or [m/s^2], the a-priori bound ``predicted_peak`` of |tau_i| [N m] or [N], near-origin
    ``omega`` [rad/s] and ``damping`` ratio, ``closing_speed`` [rad/s] or [m/s]; ``bound_met``,
    ``unmet_joints``, the ``payload`` [kg] the bounds reject and ``notes``."""

    bank: SectorialFuzzyBank
    output_bound: np.ndarray
    predicted_peak: np.ndarray
    bound_met: bool
    unmet_joints: tuple[str, ...]
    notes: tuple[str, ...]
    omega: np.ndarray | None = None
    closing_speed: np.ndarray | None = None
    damping: np.ndarray | None = None
    payload: float = 0.0

    def __post_init__(self) -> None:
        n = self.bank.n
        for name in ("omega", "closing_speed", "damping"):
            if getattr(self, name) is None:
                object.__setattr__(self, name, np.full(n, np.nan))
        freeze_vectors(self, ("output_bound", "predicted_peak", "omega", "closing_speed",
                              "damping"), n)
        object.__setattr__(self, "unmet_joints", tuple(self.unmet_joints))
        object.__setattr__(self, "notes", tuple(self.notes))
        unknown = set(self.unmet_joints) - set(self.bank.names)
        if unknown:
            raise SettingsError(f"unmet_joints: {sorted(unknown)} are not joints of the bank",
                                field="unmet_joints", value=self.unmet_joints)


def noise_torque(abs_m: np.ndarray, noise: SensorNoise | None, omega: float) -> np.ndarray:
    """Per joint, NOISE_SIGMAS standard deviations of the torque noise [N m] or [N] that gains
    of ``omega`` [rad/s] pass from ``noise`` (0 for none); ``abs_m`` ``|M|`` [kg m^2]."""
    n = abs_m.shape[1]
    if noise is None:
        return np.zeros(n)
    sigma = float(np.hypot(omega**2 * noise.position_std, 2.0 * omega * noise.velocity_std))
    return NOISE_SIGMAS * sigma * np.max(np.diagonal(abs_m, axis1=1, axis2=2), axis=0)


def estimator_omega(noise: SensorNoise | None, share: float | None = None) -> float:
    """The near-origin frequency's cap [rad/s] under ``noise``: ``share`` (None:
    ESTIMATOR_SHARE) of its ``velocity_std / position_std`` [rad/s], the estimate's
    bandwidth; inf for exact sensing."""
    if noise is None or not noise.position_std > 0:
        return math.inf
    return (ESTIMATOR_SHARE if share is None else share) * noise.velocity_std \
        / noise.position_std


def _inner_cell(w: np.ndarray, y2: np.ndarray, held: np.ndarray,
                closing: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per joint the inner cell's (omega [rad/s], damping, closing speed [rad/s] or [m/s], y1
    [rad/s^2]) from omega at most ``w``, the output bounds ``y2`` and the payload's demand
    ``held`` [rad/s^2]: y1 = 2 zeta omega p1(rate) <= 0.8 y2, the closing speed gives way,
    then zeta, then omega; the demand raises y1 (within 0.8 y2), the closing speed with it."""
    room = INNER_OUTPUT_MAX * y2 / 2.0  # zeta omega p1(rate) at y1 = 0.8 y2
    zeta = np.clip(room / (w * MIN_CLOSING), MIN_DAMPING, 1.0)
    omega = np.minimum(np.where(room / (zeta * w) < MIN_CLOSING,
                                np.maximum(room / (zeta * MIN_CLOSING), MIN_OMEGA), w), w)
    closing = np.minimum(closing, room / (zeta * omega))
    y1 = np.maximum(2.0 * zeta * omega * closing, np.minimum(held, INNER_OUTPUT_MAX * y2))
    return omega, zeta, y1 / (2.0 * zeta * omega), y1


def stiff_omega(abs_m: np.ndarray, limit: np.ndarray, margin: float, dt: float,
                noise: SensorNoise | None, omega: float) -> np.ndarray:
    """Per joint, the near-origin natural frequency [rad/s], at least ``omega`` [rad/s], that
    stiffens a light joint (docs/control.md#bank-design); ``dt`` [s], ``abs_m`` [kg m^2]."""
    light = np.diagonal(abs_m, axis1=1, axis2=2).min(axis=0)
    limited = np.isfinite(limit)
    rows = limited & (light > 0)
    budget = (1.0 - margin) * np.where(limited, limit, 0.0)
    error = STIFF_ERROR if noise is None else max(STIFF_ERROR, STIFF_COUNTS * noise.resolution)
    need = np.sqrt(budget / (error * np.where(rows, light, 1.0)))
    top = np.full(limit.shape, max(STIFF_OMEGA_DT / dt, omega))
    if noise is not None:  # joint j's noise reaches every limited joint i through |M_ij|
        with np.errstate(divide="ignore"):
            room = np.min(budget[limited, None] / abs_m.max(axis=0)[limited], axis=0)
        sigma_q, sigma_v = NOISE_SIGMAS * noise.position_std, NOISE_SIGMAS * noise.velocity_std
        # the largest w with hypot(w^2 sigma_q, 2 w sigma_v) <= room: a quadratic in w^2
        b = (2.0 * sigma_v) ** 2
        w2 = (-b + np.sqrt(b * b + 4.0 * sigma_q**2 * room**2)) / (2.0 * sigma_q**2) \
            if sigma_q > 0 else room**2 / max(b, 1e-300)
        top = np.minimum(top, np.sqrt(w2))
    return np.where(rows, np.maximum(omega, np.minimum(need, top)), omega)


def _sampled_pd_radius(kp: float, kv: float, dt: float) -> float:
    """Spectral radius of the PD ``kp`` [1/s^2], ``kv`` [1/s] sampled every ``dt`` [s]."""
    a = np.array([[1.0 - 0.5 * kp * dt**2, dt - 0.5 * kv * dt**2],
                  [-kp * dt, 1.0 - kv * dt]])
    return float(np.max(np.abs(np.linalg.eigvals(a))))


def carried_payload(robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, frame: str,
                    margin: float = DEFAULT_MARGIN, per_kg: np.ndarray | None = None) -> float:
    """The heaviest point mass [kg] at ``frame`` the motion ``(q, v, a)`` ([rad], [rad/s],
    [rad/s^2], T rows) carries with every limited torque inside ``margin`` of its limit; 0 when
    the motion alone passes one, inf when no joint has one. ``per_kg`` [N m/kg]: precomputed
    :func:`payload_torque` of 1 kg."""
    limit = robot.effort_limit
    rows = np.isfinite(limit)
    if not rows.any():
        return float("inf")
    data = robot.model.createData()
    nominal = np.array([pin.rnea(robot.model, data, qk, vk, ak)
                        for qk, vk, ak in zip(q, v, a, strict=True)])[:, rows]
    per_kg = (payload_torque(robot, q, v, a, frame, 1.0) if per_kg is None else per_kg)[:, rows]
    cap = margin * limit[rows]
    if np.any(np.abs(nominal) > cap):
        return 0.0
    with np.errstate(divide="ignore"):
        room = np.where(per_kg > 0, (cap - nominal) / per_kg,
                        np.where(per_kg < 0, (cap + nominal) / -per_kg, np.inf))
    return float(np.min(room))


def motion_payload(robot: Robot, trajectory: Trajectory, duration: float,
                   frame: str | None = None, margin: float = DEFAULT_MARGIN) -> float:
    """:func:`carried_payload` [kg] of ``trajectory`` over ``duration`` [s]; inf if not finite."""
    desired = trajectory(np.linspace(0.0, duration, BOUND_SAMPLES))
    heaviest = carried_payload(robot, robot.configuration(desired.q), desired.v, desired.a,
                               tip_frame(robot) if frame is None else frame, margin)
    return heaviest if 0.0 < heaviest < np.inf else float("inf")


@one_blas_thread()
def design_bank(robot: Robot, trajectory: Trajectory, duration: float, *,
                dt: float = 1e-3, omega: float | None = None, margin: float = DEFAULT_MARGIN,
                payload: float | None = None, payload_frame: str | None = None,
                closing_share: float = CLOSING_SHARE, closing_speed: float = CLOSING_SPEED,
                friction: Friction | None = None, noise: SensorNoise | None = None,
                stiffen: bool = True) -> BankDesign:
    """Default partitions for ``robot`` tracking ``trajectory`` over ``duration`` [s] at the
    control period ``dt`` [s] (docs/control.md#bank-design): near-origin ``omega`` [rad/s]
    (None: ``OMEGA_DT / dt``, at most ``MAX_OMEGA`` and :func:`estimator_omega`); the share
    ``margin`` of each limit; the unknown ``payload`` [kg] at ``payload_frame`` (None: the tip)
    to reject (None: :func:`carried_payload`); ``closing_share`` of the velocity limit
    (``closing_speed`` [rad/s] or [m/s] without one); the ``friction`` to note; the sensor's
    ``noise``; ``stiffen`` for :func:`stiff_omega` (off with an explicit ``omega``)."""
    if omega is not None:
        number("omega", omega, low=0, above=True, unit="[rad/s]")
    number("dt", dt, low=0, above=True, unit="[s]")
    if isinstance(margin, bool) or not 0 < margin <= 1:
        raise SettingsError(f"margin: expected 0 < margin <= 1, got {margin}", field="margin",
                            value=margin)
    if payload is not None:
        number("payload", payload, low=0, unit="[kg]")
    number("closing_share", closing_share, low=0, above=True, high=1)
    number("closing_speed", closing_speed, low=0, above=True, unit="[rad/s] or [m/s]")
    n = robot.nv
    cap = estimator_omega(noise)
    w_top = min(MAX_OMEGA, OMEGA_DT / dt, cap) if omega is None else float(omega)
    t = np.linspace(0.0, duration, BOUND_SAMPLES)
    desired = trajectory(t)
    q = robot.configuration(desired.q)
    data = robot.model.createData()
    abs_m = np.empty((t.size, n, n))
    base = np.empty((t.size, n))
    demand = np.zeros(n)
    disturbance = None
    carried, heaviest = payload is None, 0.0
    if payload is None or payload > 0:
        frame = payload_frame if payload_frame is not None else tip_frame(robot)
        unit = payload_torque(robot, q, desired.v, desired.a, frame, 1.0)  # [N m/kg]
        heaviest = carried_payload(robot, q, desired.v, desired.a, frame, margin, unit)
        if payload is None:
            payload = heaviest if np.isfinite(heaviest) else 0.0
    if payload > 0:
        disturbance = payload * unit  # the torque is linear in the mass
    holding = np.zeros(n)  # the largest |torque| of the motion carrying the payload
    for k in range(t.size):
        m = pin.crba(robot.model, data, q[k])
        m = np.triu(m) + np.triu(m, 1).T
        h = pin.nonLinearEffects(robot.model, data, q[k], desired.v[k])
        abs_m[k] = np.abs(m)
        base[k] = abs_m[k] @ np.abs(desired.a[k]) + np.abs(h)
        if disturbance is not None:  # the acceleration error the payload causes
            demand = np.maximum(demand, np.abs(np.linalg.solve(m, disturbance[k])))
            holding = np.maximum(holding, np.abs(m @ desired.a[k] + h + disturbance[k]))
    limit = robot.effort_limit
    # the demand is on y1, what Table 1 gives a large error at zero rate (y2 >= y1 / 0.8)
    held = PAYLOAD_DEMAND_FACTOR * demand
    alloc = allocate_output_bounds(abs_m, base, limit, margin=margin, floor=MIN_OUTPUT,
                                   demand=held / INNER_OUTPUT_MAX if payload > 0
                                   else None, unlimited=UNLIMITED_OUTPUT,
                                   fallback=FALLBACK_OUTPUT, names=robot.joint_names)
    names = robot.joint_names
    notes = list(alloc.notes)
    y2 = np.array(alloc.output_bound, dtype=float)
    unmet = tuple(names[i] for i in alloc.unmet_joints)
    if not alloc.feasible:
        notes.append("the a-priori torque bound cannot be met: the feed-forward alone "
                     f"exceeds {margin:.0%} of the limit of {', '.join(unmet) or 'some joint'}; "
                     f"output bound y2 = {FALLBACK_OUTPUT:g} per s^2, the run reports the "
                     "joints that saturate")
    if payload > 0 and not alloc.demand_met:  # as far as docs/control.md#bank-design says
        short = [i for i in alloc.unmet_joints if np.isfinite(limit[i])]
        rows = np.isfinite(limit)
        fits = bool(np.all(holding[rows] <= margin * limit[rows] * (1.0 + 1e-9)))
        own = np.where(np.isfinite(alloc.headroom), alloc.headroom, 0.0)  # nan: none
        headroom_only = np.minimum(held / INNER_OUTPUT_MAX, own)
        beyond = held / INNER_OUTPUT_MAX if fits else np.maximum(
            headroom_only, held * min(heaviest / payload, 1.0) / INNER_OUTPUT_MAX)
        quiet = noise_torque(abs_m, noise, w_top) <= (1.0 - margin) * limit
        y2[short] = np.maximum(y2[short], np.where(quiet, beyond, headroom_only)[short])
        whole = [names[i] for i in short if quiet[i]]
        noisy = [names[i] for i in short if not quiet[i]]
        if fits and not noisy:  # the allocation's "not met" no longer holds
            notes = [note for note in notes if not note.startswith(_UNMET_NOTE)]
        if whole:
            notes.append(f"to reject a payload of {payload:.3g} kg, {', '.join(whole)} get "
                         + ("their whole demand (the motion carrying it fits the limits)"
                            if fits else "the bound the heaviest payload that fits needs, or "
                            "their own headroom")
                         + ", beyond the joint a-priori torque bound: check the run's "
                         "saturation")
        if noisy:
            notes.append(f"to reject a payload of {payload:.3g} kg, {', '.join(noisy)} get "
                         "the bound their own headroom allows: beyond it the sensor noise "
                         f"their near-origin gains pass would exceed the {1 - margin:.0%} "
                         "margin below the limit")
    if carried and payload > 0:
        notes.append(f"the bounds are sized for an unknown payload of up to {payload:.3g} kg "
                     f"at {frame}, the heaviest the motion can carry inside "
                     f"{margin:.0%} of the torque limits")
    w = np.minimum(stiff_omega(abs_m, limit, margin, dt, noise, w_top),
                   estimator_omega(noise, STIFF_ESTIMATOR_SHARE)) \
        if stiffen and omega is None else w_top * np.ones(n)
    closing = np.array([closing_share * j.velocity_limit if j.velocity_limit else closing_speed
                        for j in robot.joints])  # [rad/s] or [m/s]
    if noise is not None:  # past the quarter only a joint whose inner cell ends within counts
        inner, _, _, y1 = _inner_cell(w, y2, held, closing)
        wide = (w > cap * (1 + 1e-9)) & (y1 / inner**2 > RING_COUNTS * noise.resolution)
        w = np.where(wide, cap, w)
    raised = w > w_top * (1 + 1e-9)
    stiff = [f"{names[j]} ({w[j]:.3g} rad/s)" for j in np.flatnonzero(raised)]
    if stiff:
        notes.append(f"light joints stiffened against loads the model does not know: "
                     f"{', '.join(stiff)} near the origin, the others at most {w_top:.3g} rad/s")
    if noise is None and raised.any():  # exact sensing: each its own headroom as its bound
        own = np.where(raised & np.isfinite(alloc.headroom), alloc.headroom, 0.0)
        y2 = np.maximum(y2, own)
    w, zeta, closing, y1 = _inner_cell(w, y2, held, closing)
    if noise is not None:  # no outer cell steeper in e' than the inner one (bank-design)
        y2 = np.minimum(y2, RATE_SPREAD * y1)
    p1_e = y1 / w**2
    radius = max(_sampled_pd_radius(wi**2, 2.0 * zi * wi, dt) for wi, zi in zip(w, zeta,
                                                                                  strict=True))
    if radius >= 1.0:
        notes.append(f"the near-origin gains (omega up to {w.max():.3g} rad/s) make the "
                     f"loop sampled every {dt:g} s diverge (spectral radius {radius:.3g})")
    if friction is not None:
        m0 = np.diag(abs_m[0])
        stuck = np.maximum(friction.static_pos, friction.static_neg) / np.maximum(m0 * w**2, 1e-12)
        worst = int(np.argmax(stuck))
        if stuck[worst] > 0:
            notes.append(f"the break-away friction of {names[worst]} needs an error of about "
                         f"{stuck[worst]:.2g} {robot.joints[worst].unit} near the origin to "
                         "be overcome by the inner gains (friction is not compensated)")
    peak = np.max(base + np.einsum("tij,j->ti", abs_m, y2), axis=0)
    parts = [JointPartition(error=(float(p1_e[j]), float(ERROR_SPREAD * p1_e[j])),
                            error_rate=(float(closing[j]), float(RATE_SPREAD * closing[j])),
                            output=(float(y1[j]), float(y2[j])), name=names[j])
             for j in range(n)]
    return BankDesign(bank=SectorialFuzzyBank(parts), output_bound=y2, predicted_peak=peak,
                      bound_met=alloc.feasible, unmet_joints=unmet, notes=tuple(notes),
                      omega=w, closing_speed=closing, damping=zeta, payload=payload)


#: Successive shrink factors tried for the default trajectory until the torque bound fits.
DEFAULT_SCALES = (1.0, 0.5, 0.25, 0.125, 0.0625)
#: Smallest output bound y2 a fitted default design may have [rad/s^2] or [m/s^2]: the
#: authority left beyond the nominal motion, against sampling and model errors.
MIN_OUTPUT = 10.0


@dataclass(frozen=True)
class DefaultMotion:
    """A default ``trajectory``, its ``start`` [rad] or [m], ``scale``, ``design`` and ``notes``."""

    trajectory: Trajectory
    start: np.ndarray
    design: BankDesign
    scale: float
    notes: tuple[str, ...]

    def __post_init__(self) -> None:
        start = np.array(self.start, dtype=float)
        if start.shape != (self.trajectory.nv,) or not np.all(np.isfinite(start)):
            raise SettingsError(f"start: expected {self.trajectory.nv} finite positions, got "
                                f"{start.tolist()}", field="start", value=start.tolist())
        start.flags.writeable = False
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "notes", tuple(self.notes))


@one_blas_thread()
def default_motion(robot: Robot, duration: float, *, dt: float = 1e-3,
                   payload: float | None = None, payload_frame: str | None = None,
                   noise: SensorNoise | None = None, stiffen: bool = True) -> DefaultMotion:
    """The largest default trajectory over ``duration`` [s] whose design at the period ``dt``
    [s] fits (docs/control.md#bank-design), its design then sized for the other arguments."""
    first = default_start(robot)
    for start in (first, None):
        start = low_gravity_posture(robot, first) if start is None else start
        for scale in DEFAULT_SCALES:
            traj = default_trajectory(robot, start, scale=scale)
            design = design_bank(robot, traj, duration, dt=dt, payload=0.0)
            if design.bound_met and design.output_bound.min() >= MIN_OUTPUT:
                break
        else:
            continue
        break
    # the motion is the nominal design's: a payload, stated or carried, never changes it
    design = design_bank(robot, traj, duration, dt=dt, payload=payload,
                         payload_frame=payload_frame, noise=noise, stiffen=stiffen)
    notes = list(design.notes)
    if scale < 1.0:
        notes.insert(0, f"default trajectory scaled by {scale:g} to fit the torque limits")
    return DefaultMotion(trajectory=traj, start=traj(0.0).q[0], design=design, scale=scale,
                         notes=tuple(notes))
