#!/usr/bin/env python3
"""The stress matrix, through the Python API: the UR5 with 5 kg at tool0 and the Panda with
3 kg at panda_hand_tcp, neither told to the controller, under real conditions (a coarse
encoder, delay and a wrong model, friction the model does not know, long runs, a payload
picked up and put down, a payload whose centre of mass is off its frame, missed and late
samples), for the default SFC, the adaptive SFC, computed torque and adaptive computed
torque. Prints one Markdown row per case and robot: per law the worst joint's RMS error over
the second half [deg], with its verdict when not ok (and the swing before the window when
that is why), its saturated share when above 1 % and, for the adaptive laws, the estimates
more than 5 % off the truth over the second half (the payload's mass "m", the worst
joint's viscous "fv" and Coulomb "fc" friction); for the payload events the largest
error after an event and the time until every joint is back under 0.5 deg. With
--thresholds, prints instead, per robot and law, the first encoder resolution, drop rate and
extra friction on the scanned ladders at which the run is no longer ok. With --estimate-com,
the adaptive laws also estimate the payload's centre of mass, and their cells give how far
its estimate ends from the truth (while a payload is held at the end). With
--velocity-estimator NAME, the cases with an encoder use that estimator."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from sfc_pin.runs.execute import RunOutcome, execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.recovery import event_recovery
from sfc_pin.simulation.sensing import velocity_estimator_names

#: robot -> (payload frame, payload [kg], payload schedule of the events case).
ROBOTS = {"ur5": ("tool0", 5.0, "0:0,3:5,8:0"), "panda": ("panda_hand_tcp", 3.0, "0:0,3:3,8:0")}
#: The laws compared, each with its defaults; those that estimate the payload.
LAWS = ("sfc", "sfc-adaptive", "ctc", "ctc-adaptive")
ADAPTIVE = ("sfc-adaptive", "ctc-adaptive")
#: The cases: name -> (run changes, imperfection changes); "{schedule}" is the robot's.
CASES: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
    "--encoder 4096": ({}, {"encoder": 4096}),
    "--encoder 1024": ({}, {"encoder": 1024}),
    "--encoder 4096 --delay 2 --mass-scale 1.2": ({}, {"encoder": 4096, "delay": 2,
                                                       "mass_scale": 1.2}),
    "--extra-friction 1,0.5": ({}, {"extra_friction": (1.0, 0.5)}),
    "--extra-friction 3,2": ({}, {"extra_friction": (3.0, 2.0)}),
    "--duration 60": ({"duration": 60.0}, {}),
    "--duration 300": ({"duration": 300.0}, {}),
    "payload events, --duration 12": ({"duration": 12.0}, {"payload": 0.0,
                                                           "payload_schedule": "{schedule}"}),
    "--payload-com 0,0,0.1": ({}, {"payload_com": (0.0, 0.0, 0.1)}),
    "--drop-rate 0.01 --jitter 0.0003": ({}, {"drop_rate": 0.01, "jitter": 3e-4}),
}
#: The ladders of --thresholds: encoder counts, drop rates, extra Coulomb friction [N m]
#: (with half as much viscous friction [N m s/rad]).
ENCODERS = (16384, 8192, 4096, 2048, 1024, 512, 256)
DROP_RATES = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4)
FRICTIONS = (0.5, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0)
#: Back on track after an event: every joint's error under this [rad] (0.5 deg).
BOUND = math.radians(0.5)
#: An estimate's cell note: its second half's mean further than this share from the truth.
ESTIMATE_SHARE = 0.05


def spec_for(robot: str, law: str, runs: dict[str, Any], imperfect: dict[str, Any],
             duration: float | None = None, estimate_com: bool = False,
             estimator: str | None = None) -> RunSpec:
    """The run of ``law`` on ``robot`` carrying its payload, changed by ``runs`` (RunSpec
    fields) and ``imperfect`` (Imperfections fields); ``duration`` [s] overrides both;
    ``estimate_com`` asks an adaptive law for the centre of mass too; ``estimator`` is an
    encoder's velocity estimator (None: the default)."""
    frame, mass, schedule = ROBOTS[robot]
    imperfect = dict(imperfect)
    if estimator is not None and imperfect.get("encoder") is not None:
        imperfect["velocity_estimator"] = estimator
    if estimate_com and law in ADAPTIVE:
        runs = {**runs, "estimate_com": True}
    if imperfect.get("payload_schedule") == "{schedule}":
        imperfect["payload_schedule"] = parse_schedule(schedule)
    base = Imperfections(payload=mass, payload_frame=frame)
    spec = RunSpec(robot=RobotSpec(robot), controller=law,  # type: ignore[arg-type]
                   imperfections=replace(base, **imperfect), **runs)
    return spec if duration is None else spec.with_changes(duration=duration)


def estimate_notes(outcome: RunOutcome) -> list[str]:
    """What an adaptive law's estimates miss over the second half (their mean against the
    truth), when more than ESTIMATE_SHARE: the payload's mass [%] (a run whose payload and
    link masses do not change), and the worst joint's viscous and Coulomb friction [%] (a run
    with extra friction: the truth is the model's friction plus it; a joint whose truth is
    none is left out)."""
    mass = outcome.payload_estimate
    if mass is None:
        return []
    imp, start = outcome.spec.imperfections, int(np.searchsorted(outcome.result.t,
                                                                  outcome.spec.window_start))
    notes = []
    if imp.payload > 0 and not imp.payload_schedule and imp.mass_scale == 1.0:
        off = float(np.mean(mass[start:])) / imp.payload - 1.0
        if abs(off) > ESTIMATE_SHARE:
            notes.append(f"m {100 * off:+.0f} %")
    friction = getattr(outcome.controller, "friction_history", None)
    if friction is not None and imp.adds_friction:
        model = outcome.context.friction
        coulomb, viscous = imp.extra_friction_of(outcome.context.robot)
        for k, (what, truth) in enumerate((("fv", np.add(model.viscous, viscous)),
                                           ("fc", np.add(model.coulomb, coulomb)))):
            some = truth > 0
            off = np.abs(np.mean(friction[start:, k][:, some], axis=0) / truth[some] - 1.0)
            if off.size and np.max(off) > ESTIMATE_SHARE:
                notes.append(f"{what} {100 * float(np.max(off)):.0f} % off")
    return notes


def cell(outcome: RunOutcome) -> str:
    """The worst joint's RMS error over the second half [deg], its verdict when not ok (with
    the largest swing before the window beyond the start's [deg] when that is a reason), its
    saturated share when above 1 % and :func:`estimate_notes`; for a run with payload
    events, its largest error after an event [deg] and its slowest recovery [s]."""
    text = f"{math.degrees(float(outcome.metrics.rms_error.max())):.3g}"
    verdict = outcome.judgement.verdict.value
    notes = [] if verdict == "ok" else [verdict]
    swing = outcome.metrics.transient_excess
    if any(r.kind == "transient_error" for r in outcome.judgement.reasons) and swing is not None:
        notes.append(f"swing {math.degrees(float(swing.max())):.3g}")
    saturated = outcome.metrics.saturated_any
    if saturated > 0.01:
        notes.append(f"{100 * saturated:.3g} % sat.")
    notes += estimate_notes(outcome)
    imp = outcome.spec.imperfections
    held = imp.payload_schedule[-1][1] if imp.payload_schedule else imp.payload  # at the end
    com = outcome.to_dict().get("adaptive", {}).get("final_com_m")
    if com is not None and held > 0:  # no payload, no centre of mass
        truth = imp.payload_com
        notes.append(f"c {1e3 * float(np.linalg.norm(np.subtract(com, truth))):.2g} mm off")
    events = [t for t, _ in imp.payload_schedule if t > 0]
    if events:
        result = outcome.result
        after = event_recovery(result.t, result.error, events, BOUND)
        peak = max(e.peak_error for e in after)
        slowest = [e.recovery for e in after]
        back = "never" if None in slowest else f"{max(s for s in slowest if s is not None):.2g} s"
        notes.append(f"peak {math.degrees(peak):.3g}, back in {back}")
    return text + (f" ({', '.join(notes)})" if notes else "")


def matrix(robots: Sequence[str], cases: Sequence[str], duration: float | None,
           estimate_com: bool = False, estimator: str | None = None) -> None:
    """Print the stress matrix's Markdown table."""
    print("| case | robot | " + " | ".join(f"`{law}`" for law in LAWS) + " |")
    print("|" + " --- |" * (2 + len(LAWS)))
    for case in cases:
        runs, imperfect = CASES[case]
        for robot in robots:
            row = [cell(execute(spec_for(robot, law, runs, imperfect, duration, estimate_com,
                                         estimator))) for law in LAWS]
            print(f"| `{case}` | {robot} | " + " | ".join(row) + " |", flush=True)


def first_failure(robot: str, law: str, ladder: Sequence[Any], key: str,
                  duration: float | None, estimate_com: bool = False,
                  estimator: str | None = None) -> str:
    """The first level of ``ladder`` for the imperfection ``key`` at which the run is not
    ``ok`` (its verdict in brackets), or '> last level'."""
    for level in ladder:
        value = (level, level / 2) if key == "extra_friction" else level
        outcome = execute(spec_for(robot, law, {}, {key: value}, duration, estimate_com,
                                   estimator))
        verdict = outcome.judgement.verdict.value
        if verdict != "ok":
            return f"{level:g} ({verdict})"
    return f"> {ladder[-1]:g}"


def thresholds(robots: Sequence[str], duration: float | None, estimate_com: bool = False,
               estimator: str | None = None) -> None:
    """Print the thresholds table."""
    print("| robot | law | encoder [CPR] | drop rate | extra Coulomb friction [N m] |")
    print("| --- | --- | --- | --- | --- |")
    for robot in robots:
        for law in LAWS:
            cells = [first_failure(robot, law, ladder, key, duration, estimate_com, estimator)
                     for ladder, key in ((ENCODERS, "encoder"), (DROP_RATES, "drop_rate"),
                                         (FRICTIONS, "extra_friction"))]
            print(f"| {robot} | `{law}` | " + " | ".join(cells) + " |", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--robots", nargs="+", choices=sorted(ROBOTS), default=list(ROBOTS),
                        metavar="ROBOT", help="robots of the table (default: ur5 panda)")
    parser.add_argument("--cases", nargs="+", choices=list(CASES), default=list(CASES),
                        metavar="CASE", help="cases of the table (default: all)")
    parser.add_argument("--thresholds", action="store_true",
                        help="print the thresholds at which each law stops being ok instead")
    parser.add_argument("--estimate-com", action="store_true",
                        help="the adaptive laws estimate the payload's centre of mass too")
    parser.add_argument("--velocity-estimator", choices=velocity_estimator_names(),
                        metavar="NAME", help="the encoder cases' velocity estimator: "
                        + ", ".join(velocity_estimator_names()) + " (default: the package's)")
    parser.add_argument("--quick", action="store_true",
                        help="the UR5, two cases, 1 s runs (a check that the script runs)")
    args = parser.parse_args(argv)
    duration = None
    if args.quick:
        args.robots, duration = ["ur5"], 1.0
        args.cases = ["--encoder 4096", "--drop-rate 0.01 --jitter 0.0003"]
    np.seterr(all="ignore")
    if args.thresholds:
        thresholds(args.robots, duration, args.estimate_com, args.velocity_estimator)
    else:
        matrix(args.robots, args.cases, duration, args.estimate_com, args.velocity_estimator)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
