"""The plants by name, as ``--plant`` and campaigns take them; optional engines imported lazily."""

from __future__ import annotations

from typing import Literal, get_args

from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.simulation.plant import Plant

__all__ = ["PlantName", "make_plant", "plant_names"]

PlantName = Literal["native", "mujoco"]  #: The names of the plants.


def plant_names() -> tuple[str, ...]:
    """The names :func:`make_plant` accepts (:data:`PlantName`)."""
    return get_args(PlantName)


def make_plant(name: str, robot: Robot, friction: Friction | None = None, *,
               substeps: int = 1, limits: bool = True) -> Plant:
    """The plant ``name`` (:func:`plant_names`) of ``robot``, the rest as :class:`Plant` takes
    them; SettingsError for an unknown name, MissingDependencyError for an engine not installed."""
    if name == "native":
        from sfc_pin.simulation.native_plant import PinocchioPlant
        return PinocchioPlant(robot, friction, substeps=substeps, limits=limits)
    if name == "mujoco":
        from sfc_pin.simulation.mujoco_plant import MujocoPlant  # MissingDependencyError
        return MujocoPlant(robot, friction, substeps=substeps, limits=limits)
    raise SettingsError(f"unknown plant {name!r}; plants are: {', '.join(plant_names())}",
                        field="plant", value=name)
