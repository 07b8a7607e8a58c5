"""Closed-loop simulation: sampled control, zero-order hold, saturation, friction.

At each sample ``t_k = k dt`` the sensor measures the plant, the controller computes a
torque from the measurement and the desired motion, the torque is clipped to the effort
limits and held while the plant integrates over ``[t_k, t_k + dt)``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from .control import TrackingController
from .errors import SettingsError, SimulationError, SingularInertiaError
from .friction import Friction
from .kernels import native
from .plant import Plant
from .result import SimulationResult
from .robot import Robot
from .sensing import IdealSensor, Sensor
from .trajectory import DesiredMotion, Trajectory

#: A speed above which the state is taken to have diverged [rad/s] or [m/s].
DIVERGENCE_SPEED = 1e4


@dataclass(frozen=True)
class SimulationSettings:
    """How a run is simulated.

    Attributes:
        duration: Length of the run [s], > 0.
        dt: Control sample period [s], > 0; the torque is held between samples.
        substeps: Integration steps per sample period (RK4), >= 1.
        saturate: Clip torques to the effort limits.
        friction: Simulate the plant's friction (the controller never compensates it).
        progress: Print progress on stderr for runs longer than about a second.
        stop_on_saturation: End the run (``completed`` False, no error) at the first sample
            whose commanded torque exceeds a limit; used by gain searches.
        sensor: What the controller measures (default: the true state).
    """

    duration: float = 10.0
    dt: float = 1e-3
    substeps: int = 1
    saturate: bool = True
    friction: bool = True
    progress: bool = False
    stop_on_saturation: bool = False
    sensor: Sensor = field(default_factory=IdealSensor)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise SettingsError(f"duration: expected a positive number of seconds, got "
                                f"{self.duration}")
        if not (np.isfinite(self.dt) and 0 < self.dt <= self.duration):
            raise SettingsError(f"dt: expected 0 < dt <= duration [s], got {self.dt}")
        if int(self.substeps) != self.substeps or self.substeps < 1:
            raise SettingsError(f"substeps: expected an integer >= 1, got {self.substeps}")

    @property
    def samples(self) -> int:
        """Number of control samples."""
        return round(self.duration / self.dt)


def simulate(plant: Robot, controller: TrackingController, trajectory: Trajectory,
             settings: SimulationSettings | None = None, *,
             q0: npt.ArrayLike | None = None, v0: npt.ArrayLike | None = None,
             friction: Friction | None = None, label: str | None = None) -> SimulationResult:
    """Run the closed loop and return its record.

    Args:
        plant: The simulated robot (its model may differ from the controller's).
        controller: The control law, built on its own model of the robot.
        trajectory: Desired joint motion.
        settings: Simulation settings (defaults: 10 s at 1 ms with friction and saturation).
        q0: Initial joint positions [rad] or [m] (size nv); default zero.
        v0: Initial joint velocities [rad/s] (size nv); default zero.
        friction: The plant's friction; default :meth:`Friction.for_robot`.
        label: Name of the controller in the result; default its class name.

    Raises:
        SimulationError: The state became non-finite or diverged; ``.result`` holds the run
            up to that sample.
    """
    s = settings or SimulationSettings()
    n = plant.nv
    if controller.robot.nv != n or trajectory.nv != n:
        raise SettingsError(f"plant has {n} joints, controller {controller.robot.nv}, "
                            f"trajectory {trajectory.nv}")
    fr = (friction or Friction.for_robot(plant)) if s.friction else None
    sim = Plant(plant, fr)
    steps = s.samples
    t = np.arange(steps) * s.dt
    desired = trajectory(t)
    qd_conf = plant.configuration(desired.q)
    limit = plant.effort_limit
    positions0 = np.zeros(n) if q0 is None else np.asarray(q0, dtype=float)
    q = plant.configuration(positions0)
    v = np.zeros(n) if v0 is None else np.array(v0, dtype=float)
    if q.shape != (plant.nq,) or v.shape != (n,):
        raise SettingsError(f"q0, v0: expected {n} values each, got {positions0.shape}, "
                            f"{v.shape}")
    check_inertia(plant, q)

    rec_q = np.empty((steps, plant.nq))
    rec_v = np.empty((steps, n))
    rec_cmd = np.empty((steps, n))
    rec_tau = np.empty((steps, n))
    sensor = s.sensor
    sensor.reset(positions0, v)
    euclidean = plant.nq == n
    h = s.dt / s.substeps
    clip_limit = limit if s.saturate else np.full(n, np.inf)
    clip = native.clip if native is not None else _clip
    ideal = sensor.ideal
    torque = controller.torque
    advance = sim.advance
    stop_on_saturation = s.stop_on_saturation
    substeps = range(s.substeps)
    rows = zip(qd_conf, desired.v, desired.a, rec_tau, rec_cmd, strict=True)  # row views
    progress = _Progress(steps) if s.progress else None
    failure: tuple[float, str, str] | None = None
    stopped = False
    k = 0
    for k, (qd_k, vd_k, ad_k, tau, cmd) in enumerate(rows):
        rec_q[k] = q
        rec_v[k] = v
        if ideal:
            qm, vm = q, v
        else:
            pm, vm = sensor.measure(q if euclidean else plant.joint_positions(q), v)
            qm = pm if euclidean else plant.configuration(pm)
        if clip(tau, cmd, torque(qm, vm, qd_k, vd_k, ad_k), clip_limit) and stop_on_saturation:
            k += 1
            stopped = True
            break
        for _ in substeps:
            q, v = advance(q, v, tau, h)
        if not sim.speed < DIVERGENCE_SPEED:
            bad = ~(np.abs(v) < DIVERGENCE_SPEED)
            j = int(np.flatnonzero(bad)[0]) if bad.any() else 0
            failure = (float(t[k] + s.dt), plant.joint_names[j],
                       "non-finite" if not np.isfinite(v[j]) else f"{v[j]:.3g}")
            k += 1
            break
        if progress is not None:
            progress.update(k)
    else:
        k = steps
    if progress is not None:
        progress.done()

    result = _record(plant, controller, label, s.dt, t[:k], rec_q[:k], rec_v[:k], desired,
                     qd_conf[:k], rec_cmd[:k], rec_tau[:k],
                     completed=failure is None and not stopped,
                     extra={"impulse_steps": sim.impulse_steps,
                            "redone_steps": sim.redone_steps, "substeps": s.substeps})
    if failure is not None:
        when, joint, value = failure
        raise SimulationError(f"simulation diverged at t = {when:.4g} s: joint {joint!r} "
                              f"velocity {value}", time=when, joint=joint, result=result)
    return result


def _clip(out: np.ndarray, cmd: np.ndarray, x: np.ndarray, limit: np.ndarray) -> bool:
    """cmd = x, out = clip(x, -limit, limit); whether a value was clipped (NumPy fallback)."""
    cmd[:] = x
    np.clip(x, -limit, limit, out=out)
    return bool(np.any(np.abs(x) > limit))


#: Smallest eigenvalue of M(q) relative to its largest below which M counts as singular.
SINGULAR_INERTIA = 1e-12


def check_inertia(robot: Robot, q: np.ndarray) -> None:
    """Raise SingularInertiaError when M(q) is (numerically) singular: some joints move no mass,
    and forward dynamics is undefined. The message names them and the remedy."""
    w, vec = np.linalg.eigh(robot.mass_matrix(q))
    if w[0] > SINGULAR_INERTIA * max(w[-1], 1e-300):
        return
    weak = np.abs(vec[:, w <= SINGULAR_INERTIA * max(w[-1], 1e-300)]).max(axis=1)
    names = [robot.joint_names[i] for i in np.flatnonzero(weak > 0.1)]
    raise SingularInertiaError(
        f"the inertia matrix of robot {robot.name!r} is singular (smallest eigenvalue "
        f"{w[0]:.3g} kg m^2): joints {', '.join(names)} move (almost) no mass; lock them "
        "(lock_joints / --lock)", names)


def _record(plant: Robot, controller: TrackingController, label: str | None, dt: float,
            t: np.ndarray, q: np.ndarray, v: np.ndarray, desired: DesiredMotion,
            qd_conf: np.ndarray,
            cmd: np.ndarray, tau: np.ndarray, completed: bool,
            extra: dict[str, int]) -> SimulationResult:
    k = t.size
    if plant.nq == plant.nv:
        error = qd_conf - q
    else:
        error = np.array([pin.difference(plant.model, a, b)
                          for a, b in zip(q, qd_conf, strict=True)])
        error = error.reshape(k, plant.nv)
    return SimulationResult(
        t=t, q=q, positions=plant.joint_positions(q), v=v, q_d=desired.q[:k],
        v_d=desired.v[:k], error=error, tau_cmd=cmd, tau=tau, joint_names=plant.joint_names,
        units=tuple(j.unit for j in plant.joints), torque_limit=plant.effort_limit, dt=dt,
        controller=label or type(controller).__name__, robot=plant.name, completed=completed,
        extra=extra)


class _Progress:
    """Percentage on stderr, only once a run has lasted more than a second."""

    def __init__(self, steps: int) -> None:
        self.steps = steps
        self.start = time.perf_counter()
        self.shown = False
        self.last = self.start

    def update(self, k: int) -> None:
        if k % 256:
            return
        now = time.perf_counter()
        if now - self.start > 1.0 and now - self.last > 0.5:
            self.last = now
            self.shown = True
            print(f"\r  simulating {100.0 * k / self.steps:5.1f} %", end="", file=sys.stderr,
                  flush=True)

    def done(self) -> None:
        if self.shown:
            print(f"\r  simulated in {time.perf_counter() - self.start:.1f} s   ",
                  file=sys.stderr, flush=True)
