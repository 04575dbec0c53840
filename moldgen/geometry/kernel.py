"""Thin manifold3d helpers: explicit polygons only, kernel status checked after every step.

Every circle here is an explicit polygon from :mod:`moldgen.geometry.tessellation`; nothing
relies on manifold3d's circle resolution (process-global before 4.0, per call since).

The project is on manifold3d 4.0; the few calls whose spelling changed from 3.5 (the
cross-section fill rule, errors raised rather than left in ``status()``) go through this
module, which still runs on 3.5 so that an environment with 3.5 keeps working while it moves.
"""

from __future__ import annotations

import contextlib
from typing import Iterator, Sequence

import manifold3d as m3d
import numpy as np

from moldgen.files.checks import kernel
from moldgen.geometry.tessellation import circle_polygon

#: Vertices closer than this are merged (manifold ``simplify``) before export: 1e-4 mm is 600x
#: below the finest layer and ~7x the float32 spacing at 200 mm (1.5e-5 mm), so two distinct
#: vertices can no longer round to the same float32 point in the STL (which turns triangles
#: into zero-area slivers and breaks watertightness when a slicer re-reads the file).
MESH_SNAP_MM = 1e-4

Manifold = m3d.Manifold
CrossSection = m3d.CrossSection

#: 4.0 raises this from the calls that evaluate a failed Manifold (3.5: none, the status only).
ManifoldError: type[Exception] | tuple[()] = getattr(m3d, "ManifoldError", ())


@contextlib.contextmanager
def raised_as(part: str, step: str) -> Iterator[None]:
    """A kernel error raised inside (manifold3d 4) as the GeometryError that
    :func:`moldgen.files.checks.kernel` raises for the same status (3.5)."""
    try:
        yield
    except ManifoldError as exc:
        from moldgen.errors import GeometryError

        raise GeometryError(part, f"kernel status after {step}",
                            str(getattr(exc, "code", exc))) from None


def cross_section(polys: Sequence[np.ndarray]) -> CrossSection:
    """A CrossSection from counter-clockwise outer contours (clockwise ones are holes): the
    Positive fill rule, 4.0's default and 3.5's ``FillRule.Positive``."""
    contours = [np.ascontiguousarray(p, dtype=np.float64) for p in polys]
    if hasattr(m3d, "FillRule"):  # manifold3d < 4
        return CrossSection(contours, m3d.FillRule.Positive)
    return CrossSection(contours)


def prism(section: CrossSection, z0: float, z1: float, part: str, step: str) -> Manifold:
    """Extrude a cross-section from z0 to z1."""
    if section.is_empty():
        from moldgen.errors import GeometryError

        raise GeometryError(part, f"kernel status after {step}", "empty cross-section")
    with raised_as(part, step):
        solid = section.extrude(z1 - z0).translate((0.0, 0.0, z0))
        return kernel(solid, part, step)


def cylinder(radius: float, z0: float, z1: float, tol: float, part: str, step: str,
             center: tuple[float, float] = (0.0, 0.0), n: int | None = None) -> Manifold:
    """Area-equal polygonal cylinder (explicit segment count from the chord tolerance, or n)."""
    return prism(cross_section([circle_polygon(radius, tol, center, n=n)]), z0, z1, part, step)


def from_arrays(vertices: np.ndarray, faces: np.ndarray, part: str, step: str) -> Manifold:
    """A Manifold from an indexed triangle mesh (float64); raises if it is not a 2-manifold."""
    mesh = m3d.Mesh64(vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
                      tri_verts=np.ascontiguousarray(faces, dtype=np.uint64))
    with raised_as(part, step):
        return kernel(Manifold(mesh), part, step)


def union(solids: Sequence[Manifold], part: str, step: str) -> Manifold:
    with raised_as(part, step):
        return kernel(Manifold.batch_boolean(list(solids), m3d.OpType.Add), part, step)


def difference(a: Manifold, cutters: Sequence[Manifold], part: str, step: str) -> Manifold:
    with raised_as(part, step):
        return kernel(Manifold.batch_boolean([a, *cutters], m3d.OpType.Subtract), part, step)


def intersection(a: Manifold, b: Manifold, part: str, step: str,
                 allow_empty: bool = False) -> Manifold:
    with raised_as(part, step):
        return kernel(a ^ b, part, step, allow_empty=allow_empty)


def snap(solid: Manifold, part: str) -> Manifold:
    """Collapse edges shorter than MESH_SNAP_MM (and sliver triangles) before float32 export.

    CSG leaves intersection vertices arbitrarily close to existing ones (an edge of one solid
    crossing a face a hair from another vertex). Distinct in float64, such pairs round to the
    same float32 point in an STL and the triangles between them become zero-area slivers; a
    slicer's reader then merges them and the mesh is no longer watertight. Simplifying to a
    tolerance well above float32 spacing (yet far below a layer) removes the pairs.
    """
    step = "snap (simplify to MESH_SNAP_MM)"
    with raised_as(part, step):
        return kernel(solid.simplify(MESH_SNAP_MM), part, step)


def to_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    """(vertices float64 (n, 3), faces int64 (m, 3))."""
    mesh = solid.to_mesh64()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(mesh.tri_verts, dtype=np.int64)
    return v, f


def float32_arrays(solid: Manifold) -> tuple[np.ndarray, np.ndarray]:
    """Vertices rounded to float32 (what every STL holds), faces; exactly what is exported."""
    v, f = to_arrays(solid)
    return v.astype(np.float32), f


def frustum(r0: float, r1: float, z0: float, z1: float, tol: float, part: str, step: str
            ) -> Manifold:
    """Area-equal polygonal cone frustum on the z axis: radius r0 at z0, r1 at z1 (drafted
    cup walls and cores); segment count from the chord tolerance at the larger radius."""
    n = None
    from moldgen.geometry.tessellation import circle_segments

    n = circle_segments(max(r0, r1), tol)
    base = cross_section([circle_polygon(r0, tol, n=n)])
    with raised_as(part, step):
        solid = base.extrude(z1 - z0, scale_top=(r1 / r0, r1 / r0)).translate((0.0, 0.0, z0))
        return kernel(solid, part, step)


def hull(points: np.ndarray, part: str, step: str) -> Manifold:
    """Convex hull of 3-D points (drafted blocks: a rectangle and its grown copy)."""
    with raised_as(part, step):
        return kernel(Manifold.hull_points(np.ascontiguousarray(points, dtype=np.float64)),
                      part, step)


def along_matrix(origin, direction) -> np.ndarray:
    """3x4 matrix turning +z to the horizontal unit ``direction`` (x, y) -- +x to straight down,
    +y to the horizontal left of it -- then moving the origin to ``origin`` (x, y, z)."""
    dx, dy = float(direction[0]), float(direction[1])
    return np.array([[0.0, -dy, dx, float(origin[0])],
                     [0.0, dx, dy, float(origin[1])],
                     [-1.0, 0.0, 0.0, float(origin[2])]])


def along(solid: Manifold, origin, direction) -> Manifold:
    """``solid`` (built along +z) placed by :func:`along_matrix`."""
    return solid.transform(along_matrix(origin, direction))


def bore(radius: float, origin, direction, length: float, tol: float, part: str, step: str,
         n: int | None = None) -> Manifold:
    """A horizontal cylinder from ``origin`` (x, y, z) along ``direction`` for ``length``."""
    with raised_as(part, step):
        return kernel(along(cylinder(radius, 0.0, length, tol, part, step, n=n), origin,
                            direction), part, step)


def pin_segments(radius: float, tol: float) -> int:
    """Segments shared by a round pin and the press-fit holes it goes into: even, so the n-gon
    is the same whichever way along the axis it was built, and one count for all, so a hole
    whose radius is smaller than the pin's lies inside the pin's polygon everywhere."""
    from moldgen.geometry.tessellation import circle_segments

    n = circle_segments(radius, tol)
    return n + (n % 2)
