"""Chord tolerance sweep: run time against error of the three templates' parts.

    python benchmarks/tessellation.py [--quick] [--svg docs/tessellation.svg]

For swimmer, adhesion and gripper (all their default parts) and chord tolerances from 0.2 to
0.002 mm, in one process:

* CSG time -- the part builders (``moldgen.geometry``: moulds, assistor, fins);
* export + check time -- what ``moldgen build`` does after the CSG: float32 mesh, every mesh
  check, binary STL bytes, STL re-read and checks (``moldgen._buildparts.finish``), 3MF write and
  re-read (both: minimum of 5 rounds, each round running every template and tolerance once);
* triangles (all parts, one of each) and file size (STLs + 3MF);
* errors against the exact geometry: cast volume of each mould against the analytic
  pi (R^2 - R_in^2) depth - channel volume (worst of top and bottom); channel volume measured by
  CSG (rib clipped to the cavity cylinder) against the analytic one; maximum chord deviation
  measured from the meshes -- radial distance of the circular walls' vertices and edge midpoints
  (cavity wall, outer wall, annulus core of both moulds) from the true radius, and distance of
  the spiral rib's side-wall vertices and edge midpoints from the true offset curve of the
  centreline (nearest point of a 5 um sampling).

It prints the table, writes a hand-made SVG of time against maximum chord deviation and proposes
the default tolerance at the knee of that curve.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import REPO, best_of, fmt_err, fmt_time, machine, table, versions  # noqa: E402

TOLERANCES = (0.2, 0.1, 0.05, 0.02, 0.01, 0.005, 0.002)
TEMPLATES = ("swimmer", "adhesion", "gripper")
#: Ultimaker 2+: 0.4 mm nozzle, 0.06 mm finest layer (constants.NOZZLE_MM, FINEST_LAYER_MM).


def template_spec(name: str, tol: float):
    from moldgen.spec.designspec import load_template

    spec = load_template(name)
    # draft 0: the deviations measured are those of vertical walls from their true curves
    return dataclasses.replace(spec, tolerance=tol, draft=0.0)




SPECS: list = []  # the spec being measured (export_and_check needs its fins' hole count)


def build_parts(spec, lay, parts):
    from moldgen.geometry import assistor, fins, moulds, nest

    out = {}
    for p in parts:
        if p == "top":
            m = moulds.top_mould(spec, lay)
            out[p] = ("top_mould", m.solid, m)
        elif p == "bottom":
            m = nest.bottom_mould(spec, lay)
            out[p] = ("bottom_mould", m.solid, m)
        elif p == "assistor":
            out[p] = ("assistor", assistor.assistor(spec), None)
        elif p == "fins":
            out[p] = ("fins", fins.fin(spec), None)
    return out


def export_and_check(built):
    from moldgen._buildparts import finish
    from moldgen.files import export

    from moldgen.geometry import fins

    fin = {}
    for p, (_, solid, _) in built.items():
        # genus: the top mould's pin bore through its wall, the fins' keying holes
        genus = {"top": 1, "fins": len(fins.key_holes(SPECS[-1]))}.get(p, 0) if SPECS else 0
        res, files = finish(solid, p, time.perf_counter(), genus=genus)
        fin[p] = {"vertices": res.vertices, "faces": res.faces, "stats": res.stats, **files}
    data = export.threemf_bytes([(built[p][0], f["vertices"], f["faces"], (0.0, 0.0))
                                 for p, f in fin.items()])
    export.read_3mf_names(data)
    return fin, data


# --- exact-geometry errors ------------------------------------------------------------------
def circle_deviation(v, f, radii: list[float], tol: float) -> float:
    """Max |r - rho| over vertices and edge midpoints of the vertical walls on circles rho. Each
    wall triangle belongs to the nominal circle nearest its outermost vertex (the vertices sit on
    their circle, within the tolerance; the chords sag inside it), so neighbouring circles -- the
    fill ledge, the nest -- are measured against their own radius, and flat walls near a circle
    (pry notches, the port tab), whose vertices are off it, are not circle walls."""
    import numpy as np

    rho = np.array(sorted({float(r) for r in radii if r > 0}))
    v = np.asarray(v, dtype=np.float64)
    f = np.asarray(f, dtype=np.int64)
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    cen = tri.mean(axis=1)
    rc = np.hypot(cen[:, 0], cen[:, 1])
    radial = np.abs((n[:, 0] * cen[:, 0] + n[:, 1] * cen[:, 1]) / np.maximum(rc, 1e-12))
    r_v = np.hypot(tri[..., 0], tri[..., 1])
    mids = 0.5 * (tri + np.roll(tri, -1, axis=1))
    r_m = np.hypot(mids[..., 0], mids[..., 1])
    sel = (np.abs(n[:, 2]) < 1e-6) & (radial > 0.9)
    if not np.any(sel) or rho.size == 0:
        return 0.0
    r_v, r_m = r_v[sel], r_m[sel]
    own = rho[np.argmin(np.abs(r_v.max(axis=1)[:, None] - rho[None, :]), axis=1)][:, None]
    near = np.all(np.abs(r_v - own) <= 1.5 * tol + 0.005, axis=1)   # its vertices on the circle
    if not np.any(near):
        return 0.0
    return float(max(np.abs(r_v[near] - own[near]).max(), np.abs(r_m[near] - own[near]).max()))


def rib_deviation(lay) -> float:
    """Max distance error of the spiral rib's side walls from the true offset curves."""
    import numpy as np
    from scipy.spatial import cKDTree

    from moldgen import constants as C
    from moldgen.geometry import sweep as S

    sec = S.rib_sections(lay, embed=C.CSG_OVERLAP_MM)
    n_sp = len(S._spiral_params(lay))
    s = sec[:n_sp]  # (n, 4, 3) spiral sections only
    pts = [s[:, j, :2] for j in range(4)]
    pts += [0.5 * (s[1:, j, :2] + s[:-1, j, :2]) for j in range(4)]
    # corners: [bottom-in, bottom-out, top-out, top-in]; the side walls are the quads between
    # corner lines 1-2 (outer) and 3-0 (inner): add their diagonals (the triangulation's edges)
    pts += [0.5 * (s[:-1, j, :2] + s[1:, (j + 1) % 4, :2]) for j in (1, 3)]
    P = np.concatenate(pts)
    phi_end = lay.phi_end
    n_fine = int(max(2e4, lay.spiral_length / 0.005))
    c = lay.spiral_point(np.linspace(0.0, phi_end, n_fine))
    d, _ = cKDTree(c).query(P)
    # points near the two ends are cut perpendicular (nearest centreline point is an end point)
    e0 = np.linalg.norm(P - c[0], axis=1)
    e1 = np.linalg.norm(P - c[-1], axis=1)
    keep = (np.abs(d - e0) > 1e-9) & (np.abs(d - e1) > 1e-9)
    half = lay.width / 2.0  # draft 0 in the templates: the side walls are at +-w/2
    return float(np.abs(d[keep] - half).max())


def channel_volume(spec, lay) -> float:
    from moldgen.geometry import kernel as K
    from moldgen.geometry import moulds

    from moldgen.geometry import inserts

    F = spec.mould_floor
    cav = moulds.drafted_cavity(spec, lay.port, 0.0, F, F + spec.h_s, "bench")
    pin = inserts.port_pin(spec, lay.port, lay.port.s_mouth + moulds.top_wall(spec), F)
    void = K.union([moulds.channel_void(spec, lay, "bench"), pin.placed()], "bench", "void")
    return K.intersection(void, cav, "bench", "void ^ cavity").volume()


def sweep(quick: bool):
    """Rows per (template, tolerance). Times: minimum over ``repeat`` rounds, each round running
    every (template, tolerance) once, so drifting load on a shared machine hits all alike."""
    from moldgen import build as B
    from moldgen.geometry.layout import layout_from_spec

    repeat = 1 if quick else 5
    tols = TOLERANCES[::2] if quick else TOLERANCES
    cases = []
    for name in TEMPLATES:
        for tol in tols:
            spec = template_spec(name, tol)
            lay = layout_from_spec(spec)
            cases.append(dict(template=name, tol=tol, spec=spec, lay=lay,
                              parts=B.default_parts(spec), csg=math.inf, exp=math.inf))
    for _ in range(repeat):
        for c in cases:
            SPECS[:] = [c["spec"]]
            t_csg, built = best_of(lambda: build_parts(c["spec"], c["lay"], c["parts"]), 1)
            t_exp, res = best_of(lambda: export_and_check(built), 1)
            c["csg"], c["exp"] = min(c["csg"], t_csg), min(c["exp"], t_exp)
            c["built"], c["res"] = built, res
    from moldgen import constants as C
    from moldgen.geometry import moulds, nest

    rows = []
    for c in cases:
        spec, lay, built = c["spec"], c["lay"], c["built"]
        fin, data3mf = c["res"]
        tris = sum(len(f["faces"]) for f in fin.values())
        size = sum(len(f["stl"]) for f in fin.values()) + len(data3mf)
        cast_err = 0.0
        circ = 0.0
        for p in ("top", "bottom"):
            if p not in built:
                continue
            m = built[p][2]
            cast = m.cast_mm3
            cast_err = max(cast_err, abs(cast / m.analytic_cast_mm3 - 1.0))
            cav = m.cavity
            rad = cav["radius_mm"]
            # every circle of the mould: cavity, fill ledge (top) or nest (bottom), outer face,
            # the annulus core and the cut-out
            if p == "top":
                radii = [rad, rad + C.FILL_STEP_MM, rad + moulds.top_wall(spec)]
            else:
                radii = [rad, cav["nest_radius_mm"], rad + nest.bottom_wall(spec)]
            radii += [cav.get("core_radius_mm", 0.0), spec.R_in]
            circ = max(circ, circle_deviation(fin[p]["vertices"], fin[p]["faces"], radii,
                                              spec.tolerance))
        ch_err = abs(channel_volume(spec, lay) / lay.volume - 1.0)
        rib = rib_deviation(lay)
        rows.append(dict(template=c["template"], tol=c["tol"], csg=c["csg"], exp=c["exp"],
                         tris=tris, top_tris=len(fin["top"]["faces"]), size=size,
                         cast_err=cast_err, ch_err=ch_err, circ=circ, rib=rib,
                         dev=max(circ, rib)))
    return rows


# --- knee -----------------------------------------------------------------------------------
def knee(rows_t: list[dict]) -> dict:
    """Kneedle on (log10 max deviation, log10 total time): the point furthest below the chord
    joining the coarsest and the finest tolerance."""
    xs = [math.log10(r["dev"]) for r in rows_t]
    ys = [math.log10(r["csg"] + r["exp"]) for r in rows_t]
    x0, y0, x1, y1 = xs[0], ys[0], xs[-1], ys[-1]
    best, arg = -math.inf, 0
    for i, (x, y) in enumerate(zip(xs, ys)):
        # chord value at x minus the curve: how far the curve lies below the chord
        yc = y0 + (y1 - y0) * (x - x0) / (x1 - x0) if x1 != x0 else y0
        if yc - y > best:
            best, arg = yc - y, i
    return rows_t[arg]


# --- SVG ----------------------------------------------------------------------------------
def svg_plot(rows, path: Path, chosen: float) -> None:
    W, H = 760, 470
    ml, mr, mt, mb = 70, 160, 45, 60
    devs = [r["dev"] for r in rows]
    times = [(r["csg"] + r["exp"]) * 1e3 for r in rows]
    xlo, xhi = math.floor(math.log10(min(devs))), math.ceil(math.log10(max(max(devs), 0.4)))
    ylo, yhi = math.floor(math.log10(min(times))), math.ceil(math.log10(max(times)))

    def X(d):
        return ml + (math.log10(d) - xlo) / (xhi - xlo) * (W - ml - mr)

    def Y(t):
        return H - mb - (math.log10(t) - ylo) / (yhi - ylo) * (H - mt - mb)

    colours = {"swimmer": "#1f77b4", "adhesion": "#d62728", "gripper": "#2ca02c"}
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
           f'viewBox="0 0 {W} {H}" font-family="sans-serif" font-size="12">',
           f'<rect width="{W}" height="{H}" fill="white"/>',
           f'<text x="{ml}" y="18" font-size="14">moldgen: time per design against maximum '
           'chord deviation</text>',
           f'<text x="{ml}" y="33" font-size="11" fill="#444">CSG + export/check of all default '
           'parts, chord tolerance 0.2 ... 0.002 mm (benchmarks/tessellation.py)</text>']
    for e in range(xlo, xhi + 1):
        for m in (1, 2, 5):
            d = m * 10.0 ** e
            if not (10.0 ** xlo <= d <= 10.0 ** xhi):
                continue
            x = X(d)
            out.append(f'<line x1="{x:.1f}" y1="{mt}" x2="{x:.1f}" y2="{H - mb}" '
                       f'stroke="#ddd" stroke-width="{1 if m == 1 else 0.5}"/>')
            if m == 1 or m == 5 and xhi - xlo <= 3:
                out.append(f'<text x="{x:.1f}" y="{H - mb + 16}" text-anchor="middle">{d:g}</text>')
    for e in range(ylo, yhi + 1):
        for m in (1, 2, 5):
            t = m * 10.0 ** e
            if not (10.0 ** ylo <= t <= 10.0 ** yhi):
                continue
            y = Y(t)
            out.append(f'<line x1="{ml}" y1="{y:.1f}" x2="{W - mr}" y2="{y:.1f}" stroke="#ddd" '
                       f'stroke-width="{1 if m == 1 else 0.5}"/>')
            out.append(f'<text x="{ml - 6}" y="{y + 4:.1f}" text-anchor="end">{t:g}</text>')
    out.append(f'<rect x="{ml}" y="{mt}" width="{W - ml - mr}" height="{H - mt - mb}" '
               'fill="none" stroke="black"/>')
    out.append(f'<text x="{(ml + W - mr) / 2}" y="{H - 18}" text-anchor="middle">maximum chord '
               'deviation measured from the meshes, mm (log)</text>')
    out.append(f'<text x="18" y="{(mt + H - mb) / 2}" text-anchor="middle" '
               f'transform="rotate(-90 18 {(mt + H - mb) / 2})">time per design, ms (log)</text>')
    for d, label in ((0.06, "finest layer 0.06 mm"), (0.4, "nozzle 0.4 mm")):
        if 10.0 ** xlo <= d <= 10.0 ** xhi:
            x = X(d)
            out.append(f'<line x1="{x:.1f}" y1="{mt}" x2="{x:.1f}" y2="{H - mb}" stroke="#888" '
                       'stroke-dasharray="5,4"/>')
            out.append(f'<text x="{x - 5:.1f}" y="{H - mb - 8}" fill="#555" font-size="11" '
                       f'text-anchor="start" transform="rotate(-90 {x - 5:.1f} {H - mb - 8})">'
                       f'{label}</text>')
    ly = mt + 10
    for name, col in colours.items():
        rs = [r for r in rows if r["template"] == name]
        pts = " ".join(f"{X(r['dev']):.1f},{Y((r['csg'] + r['exp']) * 1e3):.1f}" for r in rs)
        out.append(f'<polyline points="{pts}" fill="none" stroke="{col}" stroke-width="2"/>')
        for r in rs:
            x, y = X(r["dev"]), Y((r["csg"] + r["exp"]) * 1e3)
            big = abs(r["tol"] - chosen) < 1e-12
            out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{6 if big else 3.5}" '
                       f'fill="{"white" if big else col}" stroke="{col}" stroke-width="2"/>')
            if name == "swimmer":
                out.append(f'<text x="{x:.1f}" y="{y - 9:.1f}" text-anchor="middle" '
                           f'font-size="10" fill="#333">{r["tol"]:g}</text>')
        out.append(f'<line x1="{W - mr + 15}" y1="{ly}" x2="{W - mr + 40}" y2="{ly}" '
                   f'stroke="{col}" stroke-width="2"/>')
        out.append(f'<text x="{W - mr + 46}" y="{ly + 4}">{name}</text>')
        ly += 20
    out.append(f'<circle cx="{W - mr + 27}" cy="{ly}" r="6" fill="white" stroke="black" '
               'stroke-width="2"/>')
    out.append(f'<text x="{W - mr + 46}" y="{ly + 4}">default {chosen:g} mm</text>')
    out.append(f'<text x="{W - mr + 15}" y="{ly + 24}" font-size="10" fill="#333">labels: chord '
               'tolerance, mm</text>')
    out.append("</svg>")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(out) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="every other tolerance, one repeat")
    ap.add_argument("--svg", default=str(REPO / "docs" / "tessellation.svg"))
    args = ap.parse_args(argv)
    from moldgen import constants as C
    from moldgen.spec.designspec import DEFAULT_CHORD_TOL_MM

    t0 = time.perf_counter()
    rows = sweep(args.quick)
    print("## Chord tolerance: run time against error (benchmarks/tessellation.py)")
    print()
    print(f"machine: {machine()}")
    print(f"versions: {versions(['manifold3d', 'trimesh', 'numpy'])}")
    print()
    print("Per design (all default parts, one of each): CSG and export + check times (minimum "
          f"of {1 if args.quick else 5} interleaved rounds), triangles, STL + 3MF bytes; relative volume errors; "
          "maximum chord deviation measured from the meshes (circular walls; spiral rib walls).")
    print()
    trows = []
    for r in rows:
        trows.append([r["template"], f"{r['tol']:g}", fmt_time(r["csg"]), fmt_time(r["exp"]),
                      f"{r['tris']:,}", f"{r['top_tris']:,}", f"{r['size'] / 1024:,.0f} KiB",
                      fmt_err(r["cast_err"]), fmt_err(r["ch_err"]), f"{r['circ']:.4f}",
                      f"{r['rib']:.4f}", f"{r['dev'] / r['tol']:.2f}"])
    print(table(["template", "tol mm", "CSG", "export+check", "triangles", "top tris", "files",
                 "cast vol err", "channel vol err", "dev circles mm", "dev rib mm",
                 "max dev / tol"], trows, "lrrrrrrrrrrr"))
    print()
    knees = {}
    for name in TEMPLATES:
        knees[name] = knee([r for r in rows if r["template"] == name])
    tols = sorted({r["tol"] for r in rows}, reverse=True)
    total = [dict(tol=t, dev=max(r["dev"] for r in rows if r["tol"] == t),
                  csg=sum(r["csg"] for r in rows if r["tol"] == t),
                  exp=sum(r["exp"] for r in rows if r["tol"] == t),
                  tris=sum(r["tris"] for r in rows if r["tol"] == t)) for t in tols]
    k_all = knee(total)
    t_min = min(r["csg"] + r["exp"] for r in total)
    srows = [[f"{r['tol']:g}", f"{r['dev']:.4f}", f"{r['tris']:,}",
              fmt_time(r["csg"] + r["exp"]), f"{(r['csg'] + r['exp']) / t_min:.2f}"]
             for r in total]
    print("All three templates together (the curve the default is chosen on):")
    print()
    print(table(["tol mm", "max dev mm", "triangles", "CSG + export/check", "x fastest"],
                srows, "lrrrr"))
    print()
    print("Knee of time against maximum deviation (Kneedle on the log-log curve: the point "
          "furthest below the chord joining the coarsest and the finest tolerance):")
    for name, k in knees.items():
        print(f"- {name}: {k['tol']:g} mm (max deviation {k['dev']:.4f} mm)")
    print(f"- all three together: {k_all['tol']:g} mm (max deviation {k_all['dev']:.4f} mm, "
          f"{(k_all['csg'] + k_all['exp']) / t_min:.2f} x the fastest)")
    # proposal: at the knee, but no finer than the printer can reproduce: the coarsest
    # tolerance whose measured deviation stays under the finest layer on every template
    finest_knee = k_all["tol"]
    printable = [t for t in sorted({r["tol"] for r in rows}) if all(
        r["dev"] <= C.FINEST_LAYER_MM for r in rows if r["tol"] == t)]
    printer_tol = max(printable) if printable else min(TOLERANCES)
    chosen = max(finest_knee, printer_tol)
    print()
    print(f"Ultimaker 2+: nozzle {C.NOZZLE_MM:g} mm, finest layer {C.FINEST_LAYER_MM:g} mm. "
          f"Coarsest tolerance whose measured deviation stays <= {C.FINEST_LAYER_MM:g} mm on "
          f"every template: {printer_tol:g} mm; knee: {finest_knee:g} mm.")
    print(f"proposed default chord tolerance: {chosen:g} mm (the knee, but no finer than the "
          f"printer resolves); spec.DEFAULT_CHORD_TOL_MM = {DEFAULT_CHORD_TOL_MM:g} mm")
    svg_plot(rows, Path(args.svg), DEFAULT_CHORD_TOL_MM)
    try:
        shown = Path(args.svg).resolve().relative_to(REPO)
    except ValueError:
        shown = Path(args.svg)
    print(f"plot: {shown}")
    print()
    print(f"(benchmark wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
