"""Gains for the fixed-gain computed-torque baseline, under the paper's rule.

The paper compares with computed torque "with gains low enough to stay inside the torque
limits". Here that rule is exact: **no sample's commanded torque exceeds its limit** over
the run (checked with :func:`sfc_pin.simulation.simulator.stop_on_saturation`, which ends an
infeasible run at its first saturating sample). Two searches:

- :func:`critically_damped_gains`: the largest critically damped gains, ``kp = w^2``,
  ``kv = 2 w`` per joint, by bisection on a common ``w`` and then on each joint's ``w``.
  On the reference run this is fixed by the first sample alone (at rest, 90 deg away, the
  torque is ``M(q0) Kp e(0)``), so ``kv`` plays no part in it.
- :func:`search_ctc_gains`: from that point, a compass (pattern) search over the ``2 n``
  gains ``log kp_j``, ``log kv_j``, minimising the sum over joints of the RMS position error
  [rad] over ``t >= transient``, an infeasible run counting as infinitely bad. Each sweep
  tries every gain times and divided by a step factor (2 at first) and moves to the first
  improvement; a sweep without one halves the step (in log), down to ``MIN_STEP``. It stops
  at the run budget.

Both take the plant, the sensor and the actuator of the run they tune, so an imperfect plant
is tuned on its own terms.
"""

from __future__ import annotations

import dataclasses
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
    """The outcome of :func:`search_ctc_gains`.

    Attributes:
        kp: Position gains found [1/s^2], per joint.
        kv: Velocity gains found [1/s], per joint.
        critical_kp: Largest critically damped position gains [1/s^2] (``w^2``).
        critical_kv: Their velocity gains [1/s] (``2 w``).
        objective: Sum over joints of the RMS error over ``t >= transient`` [rad] at (kp, kv).
        critical_objective: The same at the critically damped gains [rad].
        transient: Start of the window the objective measures [s].
        runs: Simulations made, bisection included.
        budget: Runs the compass search was allowed.
    """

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
                "objective": "sum over joints of the RMS position error over t >= "
                             "transient_s"}


def ctc_run(robot: Robot, plant: Plant, trajectory: Trajectory, settings: SimulationSettings,
            kp: np.ndarray, kv: np.ndarray, *, sensor: Sensor | None = None,
            actuator: Actuator | None = None, stop: StopCondition | None = None,
            label: str = "computed torque", q0: np.ndarray | None = None,
            events: Sequence[LinkInertiaChange] = ()) -> SimulationResult:
    """One computed-torque run with gains kp [1/s^2], kv [1/s] (controller on ``robot``)
    from ``q0`` [rad] or [m] (default the trajectory's start), the plant's ``events`` (a
    payload schedule) applied."""
    ctrl = ComputedTorqueController(robot, kp, kv)
    return simulate(plant, ctrl, trajectory, settings, sensor=sensor, actuator=actuator,
                    stop=stop, label=label, q0=q0, events=events)


class _Counter:
    """Feasibility-checked runs, counted."""

    def __init__(self, robot: Robot, plant: Plant, trajectory: Trajectory,
                 settings: SimulationSettings, sensor: Sensor | None,
                 actuator: Actuator | None, q0: np.ndarray | None,
                 events: Sequence[LinkInertiaChange] = ()) -> None:
        self.args = (robot, plant, trajectory, dataclasses.replace(settings, saturate=True))
        self.sensor = sensor
        self.actuator = actuator
        self.q0 = q0
        self.events = tuple(events)
        self.stop = stop_on_saturation(plant.effort_limit)
        self.runs = 0

    def __call__(self, kp: np.ndarray, kv: np.ndarray) -> SimulationResult | None:
        """The run, or None when a sample saturates."""
        self.runs += 1
        res = ctc_run(*self.args, kp, kv, sensor=self.sensor, actuator=self.actuator,
                      stop=self.stop, q0=self.q0, events=self.events)
        return res if res.completed else None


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
    """Largest natural frequencies w [rad/s] per joint with ``kp = w^2``, ``kv = 2 w``
    keeping every commanded torque inside its limit over the run from ``q0`` [rad] or [m]
    (default the trajectory's start); returns (w, runs)."""
    run = _Counter(robot, plant, trajectory, settings, sensor, actuator, q0)
    omega = _bisect_omega(run, robot.nv)
    return omega, run.runs


def _objective(result: SimulationResult | None, transient: float) -> float:
    if result is None:
        return float("inf")
    return float(np.sum(result.metrics(transient).rms_error))


def search_ctc_gains(robot: Robot, plant: Plant, trajectory: Trajectory,
                     settings: SimulationSettings, *, transient: float,
                     budget: int = DEFAULT_BUDGET, sensor: Sensor | None = None,
                     actuator: Actuator | None = None,
                     q0: np.ndarray | None = None,
                     events: Sequence[LinkInertiaChange] = ()) -> GainSearch:
    """Per-joint kp, kv minimising the RMS error after ``transient`` [s] with no sample
    saturating, by a compass search from the critically damped gains within ``budget``
    runs (see the module docstring), each run starting at ``q0`` [rad] or [m] (default the
    trajectory's start), the plant's ``events`` (a payload schedule) applied in each."""
    run = _Counter(robot, plant, trajectory, settings, sensor, actuator, q0, events)
    n = robot.nv
    omega = _bisect_omega(run, n)
    critical = np.concatenate([omega**2, 2.0 * omega])
    x = np.log(critical)
    best = critical_value = _objective(run(omega**2, 2.0 * omega), transient)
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
                value = _objective(run(gains[:n], gains[n:]), transient)
                if value < best:
                    x, best, improved = trial, value, True
                    break
        if not improved:
            step /= 2.0
    gains = np.exp(x)
    return GainSearch(kp=gains[:n], kv=gains[n:], critical_kp=critical[:n],
                      critical_kv=critical[n:], objective=best,
                      critical_objective=critical_value, transient=transient, runs=run.runs,
                      budget=budget)
