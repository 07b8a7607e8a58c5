"""Computed-torque baselines with the fuzzy bank's near-origin gains, ``ctc-bounded`` and
``ctc-matched`` (docs/control.md#tracking-laws)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from sfc_pin.control.laws import (
    ComputedTorqueController,
    LawOptions,
    TrackingController,
    _check_bank,
    _gains,
)
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.robot import Robot

__all__ = ["BoundedComputedTorqueController", "MatchedComputedTorqueController", "bank_gains"]


def bank_gains(bank: SectorialFuzzyBank) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bank's near-origin gains and outer bound per joint:
    ``(Kp [1/s^2], Kv [1/s], y2 [rad/s^2])`` with ``Kp = y1 / p1`` of the error,
    ``Kv = y1 / p1`` of the rate and ``y2`` the largest output singleton."""
    parts = bank.partitions
    return (np.array([p.output[0] / p.error[0] for p in parts]),
            np.array([p.output[0] / p.error_rate[0] for p in parts]),
            np.array([p.output[-1] for p in parts]))


class BoundedComputedTorqueController(TrackingController):
    """``u = clip(Kp e + Kv e', -y2, y2)``, ``kp`` [1/s^2], ``kv`` [1/s], y2 [rad/s^2] per joint."""

    name = "ctc-bounded"
    label = "computed torque, bounded"

    def __init__(self, robot: Robot, kp: npt.ArrayLike, kv: npt.ArrayLike,
                 bound: npt.ArrayLike) -> None:
        super().__init__(robot)
        self.kp = _gains("kp", kp, robot)
        self.kv = _gains("kv", kv, robot)
        self.bound = _gains("bound", bound, robot)

    @classmethod
    def from_bank(cls, robot: Robot, bank: SectorialFuzzyBank) -> BoundedComputedTorqueController:
        """The law with the bank's near-origin gains and outer bound (:func:`bank_gains`)."""
        _check_bank(robot, bank)
        return cls(robot, *bank_gains(bank))

    def feedback(self, e: np.ndarray, de: np.ndarray) -> np.ndarray:
        """clip(Kp e + Kv e', -y2, y2) [rad/s^2]."""
        return np.clip(self.kp * e + self.kv * de, -self.bound, self.bound)


class MatchedComputedTorqueController(ComputedTorqueController):
    """Computed torque ``u = Kp e + Kv e'`` with the bank's near-origin gains and no bound."""

    name = "ctc-matched"
    label = "computed torque, matched"
    gains_from = "the fuzzy bank"

    @classmethod
    def from_options(cls, robot: Robot, bank: SectorialFuzzyBank,
                     options: LawOptions) -> TrackingController:
        """The law from the bank (:meth:`from_bank`), not with ``ctc``'s default gains."""
        options.check_gains(cls)
        return cls.from_bank(robot, bank)

    @classmethod
    def from_bank(cls, robot: Robot, bank: SectorialFuzzyBank) -> MatchedComputedTorqueController:
        """The law with the bank's near-origin gains (:func:`bank_gains`)."""
        _check_bank(robot, bank)
        return cls(robot, *bank_gains(bank)[:2])
