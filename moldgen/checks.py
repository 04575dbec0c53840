"""Checks on every part: the CAD kernel's status after each CSG step, and mesh-level checks.

The mesh-level checks are plain functions over ``(vertices, faces)`` arrays, so ``moldgen check
FILE`` can run them on any STL/3MF. :func:`check_mesh` runs them all and raises
:class:`~moldgen.errors.GeometryError` naming the part and the failed check; the STL round trip
(:func:`check_stl_roundtrip`) re-reads a written binary STL the way a slicer does
(``trimesh.load(..., process=True)``: float32 coordinates, identical vertices merged) and checks
it again -- float32 rounding can merge distinct, near-coincident vertices into zero-area
triangles that break watertightness.

Importing this module is cheap (numpy only); manifold3d and trimesh are imported by the
functions that need them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from moldgen import constants as C
from moldgen.errors import GeometryError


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
    """Connected components of the face graph (via shared vertices)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    f = np.asarray(faces, dtype=np.int64)
    if len(f) == 0:
        return 0
    used = np.unique(f)
    n = int(n_vertices or (used.max() + 1))
    rows = np.concatenate([f[:, 0], f[:, 1]])
    cols = np.concatenate([f[:, 1], f[:, 2]])
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, labels = connected_components(g, directed=False)
    return int(len(np.unique(labels[used])))


def count_bodies(faces: np.ndarray) -> int:
    """Connected bodies of a mesh (alias of :func:`body_count` for ``moldgen check``)."""
    return body_count(faces)


def file_defects(vertices: np.ndarray, faces: np.ndarray,
                 min_area: float = C.DEGENERATE_AREA_MM2) -> list[str]:
    """Printability defects of any mesh as messages (empty list: none found).

    Watertightness (every edge in exactly two triangles) and zero-area triangles -- the checks
    the build runs on every part, for ``moldgen check FILE`` on files from anywhere. The mesh
    should have identical vertices merged (as trimesh's ``process=True`` does).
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
    n_v = len(np.unique(f))
    n_e = edge_report(f)["edges"]
    chi = n_v - n_e + len(f)
    return (2 - chi) // 2


def merge_vertices(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge exactly identical vertices (what an STL reader does with its triangle soup)."""
    v = np.asarray(vertices)
    uniq, inv = np.unique(v, axis=0, return_inverse=True)
    return uniq, inv.reshape(-1)[np.asarray(faces)]


@dataclass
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
               min_area: float = C.DEGENERATE_AREA_MM2, stage: str = "") -> MeshStats:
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
    used = v[np.unique(f)]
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


def read_stl(path_or_file: Any) -> tuple[np.ndarray, np.ndarray]:
    """Read an STL the way slicers do (trimesh, ``process=True``: identical vertices merged)."""
    import trimesh

    mesh = trimesh.load(path_or_file, file_type="stl", process=True, force="mesh")
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def check_stl_roundtrip(path_or_file: Any, part: str, **kwargs: Any) -> MeshStats:
    """Re-read a written binary STL with trimesh and run :func:`check_mesh` on it.

    Also asks trimesh itself (``is_watertight`` / ``is_winding_consistent``), since that is
    the reader slicers' behaviour is modelled on.
    """
    import trimesh

    mesh = trimesh.load(path_or_file, file_type="stl", process=True, force="mesh")
    stats = check_mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), part,
                       stage="after STL re-read", **kwargs)
    if not mesh.is_watertight:
        raise GeometryError(part, "watertight (after STL re-read)", "trimesh: not watertight")
    if not mesh.is_winding_consistent:
        raise GeometryError(part, "consistent winding (after STL re-read)",
                            "trimesh: inconsistent winding")
    return stats
