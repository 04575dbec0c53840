"""Top and bottom moulds (open cups printed flat side down), the channel rib, annulus cores.

* **Top mould**: a cup of depth h_s (floor ``mould_floor``, wall ``mould_wall``). The channel's
  negative -- the swept rib of :mod:`moldgen.geometry.layout` -- rises from the floor, and its
  port end runs half way into the wall, so the cast has a square opening at the rim (the tube
  port). The cast is flipped after curing: the face on the mould floor is the bonded face, the
  roof over the channel is ``h_s - h(r)``.
* **Bottom mould**: a plain cup of depth h_f and radius ``R + bond_margin``.
* **Annulus**: a core cylinder of R_in in each mould, from inside the floor up to the brim, so
  the hole goes through both layers.

Every solid that touches another in a union starts inside it (``CSG_OVERLAP_MM``) and every
cutter overshoots the face it opens, so no boolean works on coplanar faces. Ribs rise straight
(or drafted, narrowing upward) from the floor: nothing overhangs, no supports.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from moldgen import constants as C
from moldgen.geometry import kernel as K
from moldgen.geometry.layout import ChannelLayout, rib_sections, sweep_mesh
from moldgen.geometry.tessellation import circle_polygon, polygon_area


@dataclass
class MouldPart:
    """A built mould and what the report says about its cavity."""

    solid: K.Manifold
    cavity: dict
    envelope_volume_mm3: float  # filled outer cylinder; cast = envelope - mould
    analytic_cast_mm3: float
    extras: dict = field(default_factory=dict)


def rib(lay: ChannelLayout, part: str = "top_mould") -> K.Manifold:
    """The channel's negative (spiral + bend + port), z = 0 on the cavity floor."""
    verts, faces = sweep_mesh(rib_sections(lay, embed=C.CSG_OVERLAP_MM))
    swept = K.from_arrays(verts, faces, part, "rib sweep")
    # the port end follows the rim: clip at r = R + wall_reach (see ChannelLayout.port_line)
    z0, z1 = -2 * C.CSG_OVERLAP_MM, float(verts[:, 2].max()) + C.CSG_OVERLAP_MM
    reach = K.cylinder(lay.R + lay.wall_reach, z0, z1, lay.tol, part, "port reach cylinder")
    return K.intersection(swept, reach, part, "rib ^ port reach")


def _cup(radius: float, depth: float, spec, part: str, core_radius: float
         ) -> tuple[K.Manifold, float, dict]:
    tol = spec.tolerance
    F, W = spec.mould_floor, spec.mould_wall
    brim = F + depth
    outer_poly = circle_polygon(radius + W, tol)
    outer = K.prism(K.cross_section([outer_poly]), 0.0, brim, part, "outer cylinder")
    cavity = K.cylinder(radius, F, brim + C.CSG_OVERLAP_MM, tol, part, "cavity cylinder")
    cup = K.difference(outer, [cavity], part, "cup = outer - cavity")
    info = {
        "center_xy_mm": [0.0, 0.0],
        "floor_z_mm": F,
        "brim_z_mm": brim,
        "radius_mm": radius,
        "core_radius_mm": core_radius,
        "depth_mm": depth,
    }
    return cup, polygon_area(outer_poly) * brim, info


def _core(spec, brim: float, part: str) -> K.Manifold:
    return K.cylinder(spec.R_in, spec.mould_floor - C.CSG_OVERLAP_MM, brim, spec.tolerance,
                      part, "annulus core")


def top_mould(spec, lay: ChannelLayout) -> MouldPart:
    """Open cup of depth h_s with the channel rib on its floor (and the annulus core)."""
    part = "top_mould"
    cup, envelope, info = _cup(spec.R, spec.h_s, spec, part, spec.R_in)
    solids = [cup, rib(lay, part).translate((0.0, 0.0, spec.mould_floor))]
    if spec.is_annulus:
        solids.append(_core(spec, info["brim_z_mm"], part))
    mould = K.union(solids, part, "cup + rib + core")
    mould = K.snap(mould, part)
    analytic = math.pi * (spec.R ** 2 - spec.R_in ** 2) * spec.h_s - lay.volume
    return MouldPart(mould, info, envelope, analytic)


def bottom_mould(spec) -> MouldPart:
    """Open cup of depth h_f and radius R + bond_margin (and the annulus core)."""
    part = "bottom_mould"
    radius = spec.R + spec.bond_margin
    cup, envelope, info = _cup(radius, spec.h_f, spec, part, spec.R_in)
    solids = [cup]
    if spec.is_annulus:
        solids.append(_core(spec, info["brim_z_mm"], part))
    mould = K.union(solids, part, "cup + core") if len(solids) > 1 else cup
    mould = K.snap(mould, part)
    analytic = math.pi * (radius ** 2 - spec.R_in ** 2) * spec.h_f
    return MouldPart(mould, info, envelope, analytic)


def mould_extent(spec) -> dict[str, tuple[float, float, float]]:
    """Analytic bounding extents of the moulds (for a build-volume check before any CSG)."""
    # + tolerance: circle vertices sit on the area-equal radius, slightly outside the true one
    W, F = spec.mould_wall + spec.tolerance, spec.mould_floor
    d_top = 2.0 * (spec.R + W)
    d_bot = 2.0 * (spec.R + spec.bond_margin + W)
    return {"top_mould": (d_top, d_top, F + spec.h_s),
            "bottom_mould": (d_bot, d_bot, F + spec.h_f)}
