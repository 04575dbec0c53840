"""Top mould (open cup printed flat side down): channel rib, port riser, pin bore, annulus core.

* **Cavity.** The top layer's outline -- the disk of radius R plus the port's tab
  (:mod:`moldgen.geometry.port`) -- on the floor (z = ``mould_floor``), drafted: at height z
  above the floor it is grown by ``z tan(draft)``, so the cured layer pulls straight up. The
  cast fills it to the **fill level** ``floor + h_s``, where the cavity widens by FILL_STEP_MM
  (a ledge to pour to); the wall rises HEADROOM_MM above it, with PRY_NOTCHES notches in that
  headroom for a spatula.
* **Rib.** The channel's negative -- the swept spiral band of :mod:`moldgen.geometry.layout`,
  drafted -- and the port's riser, a drafted block holding the pin's press-fit socket.
  The face cast on the mould floor, where the channel is open, is the bonded face: the cured
  layer is laid on the bottom layer as it lay in its mould.
* **Port pin.** A printed pin (:mod:`moldgen.geometry.inserts`) slides through a bore in the
  tab's end wall (a press-fit lip at its inner face seals it) into the socket; silicone closes
  round it. It is listed in ``inserts``.
* **Annulus.** A core cone of radius R_in at the floor, drafted, up to the brim.

The bottom mould and the bonding nest are in :mod:`moldgen.geometry.nest`.

Every solid that touches another in a union starts inside it (``CSG_OVERLAP_MM``) and every
cutter overshoots the face it opens, so no boolean works on coplanar faces. Nothing overhangs
except the round pin bore and socket (horizontal holes under 7 mm bridge without supports).
"""

from __future__ import annotations

import math

import numpy as np

from moldgen import constants as C
from moldgen.geometry import kernel as K
from moldgen.geometry import volumes
from moldgen.geometry.layout import ChannelLayout
from moldgen.geometry.sweep import rib_sections, sweep_mesh
from moldgen.geometry.mould_common import (MouldPart, drafted_cavity, largest_body, notch_angles,
                                           outline, pry_notches)


def rib(lay: ChannelLayout, part: str = "top_mould") -> K.Manifold:
    """The spiral band's negative, z = 0 on the cavity floor (bottoms CSG_OVERLAP_MM below)."""
    verts, faces = sweep_mesh(rib_sections(lay, embed=C.CSG_OVERLAP_MM))
    return K.from_arrays(verts, faces, part, "rib sweep")


def riser(lay: ChannelLayout, part: str = "top_mould") -> K.Manifold:
    """The port's riser: a block drafted on every side, z = 0 on the cavity floor."""
    p = lay.port
    e = C.CSG_OVERLAP_MM
    H = p.riser_height
    top = p.rect(-C.RISER_OVERLAP_MM, p.riser_len, p.riser_hi, u0=p.riser_lo)
    bot = p.rect(-C.RISER_OVERLAP_MM, p.riser_len, p.riser_hi, u0=p.riser_lo,
                 grow=(H + e) * p.tan_draft)
    pts = np.vstack([np.column_stack([bot, np.full(4, -e)]), np.column_stack([top, np.full(4, H)])])
    return K.hull(pts, part, "port riser")


def channel_void(spec, lay: ChannelLayout, part: str = "top_mould") -> K.Manifold:
    """Rib + riser, on the mould floor (what the channel's void is, less the pin)."""
    F = spec.mould_floor
    return K.union([rib(lay, part).translate((0.0, 0.0, F)),
                    riser(lay, part).translate((0.0, 0.0, F))], part, "rib + riser")


# --- top mould ------------------------------------------------------------------------------
def top_levels(spec) -> dict[str, float]:
    F = spec.mould_floor
    return {"floor": F, "fill": F + spec.h_s, "brim": F + spec.h_s + C.HEADROOM_MM}


def top_wall(spec) -> float:
    """How far the mould's outer face lies outside the cavity's floor outline."""
    from moldgen.geometry.port import outer_wall

    return outer_wall(spec)


def top_mould(spec, lay: ChannelLayout, with_cast: bool = True) -> MouldPart:
    """The top mould, its port pin and (``with_cast``) its cast measured by CSG."""
    from moldgen.geometry import inserts

    part = "top_mould"
    p = lay.port
    tol = spec.tolerance
    lv = top_levels(spec)
    F, fill, brim = lv["floor"], lv["fill"], lv["brim"]
    ov = C.CSG_OVERLAP_MM
    Wt = top_wall(spec)
    g_fill = spec.h_s * p.tan_draft
    outer = K.prism(outline(spec, p, Wt), 0.0, brim, part, "outer body")
    lower = drafted_cavity(spec, p, 0.0, F, fill + ov, part)
    upper = K.prism(outline(spec, p, g_fill + C.FILL_STEP_MM), fill, brim + ov, part,
                    "fill step and headroom")
    notches = pry_notches(spec, notch_angles(p.mouth_angle_deg()), spec.R + g_fill,
                          spec.R + Wt + 1.0, fill + 0.2 * C.HEADROOM_MM,
                          brim + ov, part)
    cup = K.difference(outer, [lower, upper, *notches], part, "cup = outer - cavity")
    solids = [cup, channel_void(spec, lay, part)]
    if spec.is_annulus:
        solids.append(K.frustum(spec.R_in + ov * p.tan_draft,
                                spec.R_in - (brim - F) * p.tan_draft, F - ov, brim, tol, part,
                                "annulus core"))
    mould = K.union(solids, part, "cup + rib + riser + core")
    # the pin: press-fit socket in the riser, slip-fit bore through the tab's end wall
    d = p.diameter
    zc = F + p.z
    s_out = p.s_mouth + Wt
    sock0 = p.riser_len - p.socket_depth
    n = K.pin_segments(d / 2.0, tol)
    socket = K.bore((d - C.PIN_PRESS_FIT_MM) / 2.0, (*p.point(sock0), zc), p.t,
                    p.s_front + ov - sock0, tol, part, "pin socket", n=n)
    lip = K.bore((d - C.PIN_PRESS_FIT_MM) / 2.0, (*p.point(p.s_mouth - ov), zc), p.t,
                 s_out + 2 * ov - p.s_mouth, tol, part, "pin seal lip", n=n)
    s_lip = p.s_mouth_axis + C.PIN_SEAL_MM
    wall = K.bore((d + C.PIN_SLIP_FIT_MM) / 2.0, (*p.point(s_lip), zc), p.t, s_out + ov - s_lip,
                  tol, part, "pin bore")
    mould = K.snap(K.difference(mould, [socket, lip, wall], part, "mould - pin bores"), part)
    pin = inserts.port_pin(spec, p, s_out, F)
    info = {
        "center_xy_mm": [0.0, 0.0],
        "floor_z_mm": F,
        "fill_z_mm": fill,
        "brim_z_mm": brim,
        "radius_mm": spec.R,
        "core_radius_mm": spec.R_in,
        "depth_mm": spec.h_s,
        "headroom_mm": brim - fill,
        "fill_step_mm": C.FILL_STEP_MM,
        "draft_deg": spec.draft,
        "pry_notch_angles_deg": [round(a % 360.0, 3) for a in notch_angles(p.mouth_angle_deg())],
    }
    cast = math.nan
    if with_cast:
        # the fill reaches into floor and wall (never onto the cavity's own faces: booleans
        # of coincident faces are ambiguous); the mould cuts it back to the cavity
        ov2 = C.CSG_OVERLAP_MM
        fill_solid = drafted_cavity(spec, p, ov2, F - ov2, fill, part)
        cast = largest_body(K.difference(fill_solid, [mould, pin.placed()], part,
                                         "cast = fill - mould - pin"))
    return MouldPart(mould, info, cast, volumes.top_cast(spec, lay), inserts=[pin])


def mould_extent(spec, lay: ChannelLayout | None = None) -> dict[str, tuple[float, float, float]]:
    """Analytic bounding extents of the moulds (for a build-volume check before any CSG)."""
    from moldgen.geometry import nest
    from moldgen.geometry.layout import layout_from_spec

    lay = lay or layout_from_spec(spec)
    p = lay.port

    def extent(radius, rect, height):
        pts = np.vstack([rect, [[radius, radius], [-radius, -radius]]])
        span = pts.max(axis=0) - pts.min(axis=0)
        return (float(span[0]), float(span[1]), height)

    # + tolerance: circle vertices sit on the area-equal radius, slightly outside the true one
    Wt = top_wall(spec) + spec.tolerance
    Wb = nest.bottom_wall(spec) + spec.tolerance
    return {"top_mould": extent(spec.R + Wt, p.tab_rect(Wt), top_levels(spec)["brim"]),
            "bottom_mould": extent(spec.R + Wb, p.tab_rect(Wb),
                                   nest.bottom_levels(spec)["brim"])}


def bottom_mould(spec, lay: ChannelLayout | None = None, with_cast: bool = True) -> MouldPart:
    """The bottom mould (built in :mod:`moldgen.geometry.nest`; the layout places its nest's
    port-tab recess)."""
    from moldgen.geometry import nest
    from moldgen.geometry.layout import layout_from_spec

    return nest.bottom_mould(spec, lay or layout_from_spec(spec), with_cast)
