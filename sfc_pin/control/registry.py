"""The tracking laws by name, as ``--controller`` and campaign files accept them, each built
from the robot, the bank and the run's :class:`~sfc_pin.control.laws.LawOptions`."""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Literal, get_args

import numpy.typing as npt

from sfc_pin.control.adaptive import AdaptiveComputedTorqueController, AdaptiveSFCController
from sfc_pin.control.baselines import (
    BoundedComputedTorqueController,
    MatchedComputedTorqueController,
)
from sfc_pin.control.laws import (
    ComputedTorqueController,
    LawOptions,
    SFCTrackingController,
    TrackingController,
)
from sfc_pin.control.noise import SensorNoise
from sfc_pin.errors import SettingsError, UnknownNameError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.values import flag

__all__ = ["ESTIMATING_LAWS", "LAWS", "LAW_LABELS", "LawName", "LawOptions", "check_estimates",
           "check_gains", "controller_names", "make_controller"]

#: The names of the laws.
LawName = Literal["sfc", "ctc", "ctc-bounded", "ctc-matched", "sfc-adaptive", "ctc-adaptive"]

#: Each law's class by its name (:attr:`TrackingController.name`), in :data:`LawName` order.
LAWS: Mapping[str, type[TrackingController]] = MappingProxyType({law.name: law for law in (
    SFCTrackingController, ComputedTorqueController, BoundedComputedTorqueController,
    MatchedComputedTorqueController, AdaptiveSFCController, AdaptiveComputedTorqueController)})

#: The laws that estimate an unknown payload online (their default bank is not sized for one).
ESTIMATING_LAWS: frozenset[str] = frozenset({AdaptiveSFCController.name,
                                             AdaptiveComputedTorqueController.name})

#: How each law is shown in tables, figures and results (:attr:`TrackingController.label`).
LAW_LABELS: Mapping[str, str] = MappingProxyType({n: law.label for n, law in LAWS.items()})

if tuple(LAWS) != get_args(LawName):
    raise AssertionError("the registry's laws disagree with LawName")  # pragma: no cover


def check_estimates(name: str, estimate_friction: object, estimate_com: object,
                    estimate_inertia: object = False) -> None:
    """SettingsError unless the flags are booleans and asked only of :data:`ESTIMATING_LAWS`."""
    for field, value in (("estimate_friction", estimate_friction),
                         ("estimate_com", estimate_com), ("estimate_inertia", estimate_inertia)):
        flag(field, value)
    for field, what, asked in (("estimate_com", "centre of mass", estimate_com),
                               ("estimate_inertia", "inertia", estimate_inertia)):
        if asked and name not in ESTIMATING_LAWS:
            raise SettingsError(f"{field}: {name} estimates nothing; the payload's {what} "
                                f"is estimated by {' and '.join(sorted(ESTIMATING_LAWS))}",
                                field=field, value=True)


def check_gains(name: str, kp: object, kv: object) -> None:
    """SettingsError (field ``kp``) for gains given to the law ``name`` that takes its own."""
    LawOptions(kp, kv).check_gains(LAWS[name])  # type: ignore[arg-type]


def controller_names() -> tuple[str, ...]:
    """The names :func:`make_controller` accepts (:data:`LawName`)."""
    return get_args(LawName)


def make_controller(name: str, robot: Robot, bank: SectorialFuzzyBank, *,
                    kp: npt.ArrayLike | None = None, kv: npt.ArrayLike | None = None,
                    frame: str | None = None, compensate: Friction | None = None,
                    noise: SensorNoise | None = None, estimate_friction: bool = True,
                    estimate_com: bool = False, estimate_inertia: bool = False,
                    mass_bounds: tuple[float, float] | None = None) -> TrackingController:
    """The law ``name`` (:func:`controller_names`) on ``robot`` with the fuzzy ``bank``; ``kp``
    to ``mass_bounds`` as in :class:`LawOptions`; ``compensate`` a friction model whose
    feed-forward is added (:mod:`sfc_pin.control.friction_compensation`). UnknownNameError for
    an unknown ``name``, SettingsError (``field`` names it) for gains or estimates refused."""
    cls = LAWS.get(name)
    if cls is None:
        raise UnknownNameError(f"unknown controller {name!r}; controllers are: "
                               f"{', '.join(LAWS)}", field="controller", value=name,
                               known=list(LAWS))
    check_estimates(name, estimate_friction, estimate_com, estimate_inertia)
    law = cls.from_options(robot, bank, LawOptions(kp, kv, frame, noise, estimate_friction,
                                                   estimate_com, estimate_inertia, mass_bounds))
    if compensate is None:
        return law
    from sfc_pin.control.friction_compensation import FrictionCompensated

    return FrictionCompensated(law, compensate)
