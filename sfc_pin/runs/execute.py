"""Running a :class:`~sfc_pin.runs.spec.RunSpec`: :func:`build` its pieces, :func:`execute` it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.control.laws import TrackingController
from sfc_pin.control.registry import ESTIMATING_LAWS, LAW_LABELS, make_controller
from sfc_pin.errors import SettingsError
from sfc_pin.model.friction import Friction
from sfc_pin.runs.prepare import RobotContext, prepare
from sfc_pin.runs.spec import RunSpec
from sfc_pin.runs.verdict import Judgement, judge
from sfc_pin.simulation.actuation import Actuator
from sfc_pin.simulation.plant import LinkInertiaChange, Plant
from sfc_pin.simulation.plants import make_plant
from sfc_pin.simulation.result import SimulationResult, TrackingMetrics
from sfc_pin.simulation.sensing import Sensor
from sfc_pin.simulation.simulator import Progress, simulate

__all__ = ["BANKLESS_LAWS", "BuiltRun", "RunOutcome", "build", "execute", "start_offset"]

#: Share of a joint's effort limit below which a joint beyond tolerance had torque to spare.
SPARE_TORQUE = 0.5
#: The laws :func:`build` makes without the fuzzy bank (a bank or design payload is a no-op).
BANKLESS_LAWS: frozenset[str] = frozenset({"ctc", "ctc-adaptive"})


def start_offset(initial_error: tuple[float, ...], nv: int) -> np.ndarray:
    """The start error [rad] or [m] of ``initial_error`` (:attr:`RunSpec.initial_error`)."""
    if not initial_error:
        return np.zeros(nv)
    if len(initial_error) == 1:
        return initial_error[0] * np.where(np.arange(nv) % 2 == 0, 1.0, -1.0)
    if len(initial_error) != nv:
        raise SettingsError(f"initial_error: expected one value or {nv} (one per joint), got "
                            f"{len(initial_error)}", field="initial_error",
                            value=list(initial_error))
    return np.array(initial_error, dtype=float)


@dataclass(frozen=True)
class BuiltRun:
    """A run's pieces: law, plant, sensor, start ``q0`` [rad] or [m], actuator, payload events."""

    controller: TrackingController
    plant: Plant
    sensor: Sensor
    q0: np.ndarray
    actuator: Actuator | None = None
    events: tuple[LinkInertiaChange, ...] = ()


def _gain(values: tuple[float, ...]) -> Any:
    return None if not values else (values[0] if len(values) == 1 else list(values))


def build(spec: RunSpec, context: RobotContext) -> BuiltRun:
    """The run of ``spec`` on the prepared ``context``."""
    robot = context.robot
    imp = spec.imperfections
    sensor = imp.sensor(spec.dt, robot)
    controller = make_controller(
        spec.controller, robot, context.bank, kp=_gain(spec.kp), kv=_gain(spec.kv),
        frame=imp.payload_frame, compensate=context.friction if spec.compensate_friction else None,
        noise=sensor.noise, estimate_friction=spec.estimate_friction,
        estimate_com=spec.estimate_com, estimate_inertia=spec.estimate_inertia,
        mass_bounds=None if not np.isfinite(context.mass_bound) else (0.0, context.mass_bound))
    # the extra friction is the plant's alone: the law and its compensation keep the model's
    simulated = context.simulated
    friction = (imp.friction(simulated, context.simulated_friction if spec.friction else
                             Friction.none(simulated.nv))
                if spec.friction or imp.adds_friction else None)
    plant = make_plant(spec.plant, imp.apply_to_robot(simulated), friction,
                       substeps=spec.substeps, limits=spec.limits)
    q0 = np.asarray(context.start) + start_offset(spec.initial_error, robot.nv)
    return BuiltRun(controller=controller, plant=plant, sensor=sensor, q0=q0,
                    actuator=imp.actuator(), events=imp.payload_changes(simulated))


@dataclass(frozen=True)
class RunOutcome:
    """A run of ``spec`` on ``context``: ``result``, ``metrics`` from ``spec.window_start`` [s],
    ``judgement``, ``controller`` and ``limit_hits`` (per joint, samples on a position stop)."""

    spec: RunSpec
    context: RobotContext
    result: SimulationResult
    metrics: TrackingMetrics
    judgement: Judgement
    controller: TrackingController
    limit_hits: np.ndarray

    @property
    def payload_estimate(self) -> np.ndarray | None:
        """The adaptive law's payload estimate [kg] at each sample (None: estimates nothing)."""
        history = getattr(self.controller, "history", None)
        return None if history is None else np.asarray(history, dtype=float)

    def estimate_histories(self) -> dict[str, np.ndarray]:
        """The adaptive law's estimates per sample by NPZ name (or none): payload [kg], centre
        of mass [m], inertia [kg m^2], friction (samples, 2, nv: [N m s/rad], [N m])."""
        attributes = {"payload_estimate_kg": "history", "com_estimate_m": "com_history",
                      "inertia_estimate_kg_m2": "inertia_history",
                      "friction_estimate": "friction_history"}
        return {name: np.asarray(history, dtype=float) for name, attribute in attributes.items()
                if (history := getattr(self.controller, attribute, None)) is not None}

    def adaptive_record(self) -> dict[str, Any] | None:
        """The adaptive law's estimates as JSON (or None): initial and final payload [kg],
        final centre of mass [m], inertia [kg m^2], friction [N m s/rad], [N m], blend [s]."""
        mass = self.payload_estimate
        if mass is None:
            return None
        law: Any = self.controller  # an adaptive law (or one wrapped for compensation)
        blend = getattr(law, "start_blend", None)
        named = getattr(law, "estimates", None)
        final = {"final_kg": float(law.estimate)} if named is None else \
            named.to_dict(self.result.joint_names)
        words = ["payload mass [kg]", *(text for key, text in (
            ("final_com_m", "its centre of mass in the frame [m]"),
            ("final_inertia_kg_m2", "its rotational inertia about the centre of mass [kg m^2]"),
            ("friction", "each joint's viscous [N m s/rad] and Coulomb [N m] friction"))
            if final.get(key) is not None)]
        return {"parameter": ", ".join(words), "frame": getattr(law, "frame", None),
                "initial_kg": float(mass[0]) if mass.size else None, **final,
                "frozen_samples": int(getattr(law, "saturated_samples", 0)),
                "start_blend_s": None if blend is None else blend.duration}

    @property
    def warning(self) -> str | None:
        """Why the verdict is not ``ok``, on one line (or None), with a hint to ``sfc-adaptive``
        for a joint beyond tolerance using under :data:`SPARE_TORQUE` of its torque limit."""
        line = self.judgement.warning(self.result.joint_names, self.result.units, self.metrics)
        if line is None or self.spec.controller in ESTIMATING_LAWS:
            return line
        j = self.judgement.worst
        peak, limit = float(self.metrics.peak_torque[j]), float(self.metrics.torque_limit[j])
        if not (self.judgement.ratio[j] > 1.0 and np.isfinite(limit)
                and peak < SPARE_TORQUE * limit):
            return line
        unit = "N m" if self.result.units[j] == "rad" else "N"
        head, verdict, tail = line.rpartition(" (verdict ")
        return (f"{head}; joint {self.result.joint_names[j]!r} used {peak:.3g} of its "
                f"{limit:g} {unit}: a load the model does not know (friction or a payload) "
                "beyond the bank's bound, which --controller sfc-adaptive estimates (a payload "
                f"and each joint's friction){verdict}{tail}")

    def to_dict(self) -> dict[str, Any]:
        """The JSON record: spec, identity, metrics (SI), verdict, bank, gains, imperfections."""
        from sfc_pin.fuzzy.config import bank_to_toml

        result, robot = self.result, self.context.simulated
        out: dict[str, Any] = {
            "run": self.spec.to_dict(), "robot": result.robot,
            "model": self.context.robot.name, "model_source": self.context.robot.source,
            "joints": list(result.joint_names), "units": list(result.units),
            "controller": result.controller, "law": self.spec.controller,
            "plant": result.plant, "duration_s": self.spec.duration, "dt_s": result.dt,
            "completed": result.completed, **self.metrics.to_dict(),
            "limit_hits": dict(zip(result.joint_names, map(int, self.limit_hits), strict=True)),
            **self.judgement.to_dict(result.joint_names, result.units)}
        gains = {name: np.asarray(getattr(self.controller, name)).tolist()
                 for name in ("kp", "kv", "bound") if hasattr(self.controller, name)}
        if gains:
            out["gains"] = gains
        if (adaptive := self.adaptive_record()) is not None:
            out["adaptive"] = adaptive
        bank = self.context.bank
        out["design"] = {
            "source": self.spec.bank,
            "joints": {p.name: {"error": list(p.error), "error_rate": list(p.error_rate),
                                "output": list(p.output)} for p in bank.partitions},
            "toml": bank_to_toml(bank), "notes": list(self.context.notes)}
        out["imperfections"] = self.spec.imperfections.to_dict(robot)
        out.update(self.frame_record())
        return out

    def frame_record(self) -> dict[str, Any]:
        """A Cartesian motion's frame errors over the window: position RMS and largest [mm],
        orientation RMS [deg] (or None), IK residual [mm]; else empty."""
        from sfc_pin.model.cartesian import CartesianTrajectory, frame_errors

        traj, frame = self.context.trajectory, self.spec.frame
        if not isinstance(traj, CartesianTrajectory) or frame is None:
            return {}
        t = self.result.t
        window = t >= self.metrics.transient
        positions, orientations = traj.target(t[window])
        position, angle = frame_errors(self.context.simulated, frame, self.result.q[window],
                                       positions, orientations)
        return {
            "frame": frame,
            "frame_position_rms_mm": 1e3 * float(np.sqrt(np.mean(position**2))),
            "frame_position_max_mm": 1e3 * float(np.max(position)),
            "frame_orientation_rms_deg": None if angle is None else
            float(np.degrees(np.sqrt(np.mean(angle**2)))),
            "ik_residual_mm": 1e3 * float(traj.ik_residual.position)}


def execute(spec: RunSpec, *, context: RobotContext | None = None,
            progress: Progress | None = None,
            label: Callable[[RunSpec], str] | None = None) -> RunOutcome:
    """Prepare (unless ``context`` is given), build, simulate and judge ``spec``, ``label``
    naming the controller (default: its registry's label); SimulationError if it diverges."""
    ctx = context if context is not None else prepare(spec)
    run = build(spec, ctx)
    name = label(spec) if label is not None else LAW_LABELS[spec.controller]
    result = simulate(run.plant, run.controller, ctx.trajectory, spec.settings, q0=run.q0,
                      sensor=run.sensor, actuator=run.actuator, label=name,
                      progress=progress, events=run.events)
    metrics = result.metrics(spec.window_start)
    judgement = judge(metrics, result.units, spec.tolerance, spec.tolerance_m,
                      completed=result.completed)
    return RunOutcome(spec=spec, context=ctx, result=result, metrics=metrics, judgement=judgement,
                      controller=run.controller, limit_hits=run.plant.limit_hits)
