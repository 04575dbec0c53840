"""The first critical point of each circumferential harmonic along a section-FE run.

The run keeps its converged states (:class:`PathState`); :func:`scan` tests them with the
harmonic tangents of :mod:`moldgen.simulate.stability`:

1. the inertia of K_n (one sparse LDL^T) at the last state: stable there -> "none within the
   run" (a stability window inside the run -- unstable, then stable again -- is not looked for);
2. otherwise bisection over the states for the first unstable one (the harmonics share the
   material tangent of each state tested);
3. between the last stable and the first unstable state the eigenvalue nearest zero of the
   displacement Schur complement (inverse iteration on the same LDL^T) is interpolated
   linearly in the pressure to its zero, the equilibrium at that pressure solved (Newton from
   the stable end; by volume control past a pressure maximum) and the bracket narrowed
   (regula falsi: at most SCAN_REFINE times, while the bracket spans more than SCAN_LOAD_RTOL
   of the load, for the first critical harmonic; once for the others).

The critical point's pressure, input volume, phi, dome height and cavity volume are interpolated
between the two states of the final bracket.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from moldgen.simulate.stability import HARMONICS, Harmonic

#: a bracket of the critical point narrower than this (relative, in the segment's load) is
#: interpolated without further Newton solves
SCAN_LOAD_RTOL = 0.02
#: at most this many Newton solves to narrow the first critical harmonic's bracket (the others
#: are located from the run's states alone)
SCAN_REFINE = 1
#: solve the equilibrium at the first critical harmonic's estimated critical load and report
#: its quantities (else they are interpolated linearly between the bracket's states)
SCAN_SOLVE_CRITICAL = True


@dataclass(frozen=True)
class PathState:
    """A converged state of the run: the solution, the pressure, the load parameter and the
    control it was reached under, and the reported quantities."""

    x: np.ndarray
    pressure_kpa: float
    lam: float
    control: str
    input_volume_ml: float
    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float


_KEYS = ("pressure_kpa", "input_volume_ml", "phi_deg", "dome_height_mm", "cavity_volume_ml")


def _interp(a: PathState, b: PathState, t: float) -> dict:
    return {k: float((1 - t) * getattr(a, k) + t * getattr(b, k)) for k in _KEYS}


def scan(prob, states: list[PathState], harmonics=HARMONICS, H: Harmonic | None = None,
         known: dict | None = None, tests=None) -> dict:
    """``{"harmonics": {n: None | {pressure_kpa, input_volume_ml, phi_deg, ...}}, "first":
    None | {..., "n"}, "states": k, "tested": m, "method": str}`` along ``states`` (the first
    one the unloaded state); ``H`` and ``known`` (tests already made, keyed by (state index,
    n)) may be passed in, and ``tests`` (:class:`moldgen.simulate.checks.HarmonicTests`: the
    harmonics of one state tested on two threads; else the scan makes its own)."""
    from moldgen.simulate.checks import HarmonicTests

    H = Harmonic(prob.model) if H is None else H
    own = tests is None
    if own:
        tests = HarmonicTests(H)
    try:
        return _scan(prob, list(states), harmonics, H, known, tests)
    finally:
        if own:
            tests.close()


def _scan(prob, states: list[PathState], harmonics, H: Harmonic, known: dict | None,
          tests) -> dict:
    cache: dict = {(id(states[k]), n): v for (k, n), v in (known or {}).items()}

    def test(st: PathState, n: int) -> tuple[int, float]:
        if (id(st), n) not in cache:
            cache[id(st), n] = H.test(st.x, st.pressure_kpa, n)
        return cache[id(st), n]

    def unstable(k: int, n: int) -> bool:
        return test(states[k], n)[0] > 0

    def ensure(k: int, ns) -> None:
        # the untested harmonics of state k, at once (the same tests, on two threads)
        todo = [n for n in ns if (id(states[k]), n) not in cache]
        for n, res in zip(todo, tests.run([(states[k], n) for n in todo])):
            cache[id(states[k]), n] = res

    last = len(states) - 1
    lo = {n: 0 for n in harmonics}
    hi = {}
    if last > 0:
        ensure(last, harmonics)
    for n in harmonics:
        if last > 0 and unstable(last, n):
            hi[n] = last
    # joint bisection: [lo, hi] with lo stable, hi unstable
    while any(hi[n] - lo[n] > 1 for n in hi):
        mids = sorted({(lo[n] + hi[n]) // 2 for n in hi if hi[n] - lo[n] > 1})
        for k in mids:
            ensure(k, [n for n in hi if lo[n] < k < hi[n] and (lo[n] + hi[n]) // 2 == k])
            for n in hi:
                if lo[n] < k < hi[n] and (lo[n] + hi[n]) // 2 == k:
                    if unstable(k, n):
                        hi[n] = k
                    else:
                        lo[n] = k
    brackets = {n: (states[lo[n]], states[hi[n]]) for n in hi}
    # the tested stable state before each bracket (a third point for the quadratic)
    before = {n: next((states[k] for k in range(lo[n] - 1, 0, -1)
                       if (id(states[k]), n) in cache and not unstable(k, n)), None)
              for n in hi}
    out = {n: None for n in harmonics}
    for n, (a, b) in brackets.items():
        out[n] = _interp(a, b, _estimate(before[n], a, b, n, test))
    first = None
    if brackets:
        # the first along the path (by input volume, which grows along every run; the
        # pressure may fall past a limit point): one Newton solve at the estimate narrows
        # its bracket, the zero of the quadratic through the three states around it is the
        # critical load, and the equilibrium there is solved (its quantities reported); the
        # others from the states of the run alone (no solves)
        n0 = min(brackets, key=lambda n: out[n]["input_volume_ml"])
        out[n0] = _locate(prob, H, *brackets[n0], n0, test, SCAN_REFINE, before[n0])
        n0 = min(brackets, key=lambda n: out[n]["input_volume_ml"])
        first = dict(out[n0], n=n0)
    return {"harmonics": {str(n): v for n, v in out.items()}, "first": first,
            "states": len(states), "tested": len(cache),
            "method": "inertia of the harmonic tangent K_n (LDL^T) at the run's converged "
                      "states, bisection, then the zero of the quadratic through K_n's "
                      "eigenvalue nearest zero (inverse iteration) at the states around it; "
                      "for the first critical harmonic narrowed by a Newton solve and the "
                      "equilibrium at the critical load solved"}


def _load(st: PathState, by_p: bool) -> float:
    return st.pressure_kpa if by_p else st.input_volume_ml


def _estimate(c: PathState | None, a: PathState, b: PathState, n: int, test,
              by_p: bool | None = None) -> float:
    """The critical point's fraction t of the segment a (stable) -> b (unstable) in its load:
    the zero of the quadratic through the eigenvalues at c (a stable state before a, or None),
    a and b, else of the line through a and b."""
    if by_p is None:
        by_p = b.pressure_kpa > a.pressure_kpa
    mu_a, mu_b = test(a, n)[1], test(b, n)[1]
    t = _zero(mu_a, mu_b)
    if c is None:
        return t
    la, lb, lc = _load(a, by_p), _load(b, by_p), _load(c, by_p)
    mu_c = test(c, n)[1]
    if not (lb != la and lc < la and math.isfinite(mu_c)):
        return t
    tq = _quadratic_zero((lc - la) / (lb - la), mu_c, mu_a, mu_b)
    return t if tq is None else tq


def _quadratic_zero(tc: float, mu_c: float, mu_a: float, mu_b: float) -> float | None:
    """The zero in [0, 1] of the parabola through (tc, mu_c), (0, mu_a), (1, mu_b) (tc < 0),
    mu_a > 0 > mu_b; None if there is none or the data are not finite."""
    if not (all(map(math.isfinite, (tc, mu_c, mu_a, mu_b))) and mu_a > 0 > mu_b and tc < 0):
        return None
    # mu(t) = mu_a + p t + q t^2 with mu(1) = mu_b and mu(tc) = mu_c
    q = ((mu_c - mu_a) / tc - (mu_b - mu_a)) / (tc - 1.0)
    p = (mu_b - mu_a) - q
    if abs(q) < 1e-14 * (abs(p) + abs(mu_a)):
        return float(min(max(-mu_a / p, 0.0), 1.0))
    disc = p * p - 4.0 * q * mu_a
    if disc < 0:
        return None
    r = math.sqrt(disc)
    roots = [t for t in ((-p - r) / (2 * q), (-p + r) / (2 * q)) if 0.0 <= t <= 1.0]
    return min(roots) if roots else None


def _locate(prob, H: Harmonic, a: PathState, b: PathState, n: int, test, refine: int,
            c: PathState | None = None) -> dict:
    """The critical point of harmonic n between the stable state a and the unstable b (c: a
    tested stable state before a, or None): up to ``refine`` Newton solves at the estimate
    (:func:`_estimate`) narrow the bracket -- by pressure control while the pressure rises
    along the segment, else by volume control at the input volume; then the equilibrium at
    the final estimate is solved and its quantities reported (the estimate's load within the
    bracket; linear interpolation of the bracket's states if that solve fails)."""
    import dataclasses

    by_p = b.pressure_kpa > a.pressure_kpa
    ctrl = "pressure" if by_p else "volume"
    p = dataclasses.replace(prob, control=ctrl)

    def solve(load: float) -> PathState | None:
        # from the stable end (a linear interpolation of the states is no equilibrium: the
        # sheet's tension-field force is not linear in them, and Newton may leave from it)
        solved = p.solve(a.x, a.pressure_kpa, load)
        if solved is None:
            solved = p.solve(b.x, b.pressure_kpa, load)
        if solved is None:
            return None
        xm, Pm, _ = solved
        stp = p.step(xm, Pm)
        return PathState(xm, Pm, load, ctrl, stp.input_volume_ml, stp.phi_deg,
                         stp.dome_height_mm, stp.cavity_volume_ml)

    for _ in range(refine):
        la, lb = _load(a, by_p), _load(b, by_p)
        if abs(lb - la) <= SCAN_LOAD_RTOL * max(abs(lb), 1e-9):
            break
        mid = solve(la + _estimate(c, a, b, n, test, by_p) * (lb - la))
        if mid is None:
            break
        if test(mid, n)[0] <= 0:
            a, c = mid, a
        else:
            b = mid
    t = _estimate(c, a, b, n, test, by_p)
    la, lb = _load(a, by_p), _load(b, by_p)
    if SCAN_SOLVE_CRITICAL and 0.0 < t < 1.0:
        crit = solve(la + t * (lb - la))
        if crit is not None:
            return {k: float(getattr(crit, k)) for k in _KEYS}
    return _interp(a, b, t)


def _zero(mu_a: float, mu_b: float) -> float:
    """The zero of the line through (0, mu_a) and (1, mu_b), in [0, 1]."""
    if not (math.isfinite(mu_a) and math.isfinite(mu_b)) or mu_a <= mu_b:
        return 1.0 if not mu_a > 0 else 0.5
    return float(min(max(mu_a / (mu_a - mu_b), 0.0), 1.0))
