"""Scan G-code for what it really does: layers with extrusion, the extrusion's bounding box, and
the extrusion moves that leave the build volume.

Independent of the slicer's own log (CuraEngine exits 0 and reports layers even when nothing is
extruded, or when parts reach outside the bed); :func:`moldgen.files.slicer.slice_stl` checks its
G-code with :func:`scan_gcode`. Only the standard library is imported here.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Sequence

from moldgen import constants as C

#: G-code coordinates are printed to 3 decimals (CuraEngine); a move this far outside the build
#: volume is still round-off, not a part that does not fit.
GCODE_VOLUME_EPS_MM = 1e-3


@dataclass
class GcodeStats:
    """What the G-code itself says (independent of CuraEngine's log)."""

    layers: int = 0  #: ;LAYER: blocks holding at least one extrusion move
    layer_markers: int = 0
    extrusion_moves: int = 0
    #: min/max (x, y, z) over the endpoints of the extrusion moves, mm; None without extrusion
    bbox_min: tuple[float, float, float] | None = None
    bbox_max: tuple[float, float, float] | None = None
    outside: int = 0  #: extrusion moves with an end outside the build volume
    first_outside: list[str] = field(default_factory=list)  #: up to 3 "line N: x y z"


def _words(code: list[str]):
    """(letter, value) of a G-code command's parameter words; non-numeric words are skipped."""
    for w in code[1:]:
        try:
            yield w[:1], float(w[1:])
        except ValueError:
            continue


class _Scan:
    """The state of a G-code scan: position, extruder, modes, and what it has found."""

    def __init__(self, volume: Sequence[float], eps: float):
        vx, vy, vz = (float(v) for v in volume)
        self.lo, self.hi = -eps, (vx + eps, vy + eps, vz + eps)
        self.st = GcodeStats()
        self.x = self.y = self.z = None  # current position (None = unknown)
        self.e = 0.0
        self.abs_xyz = self.abs_e = True
        self.layer_has_ext = False
        self.box_lo = [math.inf] * 3
        self.box_hi = [-math.inf] * 3

    def layer(self) -> None:
        self.st.layer_markers += 1
        self.end_layer()

    def end_layer(self) -> None:
        if self.layer_has_ext:
            self.st.layers += 1
        self.layer_has_ext = False

    def move(self, code: list[str], lineno: int) -> None:
        """G0/G1: a move; an extrusion move if it moves in X/Y and increases E."""
        nx, ny, nz, ne = self.x, self.y, self.z, None
        for k, v in _words(code):
            if k == "X":
                nx = v if self.abs_xyz or self.x is None else self.x + v
            elif k == "Y":
                ny = v if self.abs_xyz or self.y is None else self.y + v
            elif k == "Z":
                nz = v if self.abs_xyz or self.z is None else self.z + v
            elif k == "E":
                ne = v if self.abs_e else self.e + v
        extruding = ne is not None and ne > self.e + 1e-9
        if ne is not None:
            self.e = ne
        if extruding and ((nx, ny) != (self.x, self.y)) and nx is not None and ny is not None:
            self._extrusion(nx, ny, nz if nz is not None else 0.0, lineno)
        self.x, self.y, self.z = nx, ny, nz

    def _extrusion(self, nx: float, ny: float, zz: float, lineno: int) -> None:
        st = self.st
        st.extrusion_moves += 1
        self.layer_has_ext = True
        pts = [(nx, ny, zz)]
        if self.x is not None and self.y is not None:
            pts.append((self.x, self.y, zz))
        if any(not all(self.lo <= c <= h for c, h in zip(pt, self.hi)) for pt in pts):
            st.outside += 1
            if len(st.first_outside) < 3:
                st.first_outside.append(f"line {lineno}: X{nx:g} Y{ny:g} Z{zz:g}")
        for i, c in enumerate((nx, ny, zz)):
            self.box_lo[i], self.box_hi[i] = min(self.box_lo[i], c), max(self.box_hi[i], c)

    def set_position(self, code: list[str]) -> None:
        """G92: set the position or the extruder without moving."""
        for k, v in _words(code):
            if k == "E":
                self.e = v
            elif k in ("X", "Y", "Z"):
                setattr(self, k.lower(), v)

    def command(self, cmd: str, code: list[str], lineno: int) -> None:
        if cmd in ("G0", "G1", "G00", "G01"):
            self.move(code, lineno)
        elif cmd == "G92":
            self.set_position(code)
        elif cmd in ("G90", "G91"):
            self.abs_xyz = cmd == "G90"
        elif cmd == "G28":
            self.x = self.y = self.z = None
        elif cmd in ("M82", "M83"):
            self.abs_e = cmd == "M82"

    def result(self) -> GcodeStats:
        self.end_layer()
        if self.st.extrusion_moves:
            self.st.bbox_min, self.st.bbox_max = tuple(self.box_lo), tuple(self.box_hi)
        return self.st


def scan_gcode(path: str | os.PathLike, volume: Sequence[float] = C.ULTIMAKER2P_BUILD_MM,
               eps: float = GCODE_VOLUME_EPS_MM) -> GcodeStats:
    """Layers with extrusion, extrusion bbox and moves outside ``[0, volume]`` (mm).

    Follows G90/G91, M82/M83 and G92. An extrusion move is a G0/G1 that moves in X/Y and
    increases E; both its end points must lie inside the volume (a start point is checked only
    once known, i.e. after the first explicit coordinates following a G28 home).
    """
    scan = _Scan(volume, eps)
    with open(path, "r", encoding="ascii", errors="replace") as fh:
        for lineno, raw in enumerate(fh, 1):
            c0 = raw[:1]
            if c0 == ";":
                if raw.startswith(";LAYER:"):
                    scan.layer()
            elif c0 in ("G", "M"):
                code = raw.split(";", 1)[0].split()
                if code:
                    scan.command(code[0], code, lineno)
    return scan.result()
