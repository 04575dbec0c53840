"""The photo kit: a 1:1 marker sheet (SVG and PDF), a printable stand (STL) and the "measure"
instructions for the casting sheet.

* **Sheet.** An ArUco 4x4_50 marker (id :data:`MARKER_ID`) of the stated side with a white
  margin of 1.5 cells, inside a dashed cutting line: the card, cut out, stands in the stand's
  slot with the marker's centre at the actuator's mid-height; a 50 mm check bar (ticks every
  10 mm) to verify the print scale; the short instructions. The marker's cells come from
  OpenCV's dictionary (cv2.aruco), so writing the sheet needs the ``[measure]`` extra too.
* **Stand.** A base plate; two tab clamps (a fork whose slot takes the actuator's tab, open
  at both ends so the port tube passes out behind) at +-45 deg behind the axis -- the tab hides
  behind the rim in the silhouette, and the second clamp turns the actuator a quarter turn for
  ``--views 2``; a card slot whose front wall lies in the plane of the actuator's axis that
  faces the camera, beside the actuator, so the marker's printed face is in the axis plane.
  Built with manifold3d (moldgen.geometry.kernel), no supports needed (every overhang is a
  bridge of the slot's width).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

#: The kit's marker id and default side.
MARKER_ID = 0
DEFAULT_MARKER_MM = 30.0
#: The card's slot: card thickness allowed (mm, a 300 g/m2 card is ~0.4 mm; 2 mm allows
#: foamboard-backed prints) and its clearance.
CARD_SLOT_MM = 2.0
CLEARANCE_MM = 0.3
BASE_MM = 4.0
WALL_MM = 3.0
#: Gap between the actuator's rim (at its largest deformed reach, ~1.1 R) and the card's edge.
CARD_GAP_MM = 12.0
A4 = (210.0, 297.0)


def measure_section_markdown() -> str:
    """The casting sheet's "Measure" section (Markdown): moldgen.fabrication.casting holds the text, so a
    build imports nothing of moldgen.measure."""
    from moldgen.fabrication.casting import measure_section_markdown as text

    return text()


# --- the sheet --------------------------------------------------------------------------------
def marker_bits(marker_id: int = MARKER_ID) -> np.ndarray:
    """6 x 6 cells (True = black), row 0 at the top, the border included."""
    from moldgen.measure.image import cv2

    cv = cv2()
    d = cv.aruco.getPredefinedDictionary(cv.aruco.DICT_4X4_50)
    img = cv.aruco.generateImageMarker(d, int(marker_id), 6, borderBits=1)
    return img < 128


def _layout(marker_mm: float, centre_height_mm: float) -> dict:
    """Sheet geometry, mm from the page's top-left corner."""
    cell = marker_mm / 6
    margin = 1.5 * cell
    card_w = marker_mm + 2 * margin + 20.0
    card_h = max(centre_height_mm + marker_mm / 2 + margin + 5.0, marker_mm + 2 * margin + 10)
    x0, y0 = 20.0, 60.0                     # card's top-left
    mx = x0 + (card_w - marker_mm) / 2      # marker's top-left
    my = y0 + card_h - centre_height_mm - marker_mm / 2
    return {"cell": cell, "card": (x0, y0, card_w, card_h), "marker": (mx, my),
            "bar": (x0, y0 + card_h + 25.0)}


INSTRUCTIONS = [
    "Print at 100 % (no scaling). Check: the bar below is 50 mm.",
    "Measure the marker's side on the print; give it as --marker-mm.",
    "Cut the card along the dashed line; stand it in the stand's slot,",
    "printed face against the slot's front wall (the actuator's axis plane).",
    "Camera >= 40 cm away, zoomed; lens at the actuator's height; edge-on.",
    "One photo per pressure or volume; contrasting card behind the actuator.",
]


def sheet_svg(marker_mm: float = DEFAULT_MARKER_MM, centre_height_mm: float = 30.0,
              marker_id: int = MARKER_ID) -> str:
    L = _layout(marker_mm, centre_height_mm)
    bits = marker_bits(marker_id)
    W, H = A4
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W}mm" height="{H}mm" '
           f'viewBox="0 0 {W} {H}" font-family="Helvetica, Arial, sans-serif">',
           f'<rect x="0" y="0" width="{W}" height="{H}" fill="white"/>']
    for i, line in enumerate([f"moldgen photo kit: ArUco 4x4_50 marker id {marker_id}, side "
                              f"{marker_mm:g} mm"] + INSTRUCTIONS):
        out.append(f'<text x="20" y="{18 + 6 * i}" font-size="{4.2 if i == 0 else 3.5}">'
                   f'{_esc(line)}</text>')
    x0, y0, cw, ch = L["card"]
    out.append(f'<rect x="{x0}" y="{y0}" width="{cw:.3f}" height="{ch:.3f}" fill="none" '
               'stroke="#888" stroke-width="0.3" stroke-dasharray="2,1.5"/>')
    mx, my = L["marker"]
    c = L["cell"]
    for i in range(6):
        for j in range(6):
            if bits[i, j]:
                out.append(f'<rect x="{mx + j * c:.4f}" y="{my + i * c:.4f}" width="{c:.4f}" '
                           f'height="{c:.4f}" fill="black" shape-rendering="crispEdges"/>')
    out.append(f'<text x="{x0 + 2}" y="{y0 + ch - 2}" font-size="3">marker {marker_mm:g} mm, '
               f'centre {centre_height_mm:g} mm above this edge</text>')
    bx, by = L["bar"]
    out.append(f'<rect x="{bx}" y="{by}" width="50" height="3" fill="black"/>')
    for k in range(6):
        out.append(f'<line x1="{bx + 10 * k}" y1="{by - 2}" x2="{bx + 10 * k}" y2="{by + 5}" '
                   'stroke="black" stroke-width="0.25"/>')
    out.append(f'<text x="{bx + 55}" y="{by + 3}" font-size="3.5">50 mm check bar</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _esc(s: str) -> str:
    return s.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def sheet_pdf(marker_mm: float = DEFAULT_MARKER_MM, centre_height_mm: float = 30.0,
              marker_id: int = MARKER_ID) -> bytes:
    """The same sheet as a one-page A4 PDF (vector rectangles, Helvetica text)."""
    L = _layout(marker_mm, centre_height_mm)
    bits = marker_bits(marker_id)
    k = 72.0 / 25.4
    W, H = A4

    def P(x, y):                      # page mm (top-left origin) -> PDF points
        return x * k, (H - y) * k
    ops = ["1 1 1 rg 0 0 %.3f %.3f re f" % (W * k, H * k), "0 0 0 rg"]
    lines = [f"moldgen photo kit: ArUco 4x4_50 marker id {marker_id}, side {marker_mm:g} mm"]
    for i, line in enumerate(lines + INSTRUCTIONS):
        x, y = P(20, 18 + 6 * i)
        size = 12 if i == 0 else 10
        ops.append(f"BT /F1 {size} Tf {x:.3f} {y:.3f} Td ({_pdf_esc(line)}) Tj ET")
    mx, my = L["marker"]
    c = L["cell"]
    for i in range(6):
        for j in range(6):
            if bits[i, j]:
                x, y = P(mx + j * c, my + (i + 1) * c)
                ops.append(f"{x:.4f} {y:.4f} {c * k:.4f} {c * k:.4f} re f")
    x0, y0, cw, ch = L["card"]
    x, y = P(x0, y0 + ch)
    ops.append(f"0.5 0.5 0.5 RG 0.85 w [5.7 4.25] 0 d {x:.3f} {y:.3f} {cw * k:.3f} "
               f"{ch * k:.3f} re S [] 0 d")
    x, y = P(x0 + 2, y0 + ch - 2)
    ops.append(f"BT /F1 8 Tf {x:.3f} {y:.3f} Td (marker {marker_mm:g} mm, centre "
               f"{centre_height_mm:g} mm above this edge) Tj ET")
    bx, by = L["bar"]
    x, y = P(bx, by + 3)
    ops.append(f"0 0 0 rg {x:.4f} {y:.4f} {50 * k:.4f} {3 * k:.4f} re f")
    ops.append("0 0 0 RG 0.7 w")
    for t in range(6):
        xa, ya = P(bx + 10 * t, by - 2)
        xb, yb = P(bx + 10 * t, by + 5)
        ops.append(f"{xa:.4f} {ya:.4f} m {xb:.4f} {yb:.4f} l S")
    x, y = P(bx + 55, by + 3)
    ops.append(f"BT /F1 10 Tf {x:.3f} {y:.3f} Td (50 mm check bar) Tj ET")
    content = "\n".join(ops).encode("latin-1")
    objs = [b"<< /Type /Catalog /Pages 2 0 R >>",
            b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
            (f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {W * k:.3f} {H * k:.3f}] "
             "/Resources << /Font << /F1 5 0 R >> >> /Contents 4 0 R >>").encode(),
            b"<< /Length %d >>\nstream\n" % len(content) + content + b"\nendstream",
            b"<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>"]
    out = bytearray(b"%PDF-1.4\n")
    offs = []
    for i, o in enumerate(objs, 1):
        offs.append(len(out))
        out += b"%d 0 obj\n" % i + o + b"\nendobj\n"
    xref = len(out)
    out += b"xref\n0 %d\n0000000000 65535 f \n" % (len(objs) + 1)
    out += b"".join(b"%010d 00000 n \n" % o for o in offs)
    out += b"trailer\n<< /Size %d /Root 1 0 R >>\nstartxref\n%d\n%%%%EOF\n" % (len(objs) + 1,
                                                                             xref)
    return bytes(out)


def _pdf_esc(s: str) -> str:
    return s.replace("\\", "\\\\").replace("(", "\\(").replace(")", "\\)")


# --- the stand --------------------------------------------------------------------------------
def actuator_dims(spec=None) -> dict:
    """R, total thickness, tab width, tab thickness, tab reach beyond the rim (mm)."""
    from moldgen.spec.designspec import DesignSpec

    spec = spec or DesignSpec()
    d = {"R": float(spec.R), "thickness": float(spec.h_s + spec.h_f),
         "tab_width": 3.0 * spec.tube_od, "tab_thickness": float(spec.h_s), "tab_reach": 10.0}
    try:
        from moldgen.geometry.layout import layout_from_spec

        port = getattr(layout_from_spec(spec), "port", None)
        if port is not None:
            rect = port.tab_rect()
            d["tab_width"] = float(port.tab_width)
            d["tab_reach"] = max(2.0, float(np.max(np.linalg.norm(rect, axis=1))) - spec.R)
    except Exception:                       # a layout that does not validate: the defaults
        pass
    return d


def stand_geometry(spec=None, marker_mm: float = DEFAULT_MARKER_MM) -> dict:
    """The stand's key dimensions (mm): the actuator's axis at x = y = 0, the camera at -y."""
    a = actuator_dims(spec)
    R, T = a["R"], a["thickness"]
    z_bottom = BASE_MM + 0.6 * R + 10.0            # the actuator's bottom face (room to dome)
    card_x0 = 1.1 * R + T * 0.5 + CARD_GAP_MM       # the card's inner edge
    cell = marker_mm / 6
    card_w = marker_mm + 3 * cell + 20.0
    return {**a, "z_bottom": z_bottom, "z_mid": z_bottom + T / 2, "card_x0": card_x0,
            "card_w": card_w, "marker_centre_above_slot": z_bottom + T / 2 - BASE_MM,
            "clamp_angles_deg": (45.0, 135.0)}


def stand_mesh(spec=None, marker_mm: float = DEFAULT_MARKER_MM):
    """(vertices, faces) of the stand."""
    from moldgen.geometry import kernel as K

    g = stand_geometry(spec, marker_mm)
    part = "photo stand"
    R, tw, tt, reach = g["R"], g["tab_width"], g["tab_thickness"], g["tab_reach"]
    zb = g["z_bottom"]
    # the tab's bottom: the top layer's bottom face (h_f above the actuator's bottom)
    z_tab = zb + (g["thickness"] - tt)
    cl = CLEARANCE_MM
    # a fork clamping the tab from 1 mm beyond the rim to its end, along +x, then turned
    s0, s1 = R + 1.0, R + max(reach, 3.0)
    half = tw / 2 + cl + WALL_MM
    top = z_tab + tt + cl + WALL_MM
    solids = []
    for ang in g["clamp_angles_deg"]:
        body = K.prism(K.cross_section([_rect(s0, -half, s1 + 6.0, half)]), 0.0, top,
                       part, "clamp post")
        slot = K.prism(K.cross_section([_rect(s0 - 1.0, -(tw / 2 + cl), s1 + 7.0,
                                              tw / 2 + cl)]), z_tab - cl, z_tab + tt + cl,
                       part, "clamp slot")
        post = K.difference(body, [slot], part, "clamp fork")
        solids.append(post.rotate((0.0, 0.0, ang)))
    # the card holder: its slot's front wall at y = 0 (the axis plane facing the camera)
    x0, w = g["card_x0"] - 3.0, g["card_w"] + 6.0
    holder = K.prism(K.cross_section([_rect(x0, -WALL_MM, x0 + w, CARD_SLOT_MM + cl + WALL_MM)]),
                     0.0, BASE_MM + 15.0, part, "card holder")
    cslot = K.prism(K.cross_section([_rect(x0 + 3.0 - cl, 0.0, x0 + w - 3.0 + cl,
                                           CARD_SLOT_MM + cl)]), BASE_MM, BASE_MM + 16.0,
                    part, "card slot")
    solids.append(K.difference(holder, [cslot], part, "card holder slot"))
    # base: a plate under the clamps and the holder, the actuator's footprint left open
    ext = s1 + 6.0
    base = K.prism(K.cross_section([_rect(-ext, -WALL_MM - 2.0, x0 + w, ext)]), 0.0, BASE_MM,
                   part, "base")
    hole = K.cylinder(0.8 * R, -1.0, BASE_MM + 1.0, 0.05, part, "base window")
    solids.append(K.difference(base, [hole], part, "base window"))
    stand = K.union(solids, part, "stand")
    return K.to_arrays(stand)


def _rect(x0, y0, x1, y1) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)


def write_kit(folder: str | Path, spec=None, marker_mm: float | None = None) -> list[str]:
    """Write photo-sheet.svg, photo-sheet.pdf, photo-stand.stl and photo-kit.md; the names."""
    from moldgen.files import stl
    from moldgen.files.export import Staging
    from moldgen.measure import MeasureError

    mm = DEFAULT_MARKER_MM if marker_mm is None else float(marker_mm)
    if not (10.0 <= mm <= 80.0):
        raise MeasureError(f"--marker-mm {mm:g}: the kit's marker side must be 10-80 mm "
                           "(it fits the card and the A4 sheet)")
    g = stand_geometry(spec, mm)
    h = g["marker_centre_above_slot"]
    v, f = stand_mesh(spec, mm)
    files = {"photo-sheet.svg": sheet_svg(mm, h).encode(), "photo-sheet.pdf": sheet_pdf(mm, h),
             "photo-stand.stl": stl.to_bytes(v, f),
             "photo-kit.md": (f"# Photo kit ({'default design' if spec is None else spec.name})"
                              f"\n\nMarker: ArUco 4x4_50 id {MARKER_ID}, side {mm:g} mm; its "
                              f"centre {h:.1f} mm above the card's bottom edge.\nStand: R "
                              f"{g['R']:g} mm actuator, tab {g['tab_width']:.1f} x "
                              f"{g['tab_thickness']:.1f} mm in forks at 45 and 135 deg; card "
                              f"slot {CARD_SLOT_MM:g} mm, its front wall in the axis plane.\n\n"
                              + measure_section_markdown()).encode()}
    with Staging(folder) as st:
        for name, data in files.items():
            st.add(name, data)
        st.commit()
    return list(files)
