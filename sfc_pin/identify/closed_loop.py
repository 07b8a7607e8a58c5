"""What an identified model is worth in closed loop: ``sfc-pin track TRUTH --model MODEL``."""

from __future__ import annotations

import math
import os

from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec

__all__ = ["tracking_error"]


def tracking_error(truth: str | os.PathLike[str], model: str | os.PathLike[str], controller: str,
                   duration: float = 10.0, *, compensate_friction: bool = True) -> float:
    """Largest joint RMS error [rad] or [m], second half of track's default ``duration`` [s] motion,
    of ``controller`` on URDF ``truth``, ``model`` its model (``compensate_friction``: friction)."""
    spec = RunSpec(robot=RobotSpec(os.fspath(truth), ()), model=os.fspath(model),
                   controller=controller,  # type: ignore[arg-type]
                   duration=duration, compensate_friction=compensate_friction, tolerance=math.pi)
    return float(execute(spec).metrics.rms_error.max())
