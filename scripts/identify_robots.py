"""Identify robots against seeded truths (masses +-30 %, centres of mass 3 cm, inertias
+-30 %, added friction) and print base-parameter errors, held-out torque RMS and friction
errors: noise-free (exact data) and in closed loop with an encoder and torque noise."""

from __future__ import annotations

import argparse
import os
import tempfile

import numpy as np

import sfc_pin
from sfc_pin.identify.acquisition import Measurement
from sfc_pin.identify.truth import truth_urdf
from sfc_pin.model.loading import load_robot
from sfc_pin.simulation.imperfections import Imperfections


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robots", nargs="*", default=["cicese_arm2", "ur5", "panda"])
    parser.add_argument("--quick", action="store_true", help="10 s of data, small budgets")
    parser.add_argument("--encoder", type=int, default=65536)
    parser.add_argument("--torque-noise", type=float, default=0.05)
    args = parser.parse_args()
    budget = {"duration": 10.0, "evaluations": 30} if args.quick else {}
    cases = {"exact": Measurement(exact=True),
             "closed loop": Measurement(imperfections=Imperfections(encoder=args.encoder),
                                        torque_noise=args.torque_noise)}
    print("robot | data | base error (max rel.) | held-out RMS max [N m] | URDF RMS max "
          "[N m] | friction error max [%] | smallest pseudo-inertia eigenvalue | wall [s]")
    for name in args.robots:
        robot = load_robot(name, geometry=False)
        text, _ = truth_urdf(robot, 1)
        with tempfile.TemporaryDirectory() as folder:
            path = os.path.join(folder, "truth.urdf")
            with open(path, "w", encoding="utf-8") as handle:
                handle.write(text)
            for label, measurement in cases.items():
                r = sfc_pin.identify(robot, truth=path, measurement=measurement, **budget)
                lay = r.layout
                assert r.truth is not None
                friction = np.concatenate([
                    (r.parameters[part] - r.truth[part]) / r.truth[part]
                    for part in (lay.coulomb, lay.viscous)])
                print(f"{name} | {label} | {r.base_error().max():.2g} | "  # type: ignore[union-attr]
                      f"{r.validation.rms_torque.max():.3g} | "
                      f"{r.validation.nominal_rms_torque.max():.3g} | "
                      f"{100 * np.abs(friction).max():.3g} | "
                      f"{r.consistent.min_eigenvalue:.2g} | {sum(r.seconds.values()):.3g}",
                      flush=True)


if __name__ == "__main__":
    main()
