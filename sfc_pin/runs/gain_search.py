"""Computed-torque gains with no sample's torque over its limit (docs/real-conditions.md)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sfc_pin.control.laws import ComputedTorqueController
from sfc_pin.model.robot import Robot
from sfc_pin.model.trajectory import Trajectory
from sfc_pin.simulation.actuation import Actuator
from sfc_pin.simulation.plant import LinkInertiaChange, Plant
from sfc_pin.simulation.result import SimulationResult
from sfc_pin.simulation.sensing import Sensor
from sfc_pin.simulation.simulator import (
    SimulationSettings,
    StopCondition,
    simulate,
    stop_on_saturation,
)

__all__ = ["DEFAULT_BUDGET", "GAIN_SEARCH_RANGE", "GAIN_SEARCH_TOLERANCE", "MIN_STEP",
           "GainSearch", "critically_damped_gains", "ctc_run", "search_ctc_gains"]

#: Search interval of the critically damped natural frequency w [rad/s].
GAIN_SEARCH_RANGE = (0.5, 400.0)
#: Relative width at which the bisection on w stops.
GAIN_SEARCH_TOLERANCE = 0.01
#: Runs the compass search may make beyond the bisection's.
DEFAULT_BUDGET = 120
#: First and smallest multiplicative step of the compass search.
FIRST_STEP, MIN_STEP = 2.0, 1.05


@dataclass(frozen=True)
class GainSearch:
    """:func:`search_ctc_gains`' gains per joint, ``kp`` [1/s^2], ``kv`` [1/s], found and critically
    damped, their objectives (summed RMS error [rad] from ``transient`` [s]), runs, budget."""

    kp: np.ndarray
    kv: np.ndarray
    critical_kp: np.ndarray
    critical_kv: np.ndarray
    objective: float
    critical_objective: float
    transient: float
    runs: int
    budget: int

    def to_dict(self) -> dict[str, Any]:
        """JSON form (gains [1/s^2], [1/s]; objectives [rad])."""
        return {"kp": self.kp.tolist(), "kv": self.kv.tolist(),
                "critical_kp": self.critical_kp.tolist(),
                "critical_kv": self.critical_kv.tolist(), "objective_rad": self.objective,
                "critical_objective_rad": self.critical_objective,
                "transient_s": self.transient, "runs": self.runs, "budget": self.budget,
                "rule": "no sample's commanded torque exceeds its limit",
                "objective": "sum over joints of the RMS position error over t >= transient_s"}


def ctc_run(robot: Robot, plant: Plant, trajectory: Trajectory, settings: SimulationSettings,
            kp: np.ndarray, kv: np.ndarray, *, sensor: Sensor | None = None,
            actuator: Actuator | None = None, stop: StopCondition | None = None,
            label: str = "computed torque", q0: np.ndarray | None = None,
            events: Sequence[LinkInertiaChange] = ()) -> SimulationResult:
    """A computed-torque run, gains kp [1/s^2], kv [1/s], from ``q0`` [rad] or [m], ``events``."""
    return simulate(plant, ComputedTorqueController(robot, kp, kv), trajectory, settings,
                    sensor=sensor, actuator=actuator, stop=stop, label=label, q0=q0, events=events)


#: Samples between two checks of a compass run's error against the best so far.
_BOUND_EVERY = 32
#: Relative margin of that check over the rounding of the error sums (~1e-12 on 1e4 samples).
_BOUND_MARGIN = 1e-9


class _Counter:
    """Feasibility-checked, counted runs, each gain set once; a trial ends early above the best."""

    def __init__(self, robot: Robot, plant: Plant, trajectory: Trajectory,
                 settings: SimulationSettings, transient: float | None = None,
                 **options: Any) -> None:
        settings = dataclasses.replace(settings, saturate=True)
        self.args = (robot, plant, trajectory, settings)
        self.options = options  # ctc_run's sensor, actuator, q0, events
        self.transient = transient
        self.saturated = stop_on_saturation(plant.effort_limit)
        self.limit: list[float] = np.array(plant.effort_limit, dtype=float).tolist()
        self.runs = 0
        self.done: dict[bytes, float | None] = {}  # gain set -> objective (None: saturates)
        self.cut: dict[bytes, float] = {}  # gain set -> the bound its run was cut at
        self.plant = plant
        self.window: tuple[int, float, list[list[float]]] | None = None
        if transient is not None and plant.robot.nq == plant.robot.nv:
            # the window and desired positions as the metrics compute them (e = q_d - q)
            t = np.arange(settings.samples) * settings.dt
            inside = t >= float(transient)
            if not inside.any():
                inside[:] = True
            first = int(np.argmax(inside))
            desired = plant.robot.configuration(trajectory(t).q)
            self.window = (first, 1.0 / int(inside.sum()), desired.tolist())

    def _stop(self, bound: float) -> tuple[StopCondition, list[bool]]:
        plant, cut = self.plant, [False]
        if self.window is None or not bound < float("inf"):
            return self.saturated, cut
        (first, inv_n, desired), lim = self.window, self.limit
        sums = [0.0] * len(lim)
        above = bound * (1.0 + _BOUND_MARGIN)
        joints = range(len(sums))

        def stop(k: int, cmd: np.ndarray) -> bool:
            for c, most in zip(cmd.tolist(), lim, strict=True):
                if abs(c) > most:  # stop_on_saturation's rule, inline
                    return True
            if k < first:
                return False
            qd, q = desired[k], plant.q.tolist()
            for j in joints:
                e = qd[j] - q[j]
                sums[j] += e * e
            if not (k - first) % _BOUND_EVERY and \
                    sum(math.sqrt(x * inv_n) for x in sums) > above:
                cut[0] = True
                return True
            return False

        return stop, cut

    def __call__(self, kp: np.ndarray, kv: np.ndarray, bound: float = float("inf")) -> float | None:
        """The run's summed RMS error over ``t >= transient`` [rad], None when a sample
        saturates, inf when it is above ``bound`` (the run then ends early)."""
        self.runs += 1
        key = np.asarray(kp, dtype=float).tobytes() + b"|" + np.asarray(kv, dtype=float).tobytes()
        if key in self.done:
            return self.done[key]
        if key in self.cut and bound <= self.cut[key]:
            return float("inf")
        stop, cut = self._stop(bound)
        res = ctc_run(*self.args, kp, kv, stop=stop, **self.options)
        if cut[0]:
            self.cut[key] = bound
            return float("inf")
        value = float(np.sum(res.metrics(self.transient).rms_error)) if res.completed else None
        self.done[key] = value
        return value


def _bisect_omega(run: _Counter, n: int) -> np.ndarray:
    def feasible(omega: np.ndarray) -> bool:
        return run(omega**2, 2.0 * omega) is not None

    def bisect(make: Callable[[float], np.ndarray], lo: float, hi: float) -> float:
        if not feasible(make(lo)):
            return lo
        while hi / lo > 1.0 + GAIN_SEARCH_TOLERANCE:
            mid = float(np.sqrt(lo * hi))
            lo, hi = (mid, hi) if feasible(make(mid)) else (lo, mid)
        return lo

    lo, hi = GAIN_SEARCH_RANGE
    common = bisect(lambda w: np.full(n, w), lo, hi)
    omega = np.full(n, common)
    for j in range(n):
        def make(w: float, j: int = j) -> np.ndarray:
            trial = omega.copy()
            trial[j] = w
            return trial
        omega[j] = bisect(make, common, hi)
    return omega


def critically_damped_gains(robot: Robot, plant: Plant, trajectory: Trajectory,
                            settings: SimulationSettings, *,
                            sensor: Sensor | None = None, actuator: Actuator | None = None,
                            q0: np.ndarray | None = None) -> tuple[np.ndarray, int]:
    """(w, runs): the largest w [rad/s] per joint, ``kp = w^2``, ``kv = 2 w``, keeping every
    commanded torque in its limit over the run from ``q0`` [rad] or [m] (default: the start)."""
    run = _Counter(robot, plant, trajectory, settings, sensor=sensor, actuator=actuator, q0=q0)
    return _bisect_omega(run, robot.nv), run.runs


def search_ctc_gains(robot: Robot, plant: Plant, trajectory: Trajectory,
                     settings: SimulationSettings, *, transient: float,
                     budget: int = DEFAULT_BUDGET, sensor: Sensor | None = None,
                     actuator: Actuator | None = None, q0: np.ndarray | None = None,
                     events: Sequence[LinkInertiaChange] = ()) -> GainSearch:
    """Per-joint kp, kv minimising the RMS error after ``transient`` [s], no sample saturating:
    a compass search from the critically damped gains in ``budget`` runs from ``q0`` [rad]/[m]."""
    run = _Counter(robot, plant, trajectory, settings, transient, sensor=sensor,
                   actuator=actuator, q0=q0, events=tuple(events))
    n = robot.nv
    omega = _bisect_omega(run, n)
    critical = np.concatenate([omega**2, 2.0 * omega])
    x = np.log(critical)
    found = run(omega**2, 2.0 * omega)
    best = critical_value = float("inf") if found is None else found
    spent = run.runs
    step = np.log(FIRST_STEP)
    while run.runs - spent < budget and step >= np.log(MIN_STEP):
        improved = False
        for i in range(2 * n):
            for sign in (1.0, -1.0):
                if run.runs - spent >= budget:
                    break
                trial = x.copy()
                trial[i] += sign * step
                gains = np.exp(trial)
                found = run(gains[:n], gains[n:], bound=best)
                value = float("inf") if found is None else found
                if value < best:
                    x, best, improved = trial, value, True
                    break
        if not improved:
            step /= 2.0
    gains = np.exp(x)
    return GainSearch(kp=gains[:n], kv=gains[n:], critical_kp=critical[:n],
                      critical_kv=critical[n:], objective=best, critical_objective=critical_value,
                      transient=transient, runs=run.runs, budget=budget)
