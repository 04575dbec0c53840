"""The model ladder, measured: time per evaluation and error of each tier against a more
complete one, and where the composite plate stays within 5 % of the large-rotation plate.

    python benchmarks/model_tiers.py [--quick]

Tiers: ``thin`` (the paper's thin-film plate) and ``composite`` (true neutral axis) -- one closed
form call gives both; ``large`` (Reissner large rotation, BVP with load continuation), ``fvk``
(Föppl-von Kármán, the second formulation); ``fe`` when moldgen.model.fe is importable.
Errors are relative differences of the rim angle phi (and dome height, cavity volume) against
the more complete tier: thin vs composite, composite vs large, fvk vs large, composite vs fe.

The map varies the peak strain (``--strain``) and H/R (R changed at the template's h_s, h_f) for
each template's own profile and for the uniform profile; it prints 100 (composite/large - 1) of
phi and the smallest peak strain x (R/H)^2 at which any profile leaves the 5 % band -- the value
behind ``moldgen.model.devices.TIER_BAND_INDICATOR``. Times: best of a few calls in one run, on a
shared machine: read the ratios.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _common import best_time, fmt_time, machine, table  # noqa: E402

TEMPLATES = ("swimmer", "adhesion", "gripper")
QUANT = ("phi_deg", "dome_height_mm", "cavity_volume_ml")


def _spec(name: str, **kw):
    from moldgen.spec.designspec import load_template

    return load_template(name, **kw)


def _fe():
    try:
        from moldgen.model.fe import solve_fe
    except ImportError:
        return None
    return solve_fe


def _rel(a: float, b: float) -> float:
    return a / b - 1.0 if b else float("nan")


def ladder(quick: bool) -> None:
    from moldgen.model import predict
    from moldgen.model.large import solve_large
    from moldgen.spec.profiles import profile_for_spec

    solve_fe = _fe()
    rows, err_rows = [], []
    rep = 1 if quick else 3
    for name in TEMPLATES:
        s = _spec(name)
        prof = profile_for_spec(s)
        t_cf = best_time(lambda: predict(s), repeat=rep)
        t_lg = best_time(lambda: solve_large(s, prof), repeat=rep, min_total=0.0)
        t_fv = best_time(lambda: solve_large(s, prof, formulation="fvk"), repeat=rep,
                         min_total=0.0)
        p = predict(s)
        lg = solve_large(s, prof)
        fv = solve_large(s, prof, formulation="fvk")
        fe = None
        t_fe = float("nan")
        if solve_fe is not None:
            t_fe = best_time(lambda: solve_fe(s, prof, mesh_size=None), repeat=1, min_total=0.0)
            fe = solve_fe(s, prof, mesh_size=None)
        rows.append([name, fmt_time(t_cf), fmt_time(t_lg), fmt_time(t_fv),
                     fmt_time(t_fe) if fe is not None else "n/a",
                     f"{t_lg / t_cf:.0f}x"])
        for q in QUANT:
            c, t = getattr(p, f"{q}_composite"), getattr(p, f"{q}_thin")
            big, fvk = getattr(lg, q), getattr(fv, q)
            fe_v = getattr(fe, q) if fe is not None else float("nan")
            err_rows.append([name, q, f"{c:.4g}", f"{big:.4g}",
                             f"{100 * _rel(t, c):+.1f}", f"{100 * _rel(c, big):+.1f}",
                             f"{100 * _rel(fvk, big):+.2f}",
                             f"{100 * _rel(c, fe_v):+.1f}" if fe is not None else "n/a"])
    print("Time per evaluation (thin and composite come from one closed-form call):")
    print(table(["template", "thin+composite", "large (Reissner)", "fvk", "fe",
                 "large / closed form"], rows))
    print()
    print("Error of each tier against the more complete one, % (paper templates, strain 0.2):")
    print(table(["template", "quantity", "composite", "large", "thin vs composite",
                 "composite vs large", "fvk vs large", "composite vs fe"], err_rows))


def random_profiles(quick: bool) -> None:
    from moldgen.model import predict_profile
    from moldgen.model.large import solve_large
    from moldgen.spec.profiles import Profile
    from moldgen.spec.designspec import DesignSpec

    rng = np.random.default_rng(12)
    n = 6 if quick else 20
    errs = []
    for _ in range(n):
        k = int(rng.integers(2, 5))
        x = np.concatenate(([0.0], np.sort(rng.uniform(0.05, 0.95, k - 1)), [1.0]))
        v = rng.uniform(0.0, 0.2, k + 1)
        prof = Profile("random", x, v[:-1], v[1:])
        rin = float(rng.choice([0.0, 0.25, 0.5]))
        s = DesignSpec(R=float(rng.uniform(28, 45)), rin=rin)
        p = predict_profile(s, prof)
        lg = solve_large(s, prof)
        errs.append(_rel(p.phi_deg_composite, lg.phi_deg))
    e = np.abs(errs)
    print()
    print(f"Random piecewise-linear profiles ({n}, 2-4 segments, eps in [0, 0.2], R 28-45 mm, "
          f"R_in/R 0/0.25/0.5, h_s 9, h_f 1): |composite/large - 1| of phi median "
          f"{100 * np.median(e):.1f} %, max {100 * e.max():.1f} %, "
          f"{np.mean(e <= 0.05) * 100:.0f} % within 5 %")


def band_map(quick: bool) -> float:
    from moldgen.model import predict_profile
    from moldgen.model.large import solve_large
    from moldgen.spec.profiles import profile_for_spec

    strains = (0.02, 0.05, 0.1, 0.2, 0.3) if not quick else (0.05, 0.2)
    h_over_r = (0.1, 0.2, 0.26, 0.33, 0.43) if not quick else (0.26, 0.33)
    worst_q = math.inf
    for name in TEMPLATES:
        for prof_name in ("own", "uniform"):
            base = _spec(name)
            if prof_name == "uniform":
                base = dataclasses.replace(base, profile="uniform")
            H = base.h_s + base.h_f
            rows = []
            for hr in h_over_r:
                row = [f"{hr:g}"]
                for st in strains:
                    s = dataclasses.replace(base, R=H / hr, strain=st, name="")
                    prof = profile_for_spec(s)
                    p = predict_profile(s, prof)
                    try:
                        lg = solve_large(s, prof)
                    except Exception:  # noqa: BLE001 - report, keep mapping
                        row.append("fail")
                        continue
                    d = _rel(p.phi_deg_composite, lg.phi_deg)
                    peak = max(float(np.max(np.abs(prof.e0))), float(np.max(np.abs(prof.e1))))
                    q = peak * (s.R / H) ** 2
                    if abs(d) > 0.05:
                        worst_q = min(worst_q, q)
                    row.append(f"{100 * d:+.1f}{'' if abs(d) <= 0.05 else '*'}")
                rows.append(row)
            label = f"{name}, {'its own' if prof_name == 'own' else 'uniform'} profile"
            print()
            print(f"100 (composite/large - 1) of phi, {label} (* = outside the 5 % band):")
            print(table(["H/R \\ peak strain"] + [f"{v:g}" for v in strains], rows))
    solve_fe = _fe()
    if solve_fe is not None:            # fe is linear: composite vs fe depends on H/R only
        rows = []
        for hr in h_over_r:
            row = [f"{hr:g}"]
            for name in TEMPLATES:
                base = _spec(name)
                H = base.h_s + base.h_f
                s = dataclasses.replace(base, R=H / hr, name="")
                prof = profile_for_spec(s)
                d = _rel(predict_profile(s, prof).phi_deg_composite,
                         solve_fe(s, prof, mesh_size=None).phi_deg)
                row.append(f"{100 * d:+.1f}{'' if abs(d) <= 0.05 else '*'}")
            rows.append(row)
        print()
        print("100 (composite/fe - 1) of phi (linear: independent of the strain; * = outside "
              "5 %):")
        print(table(["H/R"] + list(TEMPLATES), rows))
    print()
    print(f"smallest peak strain x (R/H)^2 outside the 5 % band: {worst_q:.3g} "
          "(devices.TIER_BAND_INDICATOR)")
    return worst_q


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    print(f"machine: {machine()}")
    if _fe() is None:
        print("fe tier: moldgen.model.fe not importable here -- its columns read n/a")
    ladder(args.quick)
    random_profiles(args.quick)
    band_map(args.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
