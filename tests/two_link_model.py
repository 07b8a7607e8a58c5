"""Closed-form dynamics of the CICESE two-link vertical arm, from its physical parameters.

Independent of Pinocchio and of the URDF: the parameters are the table of the design's
reference setup (Reyes & Kelly 1997), angles from the downward vertical.
"""

from __future__ import annotations

import numpy as np

M1, M2 = 23.902, 3.880          # [kg]
L1 = 0.45                       # [m]
LC1, LC2 = 0.091, 0.048         # [m]
I1, I2 = 1.266, 0.093           # [kg m^2]
G = 9.81                        # [m/s^2]
TAU_MAX = np.array([150.0, 15.0])


def mass_matrix(q: np.ndarray) -> np.ndarray:
    """M(q) [kg m^2]."""
    c2 = np.cos(q[1])
    m11 = M1 * LC1**2 + M2 * (L1**2 + LC2**2 + 2 * L1 * LC2 * c2) + I1 + I2
    m12 = M2 * (LC2**2 + L1 * LC2 * c2) + I2
    m22 = M2 * LC2**2 + I2
    return np.array([[m11, m12], [m12, m22]])


def coriolis_matrix(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C(q, v) from the Christoffel symbols [kg m^2/s]."""
    h = -M2 * L1 * LC2 * np.sin(q[1])
    return np.array([[h * v[1], h * (v[0] + v[1])], [-h * v[0], 0.0]])


def mass_matrix_dot(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """dM/dt along (q, v) [kg m^2/s]."""
    d = -M2 * L1 * LC2 * np.sin(q[1]) * v[1]
    return np.array([[2 * d, d], [d, 0.0]])


def gravity(q: np.ndarray) -> np.ndarray:
    """g(q) [N m]."""
    s12 = np.sin(q[0] + q[1])
    return np.array([(M1 * LC1 + M2 * L1) * G * np.sin(q[0]) + M2 * LC2 * G * s12,
                     M2 * LC2 * G * s12])


def inverse_dynamics(q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """M(q) a + C(q, v) v + g(q) [N m]."""
    return mass_matrix(q) @ a + coriolis_matrix(q, v) @ v + gravity(q)
