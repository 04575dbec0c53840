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
#: at most this many Newton solves to narrow the first critical harmonic's bracket, and the
#: others' (after the states the first one's solves added)
SCAN_REFINE = 3
SCAN_REFINE_OTHERS = 1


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


def unstable_harmonics(H: Harmonic, state: PathState, harmonics=HARMONICS,
                       cache: dict | None = None, k: int = -1) -> list[int]:
    """The harmonics against which ``state`` is unstable (``cache``: the tests, keyed by
    (k, n), for :func:`scan` to reuse)."""
    out = []
    for n in harmonics:
        res = H.test(state.x, state.pressure_kpa, n)
        if cache is not None:
            cache[k, n] = res
        if res[0] > 0:
            out.append(n)
    return out


def scan(prob, states: list[PathState], harmonics=HARMONICS, H: Harmonic | None = None,
         known: dict | None = None) -> dict:
    """``{"harmonics": {n: None | {pressure_kpa, input_volume_ml, phi_deg, ...}}, "first":
    None | {..., "n"}, "states": k, "tested": m, "method": str}`` along ``states`` (the first
    one the unloaded state); ``H`` and ``known`` (tests already made, keyed by (state index,
    n)) may be passed in."""
    H = Harmonic(prob.model) if H is None else H
    states = list(states)
    cache: dict = {(id(states[k]), n): v for (k, n), v in (known or {}).items()}

    def test(st: PathState, n: int) -> tuple[int, float]:
        if (id(st), n) not in cache:
            cache[id(st), n] = H.test(st.x, st.pressure_kpa, n)
        return cache[id(st), n]

    def unstable(k: int, n: int) -> bool:
        return test(states[k], n)[0] > 0

    last = len(states) - 1
    lo = {n: 0 for n in harmonics}
    hi = {}
    for n in harmonics:
        if last > 0 and unstable(last, n):
            hi[n] = last
    # joint bisection: [lo, hi] with lo stable, hi unstable
    while any(hi[n] - lo[n] > 1 for n in hi):
        mids = sorted({(lo[n] + hi[n]) // 2 for n in hi if hi[n] - lo[n] > 1})
        for k in mids:
            for n in hi:
                if lo[n] < k < hi[n] and (lo[n] + hi[n]) // 2 == k:
                    if unstable(k, n):
                        hi[n] = k
                    else:
                        lo[n] = k
    brackets = {n: (states[lo[n]], states[hi[n]]) for n in hi}
    out = {n: None for n in harmonics}
    for n, (a, b) in brackets.items():
        out[n] = _interp(a, b, _zero(test(a, n)[1], test(b, n)[1]))
    first = None
    if brackets:
        # the first along the path (by input volume, which grows along every run; the
        # pressure may fall past a limit point) narrowed to SCAN_LOAD_RTOL by Newton solves;
        # the others from the states those solves add (tested) and one Newton solve
        n0 = min(brackets, key=lambda n: out[n]["input_volume_ml"])
        added: list[PathState] = []
        out[n0] = _locate(prob, H, *brackets[n0], n0, test, SCAN_REFINE, added)
        for n, (a, b) in brackets.items():
            if n == n0:
                continue
            inside = sorted((st for st in added
                             if a.input_volume_ml < st.input_volume_ml < b.input_volume_ml),
                            key=lambda st: st.input_volume_ml)
            for st in inside:
                if test(st, n)[0] > 0:
                    b = st
                    break
                a = st
            out[n] = _locate(prob, H, a, b, n, test, SCAN_REFINE_OTHERS, added)
        n0 = min(brackets, key=lambda n: out[n]["input_volume_ml"])
        first = dict(out[n0], n=n0)
    return {"harmonics": {str(n): v for n, v in out.items()}, "first": first,
            "states": len(states), "tested": len(cache),
            "method": "inertia of the harmonic tangent K_n (LDL^T) at the run's converged "
                      "states, bisection, then the zero of K_n's eigenvalue nearest zero "
                      "(inverse iteration) interpolated between the two states around it, "
                      "narrowed by Newton solves"}


def _locate(prob, H: Harmonic, a: PathState, b: PathState, n: int, test, refine: int,
            added: list) -> dict:
    """The critical point of harmonic n between the stable state a and the unstable b,
    narrowed by Newton solves at the estimate: by pressure control at the pressure where the
    line through their eigenvalues (``test``) crosses zero (the eigenvalue is close to linear
    in the pressure) while the pressure rises along the segment, else by volume control at the
    input volume. The states solved are appended to ``added``."""
    import dataclasses

    mu_a, mu_b = test(a, n)[1], test(b, n)[1]
    for _ in range(refine):
        t = _zero(mu_a, mu_b)
        by_p = b.pressure_kpa > a.pressure_kpa
        la, lb = ((a.pressure_kpa, b.pressure_kpa) if by_p
                  else (a.input_volume_ml, b.input_volume_ml))
        if abs(lb - la) <= SCAN_LOAD_RTOL * max(abs(lb), 1e-9):
            break
        load = la + t * (lb - la)
        ctrl = "pressure" if by_p else "volume"
        p = dataclasses.replace(prob, control=ctrl)
        # from the stable end (a linear interpolation of the states is no equilibrium: the
        # sheet's tension-field force is not linear in them, and Newton may leave from it)
        solved = p.solve(a.x, a.pressure_kpa, load)
        if solved is None:
            solved = p.solve(b.x, b.pressure_kpa, load)
        if solved is None:
            break
        xm, Pm, _ = solved
        stp = p.step(xm, Pm)
        mid = PathState(xm, Pm, load, ctrl, stp.input_volume_ml, stp.phi_deg,
                        stp.dome_height_mm, stp.cavity_volume_ml)
        added.append(mid)
        k, mu_m = test(mid, n)
        if k <= 0:
            a, mu_a = mid, mu_m
        else:
            b, mu_b = mid, mu_m
    return _interp(a, b, _zero(mu_a, mu_b))


def _zero(mu_a: float, mu_b: float) -> float:
    """The zero of the line through (0, mu_a) and (1, mu_b), in [0, 1]."""
    if not (math.isfinite(mu_a) and math.isfinite(mu_b)) or mu_a <= mu_b:
        return 1.0 if not mu_a > 0 else 0.5
    return float(min(max(mu_a / (mu_a - mu_b), 0.0), 1.0))
