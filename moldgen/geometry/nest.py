"""Bottom mould: the strain-limiting layer's cup and, above its fill level, the bonding nest.

The bottom layer is cast to its **fill level** ``floor + h_f - BOND_FILM_MM``: it is poured
thinner by the bond film, which cures into it, so that layer + film = h_f and the prediction
holds for the as-built stack. Its cup has radius ``R + bond_margin`` at the fill level (drafted,
narrower below).

Above the fill level the wall steps out into the **nest**: the top layer's outline (disk + port
tab), grown by NEST_CLEARANCE_MM and drafted like the top mould, NEST_DEPTH_MM deep. The cured
top layer is lifted out of its mould and lowered into the nest as it lay there -- channel side
(the face cast on the top mould's floor) down -- onto the fresh film; its bonded face then rests at ``floor + h_f`` (the tab on a ledge at that
height) and the nest keeps it concentric with the bottom layer within the clearance. The step
between the cup and the nest is the visible fill line. An annulus core continues through the
nest, NEST_CLEARANCE_MM inside the top layer's hole and drafted like it.

**The sheet** (a design with a reinforcing sheet, :mod:`moldgen.spec.construction`): once the
strain-limiting layer has cured, the sheet -- cut from the 1:1 outline file
(:mod:`moldgen.fabrication.outline`) to the nest's radius at the fill level less SHEET_CLEARANCE_MM (and,
on an annulus, round the core at the fill level plus SHEET_CLEARANCE_MM) -- is dropped into the
nest onto the cured layer: the nest wall (and the core) locate it, concentric within
SHEET_CLEARANCE_MM, and the bond film poured over it to the seat wets it through and bonds the
channelled layer. A **fill gauge** opposite the port shows both pours: a two-step notch in the
nest wall whose inner step's floor is the strain-limiting layer's fill level and whose outer
step's floor is the seat, the level the bond film is poured to. Without a sheet
(``--strain-limiter none``) the mould is the one without gauge.
"""

from __future__ import annotations

import math
import numpy as np

from moldgen import constants as C
from moldgen.geometry import kernel as K
from moldgen.geometry import volumes
from moldgen.geometry.layout import ChannelLayout
from moldgen.geometry.volumes import sheet_plan
from moldgen.geometry.mould_common import (MouldPart, drafted_cavity, largest_body, notch_angles,
                                     outline, pry_notches)

#: The fill gauge: a notch in the nest wall, FILL_GAUGE_WIDTH_MM wide, in two steps each
#: FILL_GAUGE_STEP_MM deep (a nozzle line and a half: a ledge plain to see from above), at most
#: leaving one nozzle line of wall behind it on the thinnest --mould-wall.
FILL_GAUGE_WIDTH_MM = 4.0
FILL_GAUGE_STEP_MM = 0.6


def has_sheet(spec) -> bool:
    return getattr(spec, "strain_limiter", "none") != "none"


def bottom_levels(spec) -> dict[str, float]:
    F = spec.mould_floor
    fill = F + volumes.bottom_pour_mm(spec)
    return {"floor": F, "fill": fill, "seat": F + spec.h_f, "brim": fill + C.NEST_DEPTH_MM}


def bottom_wall(spec) -> float:
    """How far the mould's outer face lies outside the top layer's floor outline."""
    lv = bottom_levels(spec)
    td = math.tan(math.radians(spec.draft))
    return spec.mould_wall + C.NEST_CLEARANCE_MM + (lv["brim"] - lv["seat"]) * td


def core_radius(spec) -> float:
    """The bottom mould's core at the seat: the top layer's hole less the nest clearance."""
    return spec.R_in - C.NEST_CLEARANCE_MM


def fill_gauge_angle(mouth_deg: float) -> float:
    """The gauge lies opposite the port's mouth (between the pry notches, clear of the tab)."""
    return mouth_deg + 180.0


def fill_gauge_step(spec) -> float:
    """Depth of each of the gauge's two steps: FILL_GAUGE_STEP_MM, less where the thinnest
    wall would keep under one nozzle line behind the notch."""
    return max(0.5 * C.NOZZLE_MM, min(FILL_GAUGE_STEP_MM,
                                      0.5 * (spec.mould_wall - C.NOZZLE_MM)))


def fill_gauge(spec, angle_deg: float, part: str) -> list:
    """The gauge's two cutters (inner step from the fill level, outer step from the seat),
    drafted like the nest wall, each reaching into the nest by CSG_OVERLAP_MM."""
    lv = bottom_levels(spec)
    td = math.tan(math.radians(spec.draft))
    s = fill_gauge_step(spec)
    r_wall = spec.R + C.NEST_CLEARANCE_MM - (lv["seat"] - lv["fill"]) * td  # at the fill level
    h = FILL_GAUGE_WIDTH_MM / 2.0
    c, sn = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    rot = np.array([[c, sn], [-sn, c]])
    top = lv["brim"] + C.CSG_OVERLAP_MM
    out = []
    for z0, depth, step in ((lv["fill"], s, "fill gauge: pour level"),
                            (lv["seat"], 2.0 * s, "fill gauge: film level")):
        r_in = r_wall - C.CSG_OVERLAP_MM
        r0 = r_wall + (z0 - lv["fill"]) * td + depth
        grow = (top - z0) * td
        lo = np.array([[r_in, -h], [r0, -h], [r0, h], [r_in, h]]) @ rot
        hi = np.array([[r_in, -h], [r0 + grow, -h], [r0 + grow, h], [r_in, h]]) @ rot
        pts = np.vstack([np.column_stack([lo, np.full(4, z0)]),
                         np.column_stack([hi, np.full(4, top)])])
        out.append(K.hull(pts, part, step))
    return out


def bottom_mould(spec, lay: ChannelLayout, with_cast: bool = True) -> MouldPart:
    """The bottom mould with its nest, and (``with_cast``) its cast measured by CSG."""
    part = "bottom_mould"
    p = lay.port
    td = p.tan_draft
    tol = spec.tolerance
    ov = C.CSG_OVERLAP_MM
    lv = bottom_levels(spec)
    F, fill, seat, brim = lv["floor"], lv["fill"], lv["seat"], lv["brim"]
    c = C.NEST_CLEARANCE_MM
    Rb = spec.R + spec.bond_margin
    outer = K.prism(outline(spec, p, bottom_wall(spec)), 0.0, brim, part,
                    "outer body")
    cup = K.frustum(Rb - (fill - F) * td, Rb + ov * td, F, fill + ov, tol, part, "layer cup")
    nest = drafted_cavity(spec, p, c - (seat - fill) * td, fill, brim + ov, part, tab_z0=seat)
    mouth = p.mouth_angle_deg()
    notches = pry_notches(spec, notch_angles(mouth), spec.R + c,
                          spec.R + bottom_wall(spec) + 1.0, seat + 1.0, brim + ov, part)
    plan = sheet_plan(spec)
    gauge = fill_gauge(spec, fill_gauge_angle(mouth), part) if plan is not None else []
    mould = K.difference(outer, [cup, nest, *notches, *gauge], part, "outer - cup - nest")
    rc = core_radius(spec)
    if spec.is_annulus:
        core = K.frustum(rc + (seat - F + ov) * td, rc - (brim - seat) * td, F - ov, brim, tol,
                         part, "annulus core")
        mould = K.union([mould, core], part, "cup + core")
    mould = K.snap(mould, part)
    h = fill - F
    r0, r1 = Rb - h * td, Rb
    info = {
        "center_xy_mm": [0.0, 0.0],
        "floor_z_mm": F,
        "fill_z_mm": fill,
        "brim_z_mm": brim,
        "radius_mm": Rb,
        "core_radius_mm": rc if spec.is_annulus else 0.0,
        "depth_mm": h,
        "nest_radius_mm": spec.R + c,
        "nest_depth_mm": brim - fill,
        "nest_clearance_mm": c,
        "seat_z_mm": seat,
        "bond_film_mm": C.BOND_FILM_MM,
        "fill_step_mm": c - spec.bond_margin,
        "draft_deg": spec.draft,
        "pry_notch_angles_deg": [round(a % 360.0, 3) for a in notch_angles(mouth)],
    }
    if plan is not None:
        info["sheet"] = plan.to_dict()
        info["fill_gauge"] = {"angle_deg": round(fill_gauge_angle(mouth) % 360.0, 3),
                              "width_mm": FILL_GAUGE_WIDTH_MM,
                              "step_mm": fill_gauge_step(spec),
                              "levels_z_mm": {"strain-limiting layer": fill, "bond film": seat}}
    cast = math.nan
    if with_cast:  # reaching into floor and wall, as in moulds.top_mould
        g = C.CSG_OVERLAP_MM
        fill_solid = K.frustum(r0 + g - g * td, r1 + g, F - g, fill, tol, part, "fill")
        cast = largest_body(K.difference(fill_solid, [mould], part, "cast = fill - mould"))
    return MouldPart(mould, info, cast, volumes.bottom_cast(spec))
