"""Analytic silicone volumes of the cast layers (numpy only): the one formula the build checks
its measured casts against and the report's ``silicone`` section gives.

* Top layer: the drafted outline (disk + port tab, grown by ``z tan(draft)`` at height z)
  integrated over h_s -- the disk exactly, the tab's part outside it by
  :func:`tab_outside_area` -- less the channel (spiral, riser, port: ``ChannelLayout.volume``)
  and the drafted core.
* Bottom layer: the drafted cup of radius ``R + bond_margin`` at its fill level, poured
  ``h_f - BOND_FILM_MM`` deep, less its drafted core (see :mod:`moldgen.geometry.nest`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moldgen import constants as C

_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)


def tab_outside_area(spec, p, g: float) -> float:
    """Area of the port tab grown by g that lies outside the disk of radius R + g, mm^2.

    For each line across the tab (fixed u) the part of ``s in [-g, s_mouth + g]`` outside the
    circle is exact; the integral over u is composite Gauss-Legendre, fine enough (400 pieces)
    that the kinks where a line grazes the circle cost < 1e-6 mm^2.
    """
    half = p.tab_width / 2.0 + g
    s0, s1 = -g, p.s_mouth + g
    a0, t, n = np.asarray(p.axis0), np.asarray(p.t), np.asarray(p.n)
    Rg = spec.R + g

    def outside(u):
        q = a0[None, :] + u[:, None] * n[None, :]
        b = q @ t
        disc = b * b - ((q * q).sum(1) - Rg * Rg)
        root = np.sqrt(np.maximum(disc, 0.0))
        lo = np.where(disc > 0, -b - root, 0.0)
        hi = np.where(disc > 0, -b + root, 0.0)
        inside = np.clip(np.minimum(hi, s1) - np.maximum(lo, s0), 0.0, None)
        return (s1 - s0) - inside

    edges = np.linspace(-half, half, 401)
    mid = 0.5 * (edges[1:] + edges[:-1])[:, None]
    hw = 0.5 * (edges[1:] - edges[:-1])[:, None]
    x = (mid + hw * _GL_X[None, :]).ravel()
    return float(np.dot(outside(x), (hw * _GL_W[None, :]).ravel()))


def top_cast(spec, lay) -> float:
    """Silicone of the top layer: the drafted outline integrated over h_s (disk exactly, the
    tab's part outside it by :func:`tab_outside_area`), less the channel (spiral, riser, port)
    and the drafted core, mm^3."""
    td, h = lay.port.tan_draft, spec.h_s
    R = spec.R
    disk = math.pi * h * (R * R + R * h * td + (h * td) ** 2 / 3.0)
    zs = 0.5 * h * (1.0 + _GL_X)
    tab = 0.5 * h * float(sum(w * tab_outside_area(spec, lay.port, z * td)
                              for z, w in zip(zs, _GL_W)))
    core = 0.0
    if spec.is_annulus:
        r0, r1 = spec.R_in, spec.R_in - h * td
        core = math.pi * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    return disk + tab - core - lay.volume



def bottom_pour_mm(spec) -> float:
    """Depth the strain-limiting layer is poured to (its fill level above the mould floor):
    h_f less the bond film, so that layer + film = h_f as designed."""
    return spec.h_f - C.BOND_FILM_MM


def bottom_cast(spec) -> float:
    """Silicone of the bottom layer up to its fill level, mm^3."""
    td = math.tan(math.radians(spec.draft))
    h = bottom_pour_mm(spec)
    r1 = spec.R + spec.bond_margin
    r0 = r1 - h * td
    vol = math.pi * h * (r0 * r0 + r0 * r1 + r1 * r1) / 3.0
    if spec.is_annulus:
        k1 = spec.R_in - C.NEST_CLEARANCE_MM + C.BOND_FILM_MM * td  # at the fill level
        k0 = k1 + h * td
        vol -= math.pi * h * (k0 * k0 + k0 * k1 + k1 * k1) / 3.0
    return vol


def cast_volumes(spec, lay) -> dict[str, float]:
    """{"top": mm^3, "bottom": mm^3} of the layers as cast (analytic)."""
    return {"top": top_cast(spec, lay), "bottom": bottom_cast(spec)}


#: Radial gap between the cut sheet and its locators (the nest wall outside, the core inside)
#: at the fill level, mm: a sheet cut by hand along a printed line is within about +-0.2 mm of
#: it (scissors or a craft knife on a 0.2 mm line), the printed nest's radius within +-0.1 mm
#: (NEST_CLEARANCE_MM's reason) and a sheet wetted with silicone grows by <= 0.1 mm at these
#: sizes, so 0.5 mm lets it drop in flat without buckling on the wall even when all three err
#: against it; it is also the most it can lie off centre (1.3 % of R = 38 mm).
SHEET_CLEARANCE_MM = 0.5


@dataclass(frozen=True)
class SheetPlan:
    """Where the sheet goes in the bottom mould and what it is cut to (mm; z in the mould's
    frame: on the cured strain-limiting layer at its fill level)."""

    radius_mm: float            #: the cut sheet's outer radius
    hole_radius_mm: float       #: its cut-out (0: a disk)
    clearance_mm: float         #: radial gap to the nest wall (and to the core) at the fill level
    locator_radius_mm: float    #: the nest wall at the fill level
    core_locator_radius_mm: float  #: the core at the fill level (0: no core)
    z0_mm: float
    thickness_mm: float
    material: str
    #: a petal sheet (moldgen.spec.construction.Sheet): N radial slits from the rim in to
    #: petal_root_mm, each opened into a gore of width gore_rim_mm at the rim (0: a whole sheet)
    petals: int = 0
    petal_root_mm: float = 0.0
    gore_rim_mm: float = 0.0

    def gore_width_mm(self, r) -> float:
        """The gore's width at radius r (see :data:`PETAL_GORE_PHI_DEG`)."""
        return petal_gore_width(r, self.petal_root_mm, self.radius_mm, self.petals)

    @property
    def z1_mm(self) -> float:
        return self.z0_mm + self.thickness_mm

    @property
    def area_mm2(self) -> float:
        return math.pi * (self.radius_mm ** 2 - self.hole_radius_mm ** 2)

    def to_dict(self) -> dict:
        return {"radius_mm": self.radius_mm, "diameter_mm": 2.0 * self.radius_mm,
                "hole_radius_mm": self.hole_radius_mm,
                "hole_diameter_mm": 2.0 * self.hole_radius_mm,
                "clearance_mm": self.clearance_mm, "locator_radius_mm": self.locator_radius_mm,
                "core_locator_radius_mm": self.core_locator_radius_mm,
                "z0_mm": self.z0_mm, "z1_mm": self.z1_mm, "thickness_mm": self.thickness_mm,
                "area_mm2": self.area_mm2, "material": self.material,
                "locator": "nest wall" + (" and core" if self.hole_radius_mm else ""),
                "petals": ({"count": self.petals, "root_radius_mm": self.petal_root_mm,
                            "gore_rim_mm": self.gore_rim_mm,
                            "gore_design_phi_deg": PETAL_GORE_PHI_DEG}
                           if self.petals else None)}


#: The doming angle the petal gores are opened for, deg: the paper's working range (41-51 deg at
#: 30 kPa) with margin. A gore is the hoop length a petal bent into a meridian of uniform
#: curvature kappa = phi / (R - r_root) from the flat core gives up: at radius r,
#: w(r) = (2 pi / N) ((r - r_root) - sin(kappa (r - r_root)) / kappa), so that neighbouring
#: petals do not press on each other before that angle (the section FE takes them free in hoop).
PETAL_GORE_PHI_DEG = 60.0


def petal_gore_width(r, r_root: float, R: float, petals: int) -> float:
    """The gore width (mm) at radius r of a petal sheet (see PETAL_GORE_PHI_DEG)."""
    if petals <= 0 or r <= r_root:
        return 0.0
    L = R - r_root
    k = math.radians(PETAL_GORE_PHI_DEG) / L
    s = r - r_root
    return 2.0 * math.pi / petals * (s - math.sin(k * s) / k)


def sheet_plan(spec) -> SheetPlan | None:
    """The sheet's cut size and place in the bottom mould, or None for a design without one.
    The nest wall (radius R + NEST_CLEARANCE_MM at the seat, drafted) and, on an annulus, the
    core (R_in - NEST_CLEARANCE_MM at the seat) locate it at the fill level, one bond film
    below the seat."""
    from moldgen.spec.construction import construction

    sheet = construction(spec).sheet
    if sheet is None:
        return None
    td = math.tan(math.radians(spec.draft))
    fill = spec.mould_floor + bottom_pour_mm(spec)
    drop = C.BOND_FILM_MM * td  # the drafted walls at the fill level, a film below the seat
    wall = spec.R + C.NEST_CLEARANCE_MM - drop
    core = spec.R_in - C.NEST_CLEARANCE_MM + drop if spec.is_annulus else 0.0
    radius = wall - SHEET_CLEARANCE_MM
    return SheetPlan(radius_mm=radius,
                     hole_radius_mm=core + SHEET_CLEARANCE_MM if spec.is_annulus else 0.0,
                     clearance_mm=SHEET_CLEARANCE_MM, locator_radius_mm=wall,
                     core_locator_radius_mm=core, z0_mm=fill,
                     thickness_mm=sheet.material.thickness_mm, material=sheet.material.material,
                     petals=sheet.petals, petal_root_mm=sheet.petal_root_mm,
                     gore_rim_mm=petal_gore_width(radius, sheet.petal_root_mm, radius,
                                                  sheet.petals))


def bond_film_cast(spec) -> float:
    """Silicone of the bond film, mm^3: the bottom layer's face (R + bond_margin, less the
    cut-out) times BOND_FILM_MM, less the sheet it is poured over (taken as solid: a paper
    sheet soaks up some more, which the waste factor covers)."""
    area = math.pi * ((spec.R + spec.bond_margin) ** 2 - spec.R_in ** 2)
    vol = area * C.BOND_FILM_MM
    plan = sheet_plan(spec)
    if plan is not None:
        vol -= plan.area_mm2 * plan.thickness_mm
    return vol
