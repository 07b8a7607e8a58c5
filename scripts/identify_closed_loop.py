"""Closed-loop value of an identified model: a robot's seeded truth (masses +-30 %, centres
of mass 3 cm, inertias +-30 %, added friction) identified in closed loop (encoder, torque
noise), then tracked by each law with three models of it: the nominal URDF, the identified
URDF and the truth itself (``track TRUTH --model MODEL --compensate-friction``). Prints each
law's RMS tracking error (largest joint, over the second half) per model."""

from __future__ import annotations

import argparse
import math
import os
import tempfile

import sfc_pin
from sfc_pin.identify.acquisition import Measurement
from sfc_pin.identify.closed_loop import tracking_error
from sfc_pin.identify.regressor import nominal_parameters
from sfc_pin.identify.truth import truth_urdf
from sfc_pin.identify.urdf import write_urdf
from sfc_pin.model.loading import load_robot
from sfc_pin.simulation.imperfections import Imperfections


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robots", nargs="*", default=["cicese_arm2", "ur5", "panda"])
    parser.add_argument("--quick", action="store_true", help="10 s of data, 4 s runs")
    parser.add_argument("--duration", type=float, default=20.0,
                        help="seconds of identification data (default 20)")
    parser.add_argument("--no-compensation", action="store_true",
                        help="the laws without the model's friction feed-forward")
    args = parser.parse_args()
    budget = {"duration": 10.0, "evaluations": 30} if args.quick else \
        {"duration": args.duration}
    duration = 4.0 if args.quick else 10.0
    measurement = Measurement(imperfections=Imperfections(encoder=65536), torque_noise=0.05)
    print("robot | law | nominal URDF [deg] | identified [deg] | truth [deg] | "
          "nominal / identified | identified / truth")
    for name in args.robots:
        robot = load_robot(name, geometry=False)
        with tempfile.TemporaryDirectory() as folder:
            paths = {key: os.path.join(folder, f"{key}.urdf")
                     for key in ("truth", "nominal", "identified")}
            with open(paths["truth"], "w", encoding="utf-8") as handle:
                handle.write(truth_urdf(robot, 1)[0])
            write_urdf(robot, nominal_parameters(robot), paths["nominal"])
            result = sfc_pin.identify(robot, truth=paths["truth"], measurement=measurement,
                                      **budget)
            write_urdf(robot, result.parameters, paths["identified"])
            for law in ("ctc", "sfc"):
                rms = {key: math.degrees(tracking_error(
                    paths["truth"], path, law, duration,
                    compensate_friction=not args.no_compensation))
                       for key, path in paths.items()}
                print(f"{name} | {law} | {rms['nominal']:.3g} | {rms['identified']:.3g} | "
                      f"{rms['truth']:.3g} | {rms['nominal'] / rms['identified']:.3g} | "
                      f"{rms['identified'] / rms['truth']:.3g}", flush=True)


if __name__ == "__main__":
    main()
