"""Arrange all parts of a design on one Ultimaker 2+ build plate.

Pure: footprints (the parts' axis-aligned x/y extents, mm) in, placements and 4x4 transforms out;
no mesh library, no files. A skyline bottom-left packer places the parts largest first, trying each
part as it is and turned by 90 degrees, for a few orderings, and keeps the layout with the least
overflow. Parts are kept :data:`PLATE_SPACING_MM` apart and inside the usable
area of the bed (the 223 x 223 mm glass less the brim border and the clips), and the layout is
centred on the bed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

from moldgen import constants as C
from moldgen.errors import MoldgenError

#: Cura's default build-plate adhesion for the Ultimaker 2+ is a brim of 8 mm (fdmprinter
#: ``brim_width``); every part needs that much free glass around it.
PLATE_BRIM_MM = 8.0
#: Gap between two parts' footprints on one plate: two brims plus 1 mm, so neighbouring brims
#: never touch (parts come off the glass separately) and the nozzle can travel between them.
PLATE_SPACING_MM = 2 * PLATE_BRIM_MM + 1.0
#: The Ultimaker 2+ glass clips reach 9 mm in from the front and back edges (the definition's
#: machine_disallowed_areas run from y = +-102.5 to +-112.5 mm about the 111.5 mm centre).
UM2P_CLIP_DEPTH_MM = 9.0
#: Free border from the left/right and front/back bed edges to a part's footprint: the brim
#: plus 1 mm, and at front/back also the clips.
PLATE_EDGE_X_MM = PLATE_BRIM_MM + 1.0
PLATE_EDGE_Y_MM = UM2P_CLIP_DEPTH_MM + PLATE_BRIM_MM + 1.0

Bounds = Sequence[Sequence[float]]  # ((xmin, ymin, zmin), (xmax, ymax, zmax))


class PlateError(MoldgenError):
    """The parts do not fit on one plate; names the parts and by how much."""


@dataclass(frozen=True)
class Placement:
    """One part on the plate: footprint's min corner (x, y) in bed coordinates, mm."""

    name: str
    x: float
    y: float
    width: float  #: x extent as placed
    depth: float  #: y extent as placed
    rotated: bool  #: turned by +90 degrees about z

    @property
    def box(self) -> tuple[float, float, float, float]:
        return (self.x, self.y, self.x + self.width, self.y + self.depth)


@dataclass
class PlateLayout:
    placements: list[Placement]
    bed: tuple[float, float]
    usable: tuple[float, float, float, float]  #: x0, y0, x1, y1 of the area parts may use
    spacing: float
    extent: tuple[float, float, float, float] = field(default=(0.0, 0.0, 0.0, 0.0))

    def __getitem__(self, name: str) -> Placement:
        for p in self.placements:
            if p.name == name:
                return p
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        return {
            "bed_mm": list(self.bed),
            "usable_mm": [round(v, 3) for v in self.usable],
            "spacing_mm": self.spacing,
            "extent_mm": [round(v, 3) for v in self.extent],
            "parts": [{"name": p.name, "x": round(p.x, 3), "y": round(p.y, 3),
                       "width": round(p.width, 3), "depth": round(p.depth, 3),
                       "rotated": p.rotated} for p in self.placements],
        }


# --- skyline packing ------------------------------------------------------------------------

def _skyline_pack(rects: list[tuple[str, float, float]], width: float, rotate: bool
                  ) -> list[tuple[str, float, float, float, float, bool]]:
    """Strip-pack (name, w, h) into a strip of ``width`` (infinite height).

    Returns (name, x, y, w, h, rotated) per rect. Sizes already include the spacing.
    """
    sky: list[list[float]] = [[0.0, width, 0.0]]  # segments [x, w, y], left to right
    out = []
    eps = 1e-9
    for name, w0, h0 in rects:
        best = None
        options = [(w0, h0, False)]
        if rotate and abs(w0 - h0) > eps:
            options.append((h0, w0, True))
        for w, h, rot in options:
            if w > width + eps:
                continue
            for i, (sx, _, _) in enumerate(sky):
                if sx + w > width + eps:
                    break
                top, j = 0.0, i
                while j < len(sky) and sky[j][0] < sx + w - eps:
                    top = max(top, sky[j][2])
                    j += 1
                score = (top + h, top, sx)
                if best is None or score < best[0]:
                    best = (score, sx, top, w, h, rot)
        if best is None:  # wider than the strip either way: place it alone on top (overflow)
            top = max(s[2] for s in sky)
            w, h, rot = (w0, h0, False) if not rotate or w0 <= h0 else (h0, w0, True)
            out.append((name, 0.0, top, w, h, rot))
            sky = [[0.0, max(width, w), top + h]]
            continue
        _, x, y, w, h, rot = best
        out.append((name, x, y, w, h, rot))
        new: list[list[float]] = []
        for sx, sw, sy in sky:
            ex = sx + sw
            if ex <= x + eps or sx >= x + w - eps:
                new.append([sx, sw, sy])
                continue
            if sx < x - eps:
                new.append([sx, x - sx, sy])
            if ex > x + w + eps:
                new.append([x + w, ex - (x + w), sy])
        new.append([x, w, y + h])
        new.sort(key=lambda s: s[0])
        merged: list[list[float]] = []
        for s in new:
            if merged and abs(merged[-1][2] - s[2]) < eps:
                merged[-1][1] += s[1]
            else:
                merged.append(s)
        sky = merged
    return out


_ORDERS = (
    lambda r: (-max(r[1], r[2]), -r[1] * r[2]),  # longest side first
    lambda r: (-r[1] * r[2], -max(r[1], r[2])),  # largest area first
    lambda r: (-r[2], -r[1]),  # tallest first
    lambda r: (-r[1], -r[2]),  # widest first
)


def _best_packing(rects: list[tuple[str, float, float]], uw: float, ud: float, spacing: float,
                  rotate: bool) -> tuple[list, int, float, float]:
    """The best of the skyline packings over every order and both axes: ``(packed, axis,
    limit, overflow)``; least overflow first, then least bounding area."""
    best = None
    for order in _ORDERS:
        ordered = sorted(rects, key=order)
        for axis in (0, 1):  # pack along x, or along y (transposed)
            if axis == 0:
                packed = _skyline_pack(ordered, uw + spacing, rotate)
                limit = ud + spacing
            else:
                packed = _skyline_pack([(n, h, w) for n, w, h in ordered], ud + spacing, rotate)
                packed = [(n, y, x, h, w, r) for n, x, y, w, h, r in packed]
                limit = uw + spacing
            need = max((y + h) if axis == 0 else (x + w) for _, x, y, w, h, _ in packed)
            over = need - limit
            span = (max(x + w for _, x, _, w, _, _ in packed),
                    max(y + h for _, _, y, _, h, _ in packed))
            score = (max(over, 0.0), span[0] * span[1])
            if best is None or score < best[0]:
                best = (score, packed, axis, limit, over)
    return best[1:]


def arrange(footprints: Mapping[str, Sequence[float]], *,
            bed: Sequence[float] = C.ULTIMAKER2P_BUILD_MM[:2],
            spacing: float = PLATE_SPACING_MM,
            edge: Sequence[float] = (PLATE_EDGE_X_MM, PLATE_EDGE_Y_MM),
            rotate: bool = True) -> PlateLayout:
    """Place every footprint (name -> (x extent, y extent), mm) on the bed, without overlap.

    Raises :class:`PlateError` naming the parts that do not fit and by how much.
    """
    if not footprints:
        raise PlateError("plate: no parts to arrange")
    bw, bd = float(bed[0]), float(bed[1])
    ex, ey = float(edge[0]), float(edge[1])
    uw, ud = bw - 2 * ex, bd - 2 * ey
    if uw <= 0 or ud <= 0:
        raise PlateError(f"plate: the border ({ex:g}, {ey:g} mm) leaves no room on the "
                         f"{bw:g} x {bd:g} mm bed")
    rects = []
    for name, fp in footprints.items():
        w, d = float(fp[0]), float(fp[1])
        if not (w > 0 and d > 0):
            raise PlateError(f"plate: part '{name}' has an empty footprint {w:g} x {d:g} mm")
        rects.append((str(name), w + spacing, d + spacing))
    usable_txt = f"{uw:g} x {ud:g} mm usable area of the {bw:g} x {bd:g} mm bed"
    # one part alone larger than the plate?
    for name, w, d in ((n, w - spacing, d - spacing) for n, w, d in rects):
        fits = (w <= uw and d <= ud) or (rotate and d <= uw and w <= ud)
        if not fits:
            over = min(max(w - uw, d - ud), max(d - uw, w - ud) if rotate else float("inf"))
            raise PlateError(f"plate: part '{name}' ({w:.1f} x {d:.1f} mm) does not fit the "
                             f"{usable_txt} by {over:.1f} mm")

    packed, axis, limit, over = _best_packing(rects, uw, ud, spacing, rotate)
    if over > 1e-9:
        dim = "depth (y)" if axis == 0 else "width (x)"
        beyond = [n for n, x, y, w, h, _ in packed
                  if ((y + h) if axis == 0 else (x + w)) > limit + 1e-9]
        raise PlateError(
            f"plate: {len(footprints)} parts (with {spacing:g} mm spacing) do not fit the "
            f"{usable_txt}: the best layout needs {over:.1f} mm more {dim}; not placed: "
            + ", ".join(f"'{n}'" for n in beyond))

    # centre the layout on the bed
    sx0 = min(x for _, x, _, _, _, _ in packed)
    sy0 = min(y for _, _, y, _, _, _ in packed)
    sx1 = max(x + w - spacing for _, x, _, w, _, _ in packed)
    sy1 = max(y + h - spacing for _, _, y, _, h, _ in packed)
    ox = (bw - (sx1 - sx0)) / 2.0 - sx0
    oy = (bd - (sy1 - sy0)) / 2.0 - sy0
    placements = [Placement(n, x + ox, y + oy, w - spacing, h - spacing, r)
                  for n, x, y, w, h, r in packed]
    order = {n: i for i, n in enumerate(footprints)}
    placements.sort(key=lambda p: order[p.name])
    return PlateLayout(placements=placements, bed=(bw, bd), usable=(ex, ey, bw - ex, bd - ey),
                       spacing=spacing, extent=(sx0 + ox, sy0 + oy, sx1 + ox, sy1 + oy))


# --- meshes' bounds -> transforms -----------------------------------------------------------

def footprint(bounds: Bounds) -> tuple[float, float]:
    """(x extent, y extent) of a part's bounds ((min xyz), (max xyz))."""
    (x0, y0, _), (x1, y1, _) = bounds
    return (float(x1) - float(x0), float(y1) - float(y0))


def transform(p: Placement, bounds: Bounds) -> list[list[float]]:
    """4x4 (row-major) taking the part from its own frame onto the plate at ``p``, z min = 0."""
    (x0, y0, z0), (x1, y1, _) = ((float(v) for v in b) for b in bounds)
    if p.rotated:
        # (x, y) -> (-y, x) about z; the rotated footprint's min corner is (-y1, x0)
        return [[0.0, -1.0, 0.0, p.x + y1],
                [1.0, 0.0, 0.0, p.y - x0],
                [0.0, 0.0, 1.0, -z0],
                [0.0, 0.0, 0.0, 1.0]]
    return [[1.0, 0.0, 0.0, p.x - x0],
            [0.0, 1.0, 0.0, p.y - y0],
            [0.0, 0.0, 1.0, -z0],
            [0.0, 0.0, 0.0, 1.0]]


def arrange_bounds(bounds: Mapping[str, Bounds], *,
                   height: float = C.ULTIMAKER2P_BUILD_MM[2], **kw: Any
                   ) -> tuple[PlateLayout, dict[str, list[list[float]]]]:
    """Arrange parts given by their 3-D bounds; returns the layout and name -> 4x4 transform."""
    for name, b in bounds.items():
        h = float(b[1][2]) - float(b[0][2])
        if h > height:
            raise PlateError(f"plate: part '{name}' is {h:.1f} mm tall, over the "
                             f"{height:g} mm build height by {h - height:.1f} mm")
    layout = arrange({n: footprint(b) for n, b in bounds.items()}, **kw)
    return layout, {p.name: transform(p, bounds[p.name]) for p in layout.placements}
