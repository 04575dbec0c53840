#!/usr/bin/env python
"""Generate docs/simulate-validation.md: the section FE (moldgen simulate) beside the paper.

    python docs/make_simulate_validation.py      # ~5-10 min on 2 cores; writes the .md

Every number is computed here by moldgen.simulate with stated inputs; nothing is fitted or
tuned to the paper. The paper's values are quoted from its text (Fig 3d / S1 peak positions,
Fig 6b doming angles) with the section they come from.
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from moldgen import __version__  # noqa: E402
from moldgen import constants as C  # noqa: E402
from moldgen.simulate.material import DEFAULT_MATERIAL  # noqa: E402
from moldgen.simulate.run import simulate  # noqa: E402
from moldgen.spec.designspec import DesignSpec  # noqa: E402

OUT = ROOT / "docs" / "simulate-validation.md"
SWIMMER = DesignSpec(R=38.0, h_s=9.0, h_f=1.0, h_c=5.0, theta=0.0, name="paper-disk")
PAPER_PEAK = {-1.5: 0.85, 0.0: 0.70, 1.5: 0.50}      # Fig S1 fits (paper sec. 2.3)
PAPER_PHI30 = {0.0: 41.0, 0.5: 51.0}                  # Fig 6b, 30 kPa (paper sec. 2.5)
PRESSURES = [float(p) for p in np.arange(2.5, 30.01, 2.5)]


def smoothed(st, pitch_over_R):
    """Top-surface strain averaged over one pitch (a DIC-like window), by segment length."""
    r = np.asarray(st.strain_top[0])
    e = np.asarray(st.strain_top[1])
    out = np.array([e[np.abs(r - ri) <= pitch_over_R / 2].mean() for ri in r])
    return r, out


def peak(st, pitch_over_R):
    r, e = np.asarray(st.strain_top[0]), np.asarray(st.strain_top[1])
    rs, es = smoothed(st, pitch_over_R)
    i, j = int(np.argmax(e)), int(np.argmax(es))
    return r[i], e[i], rs[j], es[j]


def pitch_over_R(sim):
    rr = sim.section.ring_r
    return (rr[1] - rr[0]) / sim.section.R


def at4(spec, **kw):
    return simulate(spec, volumes=[1.0, 2.0, 3.0, 4.0], **kw)


def sweep30(spec, **kw):
    return simulate(spec, pressures=PRESSURES, **kw)


def f(x, nd=2):
    return "-" if x is None else f"{x:.{nd}f}"


def section4() -> list[str]:
    """The plate tiers (composite, large, fe) fed with the simulated top-surface misfit."""
    from moldgen.model import predict_profile
    from moldgen.simulate.profile import simulated_profile

    lines = ["## 4. Plate models fed with the simulated misfit vs the simulation's own phi", "",
             "`--profile simulated` = the simulated top-surface strain at 4 mL as the misfit "
             "eps_m(r) of the plate models (as the paper does with its DIC strain): the composite "
             "closed form, the large-rotation plate and the axisymmetric linear FE of the "
             "homogenised bilayer (`--model fe`).", "",
             "| theta (deg) | construction | FE phi at 4 mL (deg) | plate phi, composite (deg) | "
             "plate phi, large (deg) | plate phi, fe (deg) | FE dome height (mm) | "
             "plate dome height, composite (mm) |",
             "|---|---|---|---|---|---|---|---|"]
    for face, kw in (("paper sheet", {}), ("none", {"strain_limiter": "none"})):
        for th in (-1.5, 0.0, 1.5):
            spec = dataclasses.replace(SWIMMER, theta=th, **kw)
            s = at4(spec)
            prof = simulated_profile(spec, sim=s)
            p = predict_profile(spec, prof, tiers=("large", "fe"))
            st = s.steps[-1]
            lines.append(f"| {th:g} | {face} | {f(st.phi_deg)} | {f(p.phi_deg_composite)} | "
                         f"{f(p.phi_deg_large)} | {f(p.phi_deg_fe)} | {f(st.dome_height_mm)} | "
                         f"{f(p.dome_height_mm_composite)} |")
    lines.append("")
    return lines


CONSTRUCTIONS = (("paper sheet (default)", {}),
                 ("fibreglass sheet", {"strain_limiter": "fibreglass"}),
                 ("silk sheet", {"strain_limiter": "silk"}),
                 ("none (the paper as written)", {"strain_limiter": "none"}))


def stop_of(s) -> str:
    return s.stopped.split(":")[0] if s.stopped else "reached"


def section5() -> list[str]:
    """Adhesion holding force at 40 kPa (paper Fig 4f) from the simulated cavity."""
    from moldgen.model.large import laminate
    from moldgen.model.loads import adhesion_linear
    from moldgen.spec.designspec import load_template

    lines = ["## 5. Adhesion force at 40 kPa (paper Fig 4f: > 10 N, roughly doubling from theta "
             "= 0 to 3 deg)", "",
             "The adhesion template (R = 28, h_f = 3 mm) as built, driven to 40 kPa (pressure "
             "control; where it stops first, its last state). The free cavity under the dome, "
             "from the simulated bottom face, goes into moldgen's suction balance (rim sealed "
             "on a flat surface, trapped air isothermal, `moldgen.model.loads.adhesion_linear` "
             "with the laminate's bending stiffness): holding force = under-pressure x pi R^2.",
             "", "| construction | theta (deg) | P reached (kPa) | phi (deg) | cavity (mL) | "
             "holding force (N) | stop |", "|---|---|---|---|---|---|---|"]
    for label, kw in (CONSTRUCTIONS[0], CONSTRUCTIONS[3]):
        for th in (0.0, 1.5, 3.0):
            spec = load_template("adhesion", theta=th, **kw)
            s = simulate(spec, pressures=[10.0, 20.0, 30.0, 40.0])
            last = s.steps[-1]
            cav = max(last.cavity_volume_ml, 0.0)
            ad = adhesion_linear(spec, cav, laminate(spec).D)
            lines.append(f"| {label} | {th:g} | {f(last.pressure_kpa)} | {f(last.phi_deg)} | "
                         f"{f(last.cavity_volume_ml)} | {f(ad.adhesion_force_n)} | "
                         f"{stop_of(s)} |")
    lines.append("")
    return lines


def main() -> None:
    t_all = time.perf_counter()
    lines = [
        "# Section FE (`moldgen simulate`) beside the paper",
        "",
        f"Generated by `python docs/make_simulate_validation.py` (moldgen {__version__}). Every "
        "simulated number below comes from `moldgen.simulate` (axisymmetric finite-strain FE, "
        f"Taylor-Hood P2/P1, material {DEFAULT_MATERIAL} (docs/material.md) unless stated, "
        f"default mesh {C.SIM_DEFAULT_H_MM} mm, follower pressure, isothermal syringe); nothing "
        "is fitted or tuned to the paper. Paper values are quoted from its text. Geometry: "
        "R = 38, h_s = 9, h_f = 1, h_c = 5 mm, channel 3 mm wide, 2 mm walls, 3 mm margins, "
        f"bond film {C.BOND_FILM_MM} mm; the spiral as concentric rings. Construction: the "
        "default (a printer-paper sheet, E*t = 400 N/mm, laid on the cured strain-limiting "
        "layer in the bond film: moldgen.spec.construction), beside the paper as written "
        "(`--strain-limiter none`).",
        "",
        "Sign convention: phi > 0 and dome height > 0 mean the paper's doming (top face convex, "
        "the rim bends toward the strain-limiting layer); phi < 0 is the opposite doming.",
        "",
    ]

    # --- 1. strain peak at 4 mL ----------------------------------------------------------
    lines += ["## 1. Top-surface strain at 4 mL (paper Fig 3d / S1)", "",
              "Peak of the top-surface radial strain eps_rr at V_in = 4 mL: raw (per surface "
              "segment) and averaged over one channel pitch (a DIC-like window).", "",
              "| theta (deg) | construction | P at 4 mL (kPa) | phi at 4 mL (deg) | peak r/R raw | "
              "peak eps raw | peak r/R (pitch avg) | peak eps (pitch avg) | paper peak r/R | "
              "paper peak eps |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    timings = []
    for label, kw in (CONSTRUCTIONS[0], CONSTRUCTIONS[3]):
        for th in (-1.5, 0.0, 1.5):
            spec = dataclasses.replace(SWIMMER, theta=th, **kw)
            t0 = time.perf_counter()
            s = at4(spec)
            timings.append(("4 mL volume sweep (4 steps)", label, th, time.perf_counter() - t0))
            st = s.steps[-1]
            r, e, rs, es = peak(st, pitch_over_R(s))
            note = "" if abs(st.input_volume_ml - 4.0) < 1e-6 else f" (stopped at {st.input_volume_ml:.2f} mL)"
            lines.append(f"| {th:g} | {label}{note} | {f(st.pressure_kpa)} | {f(st.phi_deg)} | "
                         f"{f(r)} | {f(e, 3)} | {f(rs)} | {f(es, 3)} | {PAPER_PEAK[th]:.2f} | ~0.2 |")
    lines.append("")

    # --- 2. phi at 30 kPa -----------------------------------------------------------------
    lines += ["## 2. Doming angle at 30 kPa (paper Fig 6b)", "",
              "| R_in/R | construction | material | phi at 30 kPa (deg) | reached P (kPa) | "
              "phi there (deg) | V_in there (mL) | stopped | paper phi (deg) |",
              "|---|---|---|---|---|---|---|---|---|"]
    for rin in (0.0, 0.5):
        for (label, kw), mat in ((CONSTRUCTIONS[0], DEFAULT_MATERIAL),
                                 (CONSTRUCTIONS[0], "smooth-on-tds"),
                                 (CONSTRUCTIONS[3], DEFAULT_MATERIAL)):
            spec = dataclasses.replace(SWIMMER, rin=rin, **kw)
            t0 = time.perf_counter()
            s = sweep30(spec, material=mat)
            timings.append(("0:30:2.5 kPa sweep", f"{label}, {mat}, rin {rin:g}", 0.0,
                            time.perf_counter() - t0))
            st30 = s.step_at(pressure_kpa=30.0)
            last = s.steps[-1]
            lines.append(f"| {rin:g} | {label} | {mat} | {f(st30.phi_deg if st30 else None)} | "
                         f"{f(last.pressure_kpa)} | {f(last.phi_deg)} | {f(last.input_volume_ml)}"
                         f" | {'yes: ' + stop_of(s) if s.stopped else 'no'} | "
                         f"~{PAPER_PHI30[rin]:.0f} |")
    lines.append("")

    # --- 3. sensitivity -------------------------------------------------------------------
    lines += ["## 3. Sensitivity (disk, theta = 0)", "",
              "One assumption changed at a time from the moulds as built with the default "
              "construction (channel open on the bonded face over the 0.7 mm strain-limiting "
              "layer, the paper sheet and the 0.3 mm bond film; a 4 mm roof; "
              f"{DEFAULT_MATERIAL}).", "",
              "| variant | P at 4 mL (kPa) | phi at 4 mL (deg) | top peak eps at 4 mL (pitch avg) "
              "| at r/R | bottom peak eps at 4 mL | reached P (kPa) | phi there (deg) | stop |",
              "|---|---|---|---|---|---|---|---|---|"]
    variants = [
        ("as built (paper sheet)", {}, {}),
        ("fibreglass sheet (350 N/mm)", {"strain_limiter": "fibreglass"}, {}),
        ("silk sheet (70 N/mm)", {"strain_limiter": "silk"}, {}),
        ("paper sheet 10x softer (40 N/mm)", {"sheet_stiffness": 40.0}, {}),
        ("paper sheet 10x stiffer (4000 N/mm)", {"sheet_stiffness": 4000.0}, {}),
        ("no sheet (the paper as written)", {"strain_limiter": "none"}, {}),
        ("modulus: Smooth-On TDS (mu 47 kPa)", {}, {"material": "smooth-on-tds"}),
        ("modulus: SOROTOKI Yeoh (C10 14.5 kPa)", {}, {"material": "sorotoki-yeoh"}),
        ("modulus: 0.1.x Yeoh (0-100 % fit)", {}, {"material": "marechal-yeoh"}),
        ("h_f = 3 mm (thicker floor)", {"h_f": 3.0}, {}),
        ("h_c = 6 mm (3 mm roof)", {"h_c": 6.0}, {}),
    ]
    for label, sfields, kw in variants:
        spec = dataclasses.replace(SWIMMER, **sfields)
        s4 = at4(spec, **kw)
        st = s4.steps[-1]
        _, _, rs, es = peak(st, pitch_over_R(s4))
        eb = max(st.strain_bottom[1])
        s = sweep30(spec, **kw)
        last = s.steps[-1]
        stop = stop_of(s) if s.stopped else "reached 30 kPa"
        lines.append(f"| {label} | {f(st.pressure_kpa)} | {f(st.phi_deg)} | {f(es, 3)} | "
                     f"{f(rs)} | {f(eb, 3)} | {f(last.pressure_kpa)} | {f(last.phi_deg)} | {stop} |")
    lines.append("")

    # --- 4. the plate models fed with the simulated misfit ------------------------------------
    lines += section4()
    # --- 5. adhesion ----------------------------------------------------------------------------
    lines += section5()
    lines += ["## Run times", "",
              "Measured in this run on the 2-core machine (wall clock).", "",
              "| run | case | theta | s |", "|---|---|---|---|"]
    for name, case, th, t in timings:
        lines.append(f"| {name} | {case} | {th:g} | {t:.1f} |")
    lines += ["", f"Whole document: {time.perf_counter() - t_all:.0f} s.", ""]
    OUT.write_text("\n".join(lines))
    # section 6 (issue 24: dome or fold) is docs/make_stability_table.py's
    sys.path.insert(0, str(ROOT / "docs"))
    import make_stability_table

    make_stability_table.write(make_stability_table.section())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
