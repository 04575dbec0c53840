"""Checks on every part: the CAD kernel's status after each CSG step, and mesh-level checks.

The mesh-level checks are plain numpy functions over ``(vertices, faces)`` arrays, so ``moldgen
check FILE`` can run them on any STL/3MF. :func:`check_mesh` runs them all and raises
:class:`~moldgen.errors.GeometryError` naming the part and the failed check; the STL round trip
(:func:`check_stl_roundtrip`) re-reads the written binary STL the way a slicer does (float32
coordinates, corners with identical coordinates merged: :func:`moldgen.files.stl.weld`) and checks it
again -- float32 rounding can merge distinct, near-coincident vertices into zero-area triangles
that break watertightness.

Importing this module is cheap (numpy only); manifold3d is imported by :func:`kernel`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from moldgen import constants as C
from moldgen.errors import GeometryError

#: Triangles whose area is below this (mm^2) count as degenerate: well under any printable
#: feature (0.4 mm x 0.06 mm = 0.024 mm^2) yet above float32 round-off on a 200 mm part.
DEGENERATE_AREA_MM2 = 1e-9


# --- kernel -----------------------------------------------------------------------------------
def kernel(m: Any, part: str, step: str, allow_empty: bool = False) -> Any:
    """Return ``m`` if the CSG step left a valid, non-empty Manifold, else raise.

    manifold3d does not raise on failure: it returns an empty Manifold whose ``status()`` says
    why. Call this after every construction or boolean.
    """
    import manifold3d

    status = m.status()
    if status != manifold3d.Error.NoError:
        raise GeometryError(part, f"kernel status after {step}", str(status))
    if not allow_empty and m.is_empty():
        raise GeometryError(part, f"kernel status after {step}", "empty result")
    return m


# --- mesh-level checks ----------------------------------------------------------------------
def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    cr = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    return 0.5 * np.linalg.norm(cr, axis=1)


def signed_volume(vertices: np.ndarray, faces: np.ndarray) -> float:
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    return float(np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6.0)


def edge_report(faces: np.ndarray) -> dict[str, int]:
    """Counts of boundary edges (used once), non-manifold edges (> 2) and mis-oriented edges.

    A closed, consistently oriented 2-manifold has every undirected edge in exactly two faces
    and every directed edge exactly once.
    """
    f = np.asarray(faces, dtype=np.int64)
    n = int(f.max()) + 1 if len(f) else 1
    a = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])
    b = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    directed = np.sort(a * n + b)  # 1-D keys: much faster than unique(axis=0)
    und = np.sort(np.minimum(a, b) * n + np.maximum(a, b))
    counts = _run_lengths(und)
    dcounts = _run_lengths(directed)
    return {
        "boundary_edges": int((counts == 1).sum()),
        "nonmanifold_edges": int((counts > 2).sum()),
        "misoriented_edges": int((dcounts > 1).sum()),
        "edges": int(len(counts)),
    }


def _run_lengths(sorted_keys: np.ndarray) -> np.ndarray:
    if len(sorted_keys) == 0:
        return np.zeros(0, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]]))
    return np.diff(np.concatenate([starts, [len(sorted_keys)]]))


def body_count(faces: np.ndarray, n_vertices: int | None = None) -> int:
    """Connected components of the face graph (faces sharing a vertex are connected)."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if len(f) == 0:
        return 0
    n = int(n_vertices or 0) or int(f.max()) + 1
    labels = _components(n, np.concatenate([f[:, 0], f[:, 1]]),
                         np.concatenate([f[:, 1], f[:, 2]]))
    used = used_vertices(f, n)
    return int(np.count_nonzero(labels[used] == np.flatnonzero(used)))  # roots of used vertices


def used_vertices(faces: np.ndarray, n_vertices: int | None = None) -> np.ndarray:
    """Boolean mask of the vertices some face uses (``np.unique`` without its numpy.ma import)."""
    f = np.asarray(faces, dtype=np.int64).ravel()
    n = int(n_vertices or 0) or (int(f.max()) + 1 if len(f) else 0)
    mask = np.zeros(n, dtype=bool)
    mask[f] = True
    return mask


def _components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component label (its smallest vertex) of each of ``n`` vertices joined by edges a-b.

    Label propagation with pointer jumping: each round hooks every root to the smallest root
    it shares an edge with, then shortcuts every label to its root, so the roots of a component
    at least halve per round. An edge whose ends share a root keeps sharing it: it is dropped.
    """
    lab = np.arange(n)
    while True:
        la, lb = lab[a], lab[b]
        differ = la != lb
        if not differ.any():
            return lab
        a, b, la, lb = a[differ], b[differ], la[differ], lb[differ]
        np.minimum.at(lab, np.maximum(la, lb), np.minimum(la, lb))
        while True:
            nxt = lab[lab]
            if np.array_equal(nxt, lab):
                break
            lab = nxt


def file_defects(vertices: np.ndarray, faces: np.ndarray,
                 min_area: float = DEGENERATE_AREA_MM2) -> list[str]:
    """Printability defects of any mesh as messages (empty list: none found).

    Watertightness (every edge in exactly two triangles) and zero-area triangles -- the checks
    the build runs on every part, for ``moldgen check FILE`` on files from anywhere. The mesh
    should have identical vertices merged (as every STL reader does: :func:`moldgen.files.stl.weld`).
    """
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return ["empty: no triangles"]
    out = []
    er = edge_report(f)
    if er["boundary_edges"] or er["nonmanifold_edges"]:
        out.append(f"not watertight: {er['boundary_edges']} open edges, "
                   f"{er['nonmanifold_edges']} edges shared by more than two triangles")
    areas = triangle_areas(vertices, f)
    n_bad = int((areas < min_area).sum())
    if n_bad:
        out.append(f"{n_bad} degenerate (zero-area, < {min_area:g} mm^2) triangles")
    return out


def genus(vertices: np.ndarray, faces: np.ndarray) -> int:
    """Genus of a closed single-body mesh from its Euler characteristic V - E + F = 2 - 2g."""
    f = np.asarray(faces, dtype=np.int64)
    n_v = int(np.count_nonzero(used_vertices(f)))
    n_e = edge_report(f)["edges"]
    chi = n_v - n_e + len(f)
    return (2 - chi) // 2


@dataclass(frozen=True)
class MeshStats:
    triangles: int
    volume_mm3: float
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    bodies: int
    genus: int
    min_area_mm2: float

    @property
    def bbox_mm(self) -> list[list[float]]:
        return [list(self.bbox_min), list(self.bbox_max)]

    @property
    def extent_mm(self) -> tuple[float, float, float]:
        return tuple(float(b - a) for a, b in zip(self.bbox_min, self.bbox_max))


def check_mesh(vertices: np.ndarray, faces: np.ndarray, part: str, *,
               expected_genus: int | None = 0, expected_bodies: int = 1,
               build_volume: tuple[float, float, float] = C.ULTIMAKER2P_BUILD_MM,
               min_area: float = DEGENERATE_AREA_MM2, stage: str = "") -> MeshStats:
    """Run every mesh-level check; raise GeometryError(part, check) on the first failure.

    Checks: non-empty, watertight (no boundary edges), manifold and consistently oriented edges,
    no zero-area triangles, one body (``expected_bodies``), genus, positive volume, extent within
    the build volume (the part may be rotated about z on the bed, so x/y are compared sorted).
    """
    where = f" ({stage})" if stage else ""
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        raise GeometryError(part, "non-empty" + where, "no triangles")
    er = edge_report(f)
    if er["boundary_edges"] or er["nonmanifold_edges"]:
        raise GeometryError(part, "watertight" + where,
                            f"{er['boundary_edges']} open and {er['nonmanifold_edges']} "
                            "non-manifold edges")
    if er["misoriented_edges"]:
        raise GeometryError(part, "consistent winding" + where,
                            f"{er['misoriented_edges']} edges used twice in one direction")
    areas = triangle_areas(v, f)
    n_bad = int((areas < min_area).sum())
    if n_bad:
        raise GeometryError(part, "no zero-area triangles" + where,
                            f"{n_bad} triangles under {min_area:g} mm^2")
    bodies = body_count(f, len(v))
    if bodies != expected_bodies:
        raise GeometryError(part, "one body" + where,
                            f"{bodies} disconnected bodies (expected {expected_bodies})")
    g = genus(v, f) if expected_bodies == 1 else -1
    if expected_genus is not None and expected_bodies == 1 and g != expected_genus:
        raise GeometryError(part, "genus" + where, f"genus {g}, expected {expected_genus}")
    vol = signed_volume(v, f)
    if not vol > 0:
        raise GeometryError(part, "positive volume" + where, f"volume {vol:g} mm^3")
    used = v[used_vertices(f, len(v))]
    lo, hi = used.min(axis=0), used.max(axis=0)
    ext = hi - lo
    bx = sorted(build_volume[:2])
    ex = sorted(ext[:2].tolist())
    if ex[0] > bx[0] or ex[1] > bx[1] or ext[2] > build_volume[2]:
        raise GeometryError(part, "build volume" + where,
                            f"extent {ext[0]:.1f} x {ext[1]:.1f} x {ext[2]:.1f} mm exceeds the "
                            f"Ultimaker 2+ ({build_volume[0]:g} x {build_volume[1]:g} x "
                            f"{build_volume[2]:g} mm)")
    return MeshStats(triangles=int(len(f)), volume_mm3=vol,
                     bbox_min=tuple(float(x) for x in lo), bbox_max=tuple(float(x) for x in hi),
                     bodies=bodies, genus=g, min_area_mm2=float(areas.min()))


def check_stl_roundtrip(source: Any, part: str, **kwargs: Any) -> MeshStats:
    """Re-read a binary STL as a slicer does and run :func:`check_mesh` on the welded mesh.

    ``source``: the bytes, a binary file object, or a path. The bytes must be a complete binary
    STL (84 + 50 m bytes for the m triangles the header declares); the corners are merged where
    their float32 coordinates are equal (:func:`moldgen.files.stl.weld`). ``kwargs`` go to
    :func:`check_mesh` (``expected_genus``, ``expected_bodies``, ...).
    """
    from moldgen.files import stl

    data = _read_source(source)
    try:
        v, f = stl.read_welded(data)
    except stl.STLFormatError as exc:
        raise GeometryError(part, "binary STL (after STL re-read)", str(exc)) from None
    return check_mesh(v, f, part, stage="after STL re-read", **kwargs)


def _read_source(source: Any) -> bytes:
    if isinstance(source, (bytes, bytearray, memoryview)):
        return bytes(source)
    if hasattr(source, "read"):
        return source.read()
    with open(source, "rb") as fh:
        return fh.read()
