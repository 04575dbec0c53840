"""The test coupon's mould: a dumbbell after ASTM D412 die C (dimensions in
:mod:`moldgen.spec.coupon`), cast from the same batch as the actuator's layers so that
``moldgen calibrate coupon`` measures the user's own silicone.

An open tray printed flat side down, like the top mould: the dumbbell's outline (narrow section,
two tangent arcs each side, the tabs) is the cavity, cast to its **fill level** ``floor +
THICKNESS_MM``, where the cavity widens by FILL_STEP_MM (the ledge to pour to) and rises
HEADROOM_MM more. On its floor stand

* **gauge ticks**: at x = +-GAUGE_MM / 2, a rib RIB_WIDTH_MM wide and RIB_HEIGHT_MM tall running
  TICK_LENGTH_MM in from each edge of the narrow section (the middle of the section is left
  whole, so the ticks cost no cross-section there); they cast as grooves in the coupon's bottom
  face, which a caliper's tips or a ruler photo read;
* **hanging pins**: one drafted pin of HANG_HOLE_MM at the floor in the middle of each tab's
  straight part, up to the brim; they cast the holes a hook or a force gauge takes.

Nothing overhangs; the coupon peels out of the straight-walled cavity (3 mm of Ecoflex). The
silicone volume (:func:`cast_volume`) is the outline's area in closed form times the thickness,
less the pins and the ticks.
"""

from __future__ import annotations

import math

import numpy as np

from moldgen import constants as C
from moldgen.spec import coupon as D
from moldgen.geometry import kernel as K
from moldgen.geometry.mould_common import MouldPart, largest_body

#: The gauge ticks on the mould floor, mm: 1.5 nozzle lines wide (prints as a solid rib), 0.4 mm
#: tall (a groove a caliper tip finds; 13 % of the thickness, only at the edges), 1.5 mm long
#: from each edge of the 6 mm section.
RIB_WIDTH_MM = 0.6
RIB_HEIGHT_MM = 0.4
TICK_LENGTH_MM = 1.5
#: Chord sagitta of the outline's arcs, mm (fine enough that the polygon's area is the closed
#: form's within 0.01 %).
ARC_SAGITTA_MM = 0.005


def _arcs() -> dict[str, float]:
    """The transition's geometry (x along the coupon from its centre, y across it): the
    concave arc (radius RADIUS_NARROW_MM) from the narrow edge at x1 and the convex one
    (RADIUS_TAB_MM) onto the tab's edge at xt, tangent to each other at angle alpha."""
    r1, r2 = D.RADIUS_NARROW_MM, D.RADIUS_TAB_MM
    rise = (D.TAB_WIDTH_MM - D.WIDTH_MM) / 2.0
    alpha = math.acos(1.0 - rise / (r1 + r2))
    x1 = D.NARROW_LENGTH_MM / 2.0
    xt = x1 + (r1 + r2) * math.sin(alpha)
    return {"r1": r1, "r2": r2, "alpha": alpha, "x1": x1, "xt": xt,
            "xm": x1 + r1 * math.sin(alpha)}


def hole_x() -> float:
    """Centre of each hanging hole, |x|, mm: the middle of the tab's straight part."""
    return 0.5 * (_arcs()["xt"] + D.OVERALL_LENGTH_MM / 2.0)


def half_profile() -> np.ndarray:
    """Upper edge y(x) for x from 0 to the coupon's end, as points (polygon vertices)."""
    a = _arcs()
    r1, r2, al, x1, xt = a["r1"], a["r2"], a["alpha"], a["x1"], a["xt"]
    pts = [(0.0, D.WIDTH_MM / 2.0), (x1, D.WIDTH_MM / 2.0)]
    for r, sign in ((r1, 1.0), (r2, -1.0)):
        n = max(4, math.ceil(al / (2.0 * math.acos(1.0 - ARC_SAGITTA_MM / r))))
        t = np.linspace(0.0, al, n + 1)[1:]
        if sign > 0:  # concave arc, centre (x1, W/2 + r1)
            pts += [(x1 + r * math.sin(v), D.WIDTH_MM / 2.0 + r - r * math.cos(v)) for v in t]
        else:  # convex arc, centre (xt, A/2 - r2), from alpha down to 0
            pts += [(xt - r * math.sin(al - v), D.TAB_WIDTH_MM / 2.0 - r + r * math.cos(al - v))
                    for v in t]
    pts.append((D.OVERALL_LENGTH_MM / 2.0, D.TAB_WIDTH_MM / 2.0))
    return np.array(pts)


def outline_polygon() -> np.ndarray:
    """The dumbbell's outline, counter-clockwise, centred on the origin, long axis along x."""
    q = half_profile()  # x >= 0, y >= 0, from the centre out
    upper = np.vstack([(q * [-1.0, 1.0])[::-1], q[1:]])   # y > 0, x ascending
    # counter-clockwise: the lower edge left to right, then the upper edge right to left
    poly = np.vstack([upper * [1.0, -1.0], upper[::-1]])
    return poly


def area_mm2() -> float:
    """The outline's area in closed form: four quarter-profiles, each the narrow section, the
    concave arc's segment, the convex arc's and the tab."""
    a = _arcs()
    r1, r2, al, x1, xt = a["r1"], a["r2"], a["alpha"], a["x1"], a["xt"]

    def under_circle(u: float, r: float) -> float:  # int_0^u sqrt(r^2 - s^2) ds
        return 0.5 * (u * math.sqrt(r * r - u * u) + r * r * math.asin(u / r))

    a1, a2 = r1 * math.sin(al), r2 * math.sin(al)
    concave = (D.WIDTH_MM / 2.0 + r1) * a1 - under_circle(a1, r1)
    convex = (D.TAB_WIDTH_MM / 2.0 - r2) * a2 + under_circle(a2, r2)
    quarter = (x1 * D.WIDTH_MM / 2.0 + concave + convex
               + (D.OVERALL_LENGTH_MM / 2.0 - xt) * D.TAB_WIDTH_MM / 2.0)
    return 4.0 * quarter


def levels(spec) -> dict[str, float]:
    F = spec.mould_floor
    return {"floor": F, "fill": F + D.THICKNESS_MM, "brim": F + D.THICKNESS_MM + C.HEADROOM_MM}


def outer_wall(spec) -> float:
    """How far the tray's outer face lies outside the coupon's outline (the headroom's step
    included, so that the wall there is still --mould-wall)."""
    return spec.mould_wall + C.FILL_STEP_MM


def extent(spec) -> tuple[float, float, float]:
    w = outer_wall(spec)
    return (D.OVERALL_LENGTH_MM + 2 * w, D.TAB_WIDTH_MM + 2 * w, levels(spec)["brim"])


def _pin_radii(spec) -> tuple[float, float]:
    """The hanging pin's radius at the floor and at the fill level (drafted, narrower up)."""
    r0 = D.HANG_HOLE_MM / 2.0
    return r0, r0 - D.THICKNESS_MM * math.tan(math.radians(spec.draft))


def _ticks() -> list[tuple[float, float, float, float]]:
    """(x0, x1, y0, y1) of the gauge ticks at the floor, each reaching CSG_OVERLAP_MM into the
    side wall."""
    h, ov = RIB_WIDTH_MM / 2.0, C.CSG_OVERLAP_MM
    out = []
    for x in (-D.GAUGE_MM / 2.0, D.GAUGE_MM / 2.0):
        for sign in (-1.0, 1.0):
            y_in, y_out = D.WIDTH_MM / 2.0 - TICK_LENGTH_MM, D.WIDTH_MM / 2.0 + ov
            y0, y1 = sorted((sign * y_in, sign * y_out))
            out.append((x - h, x + h, y0, y1))
    return out


def cast_volume(spec) -> float:
    """Silicone of the coupon, mm^3: area x thickness, less the two drafted pins and the ticks'
    part inside the outline."""
    r0, r1 = _pin_radii(spec)
    pins = 2.0 * math.pi * D.THICKNESS_MM * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    ticks = 4.0 * RIB_WIDTH_MM * TICK_LENGTH_MM * RIB_HEIGHT_MM
    return area_mm2() * D.THICKNESS_MM - pins - ticks


def dimensions() -> dict[str, float]:
    return {"overall_length_mm": D.OVERALL_LENGTH_MM, "tab_width_mm": D.TAB_WIDTH_MM,
            "width_mm": D.WIDTH_MM, "narrow_length_mm": D.NARROW_LENGTH_MM,
            "radius_narrow_mm": D.RADIUS_NARROW_MM, "radius_tab_mm": D.RADIUS_TAB_MM,
            "gauge_mm": D.GAUGE_MM, "thickness_mm": D.THICKNESS_MM,
            "hang_hole_mm": D.HANG_HOLE_MM, "hang_hole_x_mm": hole_x(),
            "area_mm2": area_mm2(), "cross_section_mm2": D.WIDTH_MM * D.THICKNESS_MM}


def coupon_mould(spec, with_cast: bool = True) -> MouldPart:
    """The coupon's tray mould and (``with_cast``) its cast measured by CSG."""
    part = "coupon_mould"
    tol = spec.tolerance
    ov = C.CSG_OVERLAP_MM
    lv = levels(spec)
    F, fill, brim = lv["floor"], lv["fill"], lv["brim"]
    shape = K.cross_section([outline_polygon()])
    L, A = extent(spec)[:2]
    box = np.array([[-L / 2, -A / 2], [L / 2, -A / 2], [L / 2, A / 2], [-L / 2, A / 2]])
    outer = K.prism(K.cross_section([box]), 0.0, brim, part, "outer body")
    lower = K.prism(shape, F, fill + ov, part, "coupon cavity")
    upper = K.prism(shape.offset(C.FILL_STEP_MM, K.m3d.JoinType.Round, 2.0, 64), fill, brim + ov,
                    part, "fill step and headroom")
    tray = K.difference(outer, [lower, upper], part, "tray = outer - cavity")
    td = math.tan(math.radians(spec.draft))
    r0 = D.HANG_HOLE_MM / 2.0
    pins = [K.frustum(r0 + ov * td, r0 - (brim - F) * td, F - ov, brim, tol, part,
                      "hanging pin").translate((sx * hole_x(), 0.0, 0.0)) for sx in (-1.0, 1.0)]
    ticks = [K.prism(K.cross_section([np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]),
                     F - ov, F + RIB_HEIGHT_MM, part, "gauge tick")
             for x0, x1, y0, y1 in _ticks()]
    mould = K.snap(K.union([tray, *pins, *ticks], part, "tray + pins + ticks"), part)
    info = {
        "center_xy_mm": [0.0, 0.0],
        "floor_z_mm": F,
        "fill_z_mm": fill,
        "brim_z_mm": brim,
        "depth_mm": D.THICKNESS_MM,
        "headroom_mm": brim - fill,
        "fill_step_mm": C.FILL_STEP_MM,
        "gauge_marks_x_mm": [-D.GAUGE_MM / 2.0, D.GAUGE_MM / 2.0],
        "gauge_groove_mm": {"width": RIB_WIDTH_MM, "depth": RIB_HEIGHT_MM,
                            "length": TICK_LENGTH_MM},
        "hang_holes_xy_mm": [[-hole_x(), 0.0], [hole_x(), 0.0]],
        "standard": "ASTM D412 die C (moulded, D412 11.1.4)",
        **{k: v for k, v in dimensions().items() if k not in ("hang_hole_x_mm",)},
    }
    cast = math.nan
    if with_cast:  # the fill reaches into floor and wall, as in moulds.top_mould
        fill_solid = K.prism(shape.offset(ov, K.m3d.JoinType.Round, 2.0, 64), F - ov, fill,
                             part, "fill")
        cast = largest_body(K.difference(fill_solid, [mould], part, "cast = fill - mould"))
    return MouldPart(mould, info, cast, cast_volume(spec))
