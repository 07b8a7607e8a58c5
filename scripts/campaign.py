#!/usr/bin/env python3
"""A robustness campaign through the Python API: the sectorial fuzzy controller against
computed torque on one robot, every sample's plant carrying a tip payload, mass and friction
errors the controllers do not know; the runs go into a folder (resumable), and the paired
comparison is printed."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sfc_pin.campaign import parse_campaign, run_campaign_folder


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``--runs`` samples of ``--duration`` seconds on ``robot`` into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robot", nargs="?", default="cicese_arm2",
                        help="URDF path or robot name")
    parser.add_argument("--runs", type=int, default=20, help="samples (paired plants)")
    parser.add_argument("--duration", type=float, default=3.0, help="run length [s]")
    parser.add_argument("--payload", type=float, default=0.5, help="largest tip payload [kg]")
    parser.add_argument("--out", default="out/campaign-script", help="output folder")
    parser.add_argument("--jobs", type=int, default=None, help="worker processes")
    parser.add_argument("--resume", action="store_true", help="complete an earlier run")
    args = parser.parse_args(argv)

    spec = parse_campaign({
        "name": "script", "seed": 11, "runs": args.runs,
        "robots": [args.robot], "controllers": ["sfc", "ctc"],
        "run": {"duration": args.duration,  # [s]
                "transient": args.duration / 3},  # [s] left out of the error metrics
        "vary": {"payload": [0.0, args.payload],  # [kg], uniform
                 "mass_scale": [0.9, 1.1], "friction_scale": [0.5, 1.5]}})

    def progress(done: int, total: int) -> None:
        print(f"\r{done}/{total} runs", end="", file=sys.stderr, flush=True)

    outcome = run_campaign_folder(spec, args.out, jobs=args.jobs, resume=args.resume,
                                  progress=progress)
    print(file=sys.stderr)
    robot = next(iter(outcome.summary["robots"]))
    for controller, cell in outcome.summary["robots"][robot].items():
        print(f"{controller:4s} ok {cell['ok']}/{cell['runs']}, median relative RMS error "
              f"{cell['median_rms_error_rel']:.4g}, runs at a torque limit "
              f"{cell['saturated_runs']}")
    for pair in outcome.summary["paired"][robot]:
        print(f"paired over {pair['pairs']} plants: {pair['a']} better in {pair['a_wins']}, "
              f"{pair['b']} in {pair['b_wins']}")
    print("wrote " + ", ".join(str(p) for p in outcome.written))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
