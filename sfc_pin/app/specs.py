"""What the command line and campaign files name in words: trajectories and fuzzy banks.

The library takes typed objects (a Robot, a Trajectory, a bank, a controller); this module
turns the user's words (``default``, ``paper``, a CSV or TOML path) into them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from sfc_pin.control.design import BankDesign, default_motion, design_bank
from sfc_pin.errors import BankSizeError, TrajectoryError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import CsvTrajectory, Trajectory, paper_trajectory

__all__ = ["TRAJECTORY_NAMES", "Motion", "bank_from_spec", "motion_from_spec"]

#: The trajectory words besides a CSV path.
TRAJECTORY_NAMES = ("default", "paper")


@dataclass(frozen=True)
class Motion:
    """A desired motion and where the robot starts.

    Attributes:
        trajectory: The desired joint motion.
        start: Initial joint positions [rad] or [m].
        design: The default fuzzy design fitted to it, when one was made.
        notes: Remarks for the user, one sentence each.
    """

    trajectory: Trajectory
    start: np.ndarray
    design: BankDesign | None = None
    notes: tuple[str, ...] = ()


def motion_from_spec(robot: Robot, spec: str, duration: float) -> Motion:
    """The motion named by ``spec`` over ``duration`` [s]: ``default`` (the default family,
    fitted with its design, starting on the trajectory), ``paper`` (eq. (9), 2 joints,
    starting at rest hanging, as in the paper's experiment) or a CSV path (starting on it)."""
    if spec == "default":
        fitted = default_motion(robot, duration)
        return Motion(fitted.trajectory, fitted.start, fitted.design, fitted.notes)
    if spec == "paper":
        if robot.nv != 2:
            raise TrajectoryError(f"the paper's trajectory, eq. (9), is for 2 joints; robot "
                                  f"{robot.name!r} has {robot.nv}")
        return Motion(paper_trajectory(), np.zeros(2))
    if not spec.lower().endswith(".csv") and not os.path.exists(spec):
        raise TrajectoryError(f"unknown trajectory {spec!r}; expected "
                              f"{', '.join(TRAJECTORY_NAMES)} or a CSV file")
    traj = CsvTrajectory(spec, robot)
    return Motion(traj, traj(0.0).q[0])


def bank_from_spec(robot: Robot, spec: str | None, motion: Motion,
                   duration: float) -> tuple[SectorialFuzzyBank, tuple[str, ...]]:
    """The fuzzy bank named by ``spec`` and the notes of its design: None for the default
    design fitted to ``motion``, ``paper`` for the paper's Sec. 6 bank (2 joints), or a TOML
    file of partitions (joints it leaves out take the default design)."""
    if spec == "paper":
        if robot.nv != 2:
            raise BankSizeError(f"the paper's bank is for 2 joints; robot {robot.name!r} has "
                                f"{robot.nv}", field="sfc", value=spec)
        return SectorialFuzzyBank.paper(names=robot.joint_names), ()
    design = motion.design if motion.design is not None else design_bank(
        robot, motion.trajectory, duration)
    if spec is None:
        return design.bank, design.notes
    from sfc_pin.fuzzy.config import load_bank_toml

    defaults = dict(zip(robot.joint_names, design.bank.partitions, strict=True))
    return load_bank_toml(spec, robot.joint_names, defaults), design.notes
