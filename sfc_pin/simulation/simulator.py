"""Closed-loop simulation: at each sample ``t_k = k dt`` [s] the sensor measures the plant and the
torque, clipped to the effort limits, is held over ``[t_k, t_k + dt)`` (or is late or missed)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sfc_pin.control.laws import TrackingController
from sfc_pin.errors import SettingsError, SimulationError
from sfc_pin.kernels import clip as _clip
from sfc_pin.model.trajectory import Trajectory, position_range
from sfc_pin.simulation.actuation import Actuator
from sfc_pin.simulation.budget import check_run_size
from sfc_pin.simulation.plant import LinkInertiaChange, Plant
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.sensing import IdealSensor, Sensor
from sfc_pin.values import is_number

__all__ = ["DIVERGENCE_SPEED", "PROGRESS_EVERY", "Progress", "SimulationSettings",
           "StopCondition", "event_samples", "simulate", "stop_on_saturation"]

DIVERGENCE_SPEED = 1e4  #: A speed [rad/s] or [m/s] above which the state has diverged.
#: ``stop(k, tau_cmd)``: whether to end the run after sample ``k`` (unclipped torque [N m]).
StopCondition = Callable[[int, np.ndarray], bool]
Progress = Callable[[int, int], None]  #: (done, total) [samples], every PROGRESS_EVERY and at end.
PROGRESS_EVERY = 256


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is sampled, validated."""

    duration: float = 10.0  # [s] > 0
    dt: float = 1e-3  # the control period [s], 0 < dt <= duration: the torque held between samples
    saturate: bool = True  # to the effort limits

    def __post_init__(self) -> None:
        for name in ("duration", "dt"):
            value = getattr(self, name)
            if not is_number(value):
                raise SettingsError(f"{name}: expected a number of seconds, got {value!r}",
                                    field=name, value=value)
            object.__setattr__(self, name, float(value))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise SettingsError(f"duration: expected a positive number of seconds, "
                                f"got {self.duration}", field="duration", value=self.duration)
        if not (np.isfinite(self.dt) and 0 < self.dt <= self.duration):
            raise SettingsError(f"dt: expected 0 < dt <= duration [s], got {self.dt}",
                                field="dt", value=self.dt)

    @property
    def samples(self) -> int:
        """Number of control samples."""
        return round(self.duration / self.dt)


def stop_on_saturation(limit: npt.ArrayLike) -> StopCondition:
    """Stop at the first sample asking more than ``limit`` [N m] of a joint (floats: no NumPy)."""
    lim = np.array(limit, dtype=float).tolist()

    def stop(k: int, tau_cmd: np.ndarray) -> bool:
        for c, bound in zip(tau_cmd.tolist(), lim, strict=True):
            if abs(c) > bound:
                return True
        return False

    return stop


class _Run:
    """The arrays and pieces of one run, all reset before its loop."""

    def __init__(self, plant: Plant, controller: TrackingController, trajectory: Trajectory,
                 settings: SimulationSettings, q0: npt.ArrayLike | None, v0: npt.ArrayLike | None,
                 sensor: Sensor | None, actuator: Actuator | None) -> None:
        robot, n = plant.robot, plant.robot.nv
        if controller.robot.nv != n or trajectory.nv != n:
            raise SettingsError(
                f"plant has {n} joints, controller {controller.robot.nv}, trajectory "
                f"{trajectory.nv}", field="joints", value=(n, controller.robot.nv, trajectory.nv))
        positions0 = np.array(trajectory(np.zeros(1)).q[0] if q0 is None else q0, dtype=float)
        v = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
        if positions0.shape != (n,) or v.shape != (n,):
            raise SettingsError(f"q0, v0: expected {n} values each, got shapes {positions0.shape}, "
                                f"{v.shape}", field="q0", value=(positions0.shape, v.shape))
        if not (np.all(np.isfinite(positions0)) and np.all(np.isfinite(v))):
            raise SettingsError(f"q0, v0: expected finite values, got {positions0.tolist()}, "
                                f"{v.tolist()}", field="q0",
                                value=(positions0.tolist(), v.tolist()))
        q = robot.configuration(positions0)
        robot.check_inertia(q)
        plant.reset(q, v)
        self.sensor = sensor if sensor is not None else IdealSensor()
        self.sensor.reset(positions0, v)
        controller.reset(settings.dt)
        if actuator is not None:
            actuator.reset(n, settings.dt)
        self.plant, self.controller, self.actuator = plant, controller, actuator
        steps, self.dt = settings.samples, settings.dt
        check_run_size(steps, robot.nq, n, duration=settings.duration, dt=settings.dt)
        self.t = np.arange(steps) * settings.dt
        self.desired = trajectory(self.t)
        self.qd_config = robot.configuration(self.desired.q)
        self.record = tuple(np.empty((steps, m)) for m in (robot.nq, n, n, n))  #: q, v, asked, tau
        self.limit = plant.effort_limit if settings.saturate else np.full(n, np.inf)
        #: q_d, v_d and a_d as C-contiguous arrays (samples, nv), for :meth:`Plant.closed_loop`.
        self.law_inputs = tuple(np.ascontiguousarray(x, dtype=float)
                                for x in (self.qd_config, self.desired.v, self.desired.a))


def _samples(run: _Run, stop: StopCondition | None, progress: Progress | None, start: int,
             end: int) -> tuple[int, str | None, bool]:
    """:func:`_loop`'s samples, by :meth:`Plant.closed_loop` where the plant and law allow it."""
    law = run.controller.euclidean_law() if run.sensor.ideal and run.actuator is None else None
    k = start
    while law is not None and k < end:
        # through the next sample that reports progress (k % PROGRESS_EVERY == 0)
        upto = end if progress is None else min(end, -(-k // PROGRESS_EVERY) * PROGRESS_EVERY + 1)
        ran = run.plant.closed_loop(law, run.law_inputs, run.record, run.limit, k, upto,
                                    run.dt, DIVERGENCE_SPEED, stop)
        if ran is None:
            break
        k, why = ran
        if why == "refused":
            k, failure, early = _loop(run, stop, progress, k, k + 1)
            if early:
                return k, failure, True
        elif why == "stop":
            return k, None, True
        elif why == "diverged":
            return k, _divergence(run.plant, float(run.t[k - 1] + run.dt)), True
        elif progress is not None and not (k - 1) % PROGRESS_EVERY:
            progress(k - 1, len(run.t))
    return _loop(run, stop, progress, k, end)


def _loop(run: _Run, stop: StopCondition | None, progress: Progress | None, start: int,
          end: int) -> tuple[int, str | None, bool]:
    """Samples ``start`` to ``end - 1``: (samples recorded, why it ended early or None, early)."""
    plant, sensor, robot, actuator = run.plant, run.sensor, run.plant.robot, run.actuator
    euclidean = robot.nq == robot.nv
    torque, advance, dt, limit = run.controller.torque, plant.advance, run.dt, run.limit
    rec_q, rec_v, rec_cmd, rec_tau = run.record
    rows = zip(run.qd_config[start:end], run.desired.v[start:end], run.desired.a[start:end],
               rec_tau[start:end], rec_cmd[start:end], strict=True)  # row views
    for k, (qd_k, vd_k, ad_k, tau, cmd) in enumerate(rows, start):
        q, v = plant.q, plant.v
        rec_q[k], rec_v[k] = q, v
        if not sensor.ideal:
            pm, v = sensor.measure(q if euclidean else robot.joint_positions(q), v)
            q = pm if euclidean else robot.configuration(pm)
        try:
            asked = torque(q, v, qd_k, vd_k, ad_k)
        except SettingsError as exc:  # a state or measurement gone non-finite
            return (k + 1, f"the controller refused its inputs at t = {run.t[k]:.4g} s: "
                           f"{exc}", True)
        if _clip(tau, cmd, asked, limit) < 0:
            return k + 1, f"the commanded torque is not a number at t = {run.t[k]:.4g} s", True
        if not sensor.ideal:
            sensor.command(tau)
        if stop is not None and stop(k, cmd):
            return k + 1, None, True
        if actuator is None:
            advance(tau, dt)
        else:
            actuator.advance(plant, tau)  # tau becomes the torque the sample ends with
        if not plant.speed < DIVERGENCE_SPEED:
            return k + 1, _divergence(plant, float(run.t[k] + dt)), True
        if progress is not None and not k % PROGRESS_EVERY:
            progress(k, len(run.t))
    return end, None, False


def event_samples(events: Sequence[LinkInertiaChange], dt: float,
                  samples: int) -> list[tuple[int, LinkInertiaChange]]:
    """Each change of ``events`` in time order, with the first sample ``k`` at or after its time
    (``k dt`` [s], to 1e-9 of a sample) below ``samples``; SettingsError unless finite, >= 0 [s]."""
    out = []
    for event in sorted(events, key=lambda e: e.time):
        if not (math.isfinite(event.time) and event.time >= 0):
            raise SettingsError(f"events: expected times >= 0 [s], got {event.time!r}",
                                field="events", value=event.time)
        k = max(0, math.ceil(event.time / dt - 1e-9))
        if k < samples:
            out.append((k, event))
    return out


def _fastest_joint(plant: Plant) -> int:
    """Index of the first joint whose speed is not below DIVERGENCE_SPEED (0 when none)."""
    return int(np.argmax(~(np.abs(plant.v) < DIVERGENCE_SPEED)))


def _divergence(plant: Plant, when: float) -> str:
    """Why the run ended at ``when`` [s]: its state diverged."""
    j = _fastest_joint(plant)
    value = "non-finite" if not np.isfinite(plant.v[j]) else f"{plant.v[j]:.3g}"
    return (f"simulation diverged at t = {when:.4g} s: joint {plant.joint_names[j]!r} "
            f"velocity {value}")


def simulate(plant: Plant, controller: TrackingController, trajectory: Trajectory,
             settings: SimulationSettings | None = None, *, q0: npt.ArrayLike | None = None,
             v0: npt.ArrayLike | None = None, sensor: Sensor | None = None,
             actuator: Actuator | None = None, stop: StopCondition | None = None,
             label: str | None = None, progress: Progress | None = None,
             events: Sequence[LinkInertiaChange] = ()) -> SimulationResult:
    """Run ``controller`` (built on its own model of the robot) on ``plant`` along ``trajectory``
    and return the record, sampled as ``settings`` say (default 10 s at 1 ms, saturated), from
    joint positions ``q0`` [rad] or [m] and velocities ``v0`` [rad/s] (size nv each; default
    ``trajectory(0).q`` and zero). ``sensor`` is what the controller measures (default the true
    state), ``actuator`` how each sample's torque reaches the plant, late or missed (default at
    once), both reset here; the result's ``tau`` is the torque each sample ends with. ``stop``
    returning True ends the run early (``completed`` False, no error); ``label`` names the
    controller in the result (default its class name); ``progress`` is told (samples done, samples
    in all) as the run goes and at its end; ``events``, payload events, apply before the first
    sample at or after their time (:func:`event_samples`), the controller not told.
    SimulationError when the state becomes non-finite or diverges (``.result``: the run so far)."""
    s = settings if settings is not None else SimulationSettings()
    run = _Run(plant, controller, trajectory, s, q0, v0, sensor, actuator)
    start = 0
    changes: list[tuple[int, LinkInertiaChange | None]] = [
        *event_samples(events, run.dt, len(run.t)), (len(run.t), None)]
    for end, event in changes:  # the inertia changed before sample end
        k, failure, early = _samples(run, stop, progress, start, end)
        if early or event is None:
            break
        run.plant.set_link_inertia(event.joint, event.inertia)
        start = k
    if progress is not None:
        progress(k, len(run.t))
    robot = run.plant.robot
    rec_q, rec_v, rec_cmd, rec_tau = run.record
    q, qd = rec_q[:k], run.qd_config[:k]
    error = qd - q if robot.nq == robot.nv else np.array(
        [robot.difference(a, b) for a, b in zip(q, qd, strict=True)]).reshape(k, robot.nv)
    result = SimulationResult(
        t=run.t[:k], q=q, positions=robot.joint_positions(q), v=rec_v[:k], q_d=run.desired.q[:k],
        q_d_config=qd, v_d=run.desired.v[:k], error=error, tau_cmd=rec_cmd[:k], tau=rec_tau[:k],
        joint_names=robot.joint_names, units=tuple(j.unit for j in robot.joints),
        torque_limit=robot.effort_limit, dt=run.dt,
        controller=label or type(run.controller).__name__, robot=robot.name, plant=run.plant.name,
        completed=k == len(run.t) and failure is None, plant_stats=dict(run.plant.stats()),
        joint_range=np.ptp(np.stack(position_range(robot)), axis=0))
    if failure is not None:
        raise SimulationError(failure, time=float(run.t[k - 1] + s.dt),
                              joint=plant.joint_names[_fastest_joint(plant)], result=result)
    return result
