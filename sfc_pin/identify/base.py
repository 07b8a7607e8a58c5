"""Base parameters: the combinations the torques determine (docs/identify.md#base-parameters)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from sfc_pin.identify.regressor import layout_of, regressor
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import DEFAULT_VELOCITY_LIMIT, position_range

__all__ = ["RANK_TOLERANCE", "BaseParameters", "base_parameters", "random_states"]

RANK_TOLERANCE = 1e-9  #: Relative size of a pivot of R below which a column is dependent.
ZERO_COLUMN = 1e-10  #: Norm of a regressor column, relative to the largest, below which it is 0.
STATES_PER_PARAMETER = 4  #: States the regressor is stacked over, per full parameter.


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a robot's full parameter vector (SI units of their columns)."""

    columns: np.ndarray  # indices of the full parameters kept as base columns (pivot order)
    dependent: np.ndarray  # indices of the other full parameters
    combination: np.ndarray  # K, shape (r, n - r): beta = p[columns] + K p[dependent]
    names: tuple[str, ...]  # per base parameter its leading full one, "+ ..." if others join
    tolerance: float  # the rank tolerance used (relative pivot size)
    method: str  # how they were found, in words

    @property
    def count(self) -> int:
        """Number of base parameters."""
        return int(self.columns.size)

    def of(self, full: npt.ArrayLike) -> np.ndarray:
        """The base parameters of full parameters ``full`` (one vector or rows)."""
        p = np.asarray(full, dtype=float)
        return p[..., self.columns] + p[..., self.dependent] @ self.combination.T

    def matrix(self, size: int) -> np.ndarray:
        """The (r, size) matrix that maps full parameters to base parameters."""
        out = np.zeros((self.count, size))
        out[:, self.columns] = np.eye(self.count)
        out[:, self.dependent] = self.combination
        return out


def random_states(robot: Robot, samples: int, seed: int = 0
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``samples`` random joint positions [rad] or [m] in the ranges, velocities [rad/s] and
    accelerations [rad/s^2] up to each joint's velocity limit (per second)."""
    rng = np.random.default_rng(seed)
    lo, hi = position_range(robot)
    vmax = np.array([j.velocity_limit or DEFAULT_VELOCITY_LIMIT[j.unit] for j in robot.joints])
    q = rng.uniform(lo, hi, (samples, robot.nv))
    v = rng.uniform(-1, 1, (samples, robot.nv)) * vmax
    a = rng.uniform(-1, 1, (samples, robot.nv)) * vmax
    return q, v, a


def base_parameters(robot: Robot, seed: int = 0,
                    tolerance: float = RANK_TOLERANCE) -> BaseParameters:
    """The base parameters of ``robot``; ``tolerance``: relative pivot size of the rank."""
    layout = layout_of(robot)
    samples = max(STATES_PER_PARAMETER * layout.size // robot.nv, 20)
    y = regressor(robot, *random_states(robot, samples, seed))
    norms = np.linalg.norm(y, axis=0)
    # a column of round-off alone is zero, not scaled up to look independent
    live = norms > ZERO_COLUMN * norms.max()
    scale = np.where(live, norms, 1.0)
    _, r, pivots = scipy.linalg.qr(np.where(live, y / scale, 0.0), mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    rank = int(np.sum(diag > tolerance * diag[0]))
    columns, dependent = pivots[:rank], pivots[rank:]
    # scaled columns: Y_d / s_d = (Y_b / s_b) R11^-1 R12  =>  K = diag(1/s_b) R11^-1 R12 diag(s_d)
    k = scipy.linalg.solve_triangular(r[:rank, :rank], r[:rank, rank:])
    k = k / scale[columns][:, None] * scale[dependent][None, :]
    k[np.abs(k) < 1e-12 * max(1.0, float(np.abs(k).max(initial=0.0)))] = 0.0
    names = tuple(layout.names[col] + (" + ..." if np.any(k[i] != 0) else "")
                  for i, col in enumerate(columns))
    return BaseParameters(
        columns=columns, dependent=dependent, combination=k, names=names, tolerance=tolerance,
        method=(f"QR with column pivoting of the regressor stacked over {samples} random states "
                f"(columns scaled to unit norm, those below {ZERO_COLUMN:g} of the largest taken "
                f"as zero), rank = pivots above {tolerance:g} times the largest"))
