"""The paper's experiment: every law on the CICESE arm (docs/real-conditions.md)."""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from sfc_pin.errors import SettingsError
from sfc_pin.fuzzy.bank import SectorialFuzzyBank
from sfc_pin.model.loading import ARM_URDF
from sfc_pin.runs.execute import RunOutcome, build, execute
from sfc_pin.runs.gain_search import DEFAULT_BUDGET, GainSearch, search_ctc_gains
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.plants import PlantName
from sfc_pin.simulation.result import SimulationResult, TrackingMetrics
from sfc_pin.simulation.simulator import Progress
from sfc_pin.values import integer

__all__ = ["CONTROLLERS", "TRANSIENT", "ExperimentOutcome", "run_paper_experiment"]

#: Errors are evaluated after this initial transient [s] (the reference setup).
TRANSIENT = 2.0

#: The laws compared, JSON key (``ctc-critical``: ``ctc`` at critically damped gains) -> label.
CONTROLLERS: Mapping[str, str] = MappingProxyType({
    "sfc": "SFC (paper)", "ctc": "CTC searched", "ctc-critical": "CTC crit. damped",
    "ctc-bounded": "CTC bounded", "ctc-matched": "CTC matched"})


@dataclass(frozen=True)
class ExperimentOutcome:
    """Every law's :class:`~sfc_pin.runs.execute.RunOutcome` from ``TRANSIENT`` [s], keyed as
    :data:`CONTROLLERS`, the gain ``search``, the SFC's ideal closed loop, ``wall_time`` [s]."""

    outcomes: Mapping[str, RunOutcome]
    search: GainSearch
    ideal_sfc: SimulationResult
    wall_time: float

    def __post_init__(self) -> None:
        if set(self.outcomes) != set(CONTROLLERS):
            raise SettingsError(f"outcomes: expected one per law {list(CONTROLLERS)}, got "
                                f"{list(self.outcomes)}", field="outcomes",
                                value=list(self.outcomes))
        object.__setattr__(self, "outcomes", MappingProxyType(dict(self.outcomes)))

    @property
    def runs(self) -> Mapping[str, SimulationResult]:
        """Each law's closed-loop record."""
        return MappingProxyType({k: o.result for k, o in self.outcomes.items()})

    @property
    def gains(self) -> Mapping[str, tuple[np.ndarray, np.ndarray]]:
        """Gains per computed-torque law: ``(kp [1/s^2], kv [1/s])``."""
        return MappingProxyType({
            k: (np.asarray(o.controller.kp), np.asarray(o.controller.kv))  # type: ignore[attr-defined]
            for k, o in self.outcomes.items() if hasattr(o.controller, "kp")})

    @property
    def verdicts(self) -> Mapping[str, str]:
        """Each law's verdict (:mod:`sfc_pin.runs.verdict`)."""
        return MappingProxyType({k: o.judgement.verdict.value for k, o in self.outcomes.items()})

    @property
    def bank(self) -> SectorialFuzzyBank:
        """The fuzzy bank used."""
        return self.outcomes["sfc"].context.bank

    @property
    def sfc(self) -> SimulationResult:
        """The sectorial fuzzy controller's run."""
        return self.runs["sfc"]

    @property
    def ctc(self) -> SimulationResult:
        """The computed-torque run at the searched gains."""
        return self.runs["ctc"]

    @property
    def kp(self) -> np.ndarray:
        """Searched computed-torque position gains [1/s^2]."""
        return self.search.kp

    @property
    def settled_from(self) -> float:
        """Start of the settled window, half the run [s]."""
        return 0.5 * self.duration

    @property
    def duration(self) -> float:
        """Length of the runs [s]."""
        return float(self.sfc.t[-1] + self.sfc.dt)

    def metrics(self, name: str, settled: bool = False) -> TrackingMetrics:
        """Metrics of law ``name`` over ``t >= TRANSIENT`` (or the settled window)."""
        if not settled:
            return self.outcomes[name].metrics
        return self.runs[name].metrics(self.settled_from)

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary: per law its ``track --json`` record, errors [deg] over both windows,
        gains kp [1/s^2], kv [1/s]; windows [s], timing, search, imperfections."""
        deg = np.ones(self.sfc.error.shape[1], dtype=bool)
        errors = ("rms_error_deg", "max_error_deg")
        out: dict[str, Any] = {}
        gains = self.gains
        for name, outcome in self.outcomes.items():
            d = outcome.to_dict()
            early = outcome.metrics.to_dict(degrees=deg)
            late = self.metrics(name, settled=True).to_dict(degrees=deg)
            d.update({key: early[key] for key in errors})
            d["settled"] = {"from_s": late["transient_s"], **{key: late[key] for key in errors}}
            if name in gains:
                d["kp"], d["kv"] = (gain.tolist() for gain in gains[name])
            out[name] = d
        out["ctc-bounded"]["bound_rad_per_s2"] = [p.output[-1] for p in self.bank.partitions]
        out.update({
            "transient_s": TRANSIENT, "settled_from_s": self.settled_from, "plant": self.sfc.plant,
            "duration_s": self.duration, "dt_s": self.sfc.dt, "wall_time_s": self.wall_time,
            "gain_search": self.search.to_dict(), "gain_search_runs": self.search.runs,
            "imperfections": out["sfc"]["imperfections"],
        })
        return out


def run_paper_experiment(duration: float = 10.0, dt: float = 1e-3, *,
                         imperfections: Imperfections | None = None,
                         plant: PlantName = "native", budget: int = DEFAULT_BUDGET,
                         progress: Progress | None = None) -> ExperimentOutcome:
    """The reference experiment, runs of ``duration`` [s] sampled every ``dt`` [s] on ``plant``
    with ``imperfections``; ``budget``: the compass search's runs; ``progress``: the SFC run's."""
    start = time.perf_counter()
    integer("gain search budget", budget, low=0, field="budget")
    imp = imperfections if imperfections is not None else Imperfections()
    base = RunSpec(robot=RobotSpec(str(ARM_URDF)), controller="sfc", trajectory="paper",
                   bank="paper", plant=plant, imperfections=imp, duration=duration, dt=dt,
                   transient=TRANSIENT if TRANSIENT < duration else None)
    context = prepare(base)
    built = build(base, context)
    outcomes: dict[str, RunOutcome] = {}

    def run(name: str, spec: RunSpec) -> None:
        outcomes[name] = execute(spec, context=context, label=lambda _: CONTROLLERS[name],
                                 progress=progress if name == "sfc" else None)

    run("sfc", base)
    search = search_ctc_gains(context.robot, built.plant, context.trajectory, base.settings,
                              transient=TRANSIENT, budget=budget, sensor=built.sensor,
                              actuator=built.actuator, q0=built.q0, events=built.events)
    for name, kp, kv in (("ctc", search.kp, search.kv),
                         ("ctc-critical", search.critical_kp, search.critical_kv)):
        run(name, base.with_changes(controller="ctc", kp=tuple(kp), kv=tuple(kv)))
    for name in ("ctc-bounded", "ctc-matched"):
        run(name, base.with_changes(controller=name))
    ideal = execute(base.with_changes(plant="native", friction=False, saturate=False,
                                      imperfections=Imperfections()),
                    context=context, label=lambda _: "SFC, ideal loop").result
    return ExperimentOutcome(outcomes=outcomes, search=search, ideal_sfc=ideal,
                             wall_time=time.perf_counter() - start)
