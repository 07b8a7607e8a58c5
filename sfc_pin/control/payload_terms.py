"""The adaptive laws' per-sample arithmetic around their RNEA calls: the estimator handle
:data:`estimator_new` (compiled, else :class:`EstimatorNumpy`) and the NumPy definitions it is
tested against; both raise SettingsError naming the function and the argument. Units: [rad],
[rad/s], [rad/s^2], [N m], [kg], gains [1/s]. Algebra: docs/control.md#estimator-kernels."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.kernels import clip_verdict, native, vector
from sfc_pin.values import is_number

__all__ = ["INERTIA_COLUMNS", "EstimatorNumpy", "adapt_update_numpy", "estimator_new",
           "payload_step_numpy", "project_inertia_numpy", "slotine_inputs_numpy",
           "slotine_torque_numpy"]

#: The most joints an estimator serves (the compiled kernels' MAX_JOINTS).
MAX_JOINTS = 4096
#: The payload's column count p for its 10 inertial parameters (the most a handle takes).
INERTIA_COLUMNS = 10

_SQRT2 = math.sqrt(2.0)


def _size(x: Any) -> int:
    """The length of a 1-D array, else -1 (for the :func:`vector` check to refuse)."""
    return x.shape[0] if isinstance(x, np.ndarray) and x.ndim == 1 else -1


def _refuse(function: str, name: str, x: np.ndarray, ok: Any, wanted: str) -> None:
    """SettingsError for the first value of ``x`` where ``ok`` is False."""
    if not np.all(ok):
        bad = float(x[~ok][0])
        raise SettingsError(f"{function}: {name}: expected {wanted}, received {bad!r}",
                            field=name, value=bad)


def _check(function: str, **arrays: tuple[np.ndarray, str]) -> None:
    """:func:`_refuse` for the first array whose values break its rule: "finite" or ">= 0"."""
    for name, (x, rule) in arrays.items():
        finite = rule == "finite"
        _refuse(function, name, x, np.isfinite(x) if finite else x >= 0,
                "finite gains" if finite else "values >= 0 (inf allowed)")


def _number(function: str, name: str, x: Any, finite: bool) -> float:
    if not is_number(x) or math.isnan(x) or (finite and not math.isfinite(x)):
        raise SettingsError(f"{function}: {name}: expected a {'finite ' if finite else ''}number, "
                            f"received {x!r}", field=name, value=x)
    return float(x)


def _not_negative(function: str, **numbers: float) -> None:
    """SettingsError for the first of ``numbers`` (already :func:`_number`'s) below 0."""
    for name, x in numbers.items():
        if x < 0:
            raise SettingsError(f"{function}: {name}: expected a number >= 0, received {x!r}",
                                field=name, value=x)


def _with_friction(function: str, n: int, p: int, theta: np.ndarray, g: np.ndarray) -> bool:
    """Whether ``theta`` (p or p + 2 n values, ``g`` too) carries friction; else SettingsError."""
    P = _size(theta)
    if P not in (p, p + 2 * n):
        vector(function, "theta", theta, p + 2 * n)
    vector(function, "theta", theta, P)
    vector(function, "g", g, P)
    return P > p


def _halves(function: str, name: str, r: Any, n: int) -> int:
    """``p + 1`` for a stacked vector of ``2 (p + 1) n`` values (p >= 1), else SettingsError."""
    size = _size(r)
    half = size // (2 * n) if n > 0 and size > 0 and size % (2 * n) == 0 else 0
    if half < 2:
        vector(function, name, r, 4 * n)
    return half


def _width(function: str, width: Any) -> float:
    if not is_number(width) or not (math.isfinite(width) and width > 0):
        raise SettingsError(f"{function}: width: expected a finite speed > 0, received {width!r}",
                            field="width", value=width)
    return float(width)


def _estimated_terms(tau: np.ndarray, g: np.ndarray, raw: list[np.ndarray], s: np.ndarray,
                     v: np.ndarray, theta: np.ndarray, width: float, zone: np.ndarray,
                     friction: bool, raw_u: list[np.ndarray] | None = None) -> float:
    """``tau += Y theta`` [N m] (``Y_k = raw[k] - raw[0]``, the friction at ``v`` [rad/s]) and
    ``g = U' s`` (``U`` from ``raw_u`` alike, None: ``Y``; the friction's on ``s`` shrunk by
    ``zone``); returns the sum of ``g``."""
    p = len(raw)
    update = raw if raw_u is None else raw_u
    for k, col in enumerate(raw):
        col = col if k == 0 else col - raw[0]
        tau += theta[k] * col
        g[k] = float((update[k] if k == 0 else update[k] - update[0]) @ s)
    if friction:
        n = s.shape[0]
        sign = np.tanh(v / width)
        tau += theta[p:p + n] * v + theta[p + n:] * sign
        shrunk = np.where(s > zone, s - zone, np.where(s < -zone, s + zone, 0.0 * s))
        g[p:p + n] = v * shrunk
        g[p + n:] = sign * shrunk
    return float(np.sum(g))


def payload_step_numpy(s: np.ndarray, lam: np.ndarray, bound: np.ndarray, limit: np.ndarray,
                       tau: np.ndarray, y: np.ndarray, e: np.ndarray, v: np.ndarray,
                       v_d: np.ndarray, theta: np.ndarray, width: float, zone: np.ndarray,
                       g: np.ndarray, u: np.ndarray | None = None) -> tuple[float, float, int]:
    """A ``sfc-adaptive`` sample's estimated terms: ``s = clip(lam e + (v_d - v), -bound,
    bound)`` [rad/s], ``tau += Y theta`` [N m] in place, ``g = U' s`` (``U`` the columns ``u``,
    laid out as ``y``; None: ``Y``); returns ``(sum(g), s's, clipped)``, the clip verdict of
    ``tau`` against ``limit`` [N m]. ``lam`` [1/s] finite; ``bound``, ``zone``, ``width``
    [rad/s] (docs/control.md#estimator-kernels)."""
    fn = "payload_step"
    n = _size(s)
    for name, x in (("s", s), ("lam", lam), ("bound", bound), ("limit", limit), ("tau", tau),
                    ("e", e), ("v", v), ("v_d", v_d), ("zone", zone)):
        vector(fn, name, x, n)
    size = _size(y)
    p = size // n if n > 0 and size > 0 and size % n == 0 else 0
    if p == 0:
        vector(fn, "y", y, n)  # words the refusal of a size that is no multiple of n
    if u is not None:
        vector(fn, "u", u, size)
    friction = _with_friction(fn, n, p, theta, g)
    _check(fn, lam=(lam, "finite"), bound=(bound, ">= 0"), limit=(limit, ">= 0"),
           zone=(zone, ">= 0"))
    w = _width(fn, width)
    raw = lam * e + (v_d - v)
    s[:] = np.where(raw > bound, bound, np.where(raw < -bound, -bound, raw))
    columns = [[x[k * n:(k + 1) * n] for k in range(p)] for x in (y, y if u is None else u)]
    total = _estimated_terms(tau, g, columns[0], s, v_d, theta, w, zone, friction,
                             None if u is None else columns[1])
    return total, float(s @ s), clip_verdict(tau, limit)


def slotine_inputs_numpy(q4: np.ndarray, v4: np.ndarray, a4: np.ndarray, s: np.ndarray,
                         lam: np.ndarray, kd: np.ndarray, euclidean: int, q: np.ndarray,
                         d: np.ndarray, v: np.ndarray, v_d: np.ndarray, a_d: np.ndarray) -> None:
    """``ctc-adaptive``'s RNEA inputs ``q4``, ``v4``, ``a4`` on ``2 (p + 1)`` stacked copies and
    ``s`` [rad/s], in place; ``e = d - q`` when ``euclidean`` is 1, else ``e = d``; ``lam``,
    ``kd`` [1/s] finite."""
    fn = "slotine_inputs"
    if isinstance(euclidean, bool) or euclidean not in (0, 1):
        raise SettingsError(f"{fn}: euclidean: expected an integer in [0, 1], received "
                            f"{euclidean!r}", field="euclidean", value=euclidean)
    n = _size(s)
    for name, x in (("s", s), ("lam", lam), ("kd", kd), ("d", d), ("v", v), ("v_d", v_d),
                    ("a_d", a_d)):
        vector(fn, name, x, n)
    nq = n if euclidean else _size(q)
    vector(fn, "q", q, nq)
    half = _halves(fn, "v4", v4, n)
    for name, x, size in (("q4", q4, 2 * half * nq), ("v4", v4, 2 * half * n),
                          ("a4", a4, 2 * half * n)):
        vector(fn, name, x, size)
    _check(fn, lam=(lam, "finite"), kd=(kd, "finite"))
    e = d - q if euclidean else d
    rate = v_d - v
    v_r = v_d + lam * e
    s[:] = lam * e + rate
    a_r = a_d + lam * rate
    x1, x2 = v + 0.125 * v_r, _SQRT2 * (v - 0.125 * v_r)
    q4[:] = np.tile(q, 2 * half)
    v4[:] = np.concatenate([np.tile(x1, half), np.tile(x2, half)])
    a4[:] = np.concatenate([0.5 * (a_r + kd * s), np.tile(0.5 * a_r, half - 1), np.zeros(half * n)])


def slotine_torque_numpy(s: np.ndarray, limit: np.ndarray, r: np.ndarray, theta: np.ndarray,
                         w: np.ndarray, width: float, zone: np.ndarray,
                         g: np.ndarray) -> tuple[float, float, int]:
    """``ctc-adaptive``'s torque [N m] into ``r[:n]`` from the stacked RNEA's ``r``, the friction
    at ``w`` [rad/s], and ``g = Y' s``; returns as :func:`payload_step_numpy` (``limit`` [N m])."""
    fn = "slotine_torque"
    n = _size(s)
    vector(fn, "s", s, n)
    vector(fn, "limit", limit, n)
    half = _halves(fn, "r", r, n)
    for name, x, size in (("r", r, 2 * half * n), ("w", w, n), ("zone", zone, n)):
        vector(fn, name, x, size)
    p = half - 1
    friction = _with_friction(fn, n, p, theta, g)
    _check(fn, limit=(limit, ">= 0"), zone=(zone, ">= 0"))
    width_ = _width(fn, width)
    blocks = r.reshape(2 * half, n)
    raw = [2.0 * (blocks[1 + k] + blocks[half + 1 + k]) for k in range(p)]
    tau = 2.0 * blocks[0] - blocks[half]
    total = _estimated_terms(tau, g, raw, s, w, theta, width_, zone, friction)
    r[:n] = tau
    return total, float(s @ s), clip_verdict(r[:n], limit)


def adapt_update_numpy(theta: np.ndarray, g: np.ndarray, gain_dt: np.ndarray, leak_dt: float,
                       theta0: np.ndarray, lo: np.ndarray, hi: np.ndarray, radius: float) -> None:
    """One projected Euler step in place, ``theta = clip(theta + gain_dt * g - leak_dt (theta -
    theta0), lo, hi)``, then the moments ``theta[1:4]`` [kg m] scaled into ``|h| <= radius
    theta[0]`` (``radius`` [m], inf: none); ``gain_dt``, ``leak_dt`` [1] finite >= 0."""
    fn = "adapt_update"
    P = _size(theta)
    for name, x in (("theta", theta), ("g", g), ("gain_dt", gain_dt), ("theta0", theta0),
                    ("lo", lo), ("hi", hi)):
        vector(fn, name, x, P)
    _refuse(fn, "gain_dt", gain_dt, np.isfinite(gain_dt) & (gain_dt >= 0), "finite gains >= 0")
    _refuse(fn, "lo", lo, lo <= hi, "bounds lo <= hi")
    leak = _number(fn, "leak_dt", leak_dt, finite=True)
    rad = _number(fn, "radius", radius, finite=False)
    _not_negative(fn, radius=rad, leak_dt=leak)
    if math.isfinite(rad) and P < 4:
        vector(fn, "theta", theta, 4)
    step = gain_dt * g - leak * (theta - theta0)
    theta[:] = np.minimum(np.maximum(theta + step, lo), hi)
    if math.isfinite(rad):
        h = theta[1:4]
        norm, top = math.sqrt(float(h @ h)), rad * max(float(theta[0]), 0.0)
        if norm > top:
            theta[1:4] = h * (top / norm)


def _second_moment(x: list[float], m: float) -> list[list[float]]:
    """``S = Sigma - h h' / m`` of 10 dynamic parameters (``Sigma`` alone when ``m <= 0``)."""
    _, hx, hy, hz, ixx, ixy, iyy, ixz, iyz, izz = x
    h = (hx, hy, hz) if m > 0 else (0.0, 0.0, 0.0)
    w = 1.0 / m if m > 0 else 0.0
    sigma = ((-ixx + iyy + izz) / 2, -ixy, -ixz), (-ixy, (ixx - iyy + izz) / 2, -iyz), \
        (-ixz, -iyz, (ixx + iyy - izz) / 2)
    return [[sigma[a][b] - h[a] * h[b] * w for b in range(3)] for a in range(3)]


def _physical(x: list[float], low: float, high: float, radius: float) -> bool:
    """Whether 10 dynamic parameters are in :func:`project_inertia_numpy`'s set (plain floats)."""
    m, hx, hy, hz = x[:4]
    h2 = hx * hx + hy * hy + hz * hz
    if not (m > 0 and max(low, 0.0) <= m <= high) or h2 > (radius * m) ** 2:
        return False
    (sxx, sxy, sxz), (_, syy, syz), (_, _, szz) = _second_moment(x, m)
    minors = (sxx, syy, szz, sxx * syy - sxy * sxy, sxx * szz - sxz * sxz,
              syy * szz - syz * syz, sxx * (syy * szz - syz * syz)
              - sxy * (sxy * szz - syz * sxz) + sxz * (sxy * syz - syy * sxz))
    return min(minors) >= 0.0 and sxx + syy + szz <= radius**2 * m - h2 / m


def project_inertia_numpy(parameters: np.ndarray, low: float, high: float,
                          radius: float) -> np.ndarray:
    """10 dynamic parameters ([kg], [kg m], [kg m^2] about the frame's origin) made physical, a
    new array: ``m`` into ``[max(low, 0), high]`` [kg], ``|h| <= radius m`` (``radius`` [m]),
    ``S`` positive semidefinite with ``tr(Sigma) <= radius^2 m``; parameters in the set come
    back unchanged (docs/control.md#estimated-parameters)."""
    x = np.asarray(parameters, dtype=float).tolist()
    if _physical(x, low, high, radius):
        return np.array(x)
    m0 = x[0]
    own = _second_moment(x, m0)
    m = min(max(m0, low, 0.0), high)
    h = x[1:4] if m0 > 0 and m > 0 else [0.0, 0.0, 0.0]
    norm, top = math.sqrt(sum(c * c for c in h)), radius * m
    if norm > top:
        h = [c * top / norm for c in h]
    values, vectors = np.linalg.eigh(np.array(own))
    values = np.maximum(values, 0.0)
    point = sum(c * c for c in h) / m if m > 0 else 0.0  # tr(h h' / m) [kg m^2]
    room = max(radius**2 * m - point, 0.0) if math.isfinite(radius) else math.inf
    spread = float(values.sum())
    if spread > room:
        values *= room / spread
    (sxx, sxy, sxz), (_, syy, syz), (_, _, szz) = ((vectors * values) @ vectors.T).tolist()
    w = 1.0 / m if m > 0 else 0.0
    hx, hy, hz = h
    sxx, syy, szz = sxx + hx * hx * w, syy + hy * hy * w, szz + hz * hz * w
    sxy, sxz, syz = sxy + hx * hy * w, sxz + hx * hz * w, syz + hy * hz * w
    trace = sxx + syy + szz  # I = tr(Sigma) 1 - Sigma
    return np.array([m, hx, hy, hz, trace - sxx, -sxy, trace - syy, -sxz, -syz, trace - szz])


class EstimatorNumpy:
    """NumPy twin of the compiled ``Estimator``: parameters copied once, ``theta`` (P,) and
    ``s`` (n,) the caller's, written in place. ``lam``, ``kd`` [1/s], ``bound`` [rad/s],
    ``limit`` [N m], ``zone`` [rad/s], all (n,); ``gains``, ``theta0``, ``lo``, ``hi`` (P,);
    ``p`` in 1..10; ``width``, ``dead_zone`` [rad/s]; ``radius`` [m]; ``freeze``,
    ``euclidean`` 0 or 1; ``q4``, ``v4``, ``a4`` ctc-adaptive's stacked RNEA inputs, or None."""

    def __init__(self, theta: np.ndarray, s: np.ndarray, lam: np.ndarray, bound: np.ndarray,
                 kd: np.ndarray, limit: np.ndarray, zone: np.ndarray, gains: np.ndarray,
                 theta0: np.ndarray, lo: np.ndarray, hi: np.ndarray, p: int, width: float,
                 radius: float, dead_zone: float, freeze: int, euclidean: int,
                 q4: np.ndarray | None, v4: np.ndarray | None, a4: np.ndarray | None) -> None:
        fn = "estimator_new"
        n = _size(s)
        vector(fn, "s", s, n)
        if not 1 <= n <= MAX_JOINTS:
            raise SettingsError(f"{fn}: s: expected 1 to {MAX_JOINTS} joints, received {n}",
                                field="s", value=n)
        P = _size(theta)
        vector(fn, "theta", theta, P)
        for name, flag, low, top in (("p", p, 1, INERTIA_COLUMNS), ("freeze", freeze, 0, 1),
                                     ("euclidean", euclidean, 0, 1)):
            if isinstance(flag, bool) or not isinstance(flag, (int, np.integer)) \
                    or not low <= flag <= top:
                raise SettingsError(f"{fn}: {name}: expected an integer in [{low}, {top}], "
                                    f"received {flag!r}", field=name, value=flag)
        if P not in (p, p + 2 * n):
            vector(fn, "theta", theta, p + 2 * n)
        c = {name: vector(fn, name, x, n).copy() for name, x in (
            ("lam", lam), ("bound", bound), ("kd", kd), ("limit", limit), ("zone", zone))}
        c.update((name, vector(fn, name, x, P).copy()) for name, x in (
            ("gains", gains), ("theta0", theta0), ("lo", lo), ("hi", hi)))
        _check(fn, lam=(c["lam"], "finite"), bound=(c["bound"], ">= 0"),
               kd=(c["kd"], "finite"), limit=(c["limit"], ">= 0"), zone=(c["zone"], ">= 0"))
        self._theta, self._s, self._c = theta, s, c
        self._width = _width(fn, width)
        self._radius = _number(fn, "radius", radius, finite=False)
        self._dead_zone = _number(fn, "dead_zone", dead_zone, finite=True)
        _not_negative(fn, radius=radius, dead_zone=dead_zone)
        self._freeze, self._euclidean = bool(freeze), int(euclidean)
        # the update's own checks (gains, bounds, radius against P) on zero gains
        self._gain_dt, self._leak_dt, self._g = np.zeros(P), 0.0, np.zeros(P)
        self._boost, self._decay = 0.0, 1.0
        adapt_update_numpy(theta.copy(), self._g, c["gains"], 0.0, c["theta0"], c["lo"],
                           c["hi"], self._radius)
        stacks = (q4, v4, a4)
        if any(x is None for x in stacks) and not all(x is None for x in stacks):
            raise SettingsError(f"{fn}: q4: expected q4, v4 and a4 all arrays or all None",
                                field="q4", value=None)
        self._stacks = None if q4 is None or v4 is None or a4 is None else (q4, v4, a4)
        self._rows: list[np.ndarray] = []
        #: Samples whose update was skipped for a clipped torque since the last reset.
        self.saturated_samples = 0

    @property
    def size(self) -> int:
        """The number P of estimated parameters."""
        return int(self._theta.shape[0])

    @property
    def samples(self) -> int:
        """Samples recorded since the last reset."""
        return len(self._rows)

    def reset(self, dt: float, leak_dt: float, boost: float, decay: float) -> None:
        """Gains times ``dt`` [s], leak ``leak_dt`` [1], ``theta = theta0``, counts cleared;
        ``theta[0]``'s gain times ``1 + boost`` [1], ``boost`` times ``decay`` [1] (0 to 1)
        after each recorded sample."""
        fn = "Estimator.reset"
        dt_ = _number(fn, "dt", dt, finite=True)
        leak = _number(fn, "leak_dt", leak_dt, finite=True)
        if not dt_ > 0 or leak < 0:
            raise SettingsError(f"{fn}: dt, leak_dt: expected dt > 0 and leak_dt >= 0, received "
                                f"{dt!r}, {leak_dt!r}", field="dt", value=dt)
        extra, fall = _number(fn, "boost", boost, True), _number(fn, "decay", decay, True)
        _not_negative(fn, boost=extra, decay=fall)
        if fall > 1.0:
            raise SettingsError(f"{fn}: decay: expected decay <= 1.0, received {decay!r}",
                                field="decay", value=decay)
        self._gain_dt = self._c["gains"] * dt_
        self._boost, self._decay = extra, fall
        self._leak_dt = leak
        self._theta[:] = self._c["theta0"]
        self._rows = []
        self.saturated_samples = 0

    def _record(self, total: float, ss: float, clipped: int) -> bool:
        """Record the estimate this sample used, update it unless frozen; False if not finite."""
        if not math.isfinite(total):
            return False
        self._rows.append(self._theta.copy())
        if self._freeze and clipped > 0:
            self.saturated_samples += 1
        elif self._dead_zone == 0.0 or ss >= self._dead_zone**2:
            c = self._c
            gain_dt = self._gain_dt.copy()
            gain_dt[0] *= 1.0 + self._boost
            adapt_update_numpy(self._theta, self._g, gain_dt, self._leak_dt,
                               c["theta0"], c["lo"], c["hi"], self._radius)
        self._boost *= self._decay
        return True

    def _built_for(self, method: str, ctc: bool) -> None:
        """SettingsError unless the handle was built for this law's step (``ctc``: ctc-adaptive)."""
        if (self._stacks is not None) != ctc:
            raise SettingsError(f"Estimator.{method}: self: expected an estimator built for "
                                f"this step, received {'sfc' if ctc else 'ctc'}-adaptive's",
                                field="self", value=None)

    def sfc_step(self, tau: np.ndarray, y: np.ndarray, e: np.ndarray, v: np.ndarray,
                 v_d: np.ndarray) -> bool:
        """:func:`payload_step_numpy` with the handle's parameters, then the update."""
        self._built_for("sfc_step", ctc=False)
        c = self._c
        return self._record(*payload_step_numpy(self._s, c["lam"], c["bound"], c["limit"], tau,
                                                y, e, v, v_d, self._theta, self._width,
                                                c["zone"], self._g))

    def sfc_step_split(self, tau: np.ndarray, y: np.ndarray, u: np.ndarray, e: np.ndarray,
                       v: np.ndarray, v_d: np.ndarray) -> bool:
        """:meth:`sfc_step`, the torque from the columns ``y`` and the update from ``u``."""
        self._built_for("sfc_step_split", ctc=False)
        c = self._c
        return self._record(*payload_step_numpy(self._s, c["lam"], c["bound"], c["limit"], tau,
                                                y, e, v, v_d, self._theta, self._width,
                                                c["zone"], self._g, u))

    def ctc_inputs(self, q: np.ndarray, d: np.ndarray, v: np.ndarray, v_d: np.ndarray,
                   a_d: np.ndarray) -> None:
        """:func:`slotine_inputs_numpy` into the handle's ``q4``, ``v4``, ``a4`` and ``s``."""
        self._built_for("ctc_inputs", ctc=True)
        assert self._stacks is not None
        slotine_inputs_numpy(*self._stacks, self._s, self._c["lam"], self._c["kd"],
                             self._euclidean, q, d, v, v_d, a_d)

    def ctc_torque(self, r: np.ndarray, v_d: np.ndarray) -> bool:
        """:func:`slotine_torque_numpy` (``tau`` into ``r[:n]``), then the update."""
        self._built_for("ctc_torque", ctc=True)
        return self._record(*slotine_torque_numpy(self._s, self._c["limit"], r, self._theta, v_d,
                                                  self._width, self._c["zone"], self._g))

    def history(self) -> bytes:
        """The estimate each recorded sample used, samples x P float64 values."""
        return np.array(self._rows, dtype=float).reshape(len(self._rows), self.size).tobytes()


#: The compiled ``Estimator`` or :class:`EstimatorNumpy` (the same arguments).
estimator_new: Callable[..., Any] = native.estimator_new if native is not None else EstimatorNumpy
