"""The structured mesh of the FE tier (:mod:`.fe`): nodes through the thickness (every material
boundary a mesh line, each layer split into enough rows) and along the radius (the element
size h near the free edges, growing away from them; the misfit's breakpoints as nodes)."""

from __future__ import annotations

import math

import numpy as np

#: Largest radial element length, in units of the mesh size, far from the free edges: Q2
#: represents spherical bending exactly, so elongated elements in the plate-like interior cost no
#: accuracy there, while the edge layer (~H wide) keeps square elements.
FE_ASPECT = 4.0
#: Fewest element rows per layer interval (0..h_f, h_f..z_n, z_n..H): the strain-limiting face
#: sits on the thin bottom layer, whose through-thickness field needs several Q2 rows (measured:
#: with one row its face height moved by 0.4 % between two meshes on a uniform misfit, with four
#: by < 1e-4 relative).
FE_MIN_ROWS = 4
#: Mesh lines of the thickness (layer interface, neutral axis) closer than this are merged, mm:
#: a neutral axis that falls within 1 um of the interface needs no sliver row of its own.
FE_MIN_ROW_MM = 1e-3


def z_lines(bounds, h: float) -> np.ndarray:
    """Nodes through the thickness: each interval of the sorted ``bounds`` split uniformly into
    max(FE_MIN_ROWS, ceil(length / h)) rows (intervals shorter than FE_MIN_ROW_MM are merged
    away)."""
    b = np.unique(np.asarray(bounds, dtype=float))
    keep = [b[0]]
    for v in b[1:]:
        if v - keep[-1] > FE_MIN_ROW_MM:
            keep.append(v)
    keep[-1] = b[-1]
    out = [np.array([keep[0]])]
    for lo, hi in zip(keep[:-1], keep[1:]):
        n = max(FE_MIN_ROWS, math.ceil((hi - lo) / h - 1e-9))
        out.append(np.linspace(lo, hi, n + 1)[1:])
    return np.concatenate(out)


def r_lines(r0: float, R: float, h: float, H: float, *, edges, breakpoints=()) -> np.ndarray:
    """Radial nodes on [r0, R]: spacing h * min(FE_ASPECT, 1 + d/H), d the distance to the
    nearest free edge in ``edges``; breakpoints become nodes (the nearest node moves there)."""
    xs = np.linspace(r0, R, 4001)
    d = np.min(np.abs(xs[:, None] - np.asarray(edges, dtype=float)[None, :]), axis=1)
    density = 1.0 / (h * np.minimum(FE_ASPECT, 1.0 + d / H))
    s = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(xs))))
    n = max(2, math.ceil(s[-1] - 1e-9))
    r = np.interp(np.linspace(0.0, s[-1], n + 1), s, xs)
    r[0], r[-1] = r0, R
    fixed = np.zeros(len(r), bool)
    fixed[[0, -1]] = True
    for b in sorted(float(v) for v in breakpoints):
        if not r0 < b < R:
            continue
        i = int(np.argmin(np.abs(r - b)))
        if abs(r[i] - b) <= 1e-9 * R:  # already a node (to round-off)
            fixed[i] = True
        elif not fixed[i]:
            r[i], fixed[i] = b, True  # b lies between r[i-1] and r[i+1]: order kept
        else:
            j = int(np.searchsorted(r, b))
            r, fixed = np.insert(r, j, b), np.insert(fixed, j, True)
    return r
