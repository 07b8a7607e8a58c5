#!/usr/bin/env python3
"""Any robot through the Python API: load it (a URDF path or an example-robot-data name),
fit the default trajectory and fuzzy design to its limits, track it with the sectorial
fuzzy controller on a plant that carries an unknown payload at its tip, and print the
per-joint errors."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

import sfc_pin
from sfc_pin.control.design import default_motion
from sfc_pin.model.mismatch import with_payload


def main(argv: Sequence[str] | None = None) -> int:
    """Track ``robot`` for ``--duration`` seconds with a ``--payload`` the controller does
    not know."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robot", nargs="?", default="ur5", help="URDF path or robot name")
    parser.add_argument("--duration", type=float, default=4.0, help="run length [s]")
    parser.add_argument("--payload", type=float, default=0.5, help="tip payload [kg]")
    args = parser.parse_args(argv)

    robot = sfc_pin.load_robot(args.robot)               # default locks (Panda fingers)
    # the trajectory and the design fitted to it
    motion = default_motion(robot, args.duration)
    controller = sfc_pin.SFCTrackingController(robot, motion.design.bank)
    # the plant's model, not the law's
    heavier = with_payload(robot, args.payload)
    plant = sfc_pin.PinocchioPlant(heavier, sfc_pin.model.friction.Friction.of(heavier))
    result = sfc_pin.simulate(plant, controller, motion.trajectory,
                              sfc_pin.SimulationSettings(duration=args.duration),
                              q0=motion.start)
    metrics = result.metrics()  # over the second half of the run
    for name, unit, rms, peak, limit in zip(result.joint_names, result.units,
                                            metrics.rms_error, metrics.peak_torque,
                                            metrics.torque_limit, strict=True):
        shown = f"{np.rad2deg(rms):.4f} deg" if unit == "rad" else f"{rms:.5f} m"
        print(f"{name:24s} RMS error {shown:>14s}   peak torque {peak:8.2f} of {limit:g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
