"""Dynamic identification of a fixed-base robot's link inertias and joint friction: the package
is callable as :func:`identify` (docs/identify.md#the-steps-sfc_pinidentify)."""

from __future__ import annotations

import sys
import types
from typing import Any

from sfc_pin.identify.acquisition import Measurement
from sfc_pin.identify.pipeline import Identification, identify
from sfc_pin.identify.processing import ProcessingSettings
from sfc_pin.identify.truth import TruthPerturbation, truth_urdf

__all__ = ["Identification", "Measurement", "ProcessingSettings", "TruthPerturbation",
           "identify", "truth_urdf"]


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`identify`."""

    def __call__(self, *args: Any, **kwargs: Any) -> Identification:
        return identify(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
