"""Weighted least squares of the base parameters where the joints slide (docs/identify.md#fit)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.errors import SettingsError

__all__ = ["STICTION_SPEED", "BaseFit", "fit_base"]

STICTION_SPEED = 0.05  #: Joint speed [rad/s] or [m/s] below which its rows are not fitted.


@dataclass(frozen=True)
class BaseFit:
    """The base parameters fitted to torques (SI units of their columns)."""

    beta: np.ndarray  # the base parameters
    covariance: np.ndarray  # their covariance, shape (r, r)
    std: np.ndarray  # their standard deviations
    joint_std: np.ndarray  # each joint's residual std [N m] or [N] (its weight's inverse)
    rows: int  # rows fitted (samples times joints, slow rows left out)
    condition: float  # condition number of the weighted base regressor


def fit_base(y_base: npt.ArrayLike, tau: npt.ArrayLike, sliding: npt.ArrayLike, nv: int) -> BaseFit:
    """Fit the base parameters to torques ``tau`` (T, nv) [N m] or [N] by the base regressor
    ``y_base`` (T nv, r) on the rows where ``sliding`` (T, nv) (:attr:`Samples.sliding`)."""
    y = np.asarray(y_base, dtype=float)
    t = np.asarray(tau, dtype=float).reshape(-1)
    keep = np.asarray(sliding, dtype=bool).reshape(-1)
    if y.shape[0] != t.size or keep.size != t.size:
        raise SettingsError(f"regressor rows {y.shape[0]}, torques {t.size}, velocities "
                            f"{keep.size}: expected one row per joint and sample", field="tau")
    joint = np.tile(np.arange(nv), t.size // nv)[keep]
    y, t = y[keep], t[keep]
    if y.shape[0] < y.shape[1]:
        raise SettingsError(f"{y.shape[0]} torque rows for {y.shape[1]} base parameters: "
                            "record a longer or richer motion", field="tau", value=y.shape[0])

    def joint_rms(residual: np.ndarray) -> np.ndarray:
        return np.array([np.sqrt(np.mean(residual[joint == i] ** 2)) if np.any(joint == i)
                         else 0.0 for i in range(nv)])

    beta = np.linalg.lstsq(y, t, rcond=None)[0]
    floor = max(1e-9 * float(np.sqrt(np.mean(t**2))), 1e-12)  # [N m]: zero torques too
    sigma = np.maximum(joint_rms(t - y @ beta), floor)
    w = 1.0 / sigma[joint]
    yw = y * w[:, None]
    beta = np.linalg.lstsq(yw, t * w, rcond=None)[0]
    residual = t - y @ beta
    dof = max(y.shape[0] - y.shape[1], 1)
    scale = float(np.sum((residual * w) ** 2) / dof)
    _u, s, vt = np.linalg.svd(yw, full_matrices=False)
    # matrix_rank's rank: a parameter the motion leaves free has an infinite variance
    rank = int(np.sum(s > s[0] * max(yw.shape) * np.finfo(float).eps))
    if rank < y.shape[1]:
        raise SettingsError(f"the motion excites {rank} of the {y.shape[1]} base parameters "
                            "(its regressor is rank-deficient): record a longer or richer "
                            "motion", field="tau", value=rank)
    covariance = (vt.T / s**2) @ vt * scale
    return BaseFit(beta=beta, covariance=covariance, std=np.sqrt(np.diag(covariance)),
                   joint_std=joint_rms(residual), rows=int(y.shape[0]),
                   condition=float(s[0] / s[-1]))
