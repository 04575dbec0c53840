#!/usr/bin/env python
"""The construction table of issue 24 in docs/simulate-validation.md: does the actuator as
built dome or fold? For each template and strain limiter, the as-built verdict
(moldgen.simulate.verdict.as_built: volume control to 4 mL, then pressure control to the working
pressure, with the stability scan of moldgen.simulate.bifurcation) -- the first critical point
of the harmonics n = 1-4, phi at 4 mL and the envelope.

    python docs/make_stability_table.py      # ~1 min on 2 cores; rewrites its section

Every number is computed here; nothing is tuned. The section sits between the markers
BEGIN/END below (docs/make_simulate_validation.py calls :func:`section` too).
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from moldgen.spec.designspec import load_template  # noqa: E402

OUT = ROOT / "docs" / "simulate-validation.md"
BEGIN = "<!-- BEGIN stability table (docs/make_stability_table.py) -->"
END = "<!-- END stability table -->"
CONSTRUCTIONS = (("unreinforced", dict(strain_limiter="none")),
                 ("full paper sheet", dict(sheet_petals=0)),
                 ("paper, 6 petals", dict(sheet_petals=6)),
                 ("paper, 8 petals", dict(sheet_petals=8)),
                 ("paper, 12 petals", dict(sheet_petals=12)))
TEMPLATES = ("swimmer", "gripper", "adhesion")


def _fmt(v, f="{:.3g}"):
    return "-" if v is None else f.format(v)


def rows():
    from moldgen.simulate.verdict import as_built

    out = []
    for tpl in TEMPLATES:
        for label, kw in CONSTRUCTIONS:
            spec = load_template(tpl, **kw)
            t0 = time.perf_counter()
            v = as_built(spec)
            dt = time.perf_counter() - t0
            st = v.stability or {}
            first = st.get("first")
            p4 = v.point("4 mL")
            h = st.get("harmonics", {})
            axi = as_built(spec, stability=False).envelope
            out.append(dict(template=tpl, construction=label, first=first, phi4=p4.phi_deg,
                            env=v.envelope, axi=axi, harmonics=h, seconds=dt,
                            convex=v.convex_face, working=v.point("working")))
    return out


def section(data=None) -> str:
    data = rows() if data is None else data
    lines = [BEGIN, "", "## 6. Dome or fold? Non-axisymmetric stability as built (issue 24)", "",
             "The as-built verdict's run (volume control to 4 mL, then pressure control to "
             "30 kPa; mesh 1.5 mm, Ogden N=2 whole-curve fit) scanned for the first critical "
             "point of each circumferential harmonic n = 1-4 of the axisymmetric state "
             "(`moldgen.simulate.stability`: the prestressed tangent K_n on the section mesh, "
             "with the follower pressure's load stiffness and the sheet as a 3-D tension-field "
             "membrane). *critical*: where K_n first loses positive definiteness (n, P, V_in, "
             "phi); *envelope*: the verdict's, which ends there; *axisymmetric envelope*: the "
             "same run without the check (`as_built(..., stability=False)`). Petal sheets: the paper sheet "
             "cut by radial slits, each opened into a gore, from the rim in to r = R_in + "
             "0.3 (R - R_in) (`--sheet-petals N --petal-root 0.3`): no hoop force beyond the root, the hoop "
             "stiffness a petal keeps within itself in the harmonics "
             "(`stability.petal_hoop_factor`).", "",
             "| template | construction | critical n | P_c kPa | V_in,c mL | phi_c deg | "
             "phi at 4 mL deg | envelope kPa (limited by) | axisymmetric envelope kPa | "
             "n = 1 / 2 / 3 / 4: P_c kPa | verdict s |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in data:
        f = r["first"]
        hs = " / ".join(_fmt(None if r["harmonics"].get(str(n)) is None
                             else r["harmonics"][str(n)]["pressure_kpa"]) for n in (1, 2, 3, 4))
        lines.append(
            f"| {r['template']} | {r['construction']} | {f['n'] if f else 'none'} | "
            f"{_fmt(f and f['pressure_kpa'])} | {_fmt(f and f['input_volume_ml'])} | "
            f"{_fmt(f and f['phi_deg'])} | {r['phi4']:+.3g} | "
            f"{r['env'].max_pressure_kpa:.3g} ({r['env'].limited_by}) | "
            f"{r['axi'].max_pressure_kpa:.3g} ({r['axi'].limited_by}) | {hs} | "
            f"{r['seconds']:.1f} |")
    lines += ["", "Reading it ('-': none within the run):", ""]
    for tpl in TEMPLATES:
        rs = {r["construction"]: r for r in data if r["template"] == tpl}
        un, full = rs["unreinforced"], rs["full paper sheet"]
        pet = [r for k, r in rs.items() if "petals" in k]
        fp = full["first"]
        pc = [r["first"]["pressure_kpa"] for r in pet if r["first"]]
        lines.append(
            f"- {tpl}: unreinforced it domes {'the paper way' if un['phi4'] > 0 else 'the other way (bottom face convex)'} "
            f"and {'stays axisymmetric to the end of its envelope' if not un['first'] else 'bifurcates at %.3g kPa' % un['first']['pressure_kpa']} "
            f"({un['env'].max_pressure_kpa:.3g} kPa, {un['env'].limited_by}); the whole paper "
            f"sheet domes it the paper way but "
            + (f"leaves the dome for n = {fp['n']} at {fp['pressure_kpa']:.3g} kPa, phi = "
               f"{fp['phi_deg']:.2g} deg" if fp else "keeps the dome")
            + "; the petal sheets "
            + (f"move the first critical point to {min(pc):.3g}-{max(pc):.3g} kPa "
               f"(phi {min(r['first']['phi_deg'] for r in pet if r['first']):.3g}-"
               f"{max(r['first']['phi_deg'] for r in pet if r['first']):.3g} deg)"
               if pc else "have none within the run")
            + (f"; without the stability check their envelope would end at "
               f"{min(r['axi'].max_pressure_kpa for r in pet):.3g}-"
               f"{max(r['axi'].max_pressure_kpa for r in pet):.3g} kPa "
               f"({pet[0]['axi'].limited_by})" if pet else "") + ".")
    lines += [plate_section()]
    lines += ["", "The petal count barely matters: within a petal the hoop stiffness is still "
              "three orders above the silicone's, so what counts is that the petals carry no "
              "hoop force between them (beyond the root). The plate estimate and the FE name the "
              "same thing (the rim angle where the dome is left) under different assumptions "
              "(docs/simulate.md, 'The plate estimate and the FE'): a uniform curvature and a "
              "sheet stiff in compression against channel pressure, whose curvature gathers at "
              "the rim, and a sheet that wrinkles. No construction here reaches the swimmer's "
              "30 kPa working pressure: every envelope ends below it (ballooning or the limit "
              "point) with or without the stability check.", "", END]
    return "\n".join(lines) + "\n"


def plate_rows():
    """Swimmer, per strain limiter: the plate estimate's critical rim angle (predict: phi /
    bifurcation_ratio) and the FE's first critical point."""
    from moldgen.model.api import predict
    from moldgen.simulate.verdict import as_built

    out = []
    for lim in ("none", "paper", "fibreglass", "silk"):
        spec = load_template("swimmer", strain_limiter=lim)
        p = predict(spec)
        v = as_built(spec)
        out.append(dict(limiter=lim, plate=abs(p.phi_deg_composite) / p.bifurcation_ratio,
                        first=(v.stability or {}).get("first"), env=v.envelope,
                        phi_end=v.point("working").phi_deg))
    return out


def plate_section(data=None) -> str:
    data = plate_rows() if data is None else data
    lines = ["", "### The plate estimate beside the FE (swimmer)", "",
             "`predict`'s warning (Masters & Salamon / Freund, uniform curvature, the sheet stiff "
             "in compression) against the FE's first critical point (channel pressure, the "
             "sheet's tension-field law):", "",
             "| strain limiter | plate phi_c deg | FE: n, P_c kPa, phi_c deg |", "|---|---|---|"]
    for r in data:
        f = r["first"]
        fe = (f"n = {f['n']}, {f['pressure_kpa']:.3g} kPa, {f['phi_deg']:.3g} deg" if f else
              f"none to the envelope's end ({r['env'].max_pressure_kpa:.3g} kPa, phi "
              f"{r['phi_end']:+.3g} deg, {r['env'].limited_by})")
        lines.append(f"| {r['limiter']} | {r['plate']:.3g} | {fe} |")
    return "\n".join(lines) + "\n"


def write(text: str) -> None:
    doc = OUT.read_text()
    if BEGIN in doc:
        pre, rest = doc.split(BEGIN, 1)
        post = rest.split(END, 1)[1].lstrip("\n")
        doc = pre + text + post
    else:
        doc = doc.rstrip("\n") + "\n\n" + text
    OUT.write_text(doc)


if __name__ == "__main__":
    os.environ.setdefault("MOLDGEN_CACHE_DIR", "off")
    write(section())
    print(f"wrote {OUT}")
