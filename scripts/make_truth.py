"""Write a seeded "real robot" for `sfc-pin identify --truth`: ROBOT's URDF with masses
changed by up to 30 %, centres of mass moved by up to 3 cm, principal inertias changed by up
to 30 % (kept physical), and 0.5-3 N m of Coulomb and 0.2-2 N m s/rad of viscous friction
added per joint (sfc_pin.identify.truth_urdf)."""

from __future__ import annotations

import argparse

from sfc_pin.identify.truth import truth_urdf
from sfc_pin.model.loading import load_robot
from sfc_pin.outputs import write_text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robot", help="a URDF path or a robot name (sfc-pin robots)")
    parser.add_argument("out", help="the truth URDF to write")
    parser.add_argument("--seed", type=int, default=1, help="seed of the changes (default 1)")
    args = parser.parse_args()
    text, _ = truth_urdf(load_robot(args.robot, geometry=False), args.seed)
    write_text(args.out, text)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
