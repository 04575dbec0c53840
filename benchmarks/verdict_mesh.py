"""The headline's mesh error: the as-built phi at 4 mL against the mesh size, in one run.

    python benchmarks/verdict_mesh.py [--sizes 0.3,0.375,0.5,0.75,1,1.5,2]

For the three templates in their default construction (the petal sheet) and with the whole
sheet (``--sheet-petals 0``): ``moldgen.simulate.verdict.reference_point`` (the verdict's 4 mL
leg, the headline's number, cache off) at each size, its time, and its error against the
finest size; then, per design, the exponent p and the limit of a fit phi(h) = phi_0 (1 - k h^p)
to the three finest sizes, and the verdict mesh's (1.5 mm) error against that limit.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time

sys.path.insert(0, os.path.dirname(__file__))
from _common import machine, table  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="0.3,0.375,0.5,0.75,1,1.5,2")
    args = ap.parse_args()
    os.environ["MOLDGEN_CACHE_DIR"] = "off"
    import moldgen
    from moldgen.simulate.verdict import VERDICT_MESH_MM, reference_point

    sizes = sorted(float(s) for s in args.sizes.split(","))
    print(machine())
    rows, fits = [], []
    for name in ("swimmer", "adhesion", "gripper"):
        base = moldgen.load_template(name)
        for label, spec in (("petals (default)", base),
                            ("whole sheet", dataclasses.replace(base, sheet_petals=0))):
            phi, secs = {}, {}
            for h in sizes:
                t = time.perf_counter()
                phi[h] = reference_point(spec, h=h).phi_deg
                secs[h] = time.perf_counter() - t
            ref = phi[sizes[0]]
            for h in sizes:
                rows.append([name, label, f"{h:g}", f"{secs[h]:.2f}", f"{phi[h]:.4f}",
                             f"{100 * (phi[h] / ref - 1):+.2f}%"])
            a, b, c = (phi[h] for h in sizes[:3])
            ha, hb, hc = sizes[:3]
            p = _exponent(ha, hb, hc, a, b, c)
            if p is None:
                fits.append([name, label, "-", "-", "-"])
                continue
            k_phi0 = (a - b) / (hb ** p - ha ** p)        # phi_0 k
            phi0 = a + k_phi0 * ha ** p
            h = VERDICT_MESH_MM
            fits.append([name, label, f"{p:.2f}", f"{phi0:.4f}",
                         f"{100 * (phi.get(h, math.nan) / phi0 - 1):+.2f}%"])
    print(f"\nphi at 4 mL (deg) against the mesh size; error against h = {sizes[0]:g} mm:")
    print(table(["design", "sheet", "h mm", "s", "phi 4 mL", "err"], rows))
    print(f"\nFit phi(h) = phi_0 (1 - k h^p) to h = {', '.join(f'{h:g}' for h in sizes[:3])} mm; "
          f"the {VERDICT_MESH_MM:g} mm headline's error against phi_0:")
    print(table(["design", "sheet", "p", "phi_0", f"err at {VERDICT_MESH_MM:g} mm"], fits))


def _exponent(ha, hb, hc, a, b, c):
    """p with (a - b) / (b - c) = (hb^p - ha^p) / (hc^p - hb^p) (bisection on [0.2, 6]), or
    None if the differences change sign or p is outside."""
    if not ((a - b) * (b - c) > 0):
        return None
    target = (a - b) / (b - c)

    def f(p):
        return (hb ** p - ha ** p) / (hc ** p - hb ** p) - target
    lo, hi = 0.2, 6.0
    if f(lo) * f(hi) > 0:
        return None
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


if __name__ == "__main__":
    main()
