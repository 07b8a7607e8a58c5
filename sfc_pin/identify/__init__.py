"""Dynamic identification of a fixed-base robot: link inertias and joint friction.

From an exciting trajectory (:mod:`~sfc_pin.identify.excitation`) and data taken on a robot
given as the truth (:mod:`~sfc_pin.identify.acquisition`) or read from a log
(:mod:`~sfc_pin.identify.recording`), filtered without lag
(:mod:`~sfc_pin.identify.processing`), fit the base parameters of the regressor
(:mod:`~sfc_pin.identify.regressor`, :mod:`~sfc_pin.identify.base`,
:mod:`~sfc_pin.identify.fit`), make every link physically consistent
(:mod:`~sfc_pin.identify.consistency`), check the prediction on held-out data
(:mod:`~sfc_pin.identify.validation`), and write the identified URDF
(:mod:`~sfc_pin.identify.urdf`). :func:`identify` runs it all
(:mod:`~sfc_pin.identify.pipeline`).

The package module is callable like :func:`identify`: ``sfc_pin.identify(...)`` is the
function, and stays so once a submodule such as ``sfc_pin.identify.base`` has been imported
(importing one sets the package as the attribute of ``sfc_pin``).
"""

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
