"""Output bounds of a fuzzy bank by linear programming within ``margin`` of every effort limit,
and the torque a point payload adds (docs/control.md#torque-allocation)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.errors import SettingsError
from sfc_pin.model.robot import Robot
from sfc_pin.values import number

__all__ = ["FALLBACK_OUTPUT", "UNLIMITED_OUTPUT", "Allocation", "allocate_output_bounds",
           "freeze_vectors", "payload_torque", "payload_torque_bound"]

#: y2 of a joint without an effort limit [rad/s^2] or [m/s^2].
UNLIMITED_OUTPUT = 50.0
#: y2 of the limited joints when the feed-forward alone breaks the bound [rad/s^2] or [m/s^2].
FALLBACK_OUTPUT = 5.0
#: Stage 2 keeps every normalised bound above stage 1's value minus this.
_STAGE_TOLERANCE = 1e-9
#: Relative tolerance of the reported checks (bound within margin, demand met).
_CHECK_TOLERANCE = 1e-9
#: HiGHS options: the solution meets the rows to ~1e-10.
_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
#: Broken rows added per round of constraint generation.
_ROWS_PER_ROUND = 32


def freeze_vectors(instance: object, names: tuple[str, ...], n: int) -> None:
    """The fields ``names`` as read-only float copies of shape (n,), else SettingsError."""
    for name in names:
        value = np.array(getattr(instance, name), dtype=float)
        _refuse(value.shape == (n,), name, f"{n} values, got shape {value.shape}", value.shape)
        value.flags.writeable = False
        object.__setattr__(instance, name, value)


def _refuse(ok: Any, name: str, wanted: str, value: Any) -> None:
    """SettingsError ``"{name}: expected {wanted}"`` (field ``name``) unless ``ok``."""
    if not ok:
        raise SettingsError(f"{name}: expected {wanted}", field=name, value=value)


@dataclass(frozen=True)
class Allocation:
    """The outcome of :func:`allocate_output_bounds`; arrays read-only, joints by index:
    ``output_bound`` y2 [rad/s^2] or [m/s^2]; ``predicted_peak`` max over the samples of
    ``base + |M| y2`` [N m] or [N]; ``feasible`` False when the feed-forward alone breaks the
    bound (at the ``infeasible_rows``, ``(sample, joint)``); ``unmet_joints`` beyond the
    bound or short of their demand (then not ``demand_met``); ``headroom`` yhat_j [rad/s^2]
    (inf for a joint on no limited row, nan when not feasible); ``notes``; ``fair_share``
    stage 1's smallest ``y2_j / yhat_j`` (nan when none). docs/control.md#torque-allocation."""

    output_bound: np.ndarray
    predicted_peak: np.ndarray
    feasible: bool
    unmet_joints: tuple[int, ...]
    headroom: np.ndarray
    notes: tuple[str, ...]
    fair_share: float = float("nan")
    demand_met: bool = True
    infeasible_rows: tuple[tuple[int, int], ...] = ()

    def __post_init__(self) -> None:
        n = np.size(self.output_bound)
        freeze_vectors(self, ("output_bound", "predicted_peak", "headroom"), n)
        object.__setattr__(self, "unmet_joints", tuple(int(i) for i in self.unmet_joints))
        object.__setattr__(self, "notes", tuple(self.notes))
        object.__setattr__(self, "infeasible_rows",
                           tuple((int(t), int(i)) for t, i in self.infeasible_rows))
        bad = [i for i in self.unmet_joints if not 0 <= i < n]
        if bad:
            raise SettingsError(f"unmet_joints: {bad} are not joint indices (0..{n - 1})",
                                field="unmet_joints", value=self.unmet_joints)


def _joints(idx: npt.ArrayLike, names: Sequence[str] | None) -> str:
    """``"joint elbow"`` or ``"joints shoulder, wrist"`` (indices where no names)."""
    items = [str(int(i)) if names is None else names[int(i)] for i in np.atleast_1d(idx)]
    return ("joint " if len(items) == 1 else "joints ") + ", ".join(items)


def _cutting_planes(c: np.ndarray, rows: np.ndarray, extra: tuple[np.ndarray, np.ndarray],
                    bounds: list[tuple[float, float]],
                    active: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
    """Minimise ``c z`` subject to ``rows z[:k] <= 1``, ``extra`` (``G z <= h``) and
    ``bounds`` by constraint generation (solve on the ``active`` rows, add those the solution
    breaks, repeat): the solution (None when infeasible) and the final active mask."""
    from scipy.optimize import linprog

    k = rows.shape[1]
    g, h = extra
    while True:
        sub = rows[active]
        a_ub = np.vstack([np.pad(sub, ((0, 0), (0, c.size - k))), g])
        b_ub = np.concatenate([np.ones(sub.shape[0]), h])
        res = linprog(c, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs", options=_HIGHS)
        if res.status != 0:
            return None, active
        z = np.asarray(res.x, dtype=float)
        excess = rows @ z[:k] - 1.0
        broken = np.flatnonzero((excess > 1e-12) & ~active)
        if broken.size == 0:
            return z, active
        worst = broken[np.argsort(excess[broken])[::-1][:_ROWS_PER_ROUND]]
        active = active.copy()
        active[worst] = True


def _solve(b_rows: np.ndarray, lower: np.ndarray) -> np.ndarray | None:
    """Both stages in ``x_j = y2_j / yhat_j``, ``lower <= x <= 1``; None when infeasible."""
    k = lower.size
    if b_rows.shape[0] == 0:  # every joint at its own headroom fits at once
        return np.ones(k)
    # start from the rows that set each headroom and those with the largest sums
    active = np.zeros(b_rows.shape[0], dtype=bool)
    active[np.argmax(b_rows, axis=0)] = True
    active[np.argsort(b_rows.sum(axis=1))[::-1][:4 * k]] = True
    # stage 1: maximise s subject to s <= x_j
    c1 = np.zeros(k + 1)
    c1[k] = -1.0
    fair = (np.hstack([-np.eye(k), np.ones((k, 1))]), np.zeros(k))
    bounds1 = [(float(lo), 1.0) for lo in lower] + [(0.0, 1.0)]
    first, active = _cutting_planes(c1, b_rows, fair, bounds1, active)
    if first is None:
        return None
    share = float(first[k])
    # stage 2: maximise sum_j x_j with every x_j >= share - tolerance
    floor = np.maximum(lower, share - _STAGE_TOLERANCE)
    second, _ = _cutting_planes(-np.ones(k), b_rows, (np.zeros((0, k)), np.zeros(0)),
                                [(float(lo), 1.0) for lo in floor], active)
    return first[:k] if second is None else second


def allocate_output_bounds(abs_m: npt.ArrayLike, base: npt.ArrayLike, limit: npt.ArrayLike, *,
                           margin: float = 0.9, floor: npt.ArrayLike | None = None,
                           demand: npt.ArrayLike | None = None, unlimited: float = UNLIMITED_OUTPUT,
                           fallback: float = FALLBACK_OUTPUT,
                           names: Sequence[str] | None = None) -> Allocation:
    """Output bounds y2 [rad/s^2] or [m/s^2] with ``sum_j abs_m[t, i, j] y2_j <= margin limit_i
    - base[t, i]`` for every sample and limited joint, fairest first, then largest
    (docs/control.md#torque-allocation).

    ``abs_m`` ``|M(q_d(t))|`` (T, n, n) [kg m^2]; ``base`` (T, n) [N m] or [N]; ``limit`` (n,)
    [N m] or [N], inf for none; ``margin`` in (0, 1]. ``floor`` (one or (n,)) and ``demand``
    ((n,)) are smallest y2 [rad/s^2], when unmet listed in ``unmet_joints``. ``unlimited``
    [rad/s^2]: y2 of a joint on no limited row; ``fallback`` [rad/s^2]: that of the limited
    joints when the feed-forward alone breaks the bound; ``names`` for the notes.
    SettingsError for arrays of the wrong shape, non-finite or negative, or a bad number."""
    lim = np.array(limit, dtype=float)
    _refuse(lim.ndim == 1 and lim.size > 0, "limit",
            f"one effort limit per joint [N m], got shape {lim.shape}", lim.shape)
    n = lim.size
    _refuse(not np.any(np.isnan(lim)) and not np.any(lim <= 0), "limit",
            f"effort limits > 0 [N m] (inf for none), got {lim.tolist()}", lim.tolist())
    m = np.array(abs_m, dtype=float)
    _refuse(m.ndim == 3 and m.shape[0] > 0 and m.shape[1:] == (n, n), "abs_m",
            f"shape (T, {n}, {n}) with T >= 1, got {m.shape}", m.shape)
    _refuse(np.all(np.isfinite(m)) and not np.any(m < 0), "abs_m",
            "finite values >= 0 (|M(q_d(t))|) [kg m^2]", m.shape)
    b = np.array(base, dtype=float)
    _refuse(b.shape == (m.shape[0], n), "base", f"shape ({m.shape[0]}, {n}), got {b.shape}",
            b.shape)
    _refuse(np.all(np.isfinite(b)) and not np.any(b < 0), "base",
            "finite torque bounds >= 0 [N m]", b.shape)
    _refuse(not isinstance(margin, bool) and np.isfinite(margin) and 0 < margin <= 1, "margin",
            f"0 < margin <= 1, got {margin}", margin)
    need = None if demand is None else np.array(demand, dtype=float)
    if need is not None:
        _refuse(need.shape == (n,) and np.all(np.isfinite(need)) and not np.any(need < 0),
                "demand", f"{n} finite values >= 0 [rad/s^2], got {need.tolist()}", need.tolist())
    if floor is not None:
        low = np.array(floor, dtype=float)
        _refuse(low.ndim <= 1 and low.size in (1, lim.size) and np.all(np.isfinite(low))
                and not np.any(low < 0), "floor", f"a finite number >= 0 or {lim.size} of "
                f"them [rad/s^2], got {low.tolist()}", low.tolist())
        low = np.broadcast_to(low.reshape(-1), lim.shape)
        need = low.copy() if need is None else np.maximum(need, low)
    unlimited = number("unlimited", unlimited, low=0, above=True, unit="[rad/s^2]")
    fallback = number("fallback", fallback, low=0, above=True, unit="[rad/s^2]")
    limited = np.isfinite(lim)
    rows = np.flatnonzero(limited)
    free = np.flatnonzero(~limited)
    notes: list[str] = []
    y2 = np.full(n, unlimited)
    headroom = np.full(n, np.inf)
    share = float("nan")
    bad_rows: list[tuple[int, int]] = []
    if free.size:
        notes.append(f"no effort limit for {_joints(free, names)}: output bound "
                     f"y2 = {unlimited:g} per s^2")
    if rows.size:
        cap = margin * lim[rows]
        a = m[:, rows][:, :, rows]  # (T, rows, limited joints)
        slack = cap - b[:, rows] - m[:, rows][:, :, free] @ y2[free]
        if np.any(slack < 0):
            t_bad, i_bad = np.nonzero(slack < 0)
            bad_rows = [(int(t), int(rows[i])) for t, i in zip(t_bad, i_bad, strict=True)]
            joints = np.unique(rows[i_bad])
            worst = int(np.argmin(np.min(slack, axis=1)))
            notes.append(f"the feed-forward alone exceeds {margin:.0%} of the limit of "
                         f"{_joints(joints, names)} at {np.unique(t_bad).size} of {slack.shape[0]} "
                         f"samples (worst at sample {worst}): output bound y2 = "
                         f"{fallback:g} per s^2 on the limited joints")
            y2[rows] = fallback
            headroom[rows] = np.nan
        else:
            flat_a = a.reshape(-1, rows.size)
            flat_s = slack.reshape(-1)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(flat_a > 0, flat_s[:, None] / flat_a, np.inf)
            yhat = ratio.min(axis=0)
            headroom[rows] = yhat
            open_ = np.isfinite(yhat) & (yhat > 0)
            stuck = rows[yhat <= 0]
            loose = rows[~np.isfinite(yhat)]
            if stuck.size:
                notes.append(f"no headroom for {_joints(stuck, names)} (the feed-forward uses the "
                             f"whole {margin:.0%} of a limit at some sample): output bound "
                             "y2 = 0")
                y2[stuck] = 0.0
            if loose.size:
                notes.append(f"the output of {_joints(loose, names)} acts on no limited joint: "
                             f"output bound y2 = {unlimited:g} per s^2")
            if open_.any():
                cols = rows[open_]
                keep = flat_s > 0
                scaled = flat_a[keep][:, open_] * (yhat[open_] / flat_s[keep, None])
                binding = np.unique(scaled[scaled.sum(axis=1) > 1.0 + 1e-12], axis=0)
                result: np.ndarray | None = None
                if need is not None:
                    lower = need[cols] / yhat[open_]
                    if np.all(lower <= 1.0):
                        result = _solve(binding, lower)
                if result is None:
                    result = _solve(binding, np.zeros(cols.size))
                if result is None:  # cannot happen: x = 0 is feasible
                    raise SettingsError("the output-bound linear program failed",
                                        field="output_bound", value=None)
                x = np.clip(result, 0.0, 1.0)
                worst_row = float(np.max(scaled @ x, initial=0.0))
                if worst_row > 1.0:  # solver tolerance: shrink onto the feasible set
                    x = x / worst_row
                y2[cols] = x * yhat[open_]
                share = float(np.min(x))
                notes.append(f"every limited joint gets at least {share:.0%} of its own "
                             "headroom, and no bound can rise without lowering another")
    peak = np.max(b + np.einsum("tij,j->ti", m, y2), axis=0)
    over = limited & (peak > margin * lim * (1.0 + _CHECK_TOLERANCE))
    short: list[int] = []
    if need is not None:
        short = [int(j) for j in np.flatnonzero(y2 < need * (1.0 - _CHECK_TOLERANCE))]
        if short:
            notes.append(f"the demanded output bound is not met for {_joints(short, names)} "
                         f"(y2 {', '.join(f'{y2[j]:.3g}' for j in short)} < demand "
                         f"{', '.join(f'{need[j]:.3g}' for j in short)} per s^2)")
    unmet = sorted(set(np.flatnonzero(over).tolist()) | set(short))
    return Allocation(output_bound=y2, predicted_peak=peak, feasible=not bad_rows,
                      unmet_joints=tuple(unmet), headroom=headroom, notes=tuple(notes),
                      fair_share=share, demand_met=not short, infeasible_rows=tuple(bad_rows))


def payload_torque_bound(robot: Robot, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike,
                         frame: str, mass: float) -> np.ndarray:
    """:func:`payload_torque`'s magnitude [N m] or [N], a bound for every mass up to it."""
    return np.abs(payload_torque(robot, q, v, a, frame, mass))


def payload_torque(robot: Robot, q: npt.ArrayLike, v: npt.ArrayLike, a: npt.ArrayLike,
                   frame: str, mass: float) -> np.ndarray:
    """``J_p(q)^T m (a_p - g)`` [N m] or [N], shape (T, nv) or (nv,): the torque a point mass
    ``mass`` [kg] at ``frame``'s origin adds along ``q`` (T, nq) or (nq,), ``v`` [rad/s] and
    ``a`` [rad/s^2] (docs/control.md#torque-allocation). UnknownNameError for an unknown frame,
    SettingsError for a bad mass or arrays of the wrong shape or not finite."""
    model = robot.model
    fid = robot.frame_id(frame, moving=True, what="payload frame", field="payload_frame")
    if isinstance(mass, bool) or not (np.isfinite(mass) and mass >= 0):
        raise SettingsError(f"payload mass: expected a finite number >= 0 [kg], got {mass}",
                            field="payload", value=mass)
    qa = np.array(q, dtype=float)
    single = qa.ndim == 1
    qa = np.atleast_2d(qa)
    va = np.atleast_2d(np.array(v, dtype=float))
    aa = np.atleast_2d(np.array(a, dtype=float))
    nq, nv = robot.nq, robot.nv
    for name, arr, size in (("q", qa, nq), ("v", va, nv), ("a", aa, nv)):
        _refuse(arr.ndim == 2 and arr.shape == (qa.shape[0], size)
                and not (single and arr.shape[0] != 1), name,
                f"shape ({qa.shape[0]}, {size}), got {np.shape(arr)}", np.shape(arr))
        _refuse(np.all(np.isfinite(arr)), name, "finite values", arr.shape)
    data = model.createData()
    gravity = np.asarray(model.gravity.linear, dtype=float)
    out = np.empty((qa.shape[0], nv))
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(qa.shape[0]):
        pin.forwardKinematics(model, data, qa[k], va[k], aa[k])
        acc = np.asarray(pin.getFrameClassicalAcceleration(model, data, fid, world).linear)
        jac = np.asarray(pin.computeFrameJacobian(model, data, qa[k], fid, world))[:3]
        out[k] = jac.T @ (mass * (acc - gravity))
    return out[0] if single else out
