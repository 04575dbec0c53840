"""What both moulds are made of: the built part (:class:`MouldPart`), the layer's plan outline,
its drafted cavity, the pry notches and the largest-body check (the top mould in
:mod:`moldgen.geometry.moulds`, the bottom mould and its nest in :mod:`moldgen.geometry.nest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from moldgen.geometry import kernel as K
from moldgen.geometry.port import PortLayout
from moldgen.geometry.tessellation import circle_polygon

#: Pry notches through the wall above the cast level: a flat spatula or screwdriver slides in
#: there, down the drafted wall, to lift the cured layer out.
PRY_NOTCH_WIDTH_MM = 6.0
PRY_NOTCHES = 2


@dataclass
class MouldPart:
    """A built mould, its cast and what the report says about its cavity."""

    solid: K.Manifold
    cavity: dict
    cast_mm3: float  # measured: the cavity up to the fill level, less mould and inserts, by CSG
    analytic_cast_mm3: float
    inserts: list = field(default_factory=list)  # moldgen.geometry.inserts.Insert


# --- plan outlines ------------------------------------------------------------------------
def mirror_y(poly: np.ndarray) -> np.ndarray:
    """(x, y) -> (x, -y), kept counter-clockwise: the top layer turned over about the x axis."""
    return (poly * np.array([1.0, -1.0]))[::-1]


def outline(spec, port: PortLayout, grow: float, mirror: bool = False) -> K.CrossSection:
    """The top layer's plan outline (disk + port tab) grown by ``grow``."""
    tab = port.tab_rect(grow)
    if mirror:
        tab = mirror_y(tab)
    return K.cross_section([circle_polygon(spec.R + grow, spec.tolerance)]) \
        + K.cross_section([tab])


def drafted_cavity(spec, port: PortLayout, g0: float, z0: float, z1: float, part: str,
                   mirror: bool = False, tab_z0: float | None = None) -> K.Manifold:
    """The outline grown by ``g0`` at z0 and by ``g0 + (z1 - z0) tan(draft)`` at z1 (the tab
    part from ``tab_z0``, default z0): union of a cone frustum and a hull of two rectangles."""
    td = port.tan_draft
    g1 = g0 + (z1 - z0) * td
    disk = K.frustum(spec.R + g0, spec.R + g1, z0, z1, spec.tolerance, part, "cavity disk")
    tz0 = z0 if tab_z0 is None else tab_z0
    gt0 = g0 + (tz0 - z0) * td
    lo, hi = port.tab_rect(gt0), port.tab_rect(g1)
    if mirror:
        lo, hi = mirror_y(lo), mirror_y(hi)
    pts = np.vstack([np.column_stack([lo, np.full(4, tz0)]), np.column_stack([hi, np.full(4, z1)])])
    tab = K.hull(pts, part, "cavity tab")
    return K.union([disk, tab], part, "cavity disk + tab")


def notch_angles(mouth_deg: float) -> list[float]:
    """Pry notches, evenly spaced and clear of the port tab (which lies by the mouth)."""
    n = PRY_NOTCHES
    return [mouth_deg + 360.0 * (k + 1) / (n + 1) for k in range(n)]


def pry_notches(spec, angles, r_in: float, r_out: float, z0: float, z1: float, part: str):
    out = []
    h = PRY_NOTCH_WIDTH_MM / 2.0
    for a in angles:
        c, s = math.cos(math.radians(a)), math.sin(math.radians(a))
        rect = np.array([[r_in, -h], [r_out, -h], [r_out, h], [r_in, h]])
        rot = rect @ np.array([[c, s], [-s, c]])
        out.append(K.prism(K.cross_section([rot]), z0, z1, part, "pry notch"))
    return out


def largest_body(solid: K.Manifold) -> float:
    """Volume of the largest connected body: what a pour fills (a pocket cut off from it, such
    as the pin's tip gap in its press-fit socket, stays air)."""
    return max((b.volume() for b in solid.decompose()), default=0.0)


# --- the channel's negative ---------------------------------------------------------------
