"""The closed loop's Lyapunov function, paper eq. (5), ``V(e, e') = 1/2 e'^T e' + sum_i int_0^{e_i}
phi_i(xi, 0) d xi``, integrated exactly (phi_i(., 0) is piecewise linear)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from sfc_pin.fuzzy.bank import SectorialFuzzyBank

__all__ = ["LyapunovFunction"]


class LyapunovFunction:
    """V of eq. (5) for a fuzzy bank; units [rad^2/s^2] for rotational joints."""

    def __init__(self, bank: SectorialFuzzyBank) -> None:
        self.bank = bank
        self._tables: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for ctrl, part in zip(bank.controllers, bank.partitions, strict=True):
            nodes = part.error_nodes
            values = np.asarray(ctrl(nodes, np.zeros_like(nodes)), dtype=float)
            # integral from 0 to each node of the piecewise-linear phi(., 0)
            seg = 0.5 * (values[1:] + values[:-1]) * np.diff(nodes)
            cum = np.concatenate([[0.0], np.cumsum(seg)])
            self._tables.append((nodes, values, cum - cum[len(part.error)]))

    def joint_potential(self, e: npt.ArrayLike) -> np.ndarray:
        """Each joint's ``int_0^{e_i} phi_i(xi, 0) d xi``, same shape as ``e``."""
        ea = np.asarray(e, dtype=float)
        out = np.empty_like(ea)
        for i, (x, y, c) in enumerate(self._tables):
            ei = ea[..., i]
            k = np.clip(np.searchsorted(x, ei) - 1, 0, x.size - 2)
            xe = np.minimum(np.maximum(ei, x[0]), x[-1])
            slope = (y[k + 1] - y[k]) / (x[k + 1] - x[k])
            yx = y[k] + slope * (xe - x[k])
            val = c[k] + 0.5 * (y[k] + yx) * (xe - x[k])
            # beyond the outer breakpoints phi(., 0) is constant
            out[..., i] = (val + np.where(ei > x[-1], y[-1] * (ei - x[-1]), 0.0)
                           + np.where(ei < x[0], y[0] * (ei - x[0]), 0.0))
        return out

    def __call__(self, e: npt.ArrayLike, de: npt.ArrayLike) -> np.ndarray:
        """V(e, e') per row ((n,) or (T, n)); e [rad] or [m], e' [rad/s] or [m/s]."""
        kinetic = 0.5 * np.sum(np.asarray(de, dtype=float) ** 2, axis=-1)
        return kinetic + self.joint_potential(e).sum(axis=-1)
