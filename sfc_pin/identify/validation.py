"""Torque prediction on held-out data, where each joint slides (as in the fit: its dry
friction is unknown where it sticks)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.identify.processing import Samples
from sfc_pin.identify.regressor import regressor
from sfc_pin.model.robot import Robot

__all__ = ["Validation", "validate"]


@dataclass(frozen=True)
class Validation:
    """Measured and predicted torques on held-out samples.

    Attributes:
        t: Times [s], shape (K,).
        measured: Measured torques [N m] or [N], shape (K, nv).
        predicted: The identified model's torques [N m], shape (K, nv).
        nominal: The URDF's own torques [N m], shape (K, nv).
        rms_torque: Per joint RMS of measured minus predicted [N m] (sliding samples).
        nominal_rms_torque: Per joint RMS of measured minus the URDF's [N m].
        relative_rms_torque: ``rms_torque`` over the RMS of the measured torque.
        nominal_relative_rms_torque: ``nominal_rms_torque`` over the same.
        unfiltered_rms_torque: Per joint RMS of the recorded (unfiltered) torques minus the
            prediction [N m] (with the noise and the feedback's encoder-driven torque).
    """

    t: np.ndarray
    measured: np.ndarray
    predicted: np.ndarray
    nominal: np.ndarray
    rms_torque: np.ndarray
    nominal_rms_torque: np.ndarray
    relative_rms_torque: np.ndarray
    nominal_relative_rms_torque: np.ndarray
    unfiltered_rms_torque: np.ndarray


def _rms(x: np.ndarray, sliding: np.ndarray) -> np.ndarray:
    """Per joint RMS of ``x`` over the sliding samples [N m]."""
    count = np.maximum(sliding.sum(axis=0), 1)
    return np.asarray(np.sqrt(np.sum(np.where(sliding, x, 0.0) ** 2, axis=0) / count))


def validate(robot: Robot, samples: Samples, identified: npt.ArrayLike,
             nominal: npt.ArrayLike) -> Validation:
    """Compare the torques that the full parameters ``identified`` and ``nominal`` predict
    at the held-out ``samples`` with the measured ones."""
    y = regressor(robot, samples.q, samples.v, samples.a, coulomb=samples.coulomb)
    predicted = (y @ np.asarray(identified, dtype=float)).reshape(-1, robot.nv)
    urdf = (y @ np.asarray(nominal, dtype=float)).reshape(-1, robot.nv)
    sliding = samples.sliding
    scale = np.maximum(_rms(samples.tau, sliding), 1e-300)
    rms = _rms(samples.tau - predicted, sliding)
    nominal_rms = _rms(samples.tau - urdf, sliding)
    return Validation(t=samples.t, measured=samples.tau, predicted=predicted, nominal=urdf,
                      rms_torque=rms, nominal_rms_torque=nominal_rms,
                      relative_rms_torque=rms / scale,
                      nominal_relative_rms_torque=nominal_rms / scale,
                      unfiltered_rms_torque=_rms(samples.tau_raw - predicted, sliding))
