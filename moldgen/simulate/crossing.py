"""Whether the deformed section is still a valid, resolved shape: the first place where its
boundary (the vertex polylines of :func:`moldgen.simulate.state.outline`) crosses itself.

A crossing means either contact (a ballooning skin meeting another part of the section or
the axis -- contact is not modelled) or a skin so thin against the length of its elements that
the elements' chords cross (the mesh no longer resolves it). Either way the FE state is not a
trustworthy answer, so the continuation stops before it (moldgen.simulate.run).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

#: crossings closer than this fraction of a segment to its ends are its neighbours' shared
#: vertices, not crossings
_END_TOL = 1e-9


def first_crossing(outline) -> tuple[float, float] | None:
    """(r, z) in mm of a point where two non-adjacent boundary segments of ``outline`` (a tuple
    of closed loops ((r...), (z...))) cross, or None if the boundary is simple."""
    ends = []
    for r, z in outline:
        p = np.column_stack([np.asarray(r, float), np.asarray(z, float)])
        ends.append(np.stack([p, np.roll(p, -1, axis=0)], axis=1))
    if not ends:
        return None
    seg = np.concatenate(ends)                       # (n, 2, 2): start, end
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    lo, hi = seg.min(axis=1), seg.max(axis=1)
    i, j = _pairs(len(seg))
    # bounding boxes first (cheap), then the exact test on the pairs whose boxes overlap
    near = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
    i, j = i[near], j[near]
    if not len(i):
        return None
    cross = lambda u, v: u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]  # noqa: E731
    den = cross(d[i], d[j])
    w = a[j] - a[i]
    ok = np.abs(den) > 1e-300
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(ok, cross(w, d[j]) / np.where(ok, den, 1.0), -1.0)
        u = np.where(ok, cross(w, d[i]) / np.where(ok, den, 1.0), -1.0)
    hit = ok & (t > _END_TOL) & (t < 1 - _END_TOL) & (u > _END_TOL) & (u < 1 - _END_TOL)
    if not hit.any():
        return None
    k = int(np.argmax(hit))
    r, z = a[i[k]] + t[k] * d[i[k]]
    return float(r), float(z)


@lru_cache(maxsize=8)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs i < j of n segments (the mesh's boundary count does not change)."""
    return np.triu_indices(n, 1)
