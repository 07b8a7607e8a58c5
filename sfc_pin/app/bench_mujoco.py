"""The MuJoCo plant's speed on the reference run against the native plant's."""

from __future__ import annotations

import statistics
import time

import numpy as np

from sfc_pin.control.laws import SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.model.trajectory import paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import Plant
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.simulator import SimulationSettings, simulate

__all__ = ["mujoco_simulation", "reference_run"]


def reference_run(plant: Plant, settings: SimulationSettings) -> tuple[float, SimulationResult]:
    """Wall time [s] and result of the reference run (the paper's bank, eq. (9)) on ``plant``."""
    robot = plant.robot
    ctrl = SFCTrackingController(robot, SectorialFuzzyBank.paper(names=robot.joint_names))
    start = time.perf_counter()
    result = simulate(plant, ctrl, paper_trajectory(), settings, q0=np.zeros(2))
    return time.perf_counter() - start, result


def mujoco_simulation(duration: float = 10.0, repeat: int = 3) -> dict[str, float]:
    """The reference run of ``duration`` [s] on each plant, ``repeat`` times: MuJoCo's (RK4)
    realtime factor, its (RK4, implicitfast) wall-time ratios to native, the median walls [s]."""
    from sfc_pin.simulation.mujoco_plant import MujocoPlant

    robot = load_robot("cicese_arm2")
    friction = Friction.of(robot)
    settings = SimulationSettings(duration=duration)
    plants: dict[str, Plant] = {
        "native": PinocchioPlant(robot, friction),
        "mujoco": MujocoPlant(robot, friction),
        "mujoco_implicitfast": MujocoPlant(robot, friction, integrator="implicitfast")}
    walls: dict[str, list[float]] = {name: [] for name in plants}
    for _ in range(repeat):
        for name, plant in plants.items():
            walls[name].append(reference_run(plant, settings)[0])
    wall = {name: statistics.median(w) for name, w in walls.items()}
    return {"mujoco_sim_realtime_factor": duration / wall["mujoco"],
            "mujoco_vs_native_wall_ratio": wall["mujoco"] / wall["native"],
            "mujoco_implicitfast_vs_native_wall_ratio":
                wall["mujoco_implicitfast"] / wall["native"],
            "native_wall_s": wall["native"], "mujoco_wall_s": wall["mujoco"],
            "mujoco_implicitfast_wall_s": wall["mujoco_implicitfast"]}
