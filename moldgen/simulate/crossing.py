"""Whether the deformed section is still a valid, resolved shape: the first place where its
boundary (the vertex polylines of :func:`moldgen.simulate.state.outline`) crosses itself.

A crossing means either contact (a ballooning skin meeting another part of the section or
the axis -- contact is not modelled) or a skin so thin against the length of its elements that
the elements' chords cross (the mesh no longer resolves it). Either way the FE state is not a
trustworthy answer, so the continuation stops before it (moldgen.simulate.run).
"""

from __future__ import annotations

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
    i, j = _overlapping_in_r(lo[:, 0], hi[:, 0])
    # bounding boxes first (cheap), then the exact test on the pairs whose boxes overlap
    near = (lo[i, 1] <= hi[j, 1]) & (lo[j, 1] <= hi[i, 1])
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


def _overlapping_in_r(lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """The index pairs i < j of the segments whose r-intervals [lo, hi] overlap, in the order
    of ``np.triu_indices`` (row by row), by a sweep over the intervals sorted by their start:
    O(n log n + pairs) in time and memory, where all n (n - 1) / 2 pairs of a long section's
    boundary (R = 1000 mm: ~6000 segments, 18e6 pairs, over 3 GB with their bounding boxes)
    would not fit."""
    n = len(lo)
    order = np.argsort(lo, kind="stable")
    stop = np.searchsorted(lo[order], hi[order], side="right")   # candidates: p+1 .. stop-1
    count = np.maximum(stop - np.arange(1, n + 1), 0)
    first = np.repeat(np.arange(n), count)
    second = first + 1 + np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    x, y = order[first], order[second]
    i, j = np.minimum(x, y), np.maximum(x, y)
    k = np.argsort(i.astype(np.int64) * n + j, kind="stable")
    return i[k], j[k]
