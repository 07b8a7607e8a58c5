"""The paper's experiment: the reference run for both controllers on the CICESE arm.

Computed torque gets the largest fixed gains whose commanded torques stay inside the limits
on this run (critically damped, ``kp = w^2``, ``kv = 2 w`` per joint, found by bisection on
a common ``w`` and then on each joint's ``w``); the sectorial fuzzy controller uses the
paper's Sec. 6 partitions. Both start at rest hanging down, ``q(0) = 0``, against eq. (9),
with the arm's friction in the plant (never compensated).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.control.laws import ComputedTorqueController, SFCTrackingController
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import ARM_URDF, load_robot
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import Trajectory, paper_trajectory
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import Plant
from sfc_pin.simulation.result import SimulationResult, TrackingMetrics
from sfc_pin.simulation.simulator import (
    SimulationSettings,
    StopCondition,
    simulate,
    stop_on_saturation,
)

__all__ = [
    "GAIN_SEARCH_RANGE",
    "GAIN_SEARCH_TOLERANCE",
    "TRANSIENT",
    "ExperimentOutcome",
    "comparison_table",
    "run_paper_experiment",
    "search_ctc_gains"
]

#: Errors are evaluated after this initial transient [s] (reference setup).
TRANSIENT = 2.0
#: Search interval of the computed-torque natural frequency w [rad/s].
GAIN_SEARCH_RANGE = (0.5, 400.0)
#: Relative width at which the bisection on w stops.
GAIN_SEARCH_TOLERANCE = 0.01


@dataclass(frozen=True)
class ExperimentOutcome:
    """Both controllers' runs of the reference experiment.

    Attributes:
        sfc: The sectorial fuzzy controller's run.
        ctc: The computed-torque run at the gains found.
        kp: Computed-torque position gains [1/s^2].
        kv: Computed-torque velocity gains [1/s].
        bank: The fuzzy bank used.
        wall_time: Wall-clock time of the whole experiment, search included [s].
        search_runs: Number of simulations the gain search made.
    """

    sfc: SimulationResult
    ctc: SimulationResult
    kp: np.ndarray
    kv: np.ndarray
    bank: SectorialFuzzyBank
    wall_time: float
    search_runs: int

    def metrics(self) -> tuple[TrackingMetrics, TrackingMetrics]:
        """(SFC, CTC) metrics over t >= TRANSIENT."""
        return self.sfc.metrics(TRANSIENT), self.ctc.metrics(TRANSIENT)

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary: errors in degrees over t >= 2 s, torques [N m], gains."""
        sfc, ctc = self.metrics()
        deg = np.ones(2, dtype=bool)
        out_sfc = sfc.to_dict(degrees=deg)
        out_ctc = ctc.to_dict(degrees=deg)
        for d in (out_sfc, out_ctc):
            d.pop("transient_s")
        out_ctc["kp"] = self.kp.tolist()
        out_ctc["kv"] = self.kv.tolist()
        return {"sfc": out_sfc, "ctc": out_ctc, "transient_s": TRANSIENT,
                "duration_s": float(self.sfc.t[-1] + self.sfc.dt), "dt_s": self.sfc.dt,
                "wall_time_s": self.wall_time, "gain_search_runs": self.search_runs}


def _ctc_run(robot: Robot, plant: Plant, trajectory: Trajectory, settings: SimulationSettings,
             omega: np.ndarray, stop: StopCondition | None = None) -> SimulationResult:
    ctrl = ComputedTorqueController(robot, omega**2, 2.0 * omega)
    return simulate(plant, ctrl, trajectory, settings, stop=stop, label="computed torque")


def search_ctc_gains(robot: Robot, plant: Plant, trajectory: Trajectory,
                     settings: SimulationSettings) -> tuple[np.ndarray, int]:
    """Largest natural frequencies w [rad/s] per joint keeping every commanded torque
    inside its limit over the run; returns (w, number of runs)."""
    probe = dataclasses.replace(settings, saturate=True)
    stop = stop_on_saturation(plant.effort_limit)
    runs = 0

    def feasible(omega: np.ndarray) -> bool:
        nonlocal runs
        runs += 1
        return _ctc_run(robot, plant, trajectory, probe, omega, stop).completed

    def bisect(make: Any, lo: float, hi: float) -> float:
        if not feasible(make(lo)):
            return lo
        while hi / lo > 1.0 + GAIN_SEARCH_TOLERANCE:
            mid = float(np.sqrt(lo * hi))
            lo, hi = (mid, hi) if feasible(make(mid)) else (lo, mid)
        return lo

    n = robot.nv
    lo, hi = GAIN_SEARCH_RANGE
    common = bisect(lambda w: np.full(n, w), lo, hi)
    omega = np.full(n, common)
    for j in range(n):
        def make(w: float, j: int = j) -> np.ndarray:
            trial = omega.copy()
            trial[j] = w
            return trial
        omega[j] = bisect(make, common, hi)
    return omega, runs


def run_paper_experiment(duration: float = 10.0, dt: float = 1e-3, *,
                         progress: bool = False) -> ExperimentOutcome:
    """Run the reference experiment (durations [s]) and return both runs."""
    start = time.perf_counter()
    robot = load_robot(ARM_URDF)
    settings = SimulationSettings(duration=duration, dt=dt)
    plant = PinocchioPlant(robot, Friction.of(robot))
    trajectory = paper_trajectory()
    bank = SectorialFuzzyBank.paper(names=robot.joint_names)
    sfc = simulate(plant, SFCTrackingController(robot, bank), trajectory, settings,
                   label="sectorial fuzzy", progress=progress)
    omega, runs = search_ctc_gains(robot, plant, trajectory, settings)
    ctc = _ctc_run(robot, plant, trajectory, settings, omega)
    return ExperimentOutcome(sfc=sfc, ctc=ctc, kp=omega**2, kv=2.0 * omega, bank=bank,
                             wall_time=time.perf_counter() - start, search_runs=runs)


def comparison_table(outcome: ExperimentOutcome) -> str:
    """A terminal table comparing both controllers (errors in degrees, torques [N m])."""
    sfc, ctc = outcome.metrics()
    names = outcome.sfc.joint_names
    rows = [f"{'':28s}" + "".join(f"{c + ' ' + j:>22s}" for c in ("SFC", "CTC")
                                  for j in names)]

    def line(label: str, a: np.ndarray, b: np.ndarray, fmt: str) -> str:
        return f"{label:28s}" + "".join(f"{x:>22{fmt}}" for x in (*a, *b))

    deg = 180.0 / np.pi
    rows.append(line(f"RMS error t>={TRANSIENT:g}s [deg]", sfc.rms_error * deg,
                     ctc.rms_error * deg, ".3f"))
    rows.append(line(f"max error t>={TRANSIENT:g}s [deg]", sfc.max_error * deg,
                     ctc.max_error * deg, ".3f"))
    rows.append(line("peak torque [N m]", sfc.peak_torque, ctc.peak_torque, ".2f"))
    rows.append(line("torque limit [N m]", sfc.torque_limit, ctc.torque_limit, ".0f"))
    rows.append(line("saturated samples [%]", 100 * sfc.saturated_fraction,
                     100 * ctc.saturated_fraction, ".2f"))
    gains = ", ".join(f"{j}: kp = {p:.1f} 1/s^2, kv = {v:.2f} 1/s"
                      for j, p, v in zip(names, outcome.kp, outcome.kv, strict=True))
    rows.append(f"computed-torque gains (largest inside the limits): {gains}")
    rows.append(f"wall time {outcome.wall_time:.2f} s, {outcome.search_runs} gain-search runs")
    return "\n".join(rows)
