#!/usr/bin/env python3
"""Hold any robot through the Python API: each robot of the table tracks its default motion
with a payload at its tip that the controller does not know, under the sectorial fuzzy law
(its default design told the payload range, and not told), the adaptive SFC, fixed-gain
computed torque and adaptive computed torque. Prints one Markdown row per robot, payload and
law: the RMS error over the second half of the joint furthest beyond its tolerance [deg], or
[mm] for a prismatic joint, the saturated share of samples and the verdict (the README's
table)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

from sfc_pin.errors import SimulationError
from sfc_pin.runs.execute import execute
from sfc_pin.runs.prepare import prepare
from sfc_pin.runs.spec import RobotSpec, RunSpec
from sfc_pin.simulation.imperfections import Imperfections

#: robot -> (payload frame or None for the tip frame, payloads [kg]): the UR5, the Panda and
#: the paper's arm over their ranges, the others at half the rated payload of their maker's
#: data sheet (UR10 10 kg, UR3 3 kg, Jaco 2 1.6 kg, Z1 2 kg, xArm7 3.5 kg, TALOS arm 6 kg,
#: Baxter arm 2.2 kg).
ROBOTS: dict[str, tuple[str | None, tuple[float, ...]]] = {
    "ur5": ("tool0", (0.0, 2.5, 5.0)),
    "panda": ("panda_hand_tcp", (0.0, 1.5, 3.0)),
    "cicese_arm2": ("tool", (0.0, 0.5, 1.0)),
    "ur10": ("tool0", (5.0,)),
    "ur3": ("tool0", (1.5,)),
    "kinova": (None, (0.8,)),
    "z1": ("gripperStator", (1.0,)),  # its tip frame is on the gripper's moving jaw
    "xarm7": (None, (1.75,)),
    "talos_arm": ("gripper_left_base_link", (3.0,)),  # its tip frame is on a jaw's motor
    "baxter": ("left_gripper", (1.1,)),  # its tip frame is a finger's tip
}
#: The laws of the table: column name -> (law, whether the design is told the payload).
LAWS = {"sfc (design told)": ("sfc", True), "sfc (not told)": ("sfc", False),
        "sfc-adaptive": ("sfc-adaptive", False), "ctc": ("ctc", False),
        "ctc-adaptive": ("ctc-adaptive", False)}


def row(robot: str, frame: str | None, payload: float, top: float, column: str,
        duration: float, compensate: bool = False, estimate_com: bool = False) -> str:
    """The table row of one run (``compensate``: with the friction feed-forward;
    ``estimate_com``: the adaptive laws estimate the payload's centre of mass too)."""
    law, told = LAWS[column]
    spec = RunSpec(robot=RobotSpec(robot), controller=law,  # type: ignore[arg-type]
                   design_payload=top if told else None, duration=duration,
                   compensate_friction=compensate,
                   estimate_com=estimate_com and law.endswith("-adaptive"),
                   imperfections=Imperfections(payload=payload, payload_frame=frame))
    try:
        outcome = execute(spec, context=prepare(spec))
    except SimulationError as exc:
        return f"| {robot} | {payload:g} | {column} | diverged | - | lost ({exc}) |"
    m = outcome.metrics
    worst = int(outcome.judgement.ratio.argmax())  # the joint furthest beyond its tolerance
    name, unit = outcome.result.joint_names[worst], outcome.result.units[worst]
    error = (f"{math.degrees(m.rms_error[worst]):.3g}" if unit == "rad"
             else f"{1e3 * m.rms_error[worst]:.3g} mm")
    return (f"| {robot} | {payload:g} | {column} | {error} ({name}) | "
            f"{100 * m.saturated_any:.2g} % | {outcome.judgement.verdict.value} |")


def main(argv: Sequence[str] | None = None) -> int:
    """Print the table (``--quick``: the UR5 alone at 5 kg, 1 s runs)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=10.0, help="run length [s]")
    parser.add_argument("--quick", action="store_true", help="one robot, short runs")
    parser.add_argument("--compensate-friction", action="store_true",
                        help="add the robots' nominal friction to every law's torque")
    parser.add_argument("--estimate-com", action="store_true",
                        help="the adaptive laws estimate the payload's centre of mass too")
    parser.add_argument("--robots", nargs="+", choices=sorted(ROBOTS), metavar="ROBOT",
                        help="only these robots of the table")
    args = parser.parse_args(argv)
    robots = {"ur5": ("tool0", (5.0,))} if args.quick else {
        name: entry for name, entry in ROBOTS.items()
        if args.robots is None or name in args.robots}
    duration = 1.0 if args.quick else args.duration
    print("| robot | payload [kg] | law | RMS error [deg] (joint furthest beyond tolerance) | "
          "saturated | verdict |")
    print("| --- | --- | --- | --- | --- | --- |")
    for robot, (frame, payloads) in robots.items():
        for payload in payloads:
            for column in LAWS:
                print(row(robot, frame, payload, max(payloads), column, duration,
                          args.compensate_friction, args.estimate_com), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
