#!/usr/bin/env python3
"""An end-effector path through the Python API: the Panda's hand traces a square in the
horizontal plane (poses turned into joint motion by differential IK), carrying a payload the
controllers do not know, under the sectorial fuzzy law, the adaptive SFC, computed torque and
adaptive computed torque. Writes the square's poses as a CSV that `sfc-pin track panda
--cartesian FILE --frame panda_hand_tcp` reads, and prints each law's position error of the
hand over the second half of the run [mm]."""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

import sfc_pin
from sfc_pin.model.trajectory import default_start

FRAME = "panda_hand_tcp"
LAWS = ("sfc", "sfc-adaptive", "ctc", "ctc-adaptive")


def write_square(path: Path, side: float, leg: float) -> None:
    """The square's corners from the hand's start posture, one every ``leg`` seconds after
    a second at rest (times [s], positions [m])."""
    robot = sfc_pin.load_robot("panda")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.configuration(default_start(robot)))
    p0 = data.oMf[robot.model.getFrameId(FRAME)].translation
    steps = ((0, 0, 0), (0, 0, 0), (side, 0, 0), (side, side, 0), (0, side, 0), (0, 0, 0))
    times = [0.0] + [1.0 + leg * k for k in range(len(steps) - 1)]
    rows = [f"{t:g},{p[0]:.6f},{p[1]:.6f},{p[2]:.6f}"
            for t, p in zip(times, (p0 + np.array(s) for s in steps), strict=True)]
    path.write_text("t,x,y,z\n" + "\n".join(rows) + "\n")


def main(argv: Sequence[str] | None = None) -> int:
    """Trace the square with each law and print the hand's error."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--side", type=float, default=0.2, help="side of the square [m]")
    parser.add_argument("--payload", type=float, default=1.0, help="unknown payload [kg]")
    parser.add_argument("--out", help="folder for square.csv (default: a temporary one)")
    parser.add_argument("--quick", action="store_true", help="a 5 cm square in 3 s")
    args = parser.parse_args(argv)
    side, leg = (0.05, 0.5) if args.quick else (args.side, 2.0)
    duration = 1.0 + 5 * leg
    folder = Path(args.out) if args.out else Path(tempfile.mkdtemp())
    folder.mkdir(parents=True, exist_ok=True)
    csv = folder / "square.csv"
    write_square(csv, side, leg)
    print(f"wrote {csv}")
    base = sfc_pin.RunSpec(robot=sfc_pin.RobotSpec("panda"), trajectory=str(csv),
                           trajectory_kind="cartesian", frame=FRAME, duration=duration,
                           imperfections=sfc_pin.Imperfections(payload=args.payload))
    context = sfc_pin.prepare(base)
    for law in LAWS:
        outcome = sfc_pin.execute(base.with_changes(controller=law), context=context)
        frame = outcome.frame_record()
        print(f"{law:13s} hand error RMS {frame['frame_position_rms_mm']:.4g} mm, largest "
              f"{frame['frame_position_max_mm']:.4g} mm, verdict "
              f"{outcome.judgement.verdict.value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
