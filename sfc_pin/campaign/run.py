"""One campaign run: (robot, controller, sample) -> one result row, whatever happens."""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from sfc_pin.campaign.design import SampleFactors, sample_factors
from sfc_pin.campaign.row import COLUMNS, CampaignRow, Status
from sfc_pin.campaign.spec import PLAIN, CampaignSpec, RobotEntry, friction_level, with_field
from sfc_pin.errors import SimulationError
from sfc_pin.runs.execute import BANKLESS_LAWS, RunOutcome, build, execute
from sfc_pin.runs.prepare import ContextKey, RobotContext, context_key, prepare
from sfc_pin.runs.spec import RunSpec
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.sensing import DEFAULT_VELOCITY_ESTIMATOR

__all__ = ["COLUMNS", "CampaignWarning", "ContextKey", "RobotContext", "RunKey", "Sensing",
           "adopt_contexts", "check_campaign", "key_run", "meaningless_keys", "model_levels",
           "plan", "planned_factors", "prepared_contexts", "robot_context", "run_batch", "run_one",
           "sample_run", "sensing_levels"]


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

    def row(self, status: Status = "failed", message: str = "", wall_s: float = 0.0) -> CampaignRow:
        """A row of this run without factors or metrics (``wall_s`` its wall time [s])."""
        return CampaignRow(run_id=self.run_id, robot=self.robot, controller=self.controller,
                           sample=self.sample, status=status, message=message, wall_s=wall_s)


_CONTEXTS: dict[ContextKey, RobotContext] = {}


def _entry(spec: CampaignSpec, robot: str) -> RobotEntry:
    return next(e for e in spec.robots if e.name == robot)


def base_spec(spec: CampaignSpec, entry: RobotEntry, controller: str | None = None) -> RunSpec:
    """The run of ``entry`` under ``controller`` (default the first) that its samples perturb."""
    return entry.spec(spec.controllers[0] if controller is None else controller)


def model_levels(spec: CampaignSpec, entry: RobotEntry) -> tuple[str | None, ...]:
    """The controllers' models of ``entry``'s runs (None: the robot itself)."""
    factor = spec.factor("model")
    return (entry.model,) if factor is None else tuple(
        None if level is None else str(level) for level in factor.levels)


def prepared_contexts(spec: CampaignSpec) -> dict[ContextKey, RobotContext]:
    """Every robot of ``spec`` prepared, by key: what an engine ships to its workers."""
    return {context_key(_context_spec(spec, *level)): robot_context(spec, *level)
            for level in _context_levels(spec)}


def _context_levels(spec: CampaignSpec) -> Iterator[tuple[RobotEntry, str | None, str, Sensing]]:
    """(entry, model, controller, sensing) of every context the runs of ``spec`` use."""
    for entry in spec.robots:
        yield from ((entry, *level) for level in itertools.product(
            model_levels(spec, entry), spec.controllers, sensing_levels(spec, entry)))


#: ``robot_context``'s default: the entry's own model.
_ENTRY_MODEL = "\0entry"
#: A sample's sensing: (encoder counts per revolution, velocity estimator), None for ideal.
Sensing = tuple[int | None, str | None]


def sensing_levels(spec: CampaignSpec, entry: RobotEntry) -> tuple[Sensing, ...]:
    """The sensings ``entry``'s samples may have (an encoder's estimator its default if none)."""
    encoder, estimator = spec.factor("encoder"), spec.factor("velocity_estimator")
    own = entry.imperfections
    encoders = (own.encoder,) if encoder is None else encoder.levels
    estimators = (own.velocity_estimator or DEFAULT_VELOCITY_ESTIMATOR,) if estimator is None \
        else estimator.levels
    return tuple(dict.fromkeys(
        (None, None) if cpr is None else (int(cpr), str(name))
        for cpr in encoders for name in estimators))


def _context_spec(spec: CampaignSpec, entry: RobotEntry, model: str | None,
                  controller: str | None, sensing: Sensing) -> RunSpec:
    """The run whose context ``entry``'s runs under ``controller``, ``model``, ``sensing`` share."""
    run = base_spec(spec, entry, controller)
    if model != _ENTRY_MODEL:
        run = run.with_changes(model=model)
    if sensing != (run.imperfections.encoder, run.imperfections.velocity_estimator):
        run = run.with_changes(imperfections=replace(
            run.imperfections, encoder=sensing[0], velocity_estimator=sensing[1]))
    return run


def robot_context(spec: CampaignSpec, entry: RobotEntry, model: str | None = _ENTRY_MODEL,
                  controller: str | None = None, sensing: Sensing = (None, None)) -> RobotContext:
    """The prepared robot of ``entry`` for ``model``, ``controller``, ``sensing`` (cached)."""
    run = _context_spec(spec, entry, model, controller, sensing)
    key = context_key(run)
    if key not in _CONTEXTS:
        _CONTEXTS[key] = prepare(run)
    return _CONTEXTS[key]


def check_campaign(spec: CampaignSpec) -> None:
    """Refuse robots, trajectories or banks that do not fit; warn of keys that change nothing."""
    for level in _context_levels(spec):
        build(_context_spec(spec, *level), robot_context(spec, *level))
    for message in meaningless_keys(spec):
        warnings.warn(message, CampaignWarning, stacklevel=2)


class CampaignWarning(UserWarning):
    """A campaign key or factor that changes nothing (:func:`meaningless_keys`)."""


def meaningless_keys(spec: CampaignSpec) -> list[str]:
    """A sentence per key or factor that changes nothing (docs/command-line.md); robots prepared."""
    out = []
    if all(c in BANKLESS_LAWS for c in spec.controllers):
        laws = ", ".join(spec.controllers) + (" uses" if len(spec.controllers) == 1 else " use")
        out += [f"design_payload is a no-op on {entry.name}: {laws} no fuzzy bank (sfc, "
                "sfc-adaptive, ctc-bounded and ctc-matched do)"
                for entry in spec.robots if entry.run["design_payload"] is not None]
    encoder, estimator = spec.factor("encoder"), spec.factor("velocity_estimator")
    if estimator is not None and (encoder is None or all(x is None for x in encoder.levels)):
        out.append("vary.velocity_estimator is a no-op: no sample has an encoder (vary.encoder)")
    for entry in spec.robots:
        context = robot_context(spec, entry)
        if spec.factor("friction_scale") is not None and context.simulated_friction.is_zero:
            out.append(f"vary.friction_scale is a no-op on {entry.name}: its URDF has no "
                       "friction; vary.extra_friction adds friction the model does not know")
        if entry.run["compensate_friction"] and context.friction.is_zero:
            out.append(f"compensate_friction is a no-op on {entry.name}: its URDF has no "
                       "friction (it adds the model's friction at the desired velocity)")
    return out


def plan(spec: CampaignSpec) -> list[RunKey]:
    """Every run of the campaign: sample by sample, each robot, each controller."""
    return [RunKey(entry.name, controller, i) for i in range(spec.runs)
            for entry in spec.robots for controller in spec.controllers]


def planned_factors(spec: CampaignSpec, robot: str, sample: int) -> SampleFactors:
    """The factors of sample ``sample`` (0-based) of ``robot`` (its campaign name)."""
    return sample_factors(spec, robot, sample, robot_context(spec, _entry(spec, robot)).robot.nv)


def _judged(row: CampaignRow, outcome: RunOutcome) -> CampaignRow:
    """``row`` with the verdict and the metrics of ``outcome``."""
    m, result = outcome.metrics, outcome.result
    limit = result.torque_limit
    finite = np.isfinite(limit)
    ratio = float(np.max(m.peak_torque[finite] / limit[finite])) if finite.any() else math.nan
    return replace(row, status=cast(Status, outcome.judgement.verdict.value),
                   message=outcome.warning or "", rms_error_rel=float(np.max(m.relative_rms_error)),
                   rms_error=float(np.max(m.rms_error)), max_error=float(np.max(m.max_error)),
                   error_unit="|".join(sorted(set(result.units))), peak_torque_ratio=ratio,
                   saturated_fraction=float(m.saturated_any))


def run_one(spec: CampaignSpec, key: RunKey) -> CampaignRow:
    """The row of one run (``wall_s`` [s]); a run that diverges or fails is a row, not an error."""
    began = time.perf_counter()
    row = key.row()
    try:
        entry = _entry(spec, key.robot)
        factors = planned_factors(spec, key.robot, key.sample)
        row = row.with_factors(factors)
        model = factors.model if spec.factor("model") is not None else _ENTRY_MODEL
        context = robot_context(spec, entry, model, key.controller,
                                (factors.encoder, factors.velocity_estimator))
        run = sample_run(spec, entry, factors, key.controller)
        row = _judged(row, execute(run, context=context, label=lambda s: s.controller))
    except SimulationError as exc:
        row = replace(row, status="diverged", message=str(exc))
    except Exception as exc:  # a failing run is a row, never an aborted campaign
        row = replace(row, status="failed", message=f"{type(exc).__name__}: {exc}")
    return replace(row, wall_s=time.perf_counter() - began)


def sample_run(spec: CampaignSpec, entry: RobotEntry, factors: SampleFactors,
               controller: str) -> RunSpec:
    """The run of ``controller`` on ``entry`` with the sample's ``factors`` in the varied fields."""
    run = base_spec(spec, entry, controller)
    values = factors.values()
    imperfections: dict[str, Any] = {"seed": factors.actuator_seed}
    changes: dict[str, Any] = {}
    for factor in spec.factors:
        name, value = factor.name, values[factor.name]
        if name in PLAIN or name == "velocity_estimator":
            imperfections[name] = value
        elif name == "encoder":
            imperfections.update(encoder=value, velocity_estimator=factors.velocity_estimator)
        elif name == "payload_schedule":
            imperfections[name] = () if value is None else parse_schedule(str(value))
        elif name == "extra_friction":
            imperfections[name] = friction_level(value)
        elif name == "model":
            changes[name] = value
        elif name == "initial_error":
            changes[name] = tuple(factors.start_offset().tolist())
    run = run.with_changes(imperfections=replace(run.imperfections, **imperfections), **changes)
    for name, value in factors.varied:
        run = with_field(run, name, value)
    return run


def key_run(spec: CampaignSpec, key: RunKey) -> RunSpec:
    """The run of the plan's ``key``."""
    return sample_run(spec, _entry(spec, key.robot),
                      planned_factors(spec, key.robot, key.sample), key.controller)


def run_batch(spec: CampaignSpec, keys: Sequence[RunKey],
              contexts: Mapping[ContextKey, RobotContext] | None = None) -> list[CampaignRow]:
    """The rows of ``keys``' runs in order; ``contexts`` spare a worker preparing the robots."""
    adopt_contexts(contexts or {})
    return [run_one(spec, key) for key in keys]


def adopt_contexts(contexts: Mapping[ContextKey, RobotContext]) -> None:
    """Take robots prepared elsewhere (:func:`prepared_contexts`) as this process's own."""
    for key, context in contexts.items():
        _CONTEXTS.setdefault(key, context)
