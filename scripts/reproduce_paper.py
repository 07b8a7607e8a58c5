#!/usr/bin/env python3
"""The paper's experiment through the Python API: the CICESE arm tracking eq. (9) from rest
under the sectorial fuzzy controller, on the native plant with the arm's own friction,
against computed torque at gains that respect the torque limits; prints the errors after
the transient in degrees."""

from __future__ import annotations

import argparse
from collections.abc import Sequence

import numpy as np

import sfc_pin
from sfc_pin.model.friction import Friction


def main(argv: Sequence[str] | None = None) -> int:
    """Run the comparison; ``--duration`` shortens it."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=10.0, help="run length [s]")
    args = parser.parse_args(argv)

    robot = sfc_pin.load_robot("cicese_arm2")           # URDF + friction sidecar
    plant = sfc_pin.PinocchioPlant(robot, Friction.of(robot))
    settings = sfc_pin.SimulationSettings(duration=args.duration, dt=1e-3)
    trajectory = sfc_pin.paper_trajectory()             # eq. (9); the arm starts hanging
    sfc = sfc_pin.SFCTrackingController(robot, sfc_pin.SectorialFuzzyBank.paper())
    ctc = sfc_pin.ComputedTorqueController(robot, kp=33.0, kv=11.5)  # [1/s^2], [1/s]
    for label, controller in (("sectorial fuzzy", sfc), ("computed torque", ctc)):
        result = sfc_pin.simulate(plant, controller, trajectory, settings, label=label,
                                  q0=np.zeros(2))  # at rest hanging down, as in the paper
        metrics = result.metrics(transient=min(2.0, args.duration / 2))
        rms = ", ".join(f"{x:.3f}" for x in np.rad2deg(metrics.rms_error))
        peak = ", ".join(f"{x:.1f}" for x in metrics.peak_torque)
        print(f"{label:16s} RMS error [deg]: {rms}   peak torque [N m]: {peak}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
