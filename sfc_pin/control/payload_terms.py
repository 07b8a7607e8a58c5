"""The adaptive laws' per-sample arithmetic around their RNEA calls, compiled or in NumPy.

Each law's step is its Pinocchio calls plus one or two of these; :data:`payload_step`,
:data:`slotine_inputs` and :data:`slotine_torque` are the compiled kernels
(``sfc_pin._kernels``) when they run, else the NumPy twins below, chosen once at import
(:mod:`sfc_pin.kernels`). Both refuse bad arguments with :class:`sfc_pin.errors.InputError`
naming the function and the argument.

- ``payload_step``: ``sfc-adaptive``'s sliding variable, ``Y's`` and ``tau + m_hat Y``;
- ``slotine_inputs`` and ``slotine_torque``: ``ctc-adaptive``'s inputs of its RNEA on four
  stacked copies of the robot, and its torque and ``Y's`` from that RNEA's result
  (:class:`sfc_pin.control.adaptive.AdaptiveComputedTorqueController` gives the identity).

Units: errors [rad], velocities [rad/s], accelerations [rad/s^2], torques [N m], masses [kg],
gains [1/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from sfc_pin.errors import InputError
from sfc_pin.kernels import clip_verdict, native, vector

__all__ = ["payload_step", "payload_step_numpy", "slotine_inputs", "slotine_inputs_numpy",
           "slotine_torque", "slotine_torque_numpy"]

_SQRT2 = math.sqrt(2.0)


def _check(function: str, **arrays: tuple[np.ndarray, str]) -> None:
    """InputError for the first array whose values break its rule: "finite" or ">= 0"."""
    for name, (x, rule) in arrays.items():
        ok = np.isfinite(x) if rule == "finite" else x >= 0
        if not np.all(ok):
            bad = float(x[~ok][0])
            wanted = "finite gains" if rule == "finite" else "values >= 0 (inf allowed)"
            raise InputError(f"{function}: {name}: expected {wanted}, received {bad!r}",
                             field=name, value=bad)


def _mass(function: str, m: Any) -> float:
    is_number = isinstance(m, (int, float, np.integer, np.floating)) and not isinstance(m, bool)
    if not is_number or not math.isfinite(m):
        raise InputError(f"{function}: m: expected a finite mass, received {m!r}", field="m",
                         value=m)
    return float(m)


def payload_step_numpy(s: np.ndarray, lam: np.ndarray, bound: np.ndarray, limit: np.ndarray,
                       tau: np.ndarray, y: np.ndarray, e: np.ndarray, v: np.ndarray,
                       v_d: np.ndarray, m: float) -> tuple[float, float, int]:
    """NumPy twin of the compiled ``payload_step``, the payload terms of a ``sfc-adaptive``
    sample (arrays of shape (n,)):

    - ``s = clip(lam e + (v_d - v), -bound, bound)`` [rad/s] (NaN stays NaN), written to ``s``;
    - ``tau += m y`` in place (``tau`` [N m] the nominal torque, ``y`` the unit payload's
      [N m / kg], ``m`` [kg]);
    - returns ``(y's, s's, clipped)`` with ``clipped`` the torque clip's result for the new
      ``tau`` against ``limit`` [N m] (1 some value beyond, 0 none, -1 a NaN).

    ``lam`` [1/s] finite, ``bound`` and ``limit`` >= 0 (inf allowed); InputError otherwise.
    """
    fn = "payload_step"
    n = np.shape(s)[0] if np.ndim(s) == 1 else -1
    for name, x in (("s", s), ("lam", lam), ("bound", bound), ("limit", limit), ("tau", tau),
                    ("y", y), ("e", e), ("v", v), ("v_d", v_d)):
        vector(fn, name, x, n)
    _check(fn, lam=(lam, "finite"), bound=(bound, ">= 0"), limit=(limit, ">= 0"))
    mass = _mass(fn, m)
    raw = lam * e + (v_d - v)
    s[:] = np.where(raw > bound, bound, np.where(raw < -bound, -bound, raw))
    ys, ss = float(y @ s), float(s @ s)
    tau += mass * y
    return ys, ss, clip_verdict(tau, limit)


def slotine_inputs_numpy(q4: np.ndarray, v4: np.ndarray, a4: np.ndarray, s: np.ndarray,
                         lam: np.ndarray, kd: np.ndarray, euclidean: int, q: np.ndarray,
                         d: np.ndarray, v: np.ndarray, v_d: np.ndarray, a_d: np.ndarray) -> None:
    """NumPy twin of the compiled ``slotine_inputs``: the inputs of ``ctc-adaptive``'s RNEA
    on four stacked copies A, B, C, D of the robot, written to ``q4``, ``v4``, ``a4``, and its
    sliding variable, written to ``s``.

    With ``e = d - q`` when ``euclidean`` is 1 (``q`` and ``d = q_d`` of size n), else
    ``e = d`` (``d`` the error from ``pin.difference``): ``v_r = v_d + lam e``,
    ``s = lam e + (v_d - v)``, ``a_r = a_d + lam (v_d - v)``; ``q4 = [q, q, q, q]``,
    ``v4 = [x1, x1, x2, x2]`` with ``x1 = v + v_r/8``, ``x2 = sqrt2 (v - v_r/8)``,
    ``a4 = [(a_r + kd s)/2, a_r/2, 0, 0]``. ``lam``, ``kd`` [1/s] finite.
    """
    fn = "slotine_inputs"
    if isinstance(euclidean, bool) or euclidean not in (0, 1):
        raise InputError(f"{fn}: euclidean: expected an integer in [0, 1], received "
                         f"{euclidean!r}", field="euclidean", value=euclidean)
    n = np.shape(s)[0] if np.ndim(s) == 1 else -1
    for name, x in (("s", s), ("lam", lam), ("kd", kd), ("d", d), ("v", v), ("v_d", v_d),
                    ("a_d", a_d)):
        vector(fn, name, x, n)
    nq = n if euclidean else (np.shape(q)[0] if np.ndim(q) == 1 else -1)
    vector(fn, "q", q, nq)
    for name, x, size in (("q4", q4, 4 * nq), ("v4", v4, 4 * n), ("a4", a4, 4 * n)):
        vector(fn, name, x, size)
    _check(fn, lam=(lam, "finite"), kd=(kd, "finite"))
    e = d - q if euclidean else d
    rate = v_d - v
    v_r = v_d + lam * e
    s[:] = lam * e + rate
    a_r = a_d + lam * rate
    x1, x2 = v + 0.125 * v_r, _SQRT2 * (v - 0.125 * v_r)
    q4[:] = np.tile(q, 4)
    v4[:] = np.concatenate([x1, x1, x2, x2])
    a4[:] = np.concatenate([0.5 * (a_r + kd * s), 0.5 * a_r, np.zeros(2 * n)])


def slotine_torque_numpy(s: np.ndarray, limit: np.ndarray, r: np.ndarray,
                         m: float) -> tuple[float, float, int]:
    """NumPy twin of the compiled ``slotine_torque``: from the stacked RNEA's result
    ``r = [rA, rB, rC, rD]`` (size 4 n), ``Y = 2 (rB + rD)`` [N m / kg] and
    ``tau = (2 rA - rC) + m Y`` [N m], written to ``r[:n]``; returns ``(Y's, s's, clipped)``,
    ``clipped`` the torque clip's result for ``tau`` against ``limit`` (>= 0, inf allowed).
    """
    fn = "slotine_torque"
    n = np.shape(s)[0] if np.ndim(s) == 1 else -1
    vector(fn, "s", s, n)
    vector(fn, "limit", limit, n)
    vector(fn, "r", r, 4 * n)
    _check(fn, limit=(limit, ">= 0"))
    mass = _mass(fn, m)
    y = 2.0 * (r[n:2 * n] + r[3 * n:])
    r[:n] = (2.0 * r[:n] - r[2 * n:3 * n]) + mass * y
    return float(y @ s), float(s @ s), clip_verdict(r[:n], limit)


#: ``payload_step(s, lam, bound, limit, tau, y, e, v, v_d, m) -> (y's, s's, clipped)``.
payload_step: Callable[..., tuple[float, float, int]] = (
    native.payload_step if native is not None else payload_step_numpy)
#: ``slotine_inputs(q4, v4, a4, s, lam, kd, euclidean, q, d, v, v_d, a_d) -> None``.
slotine_inputs: Callable[..., None] = (
    native.slotine_inputs if native is not None else slotine_inputs_numpy)
#: ``slotine_torque(s, limit, r, m) -> (y's, s's, clipped)``.
slotine_torque: Callable[..., tuple[float, float, int]] = (
    native.slotine_torque if native is not None else slotine_torque_numpy)
