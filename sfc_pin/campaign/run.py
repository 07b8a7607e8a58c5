"""One campaign run: (robot, controller, sample) -> one result row, whatever happens.

The robot, its trajectory, start and fuzzy bank are prepared once per process
(:func:`robot_context`); each run then builds the sample's perturbed plant (payload, mass and
friction errors, :mod:`sfc_pin.campaign.design`), the controller on the nominal model, the
sensor, and simulates. A run that diverges or fails becomes a row with that status and the
reason; no exception escapes :func:`run_one`. Row values are text, formatted so that the
same run gives the same characters in every process (``repr`` of floats).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sfc_pin.campaign.design import SampleFactors, sample_factors
from sfc_pin.campaign.spec import FACTORS, CampaignSpec, RobotEntry
from sfc_pin.control.registry import controller_names, make_controller
from sfc_pin.errors import CampaignError, SimulationError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.friction import Friction
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import Trajectory, position_range
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.plants import make_plant, plant_names
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.simulator import SimulationSettings, simulate

__all__ = ["COLUMNS", "METRIC_COLUMNS", "ContextKey", "RobotContext", "RunKey",
           "check_campaign", "factor_text", "format_value", "plan", "prepared_contexts",
           "robot_context", "run_batch", "run_one"]

#: The metrics of a row, after the factors and the status.
METRIC_COLUMNS = ("rms_error_rel", "rms_error", "max_error", "error_unit",
                  "peak_torque_ratio", "saturated_fraction")
#: The columns of ``runs.csv``, in order.
COLUMNS = ("run_id", "robot", "controller", "sample", *FACTORS, "status", "message",
           *METRIC_COLUMNS, "wall_s")


@dataclass(frozen=True, order=True)
class RunKey:
    """Which run: robot (campaign name), controller and sample number (0-based)."""

    robot: str
    controller: str
    sample: int

    @property
    def run_id(self) -> str:
        """``robot/controller/sample`` with the sample zero-padded (sorts as the plan)."""
        return f"{self.robot}/{self.controller}/{self.sample:06d}"


@dataclass(frozen=True)
class RobotContext:
    """What every run on one robot shares.

    Attributes:
        robot: The nominal robot (the controllers' model).
        trajectory: Desired motion.
        start: Start positions of the trajectory [rad] or [m].
        bank: The fuzzy bank.
        friction: The robot's nominal friction.
        span: Position range of each joint [rad] or [m] (limits, or the default range of a
            joint without them), the scale of ``rms_error_rel``.
    """

    robot: Robot
    trajectory: Trajectory
    start: np.ndarray
    bank: SectorialFuzzyBank
    friction: Friction
    span: np.ndarray


#: ``(robot entry, trajectory, duration, bank)``: what a prepared robot depends on.
ContextKey = tuple[RobotEntry, str, float, str]
_CONTEXTS: dict[ContextKey, RobotContext] = {}


def prepared_contexts(spec: CampaignSpec) -> dict[ContextKey, RobotContext]:
    """Every robot of ``spec`` prepared, by key: what an engine ships to workers that did
    not inherit them (plain picklable data, a few hundred kB per robot)."""
    return {_context_key(spec, entry): robot_context(spec, entry) for entry in spec.robots}


def _context_key(spec: CampaignSpec, entry: RobotEntry) -> ContextKey:
    return (entry, spec.trajectory, spec.duration, spec.bank)


def robot_context(spec: CampaignSpec, entry: RobotEntry) -> RobotContext:
    """The prepared robot of ``entry``, computed once per process (and inherited by forked
    workers)."""
    key = _context_key(spec, entry)
    context = _CONTEXTS.get(key)
    if context is None:
        context = _prepare(spec, entry)
        _CONTEXTS[key] = context
    return context


def _prepare(spec: CampaignSpec, entry: RobotEntry) -> RobotContext:
    from sfc_pin.app.specs import bank_from_spec, motion_from_spec
    from sfc_pin.model.loading import load_robot

    robot = load_robot(entry.source, lock_joints=entry.lock, fixed_base=entry.fixed_base)
    robot.check_inertia()
    # runs need no geometry; without it a context is small enough to ship to remote workers
    robot = dataclasses.replace(robot, visual_model=None, collision_model=None)
    motion = motion_from_spec(robot, spec.trajectory, spec.duration)
    bank, _ = bank_from_spec(robot, None if spec.bank == "design" else spec.bank, motion,
                             spec.duration)
    lo, hi = position_range(robot)
    return RobotContext(robot=robot, trajectory=motion.trajectory,
                        start=np.array(motion.start, dtype=float), bank=bank,
                        friction=Friction.of(robot), span=hi - lo)


def check_campaign(spec: CampaignSpec) -> None:
    """Refuse, before anything runs, what the registries and the robots cannot do: unknown
    controllers or plant, robots that do not load, trajectories or banks that do not fit.
    Prepares every robot (cached)."""
    known = controller_names()
    for name in spec.controllers:
        if name not in known:
            raise CampaignError(f"controllers: unknown controller {name!r}; controllers are: "
                                f"{', '.join(known)}", field="controllers", value=name)
    if spec.plant not in plant_names():
        raise CampaignError(f"plant: unknown plant {spec.plant!r}; plants are: "
                            f"{', '.join(plant_names())}", field="plant", value=spec.plant)
    SimulationSettings(duration=spec.duration, dt=spec.dt)
    for entry in spec.robots:
        context = robot_context(spec, entry)
        for name in spec.controllers:
            kp, kv = spec.gains(name)
            make_controller(name, context.robot, context.bank, kp=kp, kv=kv)
        make_plant(spec.plant, context.robot, context.friction, substeps=spec.substeps)


def plan(spec: CampaignSpec) -> list[RunKey]:
    """Every run of the campaign: sample by sample, each robot, each controller."""
    return [RunKey(entry.name, controller, i) for i in range(spec.runs)
            for entry in spec.robots for controller in spec.controllers]


def format_value(value: float | int | str | None) -> str:
    """A value as a row writes it: ``repr`` of a float (the same text in every process),
    an integer as is, a string on one line, None and NaN as the empty string."""
    if value is None:
        return ""
    if isinstance(value, str):
        return " ".join(value.split())  # one line, whatever the message held
    if isinstance(value, (bool, int, np.integer)):
        return str(int(value))
    x = float(value)
    return "" if math.isnan(x) else repr(x)


def factor_text(name: str, value: float | int | None) -> str:
    """A factor value as a row writes it (``ideal`` for an encoder that is not there)."""
    return "ideal" if name == "encoder" and value is None else format_value(value)


def _metrics(spec: CampaignSpec, context: RobotContext,
             result: SimulationResult) -> dict[str, str]:
    m = result.metrics(spec.transient)
    limit = result.torque_limit
    finite = np.isfinite(limit)
    ratio = float(np.max(m.peak_torque[finite] / limit[finite])) if finite.any() else math.nan
    units = sorted(set(result.units))
    saturated = float(np.mean(np.any(np.abs(result.tau_cmd) > limit, axis=1)))
    return {"rms_error_rel": format_value(float(np.max(m.rms_error / context.span))),
            "rms_error": format_value(float(np.max(m.rms_error))),
            "max_error": format_value(float(np.max(m.max_error))),
            "error_unit": "|".join(units), "peak_torque_ratio": format_value(ratio),
            "saturated_fraction": format_value(saturated)}


def run_one(spec: CampaignSpec, key: RunKey) -> dict[str, str]:
    """The row of one run (every value text; ``status`` ok, diverged or failed)."""
    began = time.perf_counter()
    row = {"run_id": key.run_id, "robot": key.robot, "controller": key.controller,
           "sample": str(key.sample)}
    row.update({c: "" for c in COLUMNS[len(row):]})
    status, message = "ok", ""
    try:
        entry = next(e for e in spec.robots if e.name == key.robot)
        context = robot_context(spec, entry)
        factors = sample_factors(spec, key.robot, key.sample, context.robot.nv)
        row.update({name: factor_text(name, value)
                    for name, value in factors.values().items()})
        row.update(_simulate(spec, context, factors, key.controller))
    except SimulationError as exc:
        status, message = "diverged", str(exc)
    except Exception as exc:  # a failing run is a row, never an aborted campaign
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    row["status"], row["message"] = status, format_value(message)
    row["wall_s"] = f"{time.perf_counter() - began:.4f}"
    return row


def _simulate(spec: CampaignSpec, context: RobotContext, factors: SampleFactors,
              controller: str) -> dict[str, str]:
    imperfect = Imperfections(payload=factors.payload, mass_scale=factors.mass_scale,
                              friction_scale=factors.friction_scale, encoder=factors.encoder,
                              delay=factors.delay)
    plant = make_plant(spec.plant, imperfect.apply_to_robot(context.robot),
                       imperfect.friction(context.robot, context.friction),
                       substeps=spec.substeps)
    kp, kv = spec.gains(controller)
    law = make_controller(controller, context.robot, context.bank, kp=kp, kv=kv)
    result = simulate(plant, law, context.trajectory,
                      SimulationSettings(duration=spec.duration, dt=spec.dt),
                      q0=context.start + factors.start_offset(),
                      sensor=imperfect.sensor(spec.dt), label=controller)
    return _metrics(spec, context, result)


def run_batch(spec: CampaignSpec, keys: Sequence[RunKey],
              contexts: Mapping[ContextKey, RobotContext] | None = None) -> list[dict[str, str]]:
    """The rows of several runs, in the order given (what an engine's task computes);
    ``contexts`` from :func:`prepared_contexts` spare a worker preparing the robots."""
    if contexts:
        for key, context in contexts.items():
            _CONTEXTS.setdefault(key, context)
    return [run_one(spec, key) for key in keys]
