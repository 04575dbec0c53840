"""The reinforcing sheet's cutting outline at 1:1, as SVG and as DXF (pure: returns bytes).

The sheet (:mod:`moldgen.spec.construction`) is cut to the size the bottom mould's nest locates
(:func:`moldgen.geometry.nest.sheet_plan`): a disk, or for an annulus (gripper) design a ring
with its cut-out. Both files draw the cut lines as true circles (no polygon), centred on the
origin, in millimetres (a petal sheet adds its gores: closed polygons on the cut layer), with
a **check dimension**: a SCALE_BAR_MM bar with end ticks and the
cut diameters as text, so that a maker can measure the print with a ruler before cutting (a
printer set to "fit to page" shrinks it). A centre cross helps cut a ring concentric.

* SVG: ``width``/``height`` in ``mm`` and a ``viewBox`` in mm (1 user unit = 1 mm); print at
  100 % ("actual size").
* DXF: AutoCAD R12 ASCII (AC1009), the most widely read DXF, with ``$INSUNITS = 4`` (mm) and
  ``$MEASUREMENT = 1`` (metric) in its header; CIRCLE entities on layer CUT, the scale bar
  (LINE) and the texts (TEXT) on layer CHECK, for laser and vinyl cutters.

Nothing is written here: the build adds the bytes to its files (moldgen.files.export stages them).
"""

from __future__ import annotations

from moldgen.geometry.volumes import SheetPlan

#: Length of the check dimension, mm (fits an A4/Letter page beside the smallest sheet).
SCALE_BAR_MM = 50.0
#: Margin round the drawing and text height, mm.
MARGIN_MM = 6.0
TEXT_MM = 2.5
STROKE_MM = 0.2


def file_names(design: str) -> dict[str, str]:
    """The outline files of a design: {"svg": name, "dxf": name}."""
    return {"svg": f"{design}-sheet_outline.svg", "dxf": f"{design}-sheet_outline.dxf"}


#: Points per gore edge (a polyline: the gore's edges are curved).
GORE_POINTS = 24


def gores(plan: SheetPlan) -> list[list[tuple[float, float]]]:
    """A petal sheet's gores as closed polygons (x, y), y upward: for petal boundary k at angle
    2 pi k / N, from the root point out along both edges, half the gore width w(r) each side
    of the boundary (moldgen.geometry.volumes.petal_gore_width), to the rim and back."""
    import math

    if not plan.petals:
        return []
    out = []
    r0, R = plan.petal_root_mm, plan.radius_mm
    rs = [r0 + (R - r0) * i / (GORE_POINTS - 1) for i in range(GORE_POINTS)]
    for k in range(plan.petals):
        th = 2.0 * math.pi * k / plan.petals
        left, right = [], []
        for r in rs:
            half = 0.5 * plan.gore_width_mm(r) / r
            left.append((r * math.cos(th + half), r * math.sin(th + half)))
            right.append((r * math.cos(th - half), r * math.sin(th - half)))
        out.append(left + right[::-1][:-1])
    return out


def _labels(plan: SheetPlan) -> list[str]:
    out = ["cut on the lines", f"sheet: {plan.material}, {plan.thickness_mm:g} mm",
           f"outer diameter {2 * plan.radius_mm:.2f} mm"]
    if plan.hole_radius_mm > 0:
        out.append(f"hole diameter {2 * plan.hole_radius_mm:.2f} mm (cut out)")
    if plan.petals:
        out.append(f"{plan.petals} petals: cut out the {plan.petals} gores (slits opened to "
                   f"{plan.gore_rim_mm:.2f} mm at the rim) in to r = {plan.petal_root_mm:.2f} mm")
    out.append(f"check: the bar is {SCALE_BAR_MM:g} mm; print at 100 % (actual size)")
    return out


def _frame(plan: SheetPlan) -> tuple[float, float, float, float, float]:
    """(x0, y0, width, height, y of the bar) of the drawing, y upward (DXF's frame)."""
    r = plan.radius_mm
    half_w = max(r, 35.0) + MARGIN_MM  # room for the texts beside a small sheet
    n = len(_labels(plan))
    bar_y = -r - MARGIN_MM - 2.0
    bottom = bar_y - 3.0 - (n + 0.5) * 1.5 * TEXT_MM
    top = r + MARGIN_MM
    return -half_w, bottom, 2.0 * half_w, top - bottom, bar_y


def _bar(bar_y: float) -> list[tuple[float, float, float, float]]:
    """The scale bar and its end ticks as line segments (x0, y0, x1, y1), y upward."""
    h = SCALE_BAR_MM / 2.0
    return [(-h, bar_y, h, bar_y), (-h, bar_y - 1.5, -h, bar_y + 1.5),
            (h, bar_y - 1.5, h, bar_y + 1.5)]


def _cross(plan: SheetPlan) -> list[tuple[float, float, float, float]]:
    a = min(3.0, 0.5 * plan.hole_radius_mm) if plan.hole_radius_mm else 3.0
    return [(-a, 0.0, a, 0.0), (0.0, -a, 0.0, a)]


def _circles(plan: SheetPlan) -> list[float]:
    return [plan.radius_mm] + ([plan.hole_radius_mm] if plan.hole_radius_mm > 0 else [])


def svg_bytes(plan: SheetPlan, title: str) -> bytes:
    """The outline as SVG, 1 user unit = 1 mm."""
    from xml.sax.saxutils import escape

    x0, y0, w, hgt, bar_y = _frame(plan)
    # SVG's y points down: a point (x, y) of the DXF frame is drawn at (x, -y)
    vb_y = -(y0 + hgt)
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<svg xmlns="http://www.w3.org/2000/svg" width="{w:.3f}mm" height="{hgt:.3f}mm" '
           f'viewBox="{x0:.3f} {vb_y:.3f} {w:.3f} {hgt:.3f}">',
           f"  <title>{escape(title)}: reinforcing sheet, cutting outline 1:1 (mm)</title>"]
    for r in _circles(plan):
        out.append(f'  <circle class="cut" cx="0" cy="0" r="{r:.4f}" fill="none" '
                   f'stroke="black" stroke-width="{STROKE_MM:g}"/>')
    for g in gores(plan):
        pts = " ".join(f"{x:.4f},{-y:.4f}" for x, y in g)
        out.append(f'  <polygon class="cut gore" points="{pts}" fill="none" stroke="black" '
                   f'stroke-width="{STROKE_MM:g}"/>')
    for (a, b, c, d) in _cross(plan):
        out.append(f'  <line class="centre" x1="{a:.4f}" y1="{-b:.4f}" x2="{c:.4f}" '
                   f'y2="{-d:.4f}" stroke="grey" stroke-width="{STROKE_MM:g}"/>')
    for k, (a, b, c, d) in enumerate(_bar(bar_y)):
        cls = ' class="scale-bar"' if k == 0 else ""
        out.append(f'  <line{cls} x1="{a:.4f}" y1="{-b:.4f}" x2="{c:.4f}" y2="{-d:.4f}" '
                   f'stroke="black" stroke-width="{STROKE_MM:g}"/>')
    for k, text in enumerate(_labels(plan)):
        y = bar_y - 3.0 - (k + 1) * 1.5 * TEXT_MM
        out.append(f'  <text x="0" y="{-y:.3f}" font-family="sans-serif" '
                   f'font-size="{TEXT_MM:g}" text-anchor="middle">{escape(text)}</text>')
    out += ["</svg>", ""]
    return "\n".join(out).encode()


def _dxf_pairs(pairs) -> str:
    return "".join(f"{code}\n{value}\n" for code, value in pairs)


def dxf_bytes(plan: SheetPlan, title: str) -> bytes:
    """The outline as DXF R12 ASCII in mm ($INSUNITS = 4)."""
    x0, y0, w, hgt, bar_y = _frame(plan)
    head = [(0, "SECTION"), (2, "HEADER"),
            (9, "$ACADVER"), (1, "AC1009"),
            (9, "$INSUNITS"), (70, 4),
            (9, "$MEASUREMENT"), (70, 1),
            (9, "$EXTMIN"), (10, f"{x0:.4f}"), (20, f"{y0:.4f}"), (30, "0.0"),
            (9, "$EXTMAX"), (10, f"{x0 + w:.4f}"), (20, f"{y0 + hgt:.4f}"), (30, "0.0"),
            (0, "ENDSEC"), (0, "SECTION"), (2, "ENTITIES")]
    ents = []
    for r in _circles(plan):
        ents += [(0, "CIRCLE"), (8, "CUT"), (10, "0.0"), (20, "0.0"), (30, "0.0"),
                 (40, f"{r:.6f}")]
    for g in gores(plan):
        for (a, b), (c, d) in zip(g, g[1:] + g[:1]):
            ents += [(0, "LINE"), (8, "CUT"), (10, f"{a:.6f}"), (20, f"{b:.6f}"), (30, "0.0"),
                     (11, f"{c:.6f}"), (21, f"{d:.6f}"), (31, "0.0")]
    for (a, b, c, d) in _cross(plan) + _bar(bar_y):
        ents += [(0, "LINE"), (8, "CHECK"), (10, f"{a:.6f}"), (20, f"{b:.6f}"), (30, "0.0"),
                 (11, f"{c:.6f}"), (21, f"{d:.6f}"), (31, "0.0")]
    labels = [title] + _labels(plan)
    for k, text in enumerate(labels):
        y = bar_y - 3.0 - k * 1.5 * TEXT_MM
        text = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text)  # R12 is ASCII
        ents += [(0, "TEXT"), (8, "CHECK"), (10, f"{-SCALE_BAR_MM / 2:.4f}"),
                 (20, f"{y:.4f}"), (30, "0.0"), (40, f"{TEXT_MM * 0.7:g}"), (1, text)]
    tail = [(0, "ENDSEC"), (0, "EOF")]
    return _dxf_pairs(head + ents + tail).encode("ascii")


def outline_files(plan: SheetPlan, design: str) -> dict[str, bytes]:
    """{file name: bytes} of the SVG and the DXF outline of ``plan``."""
    names = file_names(design)
    title = f"{design}"
    return {names["svg"]: svg_bytes(plan, title), names["dxf"]: dxf_bytes(plan, title)}
