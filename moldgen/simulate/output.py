"""What ``moldgen simulate`` prints and writes: load lists, the table, CSV and SVG bytes."""

from __future__ import annotations

import csv
import io
import math

from moldgen import constants as C
from moldgen.errors import SpecError


def parse_loads(option: str, text: str) -> list[float]:
    """``X`` (one load), ``a,b,c`` or ``start:stop:step`` (stop included) -> increasing list.
    A single value or a list not starting at 0 is reached by continuation from 0 anyway."""
    out: list[float] = []
    for item in str(text).split(","):
        item = item.strip()
        try:
            if ":" in item:
                a, b, s = (float(v) for v in item.split(":"))
                if not (s > 0 and b >= a):
                    raise ValueError
                n = int(math.floor((b - a) / s + C.GRID_RANGE_REL_TOL))
                if n + 1 > C.GRID_MAX_VALUES:
                    raise ValueError
                vals = [a + i * s for i in range(n + 1)]
                if abs(vals[-1] - b) <= C.GRID_RANGE_REL_TOL * s:
                    vals[-1] = b
                out += vals
            else:
                out.append(float(item))
        except ValueError:
            raise SpecError(option, text, "a value, 'a,b,c' or 'start:stop:step' with step > 0 "
                            f"and at most {C.GRID_MAX_VALUES} values") from None
    if any(not math.isfinite(v) or v < 0 for v in out):
        raise SpecError(option, text, "non-negative values")
    if any(b <= a for a, b in zip(out, out[1:])):
        raise SpecError(option, text, "increasing values")
    if out[-1] <= 0:
        raise SpecError(option, text, "a largest value > 0")
    return out


def table(sim) -> str:
    s = sim.spec
    lines = [f"{s.name or 'design'}: R = {s.R:g} mm, R_in/R = {s.rin:g}, theta = {s.theta:g} deg, "
             f"h_s = {s.h_s:g}, h_f = {s.h_f:g}, h_c = {s.h_c:g} mm; channel on the "
             f"{sim.section.channel_face} face, bond film {sim.section.bond:g} mm, "
             f"{len(sim.section.ring_r)} rings",
             f"material: {sim.material.name} ({sim.material.describe()}) -- "
             f"{sim.material.source}",
             f"mesh: {sim.mesh['elements']} elements, {sim.mesh['dofs']} dofs "
             f"(size {sim.mesh['size_mm']:g} mm); {sim.elapsed_s:.1f} s", ""]
    lines.append(f"{'P kPa':>8s}{'V_in mL':>9s}{'phi deg':>9s}{'dome mm':>9s}{'cavity mL':>10s}"
                 f"{'chan mL':>9s}{'top peak':>9s}{'at r/R':>7s}{'max str':>8s}")
    for st in sim.steps:
        eps = st.strain_top[1]
        i = max(range(len(eps)), key=lambda k: eps[k])
        lines.append(f"{st.pressure_kpa:8.3f}{st.input_volume_ml:9.3f}{st.phi_deg:9.3f}"
                     f"{st.dome_height_mm:9.3f}{st.cavity_volume_ml:10.3f}"
                     f"{st.channel_volume_ml:9.3f}{eps[i]:9.4f}{st.strain_top[0][i]:7.3f}"
                     f"{st.max_stretch:8.3f}")
    if sim.limit_point:
        lp = sim.limit_point
        lines.append(f"limit point: P = {lp['pressure_kpa']:.4g} kPa at V_in = "
                     f"{lp['input_volume_ml']:.4g} mL ({lp['note']})")
    elif sim.control == "volume" and len(sim.steps) >= 2 \
            and sim.steps[-1].pressure_kpa > sim.steps[-2].pressure_kpa:
        lines.append("limit point: none within the requested volumes (the pressure is still "
                     "rising at the last one)")
    for snap in sim.snaps:
        lines.append(snap["note"])
    lines += stability_lines(getattr(sim, "stability", None))
    if sim.stopped:
        last = sim.steps[-1] if sim.steps else None
        reached = (f" -- reached P = {last.pressure_kpa:.4g} kPa, V_in = "
                   f"{last.input_volume_ml:.4g} mL" if last else "")
        lines.append(f"stopped: {sim.stopped}{reached}")
    for w in warnings(sim):
        lines.append(f"warning: {w}")
    return "\n".join(lines)


def stability_lines(stab) -> list[str]:
    """The table's lines on the non-axisymmetric stability (moldgen.simulate.bifurcation)."""
    if not stab:
        return []
    parts = []
    for n, v in stab["harmonics"].items():
        parts.append(f"n = {n}: none within the run" if v is None else
                     f"n = {n}: P = {v['pressure_kpa']:.3g} kPa, V_in = "
                     f"{v['input_volume_ml']:.3g} mL, phi = {v['phi_deg']:.3g} deg")
    out = ["stability (harmonics of the axisymmetric state): " + "; ".join(parts)]
    f = stab.get("first")
    if f:
        out.append(f"bifurcation (n = {f['n']}) at P = {f['pressure_kpa']:.3g} kPa, V_in = "
                   f"{f['input_volume_ml']:.3g} mL, phi = {f['phi_deg']:.3g} deg: beyond it "
                   "the axisymmetric (dome) state is unstable and the rows above describe a "
                   "shape the actuator leaves")
    return out


def warnings(sim) -> list[str]:
    out = []
    moving = [st for st in sim.steps if abs(st.phi_deg) > 1e-6]
    if moving and moving[-1].phi_deg < 0:
        out.append("the disk domes OPPOSITE to the paper (bottom face convex): the channel's "
                   f"{sim.section.channel_z(sim.section.ring_r[0])[0]:.2g} mm floor is thinner "
                   "than its roof, so the floor side stretches more; see docs/simulate.md")
    return out


def files(sim) -> dict[str, bytes]:
    """The files ``moldgen simulate --out`` writes (and a catalogue design's): name -> bytes.
    simulate.json is :meth:`Simulation.to_dict` with the run's ``warnings``."""
    from moldgen.files.export import json_bytes

    data = sim.to_dict()
    data["warnings"] = warnings(sim)
    return {"simulate.csv": csv_bytes(sim), "simulate.svg": svg_bytes(sim),
            "simulate.json": json_bytes(data)}


def csv_bytes(sim) -> bytes:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["pressure_kpa", "input_volume_ml", "phi_deg", "dome_height_mm",
                "cavity_volume_ml", "channel_volume_ml", "max_stretch", "surface", "r_over_R",
                "eps_rr"])
    for st in sim.steps:
        head = [f"{st.pressure_kpa:.6g}", f"{st.input_volume_ml:.6g}", f"{st.phi_deg:.6g}",
                f"{st.dome_height_mm:.6g}", f"{st.cavity_volume_ml:.6g}",
                f"{st.channel_volume_ml:.6g}", f"{st.max_stretch:.6g}"]
        for name, (r, e) in (("top", st.strain_top), ("bottom", st.strain_bottom)):
            for ri, ei in zip(r, e):
                w.writerow(head + [name, f"{ri:.6g}", f"{ei:.6g}"])
    return buf.getvalue().encode()


#: How many loads the deformed-section panel draws (the last step and evenly spaced ones).
SECTION_LOADS = 4


def svg_bytes(sim) -> bytes:
    """simulate.svg: with matplotlib (the ``pictures`` extra) real axes -- phi and P against
    the input volume, the surface strain against r/R, the deformed cross-section at a few
    loads; without it the plain picture of :func:`plain_svg_bytes`, saying so."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return plain_svg_bytes(sim, note="plain picture: matplotlib is not installed "
                                         "(pip install 'moldgen-doming[pictures]')")
    return matplotlib_picture(sim)


def _section_steps(steps, n: int = SECTION_LOADS) -> list:
    """Up to ``n`` loaded steps with an outline, evenly spaced, the last one included."""
    loaded = [st for st in steps if st.outline and
              (st.pressure_kpa > 0 or st.input_volume_ml > 0)]
    if len(loaded) <= n:
        return loaded
    picks = {round(k * (len(loaded) - 1) / (n - 1)) for k in range(n)}
    return [loaded[i] for i in sorted(picks)]


def matplotlib_picture(sim, fmt: str = "svg") -> bytes:
    """The three-panel picture drawn with matplotlib (no pyplot: no global figure state), as
    ``fmt`` (svg, png, ...). In SVG text stays text (``svg.fonttype: none``) and ids are
    salted with a constant, so the file is small and the same for the same simulation."""
    import matplotlib
    from matplotlib.figure import Figure

    steps = sim.steps
    rc = {"svg.fonttype": "none", "svg.hashsalt": "moldgen-simulate", "font.size": 9}
    with matplotlib.rc_context(rc):
        fig = Figure(figsize=(10, 7.2), layout="constrained")
        grid = fig.add_gridspec(2, 2, height_ratios=[1, 1])
        ax_phi = fig.add_subplot(grid[0, 0])
        ax_eps = fig.add_subplot(grid[0, 1])
        ax_sec = fig.add_subplot(grid[1, :])
        s = sim.spec
        fig.suptitle(f"{s.name or 'design'}: R = {s.R:g} mm, R_in/R = {s.rin:g}, "
                     f"theta = {s.theta:g} deg; {sim.material.name}, {sim.control} control"
                     + (f" -- stopped: {sim.stopped.split(':')[0]}" if sim.stopped else ""))

        v = [st.input_volume_ml for st in steps]
        ax_phi.plot(v, [st.phi_deg for st in steps], "o-", color="#c03", ms=3, label="phi")
        ax_phi.set_xlabel("input volume V_in, mL")
        ax_phi.set_ylabel("rim slope phi, deg", color="#c03")
        ax_phi.axhline(0.0, color="#bbb", lw=0.6)
        ax_p = ax_phi.twinx()
        ax_p.plot(v, [st.pressure_kpa for st in steps], "s--", color="#06c", ms=3, label="P")
        ax_p.set_ylabel("channel pressure P, kPa", color="#06c")
        if sim.limit_point:
            lp = sim.limit_point
            ax_p.plot([lp["input_volume_ml"]], [lp["pressure_kpa"]], "v", color="k", ms=6,
                      label="limit point")
            ax_p.legend(loc="lower right", fontsize=8)
        ax_phi.set_title("rim slope and pressure")
        ax_phi.grid(True, lw=0.3)

        cmap = matplotlib.colormaps["viridis"]
        n = max(len(steps) - 1, 1)
        for i, st in enumerate(steps):
            col = cmap(i / n)
            ax_eps.plot(*st.strain_top, "-", color=col, lw=1)
            ax_eps.plot(*st.strain_bottom, "--", color=col, lw=1)
        ax_eps.axhline(0.0, color="#bbb", lw=0.6)
        ax_eps.set_xlabel("r/R (reference)")
        ax_eps.set_ylabel("surface strain eps_rr")
        ax_eps.set_title("top face (solid), bottom face (dashed)")
        ax_eps.grid(True, lw=0.3)
        if steps:
            sm = matplotlib.cm.ScalarMappable(cmap=cmap, norm=matplotlib.colors.Normalize(
                min(v), max(v) if max(v) > min(v) else min(v) + 1))
            fig.colorbar(sm, ax=ax_eps, label="V_in, mL", pad=0.01)

        for k, (r, z) in enumerate(sim.outline):  # the outer contour first, then channels
            line, = ax_sec.fill(r, z, facecolor="#e8e8e8" if k == 0 else "white",
                                edgecolor="#888", lw=0.8, label="unloaded" if k == 0 else None)
            line.set_gid(f"section-reference-{k}")
        for j, st in enumerate(_section_steps(steps)):
            col = cmap(steps.index(st) / n)
            for k, (r, z) in enumerate(st.outline):
                line, = ax_sec.plot(r + r[:1], z + z[:1], color=col, lw=1.0, label=(
                    f"P = {st.pressure_kpa:.3g} kPa, V_in = {st.input_volume_ml:.3g} mL"
                    if k == 0 else None))
                line.set_gid(f"section-deformed-{j}-{k}")
        ax_sec.set_aspect("equal", adjustable="datalim")
        ax_sec.set_xlabel("r, mm")
        ax_sec.set_ylabel("z, mm")
        ax_sec.set_title("cross-section (axisymmetric, r >= 0), true scale")
        ax_sec.grid(True, lw=0.3)
        if sim.outline:
            ax_sec.legend(loc="upper left", fontsize=8)
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=110,
                    metadata={"Date": None} if fmt in ("svg", "pdf") else None)
    return buf.getvalue()


def plain_svg_bytes(sim, note: str | None = None) -> bytes:
    """Two panels: phi and V_in against P; top/bottom eps_rr(r/R) at every step (no
    ticks: the fallback without matplotlib)."""
    W, H, pad = 900, 360, 50
    pw = (W - 3 * pad) / 2
    ph = H - 2 * pad
    steps = sim.steps
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}" height="{H}" '
             f'font-family="sans-serif" font-size="11">', '<rect width="100%" height="100%" '
             'fill="white"/>']

    def panel(x0, xs_list, ys_list, colors, xlabel, ylabel, title, dashes=None):
        allx = [v for xs in xs_list for v in xs] or [0, 1]
        ally = [v for ys in ys_list for v in ys] or [0, 1]
        xlo, xhi = min(allx), max(allx)
        ylo, yhi = min(ally + [0.0]), max(ally + [0.0])
        xhi = xhi if xhi > xlo else xlo + 1
        yhi = yhi if yhi > ylo else ylo + 1

        def X(v):
            return x0 + (v - xlo) / (xhi - xlo) * pw

        def Y(v):
            return pad + ph - (v - ylo) / (yhi - ylo) * ph
        parts.append(f'<rect x="{x0}" y="{pad}" width="{pw}" height="{ph}" fill="none" '
                     'stroke="#888"/>')
        parts.append(f'<line x1="{x0}" x2="{x0 + pw}" y1="{Y(0):.1f}" y2="{Y(0):.1f}" '
                     'stroke="#ccc"/>')
        parts.append(f'<text x="{x0 + pw / 2}" y="{pad - 10}" text-anchor="middle">{title}</text>')
        parts.append(f'<text x="{x0 + pw / 2}" y="{H - 12}" text-anchor="middle">{xlabel} '
                     f'[{xlo:.3g}, {xhi:.3g}]</text>')
        parts.append(f'<text x="{x0 - 8}" y="{pad + ph / 2}" text-anchor="middle" '
                     f'transform="rotate(-90 {x0 - 8} {pad + ph / 2})">{ylabel} '
                     f'[{ylo:.3g}, {yhi:.3g}]</text>')
        for k, (xs, ys) in enumerate(zip(xs_list, ys_list)):
            pts = " ".join(f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(xs, ys))
            dash = f' stroke-dasharray="{dashes[k]}"' if dashes and dashes[k] else ""
            parts.append(f'<polyline points="{pts}" fill="none" stroke="{colors[k]}"{dash}/>')

    P = [s.pressure_kpa for s in steps]
    panel(pad, [P, P], [[s.phi_deg for s in steps], [s.input_volume_ml for s in steps]],
          ["#c03", "#06c"], "pressure, kPa", "phi deg (red), V_in mL (blue)",
          "rim slope and input volume")
    xs, ys, cols, dashes = [], [], [], []
    n = max(len(steps) - 1, 1)
    for i, s in enumerate(steps):
        shade = int(200 * (1 - i / n))
        col = f"rgb({shade},{shade},{shade})"
        for (r, e), dash in ((s.strain_top, ""), (s.strain_bottom, "4,3")):
            xs.append(r)
            ys.append(e)
            cols.append(col)
            dashes.append(dash)
    panel(2 * pad + pw, xs, ys, cols, "r/R", "eps_rr", "surface strain: top (solid), "
          "bottom (dashed), darker = higher load", dashes)
    if note:
        parts.append(f'<text x="{pad}" y="{H - 30}" fill="#a00">{note}</text>')
    parts.append("</svg>")
    return ("\n".join(parts) + "\n").encode()
