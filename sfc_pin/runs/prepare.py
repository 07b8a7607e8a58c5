"""A run's robot, motion and fuzzy bank, checked once (:func:`prepare`, per :func:`context_key`)."""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.control.design import BankDesign, default_motion, design_bank, motion_payload
from sfc_pin.control.registry import ESTIMATING_LAWS
from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import CsvTrajectory, Trajectory, check_limits, paper_trajectory
from sfc_pin.runs.spec import TRAJECTORY_WORDS, RunSpec

__all__ = ["ContextKey", "RobotContext", "check_same_joints", "context_key", "load_model",
           "prepare", "resolve_bank", "resolve_motion"]

@dataclass(frozen=True)
class RobotContext:
    """What the runs on one robot, motion and bank share: the laws' ``robot`` and ``friction``,
    the ``trajectory`` and its ``start`` [rad] or [m] (read-only), the ``bank`` and its default
    ``design``, ``notes``, the plant's ``plant_robot`` and ``plant_friction`` (None: the laws')
    and ``mass_bound`` [kg], the bound of an adaptive law's payload estimate (inf: none)."""

    robot: Robot
    trajectory: Trajectory
    start: np.ndarray
    bank: SectorialFuzzyBank
    design: BankDesign | None
    friction: Friction
    notes: tuple[str, ...] = ()
    plant_robot: Robot | None = None
    plant_friction: Friction | None = None
    mass_bound: float = float("inf")

    @property
    def simulated(self) -> Robot:
        """The robot the plant simulates (before the imperfections)."""
        return self.robot if self.plant_robot is None else self.plant_robot

    @property
    def simulated_friction(self) -> Friction:
        """The friction of :attr:`simulated` (before the imperfections)."""
        return self.friction if self.plant_friction is None else self.plant_friction


def resolve_motion(robot: Robot, spec: RunSpec, **design: Any
                   ) -> tuple[Trajectory, np.ndarray, BankDesign | None, tuple[str, ...]]:
    """``spec``'s motion over its duration [s], its start [rad] or [m], the default design
    fitted to it (``default`` only; ``design``: :func:`design_bank`'s keywords), its notes."""
    word, kind = spec.trajectory, spec.trajectory_kind
    traj: Trajectory
    notes: tuple[str, ...] = ()
    if word == "default":
        fitted = default_motion(robot, spec.duration, **design)
        return fitted.trajectory, fitted.start, fitted.design, fitted.notes
    if word == "paper":
        if robot.nv != 2:
            raise SettingsError(f"the paper's trajectory, eq. (9), is for 2 joints; robot "
                                f"{robot.name!r} has {robot.nv}")
        return paper_trajectory(), np.zeros(2), None, ()
    if kind == "waypoints":
        from sfc_pin.model.waypoints import WaypointTrajectory

        traj = WaypointTrajectory.from_csv(word, robot)
    elif kind == "cartesian":
        from sfc_pin.model.cartesian import CartesianTrajectory

        assert spec.frame is not None  # RunSpec checks it
        cart = CartesianTrajectory.from_csv(word, robot, spec.frame)
        traj, notes = cart, (f"differential IK of the {spec.frame} path: largest residual "
                             f"{1e3 * cart.ik_residual.position:.3g} mm",)
    elif not word.lower().endswith(".csv") and not os.path.exists(word):
        raise SettingsError(f"unknown trajectory {word!r}; expected "
                            f"{', '.join(TRAJECTORY_WORDS)} or a CSV file")
    else:
        traj = CsvTrajectory(word, robot)
    return traj, traj(0.0).q[0], None, notes


def resolve_bank(robot: Robot, word: str, trajectory: Trajectory, duration: float,
                 design: BankDesign | None = None, **options: Any
                 ) -> tuple[SectorialFuzzyBank, BankDesign | None]:
    """The bank ``word`` names and its design: ``design`` (the default design over ``duration``
    [s], or ``design`` when made), ``paper``, or a TOML file (missing joints: the design's)."""
    if word == "paper":
        if robot.nv != 2:
            raise SettingsError(f"the paper's bank is for 2 joints; robot {robot.name!r} has "
                                f"{robot.nv}", field="bank", value=word)
        return SectorialFuzzyBank.paper(names=robot.joint_names), None
    made = design if design is not None else design_bank(robot, trajectory, duration, **options)
    if word == "design":
        return made.bank, made
    from sfc_pin.fuzzy.config import load_bank_toml

    defaults = dict(zip(robot.joint_names, made.bank.partitions, strict=True))
    return load_bank_toml(word, robot.joint_names, defaults), made


def check_stability(bank: SectorialFuzzyBank, source: str, allow: bool) -> None:
    """Refuse a bank from ``source`` failing the stability conditions, unless ``allow`` (warn)."""
    from sfc_pin.fuzzy.sectorial import check_bank

    report = check_bank(bank)
    if report.stability_conditions_hold:
        return
    failing = ", ".join(j.name for j in report.joints if not j.stability_conditions_hold)
    message = (f"the bank in {source} fails the conditions of the stability proof for "
               f"joint(s) {failing} (sfc-pin check {source} shows where)")
    if not allow:
        raise SettingsError(f"{message}; pass --allow-unstable to run it anyway")
    warnings.warn(message, UserWarning, stacklevel=3)


#: What a context depends on: robot, motion, bank and timing of a spec.
ContextKey = tuple[object, ...]


def _design_options(spec: RunSpec) -> dict[str, Any]:
    """The keywords of ``spec``'s default design (:func:`design_bank`): payload [kg] (0 for a
    law that estimates it), frame, noise, ``stiffen`` (laws that don't)."""
    estimating = spec.controller in ESTIMATING_LAWS
    return {"dt": spec.dt, "payload": 0.0 if spec.design_payload is None and estimating
            else spec.design_payload, "payload_frame": spec.imperfections.payload_frame,
            "noise": spec.imperfections.sensor(spec.dt).noise, "stiffen": not estimating}


def context_key(spec: RunSpec) -> ContextKey:
    """The fields of ``spec`` that :func:`prepare` reads."""
    return (spec.robot, spec.model, spec.trajectory, spec.trajectory_kind, spec.frame, spec.bank,
            spec.duration, *_design_options(spec).values())


def check_same_joints(robot: Robot, model: Robot) -> None:
    """Refuse (SettingsError, ``field="model"``) a ``model`` whose joints are not ``robot``'s."""
    ours = [(j.name, j.kind) for j in robot.joints]
    theirs = [(j.name, j.kind) for j in model.joints]
    if ours == theirs:
        return
    where = f"model {model.source!r}"
    if len(ours) != len(theirs):
        raise SettingsError(f"{where} has {len(theirs)} joints, robot {robot.name!r} has "
                            f"{len(ours)} ({', '.join(n for n, _ in ours)}); the model needs "
                            "the robot's joints, after the same locks", field="model",
                            value=[n for n, _ in theirs])
    i = next(k for k, (a, b) in enumerate(zip(ours, theirs, strict=True)) if a != b)
    raise SettingsError(f"{where}: joint {i + 1} is {theirs[i][0]} ({theirs[i][1]}), robot "
                        f"{robot.name!r} has {ours[i][0]} ({ours[i][1]}) there; the model "
                        "needs the robot's joints in the robot's order", field="model",
                        value=[n for n, _ in theirs])


def load_model(spec: RunSpec) -> Robot | None:
    """``spec.model`` loaded with the robot's locks and base, no geometry; None without."""
    if spec.model is None:
        return None
    from sfc_pin.model.loading import default_locks, load_robot

    locks = default_locks(spec.robot.source) if spec.robot.lock is None else spec.robot.lock
    return load_robot(spec.model, lock_joints=locks, fixed_base=spec.robot.fixed_base,
                      geometry=False)


def prepare(spec: RunSpec, robot: Robot | None = None) -> RobotContext:
    """The robot (``robot``, else loaded without geometry), motion and bank of ``spec``, checked
    (a bank file's stability too); a ``spec.model`` is the laws', the robot the plant's."""
    if robot is None:
        from sfc_pin.model.loading import load_robot

        robot = load_robot(spec.robot.source, lock_joints=spec.robot.lock,
                           fixed_base=spec.robot.fixed_base, geometry=False)
    robot.check_inertia()
    plant_friction = Friction.of(robot)
    spec.imperfections.extra_friction_of(robot)  # an unknown joint refused before the design
    if spec.friction:
        spec.imperfections.check_friction_scale(robot, plant_friction)
    model = load_model(spec)
    if model is not None:
        check_same_joints(robot, model)
        model.check_inertia()
    nominal = robot if model is None else model
    friction = plant_friction if model is None else Friction.of(model)
    options = _design_options(spec)
    trajectory, start, fitted, notes = resolve_motion(nominal, spec, **options)
    if spec.trajectory != "default":  # the default motion is made inside the limits
        check_limits(trajectory, nominal, spec.duration)
    bank, design = resolve_bank(nominal, spec.bank, trajectory, spec.duration, fitted, **options)
    if spec.bank not in ("design", "paper"):
        check_stability(bank, spec.bank, spec.allow_unstable)
    all_notes = (*notes, *(n for n in (design.notes if design else ()) if n not in notes))
    start = np.array(start, dtype=float)
    start.flags.writeable = False
    mass_bound = motion_payload(nominal, trajectory, spec.duration,
                                spec.imperfections.payload_frame) \
        if spec.controller in ESTIMATING_LAWS else float("inf")
    if np.isfinite(mass_bound):
        all_notes += (f"the payload estimate is bounded by {mass_bound:.3g} kg, the heaviest "
                      "payload the motion carries inside 90% of the torque limits",)
    return RobotContext(robot=nominal, trajectory=trajectory, start=start, bank=bank,
                        design=design, friction=friction, notes=tuple(all_notes),
                        plant_robot=None if model is None else robot,
                        plant_friction=None if model is None else plant_friction,
                        mass_bound=mass_bound)
