"""The deformed-boundary crossing test (moldgen.simulate.crossing) against a brute-force
orientation test over every pair of segments, and the continuation's use of it: a run never
reports a state whose boundary crosses itself."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from moldgen.simulate.crossing import first_crossing


def _orient(a, b, c) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _brute(loops) -> int:
    """Number of properly crossing pairs of segments (strict orientation signs; segments that
    share a vertex never count), by a double loop in plain Python."""
    segs = []
    for r, z in loops:
        pts = list(zip(r, z))
        segs += [(pts[k], pts[(k + 1) % len(pts)]) for k in range(len(pts))]
    n = 0
    for (a, b), (c, d) in itertools.combinations(segs, 2):
        if {a, b} & {c, d}:
            continue
        if (_orient(a, b, c) * _orient(a, b, d) < 0) and (_orient(c, d, a) * _orient(c, d, b) < 0):
            n += 1
    return n


def _loop(cx, cz, rad, n=40, wobble=0.0, turns=1):
    t = np.linspace(0, 2 * math.pi * turns, n, endpoint=False)
    rr = rad * (1 + wobble * np.sin(5 * t))
    return (tuple(cx + rr * np.cos(t)), tuple(cz + rr * np.sin(t)))


CASES = {
    "circle": [_loop(0, 0, 1)],
    "wobbly star": [_loop(0, 0, 1, n=97, wobble=0.4)],
    "nested loops": [_loop(0, 0, 2), _loop(0.3, 0, 1)],
    "overlapping loops": [_loop(0, 0, 2), _loop(1.5, 0, 1)],
    # 61 points: the self-crossing at the centre is not a vertex
    "figure eight": [(tuple(np.sin(np.linspace(0, 2 * math.pi, 61, endpoint=False))),
                      tuple(np.sin(2 * np.linspace(0, 2 * math.pi, 61, endpoint=False))))],
    "two turns": [_loop(0, 0, 1, n=61, wobble=0.1, turns=2)],
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_first_crossing_agrees_with_brute_force(name):
    loops = CASES[name]
    hit = first_crossing(loops)
    assert (hit is not None) == (_brute(loops) > 0)
    if hit is not None:          # the point lies on the boundary (within round-off)
        pts = np.concatenate([np.column_stack(lp) for lp in loops])
        nxt = np.concatenate([np.roll(np.column_stack(lp), -1, axis=0) for lp in loops])
        d = nxt - pts
        t = np.clip(np.einsum("ij,ij->i", np.array(hit) - pts, d) / np.einsum("ij,ij->i", d, d),
                    0, 1)
        assert np.min(np.linalg.norm(pts + t[:, None] * d - hit, axis=1)) < 1e-9


def test_the_section_mesh_unloaded_is_simple():
    from moldgen.simulate.state import boundary_loops, outline
    from moldgen.simulate.section import mesh_section, section_from_spec
    from moldgen.spec.designspec import DesignSpec

    for kw in ({}, {"rin": 0.5}, {"strain_limiter": "none"}):
        msh = mesh_section(section_from_spec(DesignSpec(R=38.0, **kw)), 1.5)
        loops = outline(msh.p, boundary_loops(msh.t))
        assert first_crossing(loops) is None and _brute(loops) == 0


@pytest.mark.parametrize("seed", range(5))
def test_sweep_pairs_are_the_overlapping_pairs_in_triu_order(seed):
    """The sweep's candidate pairs are exactly the pairs i < j of np.triu_indices whose
    r-intervals overlap, in the same order (so the first crossing reported is the one the
    all-pairs test found), including ties and degenerate (zero-length) intervals."""
    from moldgen.simulate.crossing import _overlapping_in_r

    rng = np.random.default_rng(seed)
    n = 300
    lo = np.round(rng.uniform(0, 50, n), 1)
    hi = lo + np.where(rng.random(n) < 0.2, 0.0, np.round(rng.exponential(2.0, n), 1))
    i, j = np.triu_indices(n, 1)
    keep = (lo[i] <= hi[j]) & (lo[j] <= hi[i])
    si, sj = _overlapping_in_r(lo, hi)
    assert np.array_equal(si, i[keep]) and np.array_equal(sj, j[keep])


def test_a_long_section_outline_is_checked_in_little_memory():
    """R = 1000 mm: the unloaded section's boundary (thousands of segments) is simple, and
    the check's peak allocation stays far below the all-pairs test's (18e6 pairs)."""
    import tracemalloc

    from moldgen.simulate.section import mesh_section, section_from_spec
    from moldgen.simulate.state import boundary_loops, outline
    from moldgen.spec.designspec import DesignSpec

    sec = section_from_spec(DesignSpec(R=1000.0))
    msh = mesh_section(sec, 1.5)
    loops = outline(msh.p, boundary_loops(msh.t))
    n = sum(len(r) for r, _ in loops)
    assert n > 3000
    tracemalloc.start()
    assert first_crossing(loops) is None
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # the all-pairs index arrays alone: n (n - 1) / 2 pairs x 2 x 8 bytes
    assert peak < 0.05 * n * (n - 1) / 2 * 16, (n, peak)
