"""felupe against ours only (the felupe part of benchmarks/simulate.py, without the rest):

    python benchmarks/felupe_check.py [--sizes 1.0,0.5] [--pressure 2.827]

felupe (GPL-3.0) is installed for the run only (``pip install --target`` a temporary
directory). 1. felupe's setup on the plane-strain thick tube against the finite-strain closed
form (and the former point order); 2. the swimmer section without its sheet, marechal-yeoh,
at ``--pressure`` (default 2.827 kPa, our 4 mL point on the 1.0 mm mesh) on each mesh size:
phi and dome height of felupe and of ours, so that the gap can be followed under refinement.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine, table  # noqa: E402
from simulate import felupe_side_by_side, felupe_tube  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="1.0,0.5")
    ap.add_argument("--pressure", type=float, default=2.827)
    args = ap.parse_args()
    print(machine())
    print()
    print("felupe's setup on the plane-strain thick tube (5-10 mm, Yeoh 10.269/0.3908/0.05 kPa, "
          "K = 1000 mu) against the finite-strain closed form:")
    print()
    print(table(["point order", "P kPa", "u_a closed form", "u_a felupe", "rel"],
                felupe_tube()))
    for i, h in enumerate(float(v) for v in args.sizes.split(",")):
        print()
        print(f"swimmer, --strain-limiter none, marechal-yeoh, P = {args.pressure:g} kPa, "
              f"h = {h:g} mm:")
        print()
        print(table(["solver", "dofs", "time", "phi deg", "dome mm"],
                    felupe_side_by_side(args.pressure, h, former=i == 0)))


if __name__ == "__main__":
    main()
