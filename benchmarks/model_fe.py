"""The axisymmetric FE tier (``moldgen.model.fe``): convergence, plate limit, time, 5 % map.

    python benchmarks/model_fe.py [--quick] [--out docs/model-fe.md]

1. Mesh convergence (mesh size h = H/5 ... H/40, H/80 without --quick) on the swimmer, a
   uniform misfit disk and the gripper annulus: dofs, time, the reported quantities and the
   observed order log2(|q(2h) - q(4h)| / |q(h) - q(2h)|) of each.
2. Approach to the composite plate (closed form) as R/H grows, H = 10 mm, R/H = 4 ... 32.
3. The paper's three templates (templates/*.toml): time per FE evaluation (default mesh) and
   per closed-form ``predict_profile``, and the composite-vs-FE relative differences.
4. Where composite stays within 5 % of FE, over H/R and the profile shape. Linear FE and the
   linear plate both scale exactly linearly with the misfit, so the relative difference does not
   depend on the peak strain (checked on one row at strain 0.05 and 0.3): the "(peak strain,
   H/R)" map is a map over H/R and profile shape.

Relative differences are composite/FE - 1 for phi (neutral-plane rim slope), dome height and
cavity volume (strain-limiting face), the quantities ``--model fe`` reports. Times: best of a
few calls in this process, on a shared machine -- compare ratios.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_of, fmt_time, machine, table, versions  # noqa: E402

Q3 = ("phi_deg", "dome_height_mm", "cavity_volume_ml")
BAND = 0.05


def _imports():
    from moldgen.model import fe
    from moldgen.model.api import predict_profile
    from moldgen.spec.profiles import profile_for_spec
    from moldgen.spec.designspec import DesignSpec, load_template
    return fe, predict_profile, profile_for_spec, DesignSpec, load_template




def convergence(quick: bool) -> list[str]:
    fe, _, profile_for_spec, DesignSpec, _ = _imports()
    cases = [("swimmer (calibrated theta=-1.5, disk)", DesignSpec(theta=-1.5)),
             ("uniform misfit, disk", DesignSpec(profile="uniform")),
             ("gripper (calibrated theta=0, R_in/R=0.5)", DesignSpec(rin=0.5, theta=0.0))]
    ns = (5, 10, 20, 40) if quick else (5, 10, 20, 40, 80)
    lines = ["## 1. Mesh convergence", ""]
    cols = ("phi (neutral)", "height SL", "volume SL", "phi SL face", "phi CH face",
            "height neutral")
    for label, spec in cases:
        prof = profile_for_spec(spec)
        H = spec.h_s + spec.h_f
        rows, vals = [], []
        for n in ns:
            dt, r = best_of(lambda: fe.solve_fe(spec, prof, mesh_size=H / n), repeat=1)
            q = [r.phi_deg, r.dome_height_mm, r.cavity_volume_ml,
                 r.faces["strain_limiting"].phi_deg, r.faces["channelled"].phi_deg,
                 r.neutral_plane.dome_height_mm]
            vals.append(q)
            rows.append([f"H/{n} = {H / n:.3g}", r.dofs, r.elements, fmt_time(dt)]
                        + [f"{v:.7g}" for v in q])
        v = np.array(vals)
        d = np.abs(np.diff(v, axis=0))
        with np.errstate(divide="ignore", invalid="ignore"):
            order = np.log2(d[:-1] / d[1:])
        for i in range(order.shape[0]):
            rows.append([f"order at H/{ns[i + 2]}", "", "", ""]
                        + [f"{o:.2f}" for o in order[i]])
        rel = np.abs(d[-1] / v[-1])
        rows.append(["last step (rel.)", "", "", ""] + [f"{x:.1e}" for x in rel])
        lines += [f"### {label}", "",
                  table(["h (mm)", "dofs", "elements", "time"] + list(cols), rows), ""]
    lines += ["SL = strain-limiting face z = 0, CH = channelled face z = H; phi in degrees of "
              "the slope, height in mm, volume in mL.", ""]
    return lines


def _rel_errors(fe_res, comp) -> list[float]:
    return [getattr(comp, f"{q}_composite") / getattr(fe_res, q) - 1.0 for q in Q3]


def approach(quick: bool) -> list[str]:
    fe, predict_profile, profile_for_spec, DesignSpec, _ = _imports()
    ratios = (4, 8, 16) if quick else (4, 8, 16, 32)
    lines = ["## 2. Approach to the composite plate as R/H grows (H = 10 mm, disk)", ""]
    for name in ("calibrated", "uniform"):
        rows, errs = [], []
        for rh in ratios:
            s = DesignSpec(R=10.0 * rh, theta=0.0, profile=name)
            prof = profile_for_spec(s)
            r = fe.solve_fe(s, prof)
            e = _rel_errors(r, predict_profile(s, prof))
            errs.append(np.abs(e))
            rows.append([rh, r.dofs] + [f"{x:+.2e}" for x in e])
        a = np.array(errs)
        with np.errstate(divide="ignore"):
            k = np.log2(a[:-1] / a[1:])
        rows.append(["order k in (H/R)^k, last step", ""] + [f"{x:.2f}" for x in k[-1]])
        lines += [f"### profile {name} (theta = 0)", "",
                  table(["R/H", "dofs", "phi: comp/FE - 1", "height", "volume"], rows), ""]
    return lines


def templates() -> list[str]:
    fe, predict_profile, profile_for_spec, _, load_template = _imports()
    rows = []
    for name in ("swimmer", "adhesion", "gripper"):
        spec = load_template(name)
        prof = profile_for_spec(spec)
        t_fe, r = best_of(lambda: fe.solve_fe(spec, prof))
        t_c, comp = best_of(lambda: predict_profile(spec, prof), repeat=20)
        e = _rel_errors(r, comp)
        sl, ch = r.faces["strain_limiting"], r.faces["channelled"]
        width = spec.R - spec.R_in
        rows.append([name, f"{(spec.h_s + spec.h_f) / width:.3f}", r.dofs, fmt_time(t_fe),
                     fmt_time(t_c), f"{t_fe / t_c:.0f}",
                     f"{r.phi_deg:.3f} / {comp.phi_deg_composite:.3f}",
                     f"{r.dome_height_mm:.3f} / {comp.dome_height_mm_composite:.3f}",
                     f"{r.cavity_volume_ml:.3f} / {comp.cavity_volume_ml_composite:.3f}"]
                    + [f"{x:+.2%}" for x in e]
                    + [f"{sl.phi_deg:.2f} / {ch.phi_deg:.2f}",
                       f"{ch.dome_height_mm:.3f}", f"{ch.cavity_volume_ml:.3f}"])
    return ["## 3. The paper's templates (default profile, default mesh)", "",
            table(["template", "H/(R-R_in)", "dofs", "FE time", "composite time", "FE/comp",
                   "phi FE / comp (deg)", "height FE / comp (mm)", "volume FE / comp (mL)",
                   "phi err", "height err", "volume err", "phi SL / CH face",
                   "height CH", "volume CH"], rows),
            "", "err = composite/FE - 1.", ""]


def eigenstrain_choice() -> list[str]:
    fe, _, profile_for_spec, _, load_template = _imports()
    rows = []
    for name in ("swimmer", "adhesion", "gripper"):
        spec = load_template(name)
        prof = profile_for_spec(spec)
        a = fe.solve_fe(spec, prof)
        b = fe.solve_fe(spec, prof, eigenstrain="isotropic")
        for face in ("strain_limiting", "channelled"):
            fa, fb = a.faces[face], b.faces[face]
            rows.append([name, face] + [f"{getattr(fb, q) / getattr(fa, q) - 1:+.2%}"
                                        for q in Q3])
        rows.append([name, "neutral plane"] + [
            f"{getattr(b.neutral_plane, q) / getattr(a.neutral_plane, q) - 1:+.2%}" for q in Q3])
    return ["## 5. Eigenstrain choice: isotropic (eps*_zz = eps too) against in-plane (used)", "",
            "The composite plate's misfit is an in-plane expansion (eps*_zz plays no role under "
            "plane stress); an eps*_zz = eps would also thicken the channelled layer. Change of "
            "each output, isotropic/in-plane - 1:", "",
            table(["template", "surface", "phi", "dome height", "cavity volume"], rows), ""]


MAP_PROFILES = [("calibrated -1.5", dict(profile="calibrated", theta=-1.5)),
                ("calibrated 0", dict(profile="calibrated", theta=0.0)),
                ("calibrated 1.5", dict(profile="calibrated", theta=1.5)),
                ("calibrated 3", dict(profile="calibrated", theta=3.0)),
                ("paper-s1 -1.5", dict(profile="paper-s1", theta=-1.5)),
                ("uniform", dict(profile="uniform")),
                ("calibrated 0, R_in/R=0.5", dict(profile="calibrated", theta=0.0, rin=0.5)),
                ("uniform, R_in/R=0.5", dict(profile="uniform", rin=0.5))]
#: The adhesion actuator's thicker strain-limiting layer (h_f/h_s = 1/3): a second, shorter map.
MAP_PROFILES_THICK = [MAP_PROFILES[0], MAP_PROFILES[3], MAP_PROFILES[5], MAP_PROFILES[6]]


def band_map(quick: bool) -> list[str]:
    out = _band_map(quick, 9.0, 1.0, MAP_PROFILES, linearity=True, part="4a")
    return out + _band_map(quick, 9.0, 3.0, MAP_PROFILES_THICK, linearity=False, part="4b")


def _band_map(quick: bool, h_s: float, h_f: float, profiles, linearity: bool,
              part: str) -> list[str]:
    fe, predict_profile, profile_for_spec, DesignSpec, _ = _imports()
    h_over_r = (1 / 32, 1 / 16, 1 / 8, 1 / 6, 1 / 4, 1 / 3) if quick else (
        1 / 32, 1 / 16, 1 / 10, 1 / 8, 1 / 6, 1 / 5, 1 / 4, 1 / 3, 1 / 2)
    rows, limits = [], []
    H = h_s + h_f
    for label, kw in profiles:
        row, inside = [label], []
        for x in h_over_r:
            s = DesignSpec(R=H / x, h_s=h_s, h_f=h_f, h_c=5.0, **kw)
            prof = profile_for_spec(s)
            e = np.abs(_rel_errors(fe.solve_fe(s, prof), predict_profile(s, prof)))
            worst = int(np.argmax(e))
            row.append(f"{e[worst]:.1%} {'phi h V'.split()[worst]}"
                       + (" *" if e[worst] > BAND else ""))
            inside.append(e[worst] <= BAND)
        # largest H/R up to which every smaller H/R is inside the band
        ok = [x for x, i in zip(h_over_r, np.cumprod(inside)) if i]
        limits.append((label, ok[-1] if ok else None))
        rows.append(row)
    out = [f"## {part}. Where composite stays within 5 % of FE (h_s = {h_s:g}, h_f = {h_f:g} mm, "
           f"h_f/h_s = {h_f / h_s:.3g}, E_f = E_s, nu = 0.49)", "",
           "Cell: the largest |composite/FE - 1| of phi, height, volume and which one; * = "
           "outside the 5 % band. H/R is the thickness over the outer radius (for the annulus "
           "rows too).", "",
           table(["profile (theta)"] + [f"H/R={x:.3g}" for x in h_over_r], rows), ""]
    if linearity:  # one design at two peak strains
        s = DesignSpec(R=40.0, theta=-1.5)
        lin = []
        for strain in (0.05, 0.3):
            s2 = replace(s, strain=strain)
            prof = profile_for_spec(s2)
            lin.append(_rel_errors(fe.solve_fe(s2, prof), predict_profile(s2, prof)))
        lin_diff = float(np.max(np.abs(np.subtract(*lin))))
        out += [f"Peak strain: the relative differences at strain 0.05 and 0.3 (calibrated "
                f"theta=-1.5, R/H=4) differ by {lin_diff:.1e}: the map does not depend on the "
                "strain (both tiers are linear).", ""]
    out += [f"Largest H/R inside the 5 % band at h_f/h_s = {h_f / h_s:.3g} (all smaller H/R "
            "inside too):", ""]
    out += [f"- {label}: {lim:.3g}" if lim else f"- {label}: none" for label, lim in limits]
    return out + [""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="coarser sweeps")
    ap.add_argument("--out", help="also write the output to this Markdown file")
    ap.add_argument("--only", choices=("convergence", "approach", "templates", "map",
                                       "eigenstrain"))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    head = ["# FE tier: convergence, plate limit, time, 5 % band (benchmarks/model_fe.py)", "",
            f"machine: {machine()}", f"versions: {versions(['scikit-fem', 'numpy', 'scipy'])}",
            ""]
    print("\n".join(head), flush=True)
    parts = {"convergence": lambda: convergence(args.quick),
             "approach": lambda: approach(args.quick),
             "templates": templates, "map": lambda: band_map(args.quick),
             "eigenstrain": eigenstrain_choice}
    body = []
    for key, fn in parts.items():
        if args.only and key != args.only:
            continue
        lines = fn()
        print("\n".join(lines), flush=True)
        body += lines
    tail = [f"total {time.perf_counter() - t0:.0f} s"]
    print("\n".join(tail))
    if args.out:
        Path(args.out).write_text("\n".join(head + body + tail) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
