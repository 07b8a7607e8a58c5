"""What an identified model is worth in closed loop: ``sfc-pin track TRUTH --model MODEL``."""

from __future__ import annotations

import math
import os

from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec

__all__ = ["tracking_error"]


def tracking_error(truth: str | os.PathLike[str], model: str | os.PathLike[str],
                   controller: str, duration: float = 10.0, *,
                   compensate_friction: bool = True) -> float:
    """The largest joint's RMS tracking error [rad] or [m] over the second half of track's default
    motion for ``duration`` [s], ``controller`` on the robot ``truth`` (a URDF, nothing locked) with
    ``model`` as its model; ``compensate_friction`` adds the model's friction at the desired
    velocity (the whole identified model: its rigid body and its friction)."""
    spec = RunSpec(robot=RobotSpec(os.fspath(truth), ()), model=os.fspath(model),
                   controller=controller,  # type: ignore[arg-type]
                   duration=duration, compensate_friction=compensate_friction,
                   tolerance=math.pi)
    return float(execute(spec).metrics.rms_error.max())
