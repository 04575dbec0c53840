"""Printability check of any STL or 3MF file (``moldgen check FILE``), ours or not.

Per object (an STL is one object; a 3MF has one per mesh placed in its build): watertight, no
degenerate triangles, consistent winding and outward orientation, bodies per object; for the file:
fits the Ultimaker 2+ build volume; warnings (which never fail) for walls thinner than three
extrusion lines (3 x 0.4 mm), from a sampled thickness estimate.

The array-level checks (watertight, degenerate triangles, bodies) are moldgen.files.checks', the same the
build runs on every part; this module adds reading files, winding/orientation, the build-volume fit
of a whole file and the thickness estimate. trimesh and numpy are imported inside the functions.
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from moldgen import constants as C
from moldgen.errors import MoldgenError
from moldgen.files.gcode import GCODE_VOLUME_EPS_MM

#: Surface samples of the thin-wall estimate: ~0.5 mm spacing on a mould-sized part
#: (~50,000 mm^2), a couple of seconds; larger parts are sampled more coarsely.
THICKNESS_MAX_SAMPLES = 200_000
#: A thin patch smaller than this (mm^2) is sampling noise at sharp edges, not a wall worth a
#: warning: 4 mm^2 is the face of a 1 x 4 mm fin, about 25 samples at 0.4 mm spacing.
THIN_AREA_MIN_MM2 = 4.0

SUFFIXES = (".stl", ".3mf")


@dataclass
class ObjectReport:
    name: str
    triangles: int
    bodies: int
    volume_mm3: float
    size_mm: tuple[float, float, float]
    defects: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    min_thickness_mm: float | None = None


@dataclass
class FileReport:
    path: str
    objects: list[ObjectReport]
    size_mm: tuple[float, float, float]
    defects: list[str] = field(default_factory=list)  #: file-level and per-object, named
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.defects

    def to_dict(self) -> dict[str, Any]:
        return {
            "path": self.path, "ok": self.ok, "size_mm": list(self.size_mm),
            "defects": self.defects, "warnings": self.warnings,
            "objects": [{"name": o.name, "triangles": o.triangles, "bodies": o.bodies,
                         "volume_mm3": o.volume_mm3, "size_mm": list(o.size_mm),
                         "min_thickness_mm": o.min_thickness_mm,
                         "defects": o.defects, "warnings": o.warnings} for o in self.objects],
        }


# --- reading --------------------------------------------------------------------------------

def load_objects(path: str | os.PathLike) -> list[tuple[str, Any]]:
    """(name, trimesh.Trimesh in file/world coordinates) per object; MoldgenError if unreadable.

    The bytes are looked at first (:func:`moldgen.files.fileformat.format_problem`), so a file that
    is not an STL/3MF is named as such in one line instead of reaching the mesh reader.
    """
    p = Path(path)
    kind = p.suffix.lower()[1:]
    if p.suffix.lower() not in SUFFIXES:
        raise MoldgenError(f"check: {p} is not an STL or 3MF file (allowed: "
                           + ", ".join(SUFFIXES) + ")")
    if not p.is_file():
        raise MoldgenError(f"check: file {p} does not exist")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise MoldgenError(f"check: cannot read {p}: {exc.strerror or exc}") from None
    if not data:
        raise MoldgenError(f"check: {p} is empty (0 bytes)")
    from moldgen.files import fileformat

    problem = fileformat.format_problem(data, kind)
    if problem:
        raise MoldgenError(f"check: {p} {problem}")
    if kind == "stl" and not fileformat.is_binary_stl(data):
        data = fileformat.text(data).encode("utf-8")  # ASCII STL, given to the reader as UTF-8
    import trimesh

    try:
        scene = trimesh.load_scene(io.BytesIO(data), file_type=kind)
    except ImportError as exc:  # a reader's own dependency is missing: say which
        raise MoldgenError(f"check: reading {p} needs the Python package '{exc.name}', which "
                           "is not installed") from None
    except Exception as exc:  # trimesh raises many types on corrupt files
        raise MoldgenError(f"check: cannot read {p} as {kind.upper()}: "
                           f"{type(exc).__name__}: {exc}") from None
    objects = []
    for node in scene.graph.nodes_geometry:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh):
            continue
        mesh = geom.copy()
        mesh.apply_transform(transform)
        objects.append((str(node), mesh))
    if not objects:
        raise MoldgenError(f"check: {p} holds no triangle mesh")
    return objects


# --- checks this module adds ----------------------------------------------------------------

def winding_defects(mesh: Any) -> list[str]:
    """Inconsistent winding (an edge traversed twice the same way) and inside-out orientation,
    from moldgen.files.checks' edge report and signed volume."""
    from moldgen.files import checks

    if len(mesh.faces) == 0:
        return []
    bad = checks.edge_report(mesh.faces)["misoriented_edges"]
    if bad:
        return [f"inconsistent winding: {bad} edges used twice in the same direction "
                "(flipped triangles)"]
    vol = checks.signed_volume(mesh.vertices, mesh.faces)
    if vol < 0:
        return [f"inside out: the triangles face inward (signed volume {vol:.1f} mm^3)"]
    return []


def thickness_samples(mesh: Any, limit: float = C.MIN_MOULD_WALL_MM, *,
                      max_samples: int = THICKNESS_MAX_SAMPLES, seed: int = 0
                      ) -> tuple[Any, Any, float]:
    """Sampled local wall thickness below ``limit``.

    Samples the surface (area-uniform, spacing ``s`` = max(0.4 limit, sqrt(area/max_samples)));
    for each sample p with outward normal n, the thickness is the smallest distance t along -n to
    another sample q that faces the other way (n_q . n < -cos 30 deg) and lies within s of the
    inward ray. Returns (points, thicknesses) of the samples with t < ``limit`` and ``s``.
    """
    import numpy as np
    from scipy.spatial import cKDTree

    area = float(mesh.area)
    if area <= 0 or len(mesh.faces) == 0:
        return np.empty((0, 3)), np.empty(0), 0.0
    s = max(0.4 * limit, float(np.sqrt(area / max_samples)))
    n = int(min(max_samples, max(200, area / (s * s))))
    import trimesh

    pts, fidx = trimesh.sample.sample_surface(mesh, n, seed=seed)
    nrm = mesh.face_normals[fidx]
    tree = cKDTree(pts)
    radius = float(np.hypot(limit, s))
    pairs = tree.query_pairs(radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.empty((0, 3)), np.empty(0), s
    i, j = np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])
    facing = np.einsum("ij,ij->i", nrm[i], nrm[j]) < -np.cos(np.radians(30.0))
    i, j = i[facing], j[facing]
    d = pts[j] - pts[i]
    t = -np.einsum("ij,ij->i", d, nrm[i])  # depth along the inward ray
    lat = np.linalg.norm(d + t[:, None] * nrm[i], axis=1)
    hit = (t > 1e-6) & (t < limit) & (lat <= s)
    i, t = i[hit], t[hit]
    if len(i) == 0:
        return np.empty((0, 3)), np.empty(0), s
    best = np.full(len(pts), np.inf)
    np.minimum.at(best, i, t)
    thin = np.flatnonzero(np.isfinite(best))
    return pts[thin], best[thin], s


def thin_wall_warning(mesh: Any, limit: float = C.MIN_MOULD_WALL_MM) -> tuple[str | None,
                                                                              float | None]:
    """A warning when a noticeable patch of the surface lies on walls thinner than ``limit``."""
    import numpy as np

    pts, t, s = thickness_samples(mesh, limit)
    if len(t) == 0:
        return None, None
    thin_area = len(t) * s * s
    if thin_area < THIN_AREA_MIN_MM2:
        return None, float(t.min())
    k = int(np.argmin(t))
    x, y, z = pts[k]
    return (f"thin walls: ~{thin_area:.0f} mm^2 of the surface is on walls thinner than "
            f"{limit:g} mm (3 x {C.NOZZLE_MM:g} mm lines), thinnest ~{t[k]:.2f} mm near "
            f"({x:.1f}, {y:.1f}, {z:.1f}) mm (sampled estimate)"), float(t.min())


# --- the file check -------------------------------------------------------------------------

def _array_checks(name: str, mesh: Any) -> tuple[list[str], int]:
    """Watertight, degenerate triangles and body count, by moldgen.files.checks' array-level checks."""
    from moldgen.files import checks

    return checks.file_defects(mesh.vertices, mesh.faces), checks.body_count(mesh.faces)


def check_object(name: str, mesh: Any, *, thickness: bool = True) -> ObjectReport:
    import numpy as np

    ext = mesh.extents if len(mesh.faces) else np.zeros(3)
    rep = ObjectReport(name=name, triangles=int(len(mesh.faces)), bodies=0,
                       volume_mm3=0.0, size_mm=tuple(round(float(v), 3) for v in ext))
    if len(mesh.faces) == 0:
        rep.defects.append("empty: no triangles")
        return rep
    defects, rep.bodies = _array_checks(name, mesh)
    rep.defects += defects
    rep.defects += winding_defects(mesh)
    rep.volume_mm3 = round(abs(float(mesh.volume)), 3) if mesh.is_watertight else 0.0
    if rep.bodies > 1:
        rep.warnings.append(f"{rep.bodies} separate bodies in one object (fine for a plate of "
                            "parts; a single part should be one body)")
    if thickness and not rep.defects:
        warning, rep.min_thickness_mm = thin_wall_warning(mesh)
        if warning:
            rep.warnings.append(warning)
    return rep


def check_file(path: str | os.PathLike, *, volume=C.ULTIMAKER2P_BUILD_MM,
               thickness: bool = True) -> FileReport:
    """Check every object of an STL/3MF file; raises MoldgenError only if it cannot be read."""
    import numpy as np

    objects = load_objects(path)
    reports = [check_object(name, mesh, thickness=thickness) for name, mesh in objects]
    nonempty = [m for _, m in objects if len(m.faces)]
    if nonempty:
        lo = np.min([m.bounds[0] for m in nonempty], axis=0)
        hi = np.max([m.bounds[1] for m in nonempty], axis=0)
        size = tuple(round(float(v), 3) for v in hi - lo)
    else:
        size = (0.0, 0.0, 0.0)
    rep = FileReport(path=str(path), objects=reports, size_mm=size)
    multi = len(reports) > 1
    for o in reports:
        label = f"object '{o.name}': " if multi else ""
        rep.defects += [label + d for d in o.defects]
        rep.warnings += [label + w for w in o.warnings]
    rep.defects += volume_defects(size, volume)
    return rep


def volume_defects(size, volume=C.ULTIMAKER2P_BUILD_MM) -> list[str]:
    """The file's overall size against the build volume (x/y may be swapped: the bed is square
    for the Ultimaker 2+, and any slicer can turn a part by 90 degrees)."""
    sx, sy, sz = size
    vx, vy, vz = volume
    eps = GCODE_VOLUME_EPS_MM
    fits_xy = (sx <= vx + eps and sy <= vy + eps) or (sy <= vx + eps and sx <= vy + eps)
    out = []
    vtxt = " x ".join(f"{v:g}" for v in volume)
    if not fits_xy:
        over = min(max(sx - vx, sy - vy), max(sy - vx, sx - vy))
        out.append(f"does not fit the Ultimaker 2+ build volume ({vtxt} mm): footprint "
                   f"{sx:.1f} x {sy:.1f} mm is {over:.1f} mm too large")
    if sz > vz + eps:
        out.append(f"does not fit the Ultimaker 2+ build volume ({vtxt} mm): {sz:.1f} mm tall, "
                   f"{sz - vz:.1f} mm over the {vz:g} mm build height")
    return out


def format_report(rep: FileReport) -> str:
    """Human-readable report: one line per object, then each defect and warning."""
    lines = [f"{rep.path}: {len(rep.objects)} object(s), size "
             + " x ".join(f"{v:.1f}" for v in rep.size_mm) + " mm"]
    for o in rep.objects:
        thick = (f", thinnest wall ~{o.min_thickness_mm:.2f} mm"
                 if o.min_thickness_mm is not None else "")
        lines.append(f"  {o.name}: {o.triangles} triangles, {o.bodies} body(ies), "
                     f"volume {o.volume_mm3:.1f} mm^3{thick}")
    lines += [f"DEFECT: {d}" for d in rep.defects]
    lines += [f"warning: {w}" for w in rep.warnings]
    if rep.ok:
        lines.append("OK: watertight, consistent winding, no degenerate triangles, fits the "
                     "Ultimaker 2+" + (f" ({len(rep.warnings)} warning(s))" if rep.warnings
                                       else ""))
    else:
        lines.append(f"FAIL: {len(rep.defects)} defect(s)")
    return "\n".join(lines)
