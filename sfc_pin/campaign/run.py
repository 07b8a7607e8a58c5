"""One campaign run: (robot, controller, sample) -> one result row, whatever happens.

The robot, its trajectory, start and fuzzy bank are prepared once per process
(:func:`robot_context`); each run then builds the sample's perturbed plant (payload, mass and
friction errors, :mod:`sfc_pin.campaign.design`), the controller on the nominal model, the
sensor, and simulates. A run that diverges or fails becomes a row with that status and the
reason; no exception escapes :func:`run_one`. Row values are text, formatted so that the
same run gives the same characters in every process (``repr`` of floats).
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from sfc_pin.campaign.design import SampleFactors, sample_factors
from sfc_pin.campaign.spec import FACTORS, CampaignSpec, RobotEntry
from sfc_pin.control.registry import controller_names
from sfc_pin.errors import CampaignError, SimulationError
from sfc_pin.runs.execute import RunOutcome, build, execute
from sfc_pin.runs.prepare import ContextKey, RobotContext, context_key, prepare, without_geometry
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.plants import plant_names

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


_CONTEXTS: dict[ContextKey, RobotContext] = {}


def base_spec(spec: CampaignSpec, entry: RobotEntry,
              controller: str | None = None) -> RunSpec:
    """The run of ``entry`` under ``controller`` (default the first) with the nominal
    factors: what every sample of it perturbs."""
    name = spec.controllers[0] if controller is None else controller
    kp, kv = spec.gains(name)
    return RunSpec(robot=RobotSpec(entry.source, entry.lock, entry.fixed_base),
                   controller=name,  # type: ignore[arg-type]  # checked by RunSpec
                   trajectory=spec.trajectory,
                   trajectory_kind=spec.trajectory_kind,  # type: ignore[arg-type]
                   frame=spec.frame, bank=spec.bank, kp=kp, kv=kv,
                   plant=spec.plant,  # type: ignore[arg-type]  # checked by RunSpec
                   duration=spec.duration, dt=spec.dt, substeps=spec.substeps,
                   transient=spec.transient, tolerance=spec.tolerance,
                   design_payload=spec.design_payload)


def prepared_contexts(spec: CampaignSpec) -> dict[ContextKey, RobotContext]:
    """Every robot of ``spec`` prepared, by key: what an engine ships to workers that did
    not inherit them (plain picklable data, a few hundred kB per robot)."""
    return {context_key(base_spec(spec, entry)): robot_context(spec, entry)
            for entry in spec.robots}


def robot_context(spec: CampaignSpec, entry: RobotEntry) -> RobotContext:
    """The prepared robot of ``entry``, computed once per process (and inherited by forked
    workers)."""
    run = base_spec(spec, entry)
    key = context_key(run)
    context = _CONTEXTS.get(key)
    if context is None:
        context = without_geometry(prepare(run))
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
        context = robot_context(spec, entry)
        for name in spec.controllers:
            build(base_spec(spec, entry, name), context)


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


def _metrics(outcome: RunOutcome) -> dict[str, str]:
    m, result = outcome.metrics, outcome.result
    limit = result.torque_limit
    finite = np.isfinite(limit)
    ratio = float(np.max(m.peak_torque[finite] / limit[finite])) if finite.any() else math.nan
    return {"rms_error_rel": format_value(float(np.max(m.relative_rms_error))),
            "rms_error": format_value(float(np.max(m.rms_error))),
            "max_error": format_value(float(np.max(m.max_error))),
            "error_unit": "|".join(sorted(set(result.units))),
            "peak_torque_ratio": format_value(ratio),
            "saturated_fraction": format_value(m.saturated_any)}


def run_one(spec: CampaignSpec, key: RunKey) -> dict[str, str]:
    """The row of one run (every value text; ``status`` the run's verdict, ok, degraded or
    lost, or diverged or failed)."""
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
        outcome = _simulate(spec, entry, context, factors, key.controller)
        row.update(_metrics(outcome))
        status = outcome.judgement.verdict.value
        message = outcome.warning or ""
    except SimulationError as exc:
        status, message = "diverged", str(exc)
    except Exception as exc:  # a failing run is a row, never an aborted campaign
        status, message = "failed", f"{type(exc).__name__}: {exc}"
    row["status"], row["message"] = status, format_value(message)
    row["wall_s"] = f"{time.perf_counter() - began:.4f}"
    return row


def _simulate(spec: CampaignSpec, entry: RobotEntry, context: RobotContext,
              factors: SampleFactors, controller: str) -> RunOutcome:
    imperfect = Imperfections(payload=factors.payload, mass_scale=factors.mass_scale,
                              friction_scale=factors.friction_scale, encoder=factors.encoder,
                              delay=factors.delay)
    run = base_spec(spec, entry, controller).with_changes(
        imperfections=imperfect, initial_error=tuple(factors.start_offset().tolist()))
    return execute(run, context=context, label=lambda s: s.controller)


def run_batch(spec: CampaignSpec, keys: Sequence[RunKey],
              contexts: Mapping[ContextKey, RobotContext] | None = None) -> list[dict[str, str]]:
    """The rows of several runs, in the order given (what an engine's task computes);
    ``contexts`` from :func:`prepared_contexts` spare a worker preparing the robots."""
    if contexts:
        for key, context in contexts.items():
            _CONTEXTS.setdefault(key, context)
    return [run_one(spec, key) for key in keys]
