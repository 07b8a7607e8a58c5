#!/usr/bin/env python3
"""Payload events: the UR5 picks up 5 kg at tool0 at 3 s and puts it down at 8 s, the Panda
3 kg at panda_hand_tcp, over 12 s of its default motion, under the adaptive laws, which are
not told (the plant's schedule, --payload-schedule). Prints one Markdown row per robot and
law: the worst joint's RMS error over the second half [deg], the largest error of the run
[deg], and after each event the largest error until the next and the time until every joint
is back under 0.5 deg for good [s]. With --npz, reads a `sfc-pin track --npz` file instead
and prints the same for the event times given."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np

from sfc_pin.runs.execute import execute
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections
from sfc_pin.simulation.payload_schedule import parse_schedule
from sfc_pin.simulation.recovery import event_recovery

#: robot -> (payload frame, schedule): the runs of docs/simulation.md.
CASES = {"ur5": ("tool0", "0:0,3:5,8:0"), "panda": ("panda_hand_tcp", "0:0,3:3,8:0")}
#: The laws compared.
LAWS = ("sfc-adaptive", "ctc-adaptive")
#: Back on track: every joint's error under this [rad] (0.5 deg).
BOUND = math.radians(0.5)


def cells(t: np.ndarray, error: np.ndarray, events: Sequence[float], rms: float) -> str:
    """The row's cells after its names: RMS [deg], peak [deg], then per event the peak
    until the next [deg] and the recovery [s] ('never' when the span ends above the
    bound)."""
    out = [f"{math.degrees(rms):.3g}", f"{math.degrees(float(np.abs(error).max())):.3g}"]
    for event in event_recovery(t, error, events, BOUND):
        out.append(f"{math.degrees(event.peak_error):.3g}")
        out.append("never" if event.recovery is None else f"{event.recovery:.3g}")
    return " | ".join(out)


def header(events: Sequence[float]) -> str:
    """The table's header for the event times ``events`` [s]."""
    columns = ["robot", "schedule", "law", "RMS, 2nd half [deg]", "peak [deg]"]
    for when in events:
        columns += [f"peak after {when:g} s [deg]", f"back under 0.5 deg after {when:g} s [s]"]
    return "| " + " | ".join(columns) + " |\n|" + " --- |" * len(columns)


def run_row(robot: str, frame: str, schedule: str, law: str, duration: float,
            plant: str) -> str:
    """The row of one run of ``duration`` [s], the schedule's times scaled to it."""
    scale = duration / 12.0
    events = tuple((t * scale, m) for t, m in parse_schedule(schedule))
    spec = RunSpec(robot=RobotSpec(robot), controller=law,  # type: ignore[arg-type]
                   duration=duration, plant=plant,  # type: ignore[arg-type]
                   imperfections=Imperfections(payload_frame=frame, payload_schedule=events))
    outcome = execute(spec)
    result = outcome.result
    times = [t for t, _ in events if t > 0]
    return (f"| {robot} | {schedule} | {law} | "
            + cells(result.t, result.error, times, float(np.max(outcome.metrics.rms_error)))
            + " |")


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table (``--quick``: the UR5 alone, 2 s runs, the events scaled to them)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="the UR5 alone, 2 s runs")
    parser.add_argument("--plant", default="native", choices=("native", "mujoco"),
                        help="the simulated physics (default native)")
    parser.add_argument("--npz", metavar="RUN.npz",
                        help="read a `sfc-pin track --npz` run instead of running the table")
    parser.add_argument("--events", metavar="T[,T...]", default="3,8",
                        help="with --npz, the event times [s] (default 3,8)")
    args = parser.parse_args(argv)
    if args.npz is not None:
        times = [float(x) for x in args.events.split(",")]
        with np.load(args.npz) as run:
            t, error = run["t"], run["error"]
            second = t >= 0.5 * float(t[-1] + run["dt"])
            rms = float(np.sqrt(np.mean(error[second] ** 2, axis=0)).max())
            robot, law = str(run["robot"]), str(run["controller"])
        print(header(times))
        print(f"| {robot} | {args.npz} | {law} | {cells(t, error, times, rms)} |")
        return 0
    cases = {"ur5": CASES["ur5"]} if args.quick else CASES
    duration = 2.0 if args.quick else 12.0
    print(header([3.0 * duration / 12.0, 8.0 * duration / 12.0]))
    for robot, (frame, schedule) in cases.items():
        for law in LAWS:
            print(run_row(robot, frame, schedule, law, duration, args.plant), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
