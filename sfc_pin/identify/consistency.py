"""Consistent link parameters for the base parameters (docs/identify.md#physical-consistency)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin
import scipy.optimize

from sfc_pin.errors import SettingsError
from sfc_pin.identify.base import BaseParameters
from sfc_pin.identify.regressor import ParameterLayout

__all__ = ["PRIOR_SPREAD", "ConsistentFit", "consistent_parameters", "is_consistent",
           "log_cholesky", "pseudo_inertia_eigenvalues"]

PRIOR_SPREAD = 1.0  #: The prior's spread toward the URDF, log-Cholesky (logs; [m] off-diagonal).
FRICTION_SPREAD = 10.0  #: The prior's spread on friction [N m s/rad], [N m] and offsets [N m].
COVARIANCE_FLOOR = 1e-10  #: Base parameters' relative std floor (noise-free data keep a weight).
#: The relative floors of the stages before the last (COVARIANCE_FLOOR), while above the data's.
CONTINUATION = (1e-2, 1e-4, 1e-6, 1e-8)
MAX_EVALUATIONS = 400  #: Most residual evaluations of one solve.
TOLERANCE = 1e-12  #: least_squares' tolerances (ftol, xtol, gtol).
EMPTY_BODY = (1e-3, 1e-6)  #: Start of a body inconsistent in the URDF: mass [kg], inertia [kg m^2].


def pseudo_inertia_eigenvalues(dynamic: npt.ArrayLike) -> np.ndarray:
    """Eigenvalues of the pseudo-inertia of ten inertial parameters, ascending."""
    p = pin.PseudoInertia.FromDynamicParameters(np.asarray(dynamic, dtype=float))
    return np.linalg.eigvalsh(p.toMatrix())


def is_consistent(dynamic: npt.ArrayLike) -> bool:
    """Whether ten inertial parameters have a positive definite pseudo-inertia."""
    return bool(pseudo_inertia_eigenvalues(dynamic)[0] > 0)


def log_cholesky(dynamic: npt.ArrayLike) -> np.ndarray:
    """The log-Cholesky parameters (``pin.LogCholeskyParameters`` order: alpha, d1, d2, d3, s12,
    s23, s13, t1, t2, t3) of ten consistent inertial parameters, else SettingsError."""
    j = pin.PseudoInertia.FromDynamicParameters(np.asarray(dynamic, dtype=float)).toMatrix()
    flip = np.eye(4)[::-1]
    try:
        lower = np.linalg.cholesky(flip @ j @ flip)
    except np.linalg.LinAlgError:
        raise SettingsError("inertial parameters: the pseudo-inertia is not positive definite",
                            field="inertia") from None
    u = flip @ lower @ flip  # upper triangular, J = U U^T
    e = u[3, 3]
    return np.array([np.log(e), np.log(u[0, 0] / e), np.log(u[1, 1] / e), np.log(u[2, 2] / e),
                     u[0, 1] / e, u[1, 2] / e, u[0, 2] / e, u[0, 3] / e, u[1, 3] / e, u[2, 3] / e])


@dataclass(frozen=True)
class ConsistentFit:
    """Full parameters, every body physically consistent."""

    parameters: np.ndarray  # the full parameter vector (inertial, viscous, Coulomb, offsets)
    base_residual: float  # largest |B p - beta| / max(|beta|, 1) over the base parameters
    min_eigenvalue: float  # smallest pseudo-inertia eigenvalue over the bodies [kg m^2]
    iterations: int  # evaluations least_squares made


def consistent_parameters(layout: ParameterLayout, base: BaseParameters, beta: npt.ArrayLike,
                          covariance: npt.ArrayLike, nominal: npt.ArrayLike) -> ConsistentFit:
    """Consistent full parameters nearest ``beta`` (of ``covariance``), and ``nominal`` where the
    data leave them free, friction >= 0; SettingsError for shapes not of ``layout``, ``base``."""
    b, cov, nom = (np.asarray(x, dtype=float) for x in (beta, covariance, nominal))
    nb, n = layout.nv, layout.size
    if nom.shape != (n,) or b.shape != (base.count,) or cov.shape != (b.size, b.size):
        raise SettingsError("consistent_parameters: shapes of beta, covariance and nominal do "
                            "not match the layout", field="beta")
    empty = pin.Inertia(EMPTY_BODY[0], np.zeros(3), EMPTY_BODY[1] * np.eye(3)).toDynamicParameters()
    bodies = [nom[10 * i:10 * i + 10] for i in range(nb)]
    theta0 = np.concatenate([log_cholesky(d if is_consistent(d) else empty) for d in bodies])
    x0 = np.concatenate([theta0, np.maximum(nom[layout.n_inertial:], 0.0)])
    lower = np.full(x0.size, -np.inf)
    lower[10 * nb:10 * nb + 2 * nb] = 0.0  # viscous and Coulomb friction >= 0

    def full(x: np.ndarray) -> np.ndarray:
        inertial = [pin.LogCholeskyParameters(x[10 * i:10 * i + 10]).toDynamicParameters()
                    for i in range(nb)]
        return np.concatenate([*inertial, x[10 * nb:]])

    def residual(x: np.ndarray) -> np.ndarray:
        return np.concatenate([to_base @ full(x) - target, (x[:10 * nb] - theta0) / PRIOR_SPREAD,
                               (x[10 * nb:] - x0[10 * nb:]) / FRICTION_SPREAD])

    def jacobian(x: np.ndarray) -> np.ndarray:
        dfull = np.eye(n)
        for i in range(nb):
            lc = pin.LogCholeskyParameters(x[10 * i:10 * i + 10])
            dfull[10 * i:10 * i + 10, 10 * i:10 * i + 10] = lc.calculateJacobian()
        prior = np.diag(np.concatenate([np.full(10 * nb, 1.0 / PRIOR_SPREAD),
                                        np.full(n - 10 * nb, 1.0 / FRICTION_SPREAD)]))
        return np.vstack([to_base @ dfull, prior])

    options: dict[str, Any] = {"jac": jacobian, "x_scale": "jac", "xtol": TOLERANCE,
                               "ftol": TOLERANCE, "gtol": TOLERANCE, "max_nfev": MAX_EVALUATIONS}
    x, evaluations = x0, 0
    big = max(float(np.abs(b).max()), 1.0)
    for spread in (*CONTINUATION, COVARIANCE_FLOOR):
        floor = spread * np.maximum(np.abs(b), spread * big)
        w, u = np.linalg.eigh(0.5 * (cov + cov.T) + np.diag(floor**2))
        root = (u / np.sqrt(w)).T  # root^T root = (cov + floor^2)^-1
        to_base, target = root @ base.matrix(n), root @ b
        solution = scipy.optimize.least_squares(residual, x, method="lm", **options)
        x, evaluations = solution.x, evaluations + int(solution.nfev)
        if np.any(x[10 * nb:12 * nb] < 0):  # friction >= 0: solve again within the bounds
            solution = scipy.optimize.least_squares(
                residual, np.maximum(x, lower), bounds=(lower, np.inf), method="trf", **options)
            x, evaluations = solution.x, evaluations + int(solution.nfev)
        if floor.max() ** 2 <= np.diag(cov).min():
            break  # the data's own spread is reached
    p = full(x)
    eig = min(pseudo_inertia_eigenvalues(p[10 * i:10 * i + 10])[0] for i in range(nb))
    mismatch = np.abs(base.of(p) - b) / np.maximum(np.abs(b), 1.0)
    return ConsistentFit(parameters=p, base_residual=float(np.max(mismatch)),
                         min_eigenvalue=float(eig), iterations=evaluations)
