"""The moulded cross-section as an axisymmetric (r, z) geometry, and its structured mesh.

The spiral becomes concentric rings: ``floor(turns) + 1`` rings whose centres span the spiral's
centreline radii [r_start, r_end] evenly (the spacing is >= the spiral's pitch, so every wall
is >= channel_wall and both margins hold exactly), each of the channel width, with the height
of the layout ``h(r)`` (the roof follows h(r), so a tilted channel has a sloped roof). The ring
count differs from the spiral's fractional turn count by < 1 ring: the rings' channel volume is
reported next to the layout's. The inlet bend and port are not axisymmetric and are left out;
draft is not modelled (vertical walls).

Layers from the bottom face z = 0: the strain-limiting layer as the bottom mould casts it
(h_f - BOND_FILM_MM: the mould's fill level, so that layer + film = h_f), the bond film
(``bond``, BOND_FILM_MM by default), then the channelled layer (h_s). As built the channel opens on the
bonded face: its floor is the bond film, its roof h_s - h(r). ``channel_face="top"`` is the
alternative the paper's Fig 1a suggests: the channel under a thin roof of ``top_roof`` mm.

Mesh: columns of nodes at r-breakpoints (channel walls, margins), rows following the layer
levels, which may vary with r (the roof); quads split into triangles, channel quads removed.
numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError

CHANNEL_FACES = ("bonded", "top")


@dataclass(frozen=True)
class Section:
    """Axisymmetric section: radii, layer levels and the channel rings (mm)."""

    R: float
    R_in: float
    h_f: float
    bond: float
    h_s: float
    ring_r: tuple[float, ...]       # ring centre radii
    width: float
    h_c: float
    tan_theta: float
    r_mid: float
    channel_face: str = "bonded"
    top_roof: float = 1.0
    layout_volume_ml: float = 0.0   # the spiral's (layout) channel volume, for comparison
    E_ratio: float = 1.0            # E_f / E_s: modulus factor of the strain-limiting layer
    turns: float = 0.0
    #: the reinforcing sheet (moldgen.spec.construction): a membrane at height sheet_z (its
    #: mid-height, inside the bond film) of in-plane stiffness sheet_stiffness (E*t, kPa mm),
    #: Poisson's ratio sheet_poisson, wrinkling in compression beyond sheet_wrinkle_strain;
    #: sheet_z None: no sheet
    sheet_z: float | None = None
    sheet_stiffness: float = 0.0
    sheet_poisson: float = 0.0
    sheet_wrinkle_strain: float = 0.0
    sheet_key: str = "none"
    #: a petal sheet (moldgen.spec.construction.Sheet): petal count (0: a whole sheet) and the
    #: radius the slits run in to
    sheet_petals: int = 0
    sheet_petal_radius: float = 0.0

    @property
    def H(self) -> float:
        return self.h_f + self.bond + self.h_s

    def height(self, r):
        return self.h_c - self.tan_theta * (np.asarray(r, dtype=float) - self.r_mid)

    def channel_z(self, r):
        """(z_floor, z_roof) of the channel at radius r."""
        h = self.height(r)
        if self.channel_face == "bonded":
            lo = np.full_like(np.asarray(h, dtype=float), self.h_f + self.bond)
            return lo, lo + h
        hi = np.full_like(np.asarray(h, dtype=float), self.H - self.top_roof)
        return hi - h, hi

    def ring_volume_ml(self) -> float:
        """Exact volume of the ring channels (linear roof), mL."""
        v = 0.0
        for c in self.ring_r:
            a, b = c - self.width / 2, c + self.width / 2
            # integral 2 pi r h(r) dr with h linear
            h0 = self.h_c + self.tan_theta * self.r_mid
            v += 2 * math.pi * (h0 * (b * b - a * a) / 2 - self.tan_theta * (b ** 3 - a ** 3) / 3)
        return v / 1000.0

    def to_dict(self) -> dict:
        return {"rings": len(self.ring_r), "ring_r_mm": list(self.ring_r),
                "channel_width_mm": self.width, "channel_face": self.channel_face,
                "bond_film_mm": self.bond, "strain_limiting_mm": self.h_f,
                "channelled_layer_mm": self.h_s,
                "roof_mm": [float(self.H - self.channel_z(c)[1]) for c in (self.ring_r[0],
                                                                            self.ring_r[-1])],
                "floor_mm": [float(self.channel_z(c)[0]) for c in (self.ring_r[0],
                                                                    self.ring_r[-1])],
                "sheet": (None if self.sheet_z is None else
                          {"key": self.sheet_key, "z_mm": self.sheet_z,
                           "stiffness_n_per_mm": self.sheet_stiffness / 1e3,
                           "poisson": self.sheet_poisson,
                           "wrinkle_strain": self.sheet_wrinkle_strain,
                           "petals": self.sheet_petals,
                           "petal_root_mm": self.sheet_petal_radius}),
                "ring_channel_volume_ml": self.ring_volume_ml(),
                "layout_channel_volume_ml": self.layout_volume_ml,
                "spiral_turns": self.turns}


def section_from_spec(spec, *, channel_face: str = "bonded", bond: float | None = None,
                      top_roof: float | None = None) -> Section:
    """The section the moulds of ``spec`` produce (validated by the channel layout)."""
    from moldgen.geometry.layout import layout_from_spec

    if channel_face not in CHANNEL_FACES:
        raise SpecError("--channel-face", channel_face, "one of " + ", ".join(CHANNEL_FACES))
    bond = C.BOND_FILM_MM if bond is None else float(bond)
    if not (0.0 <= bond <= 10.0):
        raise SpecError("--bond-film", bond, "a thickness in [0, 10] mm")
    lay = layout_from_spec(spec, check_inlet_clearance=False, with_port=False)
    n = int(math.floor(lay.turns)) + 1
    ring_r = tuple(float(x) for x in np.linspace(lay.r_start, lay.r_end, n))
    from moldgen.geometry.volumes import bottom_pour_mm

    cast_f = bottom_pour_mm(spec)  # the bottom mould's pour (its fill level)
    top_roof = cast_f + bond if top_roof is None else float(top_roof)
    if channel_face == "top" and not (0.0 < top_roof and spec.h_s - lay.h_max - top_roof > 0):
        raise SpecError("--top-roof", top_roof,
                        f"a roof in (0, {spec.h_s - lay.h_max:g}) mm (h_s - h_max)")
    from moldgen.spec.construction import construction

    sheet = construction(spec).sheet
    extra = {}
    if sheet is not None:
        m = sheet.material
        if not (0.0 < sheet.z_mm - cast_f < bond):
            raise SpecError("--bond-film", bond, f"> {sheet.z_mm - cast_f:g} mm (the "
                            f"{m.key} sheet lies in the bond film)")
        extra = dict(sheet_z=sheet.z_mm, sheet_stiffness=sheet.stiffness_kpa_mm,
                     sheet_poisson=m.poisson, sheet_wrinkle_strain=m.wrinkle_strain(spec.E_s),
                     sheet_key=m.key, sheet_petals=sheet.petals,
                     sheet_petal_radius=sheet.petal_root_mm)
    return Section(R=spec.R, R_in=spec.R_in, h_f=cast_f, bond=bond, h_s=spec.h_s,
                   ring_r=ring_r, width=lay.width, h_c=lay.h_c, tan_theta=lay.tan_theta,
                   r_mid=lay.r_mid, channel_face=channel_face, top_roof=top_roof,
                   layout_volume_ml=lay.spiral_volume / 1000.0,
                   E_ratio=spec.E_f / spec.E_s, turns=lay.turns, **extra)


@dataclass(frozen=True)
class SectionMesh:
    """Triangle mesh of a section: points (2, n), triangles (3, m), per-triangle layer
    modulus factor, and the node/facet sets the solver needs."""

    p: np.ndarray
    t: np.ndarray
    modulus: np.ndarray
    h: float
    top_nodes: np.ndarray = field(repr=False)     # z = H, sorted by r
    bottom_nodes: np.ndarray = field(repr=False)  # z = 0, sorted by r
    rim_nodes: np.ndarray = field(repr=False)     # r = R, sorted by z
    #: z = sheet_z, sorted by r (empty without a sheet): the membrane's vertex nodes
    sheet_nodes: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, int))


def _divide(a: float, b: float, h: float, nmin: int = 1) -> np.ndarray:
    n = max(nmin, int(math.ceil((b - a) / h - 1e-9)))
    return np.linspace(a, b, n + 1)


def _radial_nodes(sec: Section, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Node radii (breakpoints at the channel walls and margins, >= 2 elements across each
    channel) and, per column interval, whether it lies inside a channel."""
    w = sec.width
    edges = [sec.R_in]
    for c in sec.ring_r:
        edges += [c - w / 2, c + w / 2]
    edges.append(sec.R)
    rs = [np.array([sec.R_in])]
    in_channel = []
    for i in range(len(edges) - 1):
        seg = _divide(edges[i], edges[i + 1], h, nmin=2 if i % 2 == 1 else 1)
        rs.append(seg[1:])
        in_channel += [i % 2 == 1] * (len(seg) - 1)
    return np.concatenate(rs), np.array(in_channel)


def _levels(sec: Section, r: np.ndarray) -> tuple[list[np.ndarray], int]:
    """The layer levels as functions of r, [0, h_f, (h_f + bond), (z_lo(r)), z_hi(r), H], and
    the index of the level segment that holds the channel ([z_lo, z_hi])."""
    z_lo, z_hi = sec.channel_z(r)
    levels = [np.zeros_like(r), np.full_like(r, sec.h_f)]
    if sec.sheet_z is not None:
        levels.append(np.full_like(r, sec.sheet_z))
    if sec.bond > 0:
        levels.append(np.full_like(r, sec.h_f + sec.bond))
    if sec.channel_face == "top":
        levels += [z_lo, z_hi]
    else:
        levels += [z_hi]
    levels.append(np.full_like(r, sec.H))
    return levels, len(levels) - 3  # the segment below the roof's


def _row_counts(levels: list[np.ndarray], h: float) -> list[int]:
    """The row intervals of each level segment: from its thickest column, >= 2 if thinner
    than 2 h."""
    counts = []
    for k in range(len(levels) - 1):
        thick = float(np.max(levels[k + 1] - levels[k]))
        counts.append(max(2 if thick < 2 * h else 1, int(math.ceil(thick / h - 1e-9))))
    return counts


def _rows(levels: list[np.ndarray], h: float) -> tuple[np.ndarray, np.ndarray]:
    """Node heights (nz, nr): per level segment a fixed row count (:func:`_row_counts`), and
    the level segment of every row interval."""
    rows = [levels[0]]
    row_seg = []
    for k, n in enumerate(_row_counts(levels, h)):
        for j in range(1, n + 1):
            rows.append(levels[k] + (levels[k + 1] - levels[k]) * j / n)
        row_seg += [k] * n
    return np.array(rows), np.array(row_seg)


def _triangles(idx: np.ndarray, hole: np.ndarray) -> np.ndarray:
    """The grid's quads (node indices ``idx``, (nz, nr)) but the ``hole`` ones, two triangles
    each."""
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c_, d = idx[1:, 1:], idx[1:, :-1]
    keep = ~hole
    t1 = np.vstack([a[keep], b[keep], c_[keep]])
    t2 = np.vstack([a[keep], c_[keep], d[keep]])
    return np.hstack([t1, t2])


def _check_size(h: float) -> None:
    lo, hi = C.SIM_MESH_SIZE_RANGE_MM
    if not (lo <= h <= hi):
        raise SpecError("--mesh-size", h, f"an element size in [{lo:g}, {hi:g}] mm")


def section_elements(sec: Section, h: float = C.SIM_DEFAULT_H_MM) -> int:
    """The number of triangles :func:`mesh_section` makes of ``sec`` at ``h``, counted from
    its node lines alone (no mesh is built: the FE's size bound is checked before a mesh
    that would not fit is made)."""
    _check_size(h)
    r, in_channel = _radial_nodes(sec, h)
    levels, chan_seg = _levels(sec, r)
    counts = _row_counts(levels, h)
    holes = int(np.count_nonzero(in_channel)) * counts[chan_seg]
    return 2 * ((len(r) - 1) * sum(counts) - holes)


def coarsen(sec: Section, h: float, bound: int = C.SIM_MAX_ELEMENTS) -> tuple[float, int, int]:
    """(h', its elements, the elements at ``h``): h' >= h, coarsened (by the square root of
    the excess, at least 5 % at a time) until the section has at most ``bound`` elements or h'
    is the coarsest size allowed (``SIM_MESH_SIZE_RANGE_MM``)."""
    n0 = n = section_elements(sec, h)
    hh, hi = h, C.SIM_MESH_SIZE_RANGE_MM[1]
    while n > bound and hh < hi:
        hh = min(hi, hh * max(1.05, math.sqrt(n / bound)))
        n = section_elements(sec, hh)
    return hh, n, n0


def check_elements(sec: Section, h: float, bound: int = C.SIM_MAX_ELEMENTS) -> int:
    """The elements of ``sec`` at ``h``; past ``bound``, raises SpecError naming --mesh-size and
    the finest size (to 0.01 mm) within it -- or, for a section past it even at the coarsest
    size allowed (the 2 elements kept across each channel), naming --R/--hs. Counting alone:
    no mesh is made (~1 ms for a template)."""
    n = section_elements(sec, h)
    if n <= bound:
        return n
    hi = C.SIM_MESH_SIZE_RANGE_MM[1]
    hh, m, _ = coarsen(sec, h, bound)
    if m > bound:
        raise SpecError("--R/--hs", (sec.R, sec.h_s),
                        f"a section the section FE can mesh within its bound of {bound} "
                        f"elements (its memory); this one has {m} at the coarsest size, {hi:g} "
                        "mm")
    a, b = h, hh                      # a: too many elements, b: within the bound
    while b - a > 0.005:
        mid = 0.5 * (a + b)
        if section_elements(sec, mid) <= bound:
            b = mid
        else:
            a = mid
    x = max(h, math.floor(b * 100.0 + 1e-9) / 100.0)         # the 0.01 mm grid from below
    while x < hi and section_elements(sec, x) > bound:
        x = min(hi, round(x + 0.01, 2))
    raise SpecError("--mesh-size", h, f"at least {x:g} mm for this section", f"{n} elements at {h:g} "
                    f"mm, past the section FE's bound of {bound} (its memory)")


def mesh_section(sec: Section, h: float = C.SIM_DEFAULT_H_MM) -> SectionMesh:
    """Structured triangle mesh of ``sec`` with element size about ``h`` mm (>= 2 elements
    across every channel and every layer thinner than 2 h)."""
    _check_size(h)
    r, in_channel = _radial_nodes(sec, h)
    levels, chan_seg = _levels(sec, r)
    Z, row_seg = _rows(levels, h)            # (nz, nr)
    sheet_row = (int(np.argmin(np.abs(Z[:, 0] - sec.sheet_z))) if sec.sheet_z is not None
                 else None)
    nz, nr = Z.shape
    Rg = np.broadcast_to(r, (nz, nr))
    p = np.vstack([Rg.ravel(), Z.ravel()])
    idx = np.arange(nz * nr).reshape(nz, nr)
    hole = in_channel[None, :] & (row_seg == chan_seg)[:, None]   # (nz-1, nr-1)
    t = _triangles(idx, hole)
    zc = p[1, t].mean(axis=0)
    modulus = np.where(zc < sec.h_f, sec.E_ratio, 1.0)
    # drop nodes that only touched removed (channel) quads
    used = np.unique(t)
    remap = -np.ones(p.shape[1], dtype=int)
    remap[used] = np.arange(len(used))
    return SectionMesh(p=p[:, used], t=remap[t], modulus=modulus, h=h,
                       top_nodes=remap[idx[-1, :]], bottom_nodes=remap[idx[0, :]],
                       rim_nodes=remap[idx[:, -1]],
                       sheet_nodes=(remap[idx[sheet_row, :]] if sheet_row is not None
                                    else np.zeros(0, int)))
