"""One campaign run: (robot, controller, sample) -> one result row, whatever happens.

The robot, its trajectory, start and fuzzy bank are prepared once per process
(:func:`robot_context`); each run then builds the sample's perturbed plant (payload, mass and
friction errors, :mod:`sfc_pin.campaign.design`), the controller on the nominal model, the
sensor, and simulates. A run that diverges or fails becomes a row with that status and the
reason; no exception escapes :func:`run_one`. A row is a
:class:`~sfc_pin.campaign.row.CampaignRow`, whose text form is the same characters in every
process.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import cast

import numpy as np

from sfc_pin.campaign.design import SampleFactors, sample_factors
from sfc_pin.campaign.row import COLUMNS, METRIC_COLUMNS, CampaignRow, Status
from sfc_pin.campaign.spec import CampaignSpec, RobotEntry, friction_level
from sfc_pin.control.registry import controller_names
from sfc_pin.errors import CampaignError, SimulationError
from sfc_pin.runs.execute import BANKLESS_LAWS, RunOutcome, build, execute
from sfc_pin.runs.prepare import ContextKey, RobotContext, context_key, prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.plants import plant_names

__all__ = ["COLUMNS", "METRIC_COLUMNS", "CampaignWarning", "ContextKey", "RobotContext",
           "RunKey", "Sensing", "adopt_contexts", "check_campaign", "key_run",
           "meaningless_keys", "model_levels", "plan", "planned_factors", "prepared_contexts",
           "robot_context", "run_batch", "run_one", "sample_model", "sample_run",
           "sensing_levels"]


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

    def row(self, status: Status = "failed", message: str = "",
            wall_s: float = 0.0) -> CampaignRow:
        """A row of this run without factors or metrics (``wall_s`` its wall time [s])."""
        return CampaignRow(run_id=self.run_id, robot=self.robot, controller=self.controller,
                           sample=self.sample, status=status, message=message, wall_s=wall_s)


_CONTEXTS: dict[ContextKey, RobotContext] = {}


def base_spec(spec: CampaignSpec, entry: RobotEntry,
              controller: str | None = None) -> RunSpec:
    """The run of ``entry`` under ``controller`` (default the first) with the nominal
    factors: what every sample of it perturbs."""
    name = spec.controllers[0] if controller is None else controller
    kp, kv = spec.gains(name)
    return RunSpec(robot=RobotSpec(entry.source, entry.lock, entry.fixed_base),
                   model=entry.model, controller=name,  # type: ignore[arg-type]  # checked by RunSpec
                   trajectory=spec.trajectory,
                   trajectory_kind=spec.trajectory_kind,  # type: ignore[arg-type]
                   frame=spec.frame, bank=spec.bank, kp=kp, kv=kv,
                   plant=spec.plant,  # type: ignore[arg-type]  # checked by RunSpec
                   duration=spec.duration, dt=spec.dt, substeps=spec.substeps,
                   transient=spec.transient, tolerance=spec.tolerance,
                   design_payload=spec.design_payload,
                   compensate_friction=spec.compensate_friction,
                   imperfections=entry.conditions)


def model_levels(spec: CampaignSpec, entry: RobotEntry) -> tuple[str | None, ...]:
    """The controllers' models the runs of ``entry`` use: the ``model`` factor's levels
    (None: the robot itself), or the entry's own model when the campaign does not vary it."""
    factor = spec.factor("model")
    return (entry.model,) if factor is None else tuple(
        None if level is None else str(level) for level in factor.levels)


def sample_model(spec: CampaignSpec, entry: RobotEntry,
                 factors: SampleFactors) -> str | None:
    """The controllers' model of a sample of ``entry`` with ``factors``."""
    return entry.model if spec.factor("model") is None else factors.model


def prepared_contexts(spec: CampaignSpec) -> dict[ContextKey, RobotContext]:
    """Every robot of ``spec`` prepared (with each of its models, for each controller and
    each sensing whose default design differs), by key: what an engine ships to workers
    that did not inherit them (plain picklable data, a few hundred kB per robot)."""
    out: dict[ContextKey, RobotContext] = {}
    for entry in spec.robots:
        for model in model_levels(spec, entry):
            for name in spec.controllers:
                for sensing in sensing_levels(spec):
                    run = _context_spec(spec, entry, model, name, sensing)
                    out[context_key(run)] = robot_context(spec, entry, model, name, sensing)
    return out


#: ``robot_context``'s default: the entry's own model.
_ENTRY_MODEL = "\0entry"
#: A sample's sensing as the default design sees it: (encoder counts per revolution,
#: velocity estimator), (None, None) for ideal sensing.
Sensing = tuple[int | None, str | None]


def sensing_levels(spec: CampaignSpec) -> tuple[Sensing, ...]:
    """The sensings the samples of ``spec`` may have (the ``encoder`` and
    ``velocity_estimator`` factors' levels, an encoder's estimator its default when not
    varied): the default design is told the sensor's noise, as ``track`` tells it."""
    from sfc_pin.simulation.sensing import DEFAULT_VELOCITY_ESTIMATOR

    encoder, estimator = spec.factor("encoder"), spec.factor("velocity_estimator")
    encoders = (None,) if encoder is None else encoder.levels
    estimators = (DEFAULT_VELOCITY_ESTIMATOR,) if estimator is None else estimator.levels
    return tuple(dict.fromkeys(
        (None, None) if cpr is None else (int(cpr), str(name))
        for cpr in encoders for name in estimators))


def _context_spec(spec: CampaignSpec, entry: RobotEntry, model: str | None,
                  controller: str | None, sensing: Sensing) -> RunSpec:
    """The run whose context (:func:`sfc_pin.runs.prepare.prepare`) the runs of ``entry``
    under ``controller`` with the controllers' ``model`` and ``sensing`` share."""
    run = base_spec(spec, entry, controller)
    if model != _ENTRY_MODEL:
        run = run.with_changes(model=model)
    encoder, estimator = sensing
    if encoder is not None:
        run = run.with_changes(imperfections=replace(
            run.imperfections, encoder=encoder, velocity_estimator=estimator))
    return run


def robot_context(spec: CampaignSpec, entry: RobotEntry,
                  model: str | None = _ENTRY_MODEL,
                  controller: str | None = None,
                  sensing: Sensing = (None, None)) -> RobotContext:
    """The prepared robot of ``entry`` (with the controllers' ``model``, default the
    entry's) for ``controller`` (default the first: the default design a law gets depends
    on whether it estimates the payload, :func:`sfc_pin.runs.prepare.design_payload`) and
    the sample's ``sensing`` (the design is told its noise; default ideal), computed once
    per process (workers are given them, :func:`adopt_contexts`)."""
    run = _context_spec(spec, entry, model, controller, sensing)
    key = context_key(run)
    context = _CONTEXTS.get(key)
    if context is None:
        context = prepare(run)
        _CONTEXTS[key] = context
    return context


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
    for entry in spec.robots:
        for model in model_levels(spec, entry):
            for name in spec.controllers:
                for sensing in sensing_levels(spec):
                    build(_context_spec(spec, entry, model, name, sensing),
                          robot_context(spec, entry, model, name, sensing))
    for message in meaningless_keys(spec):
        warnings.warn(message, CampaignWarning, stacklevel=2)


class CampaignWarning(UserWarning):
    """A campaign key or factor that changes nothing (:func:`meaningless_keys`)."""


def meaningless_keys(spec: CampaignSpec) -> list[str]:
    """One sentence per key or factor of ``spec`` that changes nothing: a ``design_payload``
    when no controller runs a fuzzy bank, a ``velocity_estimator`` factor when no sample has
    an encoder, a ``friction_scale`` factor or
    ``compensate_friction`` on a robot whose URDF (or model's) has no friction. Needs the
    robots prepared (:func:`check_campaign`)."""
    out = []
    if spec.design_payload is not None and all(c in BANKLESS_LAWS for c in spec.controllers):
        out.append(f"design_payload is a no-op: {', '.join(spec.controllers)} use no fuzzy "
                   "bank (sfc, sfc-adaptive, ctc-bounded and ctc-matched do)")
    encoder, estimator = spec.factor("encoder"), spec.factor("velocity_estimator")
    if estimator is not None and (encoder is None or all(x is None for x in encoder.levels)):
        out.append("vary.velocity_estimator is a no-op: no sample has an encoder "
                   "(vary.encoder)")
    for entry in spec.robots:
        context = robot_context(spec, entry)
        if spec.factor("friction_scale") is not None and context.simulated_friction.is_zero:
            out.append(f"vary.friction_scale is a no-op on {entry.name}: its URDF has no "
                       "friction; vary.extra_friction adds friction the model does not know")
        if spec.compensate_friction and context.friction.is_zero:
            out.append(f"compensate_friction is a no-op on {entry.name}: its URDF has no "
                       "friction (it adds the model's friction at the desired velocity)")
    return out


def plan(spec: CampaignSpec) -> list[RunKey]:
    """Every run of the campaign: sample by sample, each robot, each controller."""
    return [RunKey(entry.name, controller, i) for i in range(spec.runs)
            for entry in spec.robots for controller in spec.controllers]


def planned_factors(spec: CampaignSpec, robot: str, sample: int) -> SampleFactors:
    """The factors of sample ``sample`` (0-based) of ``robot`` (its campaign name) as the
    plan gives them (the robot prepared once per process)."""
    entry = next(e for e in spec.robots if e.name == robot)
    return sample_factors(spec, robot, sample, robot_context(spec, entry).robot.nv)


def _judged(row: CampaignRow, outcome: RunOutcome) -> CampaignRow:
    """``row`` with the verdict and the metrics of ``outcome``."""
    m, result = outcome.metrics, outcome.result
    limit = result.torque_limit
    finite = np.isfinite(limit)
    ratio = float(np.max(m.peak_torque[finite] / limit[finite])) if finite.any() else math.nan
    return replace(row, status=cast(Status, outcome.judgement.verdict.value),
                   message=outcome.warning or "",
                   rms_error_rel=float(np.max(m.relative_rms_error)),
                   rms_error=float(np.max(m.rms_error)), max_error=float(np.max(m.max_error)),
                   error_unit="|".join(sorted(set(result.units))), peak_torque_ratio=ratio,
                   saturated_fraction=float(m.saturated_any))


def run_one(spec: CampaignSpec, key: RunKey) -> CampaignRow:
    """The row of one run (``status`` the run's verdict, ok, degraded or lost, or diverged
    or failed; ``wall_s`` its wall time [s])."""
    began = time.perf_counter()
    row = key.row()
    try:
        entry = next(e for e in spec.robots if e.name == key.robot)
        nv = robot_context(spec, entry).robot.nv
        factors = sample_factors(spec, key.robot, key.sample, nv)
        row = row.with_factors(factors)
        model = factors.model if spec.factor("model") is not None else _ENTRY_MODEL
        context = robot_context(spec, entry, model, key.controller,
                                (factors.encoder, factors.velocity_estimator))
        row = _judged(row, _simulate(spec, entry, context, factors, key.controller))
    except SimulationError as exc:
        row = replace(row, status="diverged", message=str(exc))
    except Exception as exc:  # a failing run is a row, never an aborted campaign
        row = replace(row, status="failed", message=f"{type(exc).__name__}: {exc}")
    return replace(row, wall_s=time.perf_counter() - began)


def sample_run(spec: CampaignSpec, entry: RobotEntry, factors: SampleFactors,
               controller: str) -> RunSpec:
    """The run of ``controller`` on ``entry`` perturbed by the sample's ``factors``: what
    its row records."""
    schedule = factors.payload_schedule
    imperfect = replace(entry.conditions, payload=factors.payload,
                        mass_scale=factors.mass_scale, friction_scale=factors.friction_scale,
                        encoder=factors.encoder, delay=factors.delay,
                        payload_schedule=() if schedule is None else parse_schedule(schedule),
                        extra_friction=friction_level(factors.extra_friction),
                        jitter=factors.jitter, drop_rate=factors.drop_rate,
                        velocity_estimator=factors.velocity_estimator,
                        seed=factors.actuator_seed)
    return base_spec(spec, entry, controller).with_changes(
        imperfections=imperfect, initial_error=tuple(factors.start_offset().tolist()),
        model=sample_model(spec, entry, factors))


def key_run(spec: CampaignSpec, key: RunKey) -> RunSpec:
    """The run of the plan's ``key`` (its robot prepared once per process)."""
    entry = next(e for e in spec.robots if e.name == key.robot)
    return sample_run(spec, entry, planned_factors(spec, key.robot, key.sample),
                      key.controller)


def _simulate(spec: CampaignSpec, entry: RobotEntry, context: RobotContext,
              factors: SampleFactors, controller: str) -> RunOutcome:
    return execute(sample_run(spec, entry, factors, controller), context=context,
                   label=lambda s: s.controller)


def run_batch(spec: CampaignSpec, keys: Sequence[RunKey],
              contexts: Mapping[ContextKey, RobotContext] | None = None) -> list[CampaignRow]:
    """The rows of several runs, in the order given (what an engine's task computes);
    ``contexts`` from :func:`prepared_contexts` spare a worker preparing the robots."""
    adopt_contexts(contexts or {})
    return [run_one(spec, key) for key in keys]


def adopt_contexts(contexts: Mapping[ContextKey, RobotContext]) -> None:
    """Take robots prepared elsewhere (:func:`prepared_contexts`) as this process's own."""
    for key, context in contexts.items():
        _CONTEXTS.setdefault(key, context)
