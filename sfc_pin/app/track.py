"""Tracking a trajectory on any robot: the work behind ``sfc-pin track``.

:func:`prepare_run` turns the user's choices (robot, trajectory, controller) into the pieces
of a simulation, :func:`run_tracking` runs it, and :func:`track_summary` gives the JSON
summary. Errors are in each joint's unit, RMS over the second half of the run.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.control.design import DEFAULT_OMEGA, BankDesign, design_bank, low_gravity_posture
from sfc_pin.control.laws import ComputedTorqueController, SFCTrackingController, TrackingController
from sfc_pin.errors import SettingsError, TrajectoryError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.loading import load_robot
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import (
    CsvTrajectory,
    Trajectory,
    default_start,
    default_trajectory,
    paper_trajectory,
)
from sfc_pin.simulation.native_plant import PinocchioPlant
from sfc_pin.simulation.plant import Plant
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.simulator import SimulationSettings, simulate


@dataclass(frozen=True)
class TrackingSetup:
    """Everything a tracking run needs.

    Attributes:
        robot: The robot (plant and controller model).
        trajectory: Desired joint motion.
        controller: The control law.
        start: Initial joint positions [rad] or [m].
        settings: Simulation settings.
        plant: The simulated robot.
        design: The default fuzzy design when one was made, else None.
        notes: Remarks to show the user.
    """

    robot: Robot
    plant: Plant
    trajectory: Trajectory
    controller: TrackingController
    start: np.ndarray
    settings: SimulationSettings
    design: BankDesign | None
    notes: tuple[str, ...]


#: Successive shrink factors tried for the default trajectory until the torque bound fits.
DEFAULT_SCALES = (1.0, 0.5, 0.25, 0.125, 0.0625)
#: Smallest output bound y2 a fitted default design may have [rad/s^2] or [m/s^2]: the
#: authority left beyond the nominal motion, against sampling and model errors.
MIN_OUTPUT = 10.0


def fitted_default(robot: Robot, duration: float) -> tuple[Trajectory, BankDesign, float]:
    """The largest default trajectory (scale from DEFAULT_SCALES) whose default design meets
    the a-priori torque bound with y2 >= MIN_OUTPUT; when none does from the robot's default
    start, the same from a low-gravity posture; else the smallest trajectory."""
    first = default_start(robot)
    for start in (first, None):
        if start is None:  # computed only when the robot's own start does not fit
            start = low_gravity_posture(robot, first)
        for scale in DEFAULT_SCALES:
            traj = default_trajectory(robot, start, scale=scale)
            design = design_bank(robot, traj, duration)
            if design.bound_met and design.output_bound.min() >= MIN_OUTPUT:
                return traj, design, scale
    return traj, design, scale


def make_trajectory(robot: Robot, spec: str) -> tuple[Trajectory, np.ndarray]:
    """The trajectory named by ``spec`` (``default``, ``paper`` or a CSV path) and the start
    positions [rad] or [m]: on the trajectory for ``default`` and CSV, at rest hanging
    (zero) for ``paper``, as in the paper's experiment."""
    if spec == "default":
        traj: Trajectory = default_trajectory(robot)
        return traj, traj(0.0).q[0]
    if spec == "paper":
        if robot.nv != 2:
            raise TrajectoryError(f"the paper's trajectory, eq. (9), is for 2 joints; robot "
                                  f"{robot.name!r} has {robot.nv}")
        return paper_trajectory(), np.zeros(2)
    if not spec.lower().endswith(".csv") and not os.path.exists(spec):
        raise TrajectoryError(f"unknown trajectory {spec!r}; expected default, paper or a "
                              "CSV file")
    traj = CsvTrajectory(spec, robot)
    return traj, traj(0.0).q[0]


def prepare_run(robot_spec: str, *, lock: Sequence[str] = (), fixed_base: bool = False,
                trajectory: str = "default", controller: str = "sfc",
                sfc_config: str | None = None, kp: float | None = None,
                kv: float | None = None, duration: float = 10.0, dt: float = 1e-3,
                friction: bool = True, progress: bool = False) -> TrackingSetup:
    """Load the robot and build trajectory, controller and settings for a run.

    ``sfc_config`` is a TOML file of partitions (joints it leaves out take the default
    design) or ``"paper"`` for the paper's bank (2 joints); ``kp`` [1/s^2] and ``kv`` [1/s]
    are the computed-torque gains, by default ``omega^2`` and ``2 omega`` of the default
    design's near-origin frequency.
    """
    settings = SimulationSettings(duration=duration, dt=dt)
    robot = load_robot(robot_spec, lock_joints=lock, fixed_base=fixed_base)
    robot.check_inertia()
    notes: list[str] = []
    design = None
    if trajectory == "default":
        traj, design, scale = fitted_default(robot, duration)
        start = traj(0.0).q[0]
        if scale < 1.0:
            notes.append(f"default trajectory scaled by {scale:g} to fit the torque limits")
    else:
        traj, start = make_trajectory(robot, trajectory)
    ctrl: TrackingController
    if controller == "sfc":
        if sfc_config == "paper":
            bank = SectorialFuzzyBank.paper(names=robot.joint_names) if robot.nv == 2 else None
            if bank is None:
                raise SettingsError(f"the paper's bank is for 2 joints; robot {robot.name!r} "
                                    f"has {robot.nv}")
        else:
            if design is None:
                design = design_bank(robot, traj, duration)
            notes.extend(design.notes)
            bank = design.bank
            if sfc_config is not None:
                from sfc_pin.fuzzy.config import load_bank_toml

                defaults = dict(zip(robot.joint_names, bank.partitions, strict=True))
                bank = load_bank_toml(sfc_config, robot.joint_names, defaults)
        ctrl = SFCTrackingController(robot, bank)
    elif controller == "ctc":
        kp_ = DEFAULT_OMEGA**2 if kp is None else kp
        kv_ = 2.0 * DEFAULT_OMEGA if kv is None else kv
        ctrl = ComputedTorqueController(robot, kp_, kv_)
    else:
        raise SettingsError(f"unknown controller {controller!r}; controllers are: sfc, ctc")
    plant = PinocchioPlant(robot, Friction.of(robot) if friction else None)
    return TrackingSetup(robot=robot, plant=plant, trajectory=traj, controller=ctrl,
                         start=start, settings=settings, design=design, notes=tuple(notes))


def run_tracking(setup: TrackingSetup, progress: bool = False) -> SimulationResult:
    """Simulate the prepared run."""
    label = "sectorial fuzzy" if isinstance(setup.controller, SFCTrackingController) \
        else "computed torque"
    return simulate(setup.plant, setup.controller, setup.trajectory, setup.settings,
                    q0=setup.start, label=label, progress=progress)


def track_summary(result: SimulationResult) -> dict[str, Any]:
    """The JSON summary of a tracking run (errors in joint units over the second half)."""
    metrics = result.metrics().to_dict()
    return {"robot": result.robot, "joints": list(result.joint_names),
            "units": list(result.units), "controller": result.controller,
            "duration_s": float(result.t[-1] + result.dt), "dt_s": result.dt, **metrics}


def summary_table(result: SimulationResult) -> str:
    """A per-joint table of the run's metrics for the terminal."""
    m = result.metrics()
    lines = [f"{result.robot}: {result.controller}, RMS over t >= {m.transient:.3g} s",
             f"{'joint':24s}{'rms err':>12s}{'rel rms':>10s}{'max err':>12s}"
             f"{'peak tau':>11s}{'limit':>9s}{'sat %':>7s}"]
    for i, name in enumerate(result.joint_names):
        unit = result.units[i]
        scale, shown = (180 / np.pi, "deg") if unit == "rad" else (1.0, "m")
        lim = m.torque_limit[i]
        lines.append(f"{name[:23]:24s}{m.rms_error[i] * scale:>8.4f} {shown:3s}"
                     f"{m.relative_rms_error[i]:>10.4f}{m.max_error[i] * scale:>8.4f} "
                     f"{shown:3s}{m.peak_torque[i]:>11.3f}"
                     f"{(f'{lim:.1f}' if np.isfinite(lim) else 'none'):>9s}"
                     f"{100 * m.saturated_fraction[i]:>7.2f}")
    saturated = [f"{n} ({100 * f:.1f} % of samples)" for n, f in
                 zip(result.joint_names, m.saturated_fraction, strict=True) if f > 0]
    if saturated:
        lines.append("torque limits reached by: " + ", ".join(saturated))
    return "\n".join(lines)
