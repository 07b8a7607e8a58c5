"""The native plant: Pinocchio's ABA, RK4 with stick/slip friction, rigid stops, each step
compiled (no continuous joint) or in NumPy (docs/simulation.md#the-native-plants-step)."""
from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from sfc_pin.kernels import native
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.simulation import plant
from sfc_pin.simulation.plant import Plant, on_stop

__all__ = ["MAX_VISCOUS_STEPS", "PGS_ITERATIONS", "PGS_TOLERANCE", "VISCOUS_STEP_LIMIT",
           "PinocchioPlant", "StiffFrictionWarning"]

PGS_ITERATIONS, PGS_TOLERANCE = 30, 1e-12  # sweeps, [N m]
#: Largest h lambda [1] an RK4 step may take, lambda [1/s] the largest eigenvalue of M^-1 D
#: (D the viscous friction); the most RK4 steps per sample that rule may ask for.
VISCOUS_STEP_LIMIT, MAX_VISCOUS_STEPS = 1.4, 64
_Pair = tuple[np.ndarray, np.ndarray]  # (q, v [rad/s]), or _rk4's (dq, v)


class StiffFrictionWarning(UserWarning):
    """A light link's viscous friction needs over MAX_VISCOUS_STEPS RK4 steps per sample."""


class PinocchioPlant(Plant):
    """The native plant: ``friction`` (None: none), ``substeps`` RK4 steps or more, rigid stops."""

    name = "native"

    def __init__(self, robot: Robot, friction: Friction | None = None, *,
                 substeps: int = 1, limits: bool = True) -> None:
        super().__init__(robot, friction, substeps=substeps, limits=limits)
        self.model, self.data = robot.model, robot.model.createData()
        self.friction = friction if friction is not None else Friction.none(robot.nv)
        self._q, self._v = robot.neutral(), np.zeros(robot.nv)
        self._fv = np.asarray(self.friction.viscous)
        self._viscous_rate, self._viscous_joint = 0.0, 0  # :meth:`_rate`'s [1/s], joint
        self._steps_for: tuple[float, int] = (-1.0, 0)  # (dt [s], its steps per sample)
        self._warned_cap = self._in_loop = self._owns_model = False
        self._dry, self._euclidean = self.friction.has_dry, robot.nq == robot.nv
        self._speed = 0.0  # largest |v| [rad/s] after the last step; inf if not finite
        self._steps = self._impulse_steps = self._redone_steps = self._stop_impulses = 0
        self._handle = self._new_handle()  # the compiled step's, or None for the NumPy step
        self._carried: dict[str, int] = {}  # compiled counters before the model was copied
        self._built_inertias: dict[int, pin.Inertia] = {}  # restored by :meth:`reset`
        #: The limited joints' velocity and configuration indices and bounds [rad] or [m].
        self._stop_v = np.flatnonzero(self.limited)
        self._stops = bool(self._stop_v.size)
        self._stop_q = np.array([robot.joints[j].idx_q for j in self._stop_v], dtype=int)
        self._stop_lower, self._stop_upper = self._lower[self._stop_v], self._upper[self._stop_v]
        self._bounds = self._stop_bounds(self._stop_q)
        self._box: np.ndarray | None = None  # rows (lower, upper) per coordinate, NaN: free
        if self._stops and self._euclidean:
            self._box = np.full((2, robot.nq), np.nan)
            self._box[:, self._stop_q] = self._stop_lower, self._stop_upper

    def _new_handle(self) -> Any:
        """The compiled step's handle on :attr:`model`, or None."""
        fr = self.friction
        return native.plant_new(
            pin.aba, pin.computeMinverse, self.model, self.data, np.array(fr.viscous),
            np.array(fr.coulomb), np.array(fr.static_pos), np.array(fr.static_neg),
            fr.stribeck_velocity, PGS_ITERATIONS, PGS_TOLERANCE,
        ) if native is not None and self._euclidean else None

    def set_link_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """:meth:`Plant.set_link_inertia` on its own copy of the model; :meth:`reset` undoes it."""
        self.check_link(joint, inertia)
        if not self._owns_model:
            self._carried = self._compiled_counts() if self._handle is not None else {}
            self.model = pin.Model(self.model)
            self.data = self.model.createData()
            self.robot = dataclasses.replace(self.robot, model=self.model)
            self._handle = self._new_handle()
            self._owns_model = True
        self._built_inertias.setdefault(joint, pin.Inertia(self.model.inertias[joint]))
        self.model.inertias[joint] = inertia
        if np.all(np.isfinite(self._q)):
            self._viscous_rate, self._viscous_joint = self._rate(self._q)
        self._steps_for = (-1.0, 0)

    @property
    def description(self) -> str:
        dry = "stick/slip dry friction (break-away, Stribeck)" if self._dry else "no dry friction"
        step = "compiled step" if self._handle is not None else "NumPy step"
        stops = (f", inelastic stops at the position limits of {self._stop_v.size} joint(s)"
                 if self._stops else ", no position limits")
        return (f"Pinocchio ABA, RK4 with {self.substeps} step(s) per sample, viscous friction, "
                f"{dry}{stops} ({step})")

    def reset(self, q: npt.ArrayLike, v: npt.ArrayLike) -> None:
        """:meth:`Plant.reset`, every body as built; SettingsError as :meth:`checked_state`."""
        qa, va = self.checked_state(q, v)
        for joint, inertia in self._built_inertias.items():
            self.model.inertias[joint] = inertia
        self._built_inertias.clear()
        self._q, self._v = qa, va
        finite = np.all(np.isfinite(qa)) and np.all(np.isfinite(va))
        self._speed = plant.max_speed(va) if finite else np.inf
        self._steps = self._impulse_steps = self._redone_steps = self._stop_impulses = 0
        self._viscous_rate, self._viscous_joint = self._rate(qa) if finite else (0.0, 0)
        self._warned_cap, self._steps_for, self._carried = False, (-1.0, 0), {}
        self._limit_hits.fill(0)
        if self._handle is not None:
            native.plant_reset(self._handle)  # type: ignore[union-attr]

    def _rate(self, q: np.ndarray) -> tuple[float, int]:
        """The largest eigenvalue of ``M(q)^-1 D`` [1/s] and the joint its mode moves most."""
        if not np.any(self._fv > 0):
            return 0.0, 0
        minv = np.triu(pin.computeMinverse(self.model, self.data, q))
        minv = minv + np.triu(minv, 1).T
        d = np.sqrt(self._fv)
        values, vectors = np.linalg.eigh(d[:, None] * minv * d[None, :])
        mode = minv @ (d * vectors[:, -1])  # the mode in joint velocities: M^-1 D^1/2 w
        return float(values[-1]), int(np.argmax(np.abs(mode)))

    def steps_per_sample(self, dt: float) -> int:
        """RK4 steps per sample of ``dt`` [s]: ``substeps``, or more where the viscous friction
        needs them (:data:`VISCOUS_STEP_LIMIT`, at most :data:`MAX_VISCOUS_STEPS`)."""
        need = self._viscous_rate * float(dt) / VISCOUS_STEP_LIMIT
        if need <= self.substeps:
            return self.substeps
        steps = int(np.ceil(need))
        if steps > MAX_VISCOUS_STEPS and self.substeps < steps and not self._warned_cap:
            self._warned_cap = True
            joint = self.robot.joint_names[self._viscous_joint]
            warnings.warn(
                f"robot {self.robot.name!r}: the viscous friction of joint {joint} decays at "
                f"{self._viscous_rate:.3g} 1/s, which needs {steps} RK4 steps per "
                f"{float(dt) * 1e3:g} ms sample; the plant takes {MAX_VISCOUS_STEPS}, a step "
                "outside RK4's stability interval for that joint: give substeps="
                f"{steps} (--substeps; slower) or a shorter sample period",
                StiffFrictionWarning, stacklevel=3)
        return max(self.substeps, min(steps, MAX_VISCOUS_STEPS))

    def _steps_of(self, dt: float) -> int:
        """:meth:`steps_per_sample` of ``dt`` [s], cached."""
        if dt != self._steps_for[0]:
            self._steps_for = (dt, self.steps_per_sample(dt))
        return self._steps_for[1]

    def advance(self, tau: np.ndarray, dt: float) -> None:
        """:meth:`Plant.advance` (``tau`` float64), the stops after each step."""
        steps = self._steps_of(dt)
        h = float(dt) / steps
        q, v = self._q, self._v
        for i in range(steps):
            q, v = self._free_step(q, v, tau, h)
            if self._stops and on_stop(q, self._bounds):
                q, v = self._stop_sample(q, v, i == steps - 1)
        self._q, self._v = q, v

    def closed_loop(self, law: tuple[Any, ...], desired: tuple[np.ndarray, ...],
                    record: tuple[np.ndarray, ...], limit: np.ndarray, start: int, end: int,
                    dt: float, max_speed: float, stop: Callable[[int, np.ndarray], bool] | None
                    ) -> tuple[int, str | None] | None:
        """:meth:`Plant.closed_loop` by ``plant_run``; None for the NumPy step or an own advance."""
        handle = self._handle
        if handle is None or type(self).advance is not PinocchioPlant.advance:
            return None
        steps = self._steps_of(dt)
        q0, v0 = self._q, self._v
        self._q, self._v = handle.q, handle.v  # views of the state plant_run advances
        self._in_loop = True
        try:
            k, status, self._speed = native.plant_run(  # type: ignore[union-attr]
                handle, q0, v0, law, desired, record, limit, self._box, start, end,
                steps, float(dt) / steps, max_speed, self._stop_sample, stop)
        finally:
            self._in_loop = False
        return k, (None, "refused", "stop", "diverged")[status]

    def _stop_sample(self, q: np.ndarray, v: np.ndarray, last: bool) -> _Pair:
        """(q, v) after a step's stops, counted in :attr:`limit_hits` on a ``last`` step."""
        q, v = self._stop(q, v)
        if last:
            x = q[self._stop_q]
            self._limit_hits[self._stop_v] += (x >= self._stop_upper) | (x <= self._stop_lower)
        return q, v

    @property
    def q(self) -> np.ndarray:
        return self._q

    @property
    def v(self) -> np.ndarray:
        return self._v

    @property
    def speed(self) -> float:
        """Largest |v| [rad/s] after the last step; inf when the state is not finite."""
        return plant.max_speed(self._v) if self._in_loop else self._speed

    def stats(self) -> dict[str, int]:
        """Since reset: ``steps``, ``impulse_steps`` (stick/slip by M^-1), ``redone_steps``, calls
        ``aba`` and ``computeMinverse``; with stops, ``stop_impulses``, ``limit_hits`` (summed)."""
        stops = {"stop_impulses": self._stop_impulses,
                 "limit_hits": int(self._limit_hits.sum())} if self._stops else {}
        if self._handle is not None:
            counts = {k: v + self._carried.get(k, 0) for k, v in self._compiled_counts().items()}
        else:
            counts = {"impulse_steps": self._impulse_steps, "redone_steps": self._redone_steps,
                      "aba": 4 * (self._steps + self._redone_steps),
                      "computeMinverse": self._impulse_steps, "steps": self._steps}
        return counts | stops

    def _compiled_counts(self) -> dict[str, int]:
        h = self._handle
        return {"impulse_steps": h.impulse_steps, "redone_steps": h.redone_steps,
                "aba": h.aba_calls, "computeMinverse": h.minverse_calls, "steps": h.steps}

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint accelerations [rad/s^2] under torque ``tau`` and viscous friction (ABA)."""
        return pin.aba(self.model, self.data, q, v, tau - self._fv * v).copy()

    def _advance(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return q + dq if self._euclidean else pin.integrate(self.model, q, dq)

    def step(self, q: npt.ArrayLike, v: npt.ArrayLike, tau: npt.ArrayLike, h: float) -> _Pair:
        """New (q, v) after a step of ``h`` [s] under ``tau`` [N m], then the stops (uncounted)."""
        qa, va, ta = (np.ascontiguousarray(x, dtype=float) for x in (q, v, tau))
        q_new, v_new = (np.array(x) for x in self._free_step(qa, va, ta, h))
        if self._stops and on_stop(q_new, self._bounds):
            q_new, v_new = self._stop(q_new, v_new)
        return q_new, v_new

    def _free_step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> _Pair:
        """One step before the stops, compiled (the handle's rows) or NumPy."""
        handle = self._handle
        if handle is None:
            return self.reference_step(q, v, tau, h)
        self._speed = native.plant_step(handle, q, v, tau, h)  # type: ignore[union-attr]
        return handle.q, handle.v

    def reference_step(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> _Pair:
        """One step in NumPy: the compiled step's reference, and the continuous joints' path."""
        self._steps += 1
        sliding = self._dry and bool(np.all(v != 0))
        if sliding:
            pos, neg = self.friction.sliding_bound(v)
            dq, v_new = self._rk4(q, v, tau - np.where(v > 0, pos, -neg), h)
        if not sliding or not np.all(v_new * v > 0):
            if sliding:  # a joint reversed or stopped: redo the step with the impulse
                self._redone_steps += 1
            dq, v_new = self._rk4(q, v, tau, h)
            if self._dry:
                self._impulse_steps += 1
                dv, stuck = self._dry_friction_impulse(q, v, v_new, h)
                v_new = v_new + dv
                dq = dq + 0.5 * h * dv
                if stuck is not None:
                    dq[stuck] = 0.5 * h * v[stuck]  # decelerates to rest within the step
        q_new = self._advance(q, dq)
        self._speed = plant.max_speed(v_new) if np.all(np.isfinite(q_new)) else np.inf
        return q_new, v_new

    def _stop(self, q: np.ndarray, v: np.ndarray) -> _Pair:
        """(q, v) after the stops, new arrays, or the same when those joints rest or leave."""
        iq, lower, upper = self._stop_q, self._stop_lower, self._stop_upper
        x = q[iq]
        side = (x >= upper).astype(float) - (x <= lower)  # +1 upper stop, -1 lower, 0 free
        on = np.flatnonzero(side)
        s, joints = side[on], self._stop_v[on]
        bound = np.where(s > 0, upper[on], lower[on])
        overshoot = s * (x[on] - bound)  # >= 0 [rad] or [m]
        outward = s * v[joints]  # > 0: moving out of the stop
        if not (np.any(overshoot > 0) or np.any(outward > 0)) \
                or not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            return q, v  # resting on the stops or leaving them, or diverged (reported later)
        self._stop_impulses += 1
        minv = np.asarray(pin.computeMinverse(self.model, self.data, q))  # full in Python
        cols = minv[:, joints] * s  # M^-1 S: the motion of a unit inward impulse per stop
        a = cols[joints] * s[:, None]  # S M^-1 S, symmetric positive definite
        impulse = _stop_lcp(a, outward)
        v_new = v - cols @ impulse
        shift = _stop_lcp(a, overshoot)
        q_new = self._advance(q, -(cols @ shift)) if np.any(shift > 0) else q.copy()
        v_new[joints[impulse > 0]] = 0.0  # pushed by its stop: exactly at rest on it
        moved = shift > 0
        q_new[iq[on[moved]]] = bound[moved]  # projected onto its stop: exactly on it
        x = q_new[iq]
        q_new[iq] = np.minimum(np.maximum(x, lower), upper)  # round-off, pushes by coupling
        w = v_new[self._stop_v]
        v_new[self._stop_v] = np.where(((x >= upper) & (w > 0)) | ((x <= lower) & (w < 0)), 0.0, w)
        self._speed = plant.max_speed(v_new)
        return q_new, v_new

    def _rk4(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, h: float) -> _Pair:
        """RK4 of the smooth dynamics under a constant torque: (dq, v_new)."""
        a1 = self.acceleration(q, v, tau)
        v2 = v + 0.5 * h * a1
        a2 = self.acceleration(self._advance(q, 0.5 * h * v), v2, tau)
        v3 = v + 0.5 * h * a2
        a3 = self.acceleration(self._advance(q, 0.5 * h * v2), v3, tau)
        v4 = v + h * a3
        a4 = self.acceleration(self._advance(q, h * v3), v4, tau)
        v_new = v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        dq = (h / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        return dq, v_new

    def _dry_friction_impulse(self, q: np.ndarray, v_start: np.ndarray, v_free: np.ndarray,
                              h: float) -> tuple[np.ndarray, np.ndarray | None]:
        """Dry friction's velocity change [rad/s] over a step, the sticking joints' mask or None."""
        pos, neg = self.friction.sliding_bound(v_start)
        f = np.where(v_free > 0, pos, np.where(v_free < 0, -neg, 0.0))
        minv = damped_delassus(pin.computeMinverse(self.model, self.data, q), self._fv, h)
        dv = -h * (minv @ f)
        v_new = v_free + dv
        if np.all(v_new * v_free > 0):
            return dv, None  # every joint keeps sliding the same way
        g = h * minv
        _pgs(g, v_free, f, -neg, pos, lambda change: change < PGS_TOLERANCE)
        dv = -(g @ f)
        stuck = (f > -neg) & (f < pos)
        dv[stuck] = -v_free[stuck]  # a sticking joint is exactly at rest
        return dv, stuck


def damped_delassus(minv: np.ndarray, viscous: np.ndarray, h: float) -> np.ndarray:
    """``P(X) M^-1``, ``X = h M^-1 D``, ``P(X) = I - X/2 + X^2/6 - X^3/24`` (``minv`` [1/(kg m^2)],
    ``viscous`` D [N m s/rad], ``h`` [s]); ``minv`` itself without D or unless positive definite."""
    if not np.any(viscous):
        return minv
    x = h * minv * viscous[None, :]
    eye = np.eye(minv.shape[0])
    poly = eye - x @ (0.5 * eye - x @ (eye / 6.0 - x / 24.0))
    damped = np.asarray(poly @ minv)
    try:
        np.linalg.cholesky(np.triu(damped) + np.triu(damped, 1).T)
    except np.linalg.LinAlgError:
        return minv
    return damped


def _stop_lcp(a: np.ndarray, w: np.ndarray) -> np.ndarray:
    """The ``lam >= 0`` with ``u = w - a lam <= 0``, ``lam . u = 0`` (``a`` SPD), by PGS."""
    lam = np.zeros(w.size)
    if w.size == 1:
        lam[0] = max(w[0] / a[0, 0], 0.0)
        return lam
    _pgs(a, w, lam, np.zeros(w.size), np.full(w.size, np.inf),
         lambda change: change <= 1e-15 * max(float(np.abs(lam).max()), 1e-300))
    return lam


def _pgs(a: np.ndarray, w: np.ndarray, x: np.ndarray, lower: np.ndarray, upper: np.ndarray,
         converged: Callable[[float], bool]) -> None:
    """Projected Gauss-Seidel on ``a x = w`` with ``lower <= x <= upper`` (``x`` updated in
    place), until ``converged(largest change of a sweep)`` or :data:`PGS_ITERATIONS`."""
    for _ in range(PGS_ITERATIONS):
        change = 0.0
        for i in range(w.size):
            xi = min(max((w[i] - (a[i] @ x - a[i, i] * x[i])) / a[i, i], lower[i]), upper[i])
            change = max(change, abs(xi - x[i]))
            x[i] = xi
        if converged(change):
            break
