"""The one-parameter searches of design by simulation (:mod:`.simdesign`) on the section FE:
the FE evaluations and their log (:class:`FESearch`), the coarse-mesh bracket and Illinois
regula falsi (:func:`coarse_stage`), and the default-mesh refinement (:func:`fine_stage`)."""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from typing import Callable

from moldgen.errors import SpecError
from moldgen.design.simparams import PARAMETERS, current_value, parameter_range
from moldgen.design.simresult import Evaluation, Load
from moldgen.spec.designspec import DesignSpec

#: Coarse-phase tolerance on phi, deg (the fine phase corrects the mesh offset anyway).
COARSE_TOL_DEG = 0.01
#: Target tolerance on the default mesh, deg.
FINE_TOL_DEG = 0.02
MAX_COARSE_ITER = 6
MAX_FINE_RUNS = 4
MAX_BOUNDARY_BISECTIONS = 3
#: Secant steps on the default mesh shorter than this (in the parameter's unit) give a noisy
#: slope (remeshing); the coarse slope is reported instead.
MIN_FINE_SLOPE_SPAN = 0.05


class FESearch:
    """The FE evaluations of one search, with their log."""

    def __init__(self, load: Load, material, channel_face: str,
                 log: Callable[[str], None] | None):
        self.load, self.material, self.channel_face, self.log = load, material, channel_face, log
        self.evaluations: list[Evaluation] = []

    def spec_at(self, base: DesignSpec, name: str, x: float) -> DesignSpec:
        return dataclasses.replace(base, **{PARAMETERS[name][0]: x}, name="")

    def __call__(self, base: DesignSpec, name: str, x: float, h: float) -> Evaluation:
        from moldgen.simulate.cache import simulate

        t0 = time.perf_counter()
        try:
            spec = self.spec_at(base, name, x)
            sim = simulate(spec, material=self.material, h=h, channel_face=self.channel_face,
                           **self.load.kwargs())
        except SpecError as exc:
            ev = Evaluation(name, x, h, None, None, None, f"not buildable: {exc}",
                            time.perf_counter() - t0)
        else:
            st = sim.steps[-1] if sim.steps else None
            reached = (st is not None and sim.stopped is None and
                       abs((st.input_volume_ml if self.load.kind == "volume"
                            else st.pressure_kpa) - self.load.value) < 1e-9)
            folds = _folds_before(sim, self.load) if reached else None
            ev = Evaluation(name, x, h, st.phi_deg if reached and not folds else None,
                            st.pressure_kpa if st else None, st.input_volume_ml if st else None,
                            folds if reached else (sim.stopped or "load not reached"),
                            time.perf_counter() - t0)
        self.evaluations.append(ev)
        if self.log:
            val = f"phi {ev.phi_deg:+.3f} deg" if ev.phi_deg is not None else ev.limit
            self.log(f"  {name} = {x:.4g} {PARAMETERS[name][1]}, mesh {h:g} mm: {val} "
                     f"({ev.elapsed_s:.1f} s)")
        return ev


def _folds_before(sim, load: Load) -> str | None:
    """Why the run's last state is no dome: the first critical point of a harmonic n >= 1
    (the run's stability scan, moldgen.simulate.bifurcation) at or below the load, where the
    as-built verdict's envelope ends too -- past it the axisymmetric phi describes a shape the
    actuator does not take (issue 24). None if the state at the load is still a dome."""
    first = (sim.stability or {}).get("first")
    if not first:
        return None
    at = first["input_volume_ml"] if load.kind == "volume" else first["pressure_kpa"]
    if at > load.value:
        return None
    return (f"bifurcation (n = {first['n']}) at P = {first['pressure_kpa']:.4g} kPa, V_in = "
            f"{first['input_volume_ml']:.4g} mL: the disk leaves the dome (folds) before "
            f"{load.label}")


def _round(name: str, x: float, lo: float, hi: float) -> float:
    step = PARAMETERS[name][2]
    x = round(round(x / step) * step, 6)
    return min(max(x, lo), hi)


@dataclass
class Stage:
    """The coarse outcome of one parameter's search."""

    name: str
    root: float | None = None
    slope: float | None = None
    closest: Evaluation | None = None
    limited_by: str = ""
    points: list = field(default_factory=list)


def coarse_stage(search: FESearch, base: DesignSpec, name: str, target: float,
            h: float) -> Stage:
    lo, hi = parameter_range(base, name)
    x0 = _round(name, current_value(base, name), lo, hi)
    pts: dict[float, Evaluation] = {}

    def ev(x: float) -> Evaluation:
        x = _round(name, x, lo, hi)
        if x not in pts:
            pts[x] = search(base, name, x, h)
        return pts[x]

    for x in (x0, lo, hi):
        ev(x)
    stage = Stage(name)
    for _ in range(MAX_BOUNDARY_BISECTIONS + 1):
        bracket = _nearest_bracket(pts, target, x0)
        if bracket is not None:
            break
        # an infeasible neighbour of the closest feasible point: move the boundary toward it
        moved = False
        xs = sorted(pts)
        feas = [x for x in xs if pts[x].phi_deg is not None]
        if not feas:
            break
        best = min(feas, key=lambda x: abs(pts[x].phi_deg - target))
        i = xs.index(best)
        for j in (i - 1, i + 1):
            if 0 <= j < len(xs) and pts[xs[j]].phi_deg is None:
                mid = _round(name, 0.5 * (best + xs[j]), lo, hi)
                if mid not in pts:
                    ev(mid)
                    moved = True
        if not moved:
            break
    stage.points = sorted(pts.items())
    feas = [(x, e) for x, e in stage.points if e.phi_deg is not None]
    if bracket is None:
        if feas:
            x, e = min(feas, key=lambda t: abs(t[1].phi_deg - target))
            stage.closest = e
            stage.limited_by = _limit_of(stage.points, x, lo, hi, name)
        else:
            stage.limited_by = "no design in the range reaches the load: " + (
                stage.points[0][1].limit or "")
        return stage
    (a, ea), (b, eb) = bracket
    fa, fb = ea.phi_deg - target, eb.phi_deg - target
    stage.root, stage.slope = _illinois(ev, target, a, b, fa, fb, name, lo, hi, pts)
    stage.closest = ev(stage.root)
    stage.points = sorted(pts.items())
    return stage


def _nearest_bracket(pts: dict, target: float, x0: float):
    xs = sorted(pts)
    best = None
    for a, b in zip(xs, xs[1:]):
        fa, fb = pts[a].phi_deg, pts[b].phi_deg
        if fa is None or fb is None:
            continue
        if (fa - target) * (fb - target) <= 0:
            d = 0.0 if a <= x0 <= b else min(abs(a - x0), abs(b - x0))
            if best is None or d < best[0]:
                best = (d, ((a, pts[a]), (b, pts[b])))
    return None if best is None else best[1]


def _quadratic_step(pts: dict, target: float, a: float, b: float) -> float | None:
    """The root inside (a, b) of the parabola through the bracket ends and the evaluated point
    nearest them (phi(theta) is smooth and curved: the first secant across the whole range
    lands far off), or None."""
    import numpy as np

    lo, hi = min(a, b), max(a, b)
    others = [x for x, e in pts.items() if e.phi_deg is not None and x not in (a, b)]
    if not others:
        return None
    c = min(others, key=lambda x: min(abs(x - a), abs(x - b)))
    xs = np.array([a, b, c])
    ys = np.array([pts[a].phi_deg, pts[b].phi_deg, pts[c].phi_deg]) - target
    coef = np.polyfit(xs - a, ys, 2)
    roots = [float(r.real) + a for r in np.roots(coef) if abs(r.imag) < 1e-12]
    inside = [r for r in roots if lo < r < hi]
    return inside[0] if len(inside) == 1 else None


def _illinois(ev, target, a, b, fa, fb, name, lo, hi, pts):
    """Illinois regula falsi on the coarse mesh, each step tried first as the parabola through
    three evaluated points (_quadratic_step): (root, slope of the last secant)."""
    slope = (fb - fa) / (b - a) if b != a else 0.0
    if fa == 0:
        return a, slope
    if fb == 0:
        return b, slope
    c = a
    for _ in range(MAX_COARSE_ITER):
        q = _quadratic_step(pts, target, a, b)
        c = _round(name, q if q is not None else b - fb * (b - a) / (fb - fa), lo, hi)
        e = ev(c)
        if e.phi_deg is None:  # an infeasible design inside a feasible bracket: give up here
            break
        fc = e.phi_deg - target
        if c != b:
            slope = (fc - fb) / (c - b)
        if abs(fc) <= COARSE_TOL_DEG or c in (a, b):
            return c, slope
        if fc * fb < 0:
            a, fa = b, fb
        else:
            fa = fa / 2
        b, fb = c, fc
        if abs(b - a) <= PARAMETERS[name][2]:
            break
    return c, slope


def _limit_of(points, x, lo, hi, name) -> str:
    unit = PARAMETERS[name][1]
    xs = [p for p, _ in points]
    i = xs.index(x)
    for j in (i - 1, i + 1):
        if 0 <= j < len(points) and points[j][1].phi_deg is None:
            return (f"the FE cannot bring the design at {name} = {points[j][0]:.4g} {unit} to "
                    f"the load: {points[j][1].limit}")
    if x in (lo, hi):
        return f"the end of the {name} range [{lo:g}, {hi:g}] {unit}"
    return (f"an extremum of phi inside the {name} range (at {name} ~ {x:.4g} {unit}): "
            "phi is not monotone there")


def fine_stage(search: FESearch, base: DesignSpec, stage: Stage, target: float, h: float):
    """Default-mesh refinement from the coarse root: the reported evaluation, the fine slope
    (or None) and the parameter value."""
    name = stage.name
    lo, hi = parameter_range(base, name)
    x = stage.root
    e = search(base, name, x, h)
    hist = [(x, e)]
    slope = stage.slope or 0.0
    for k in range(MAX_FINE_RUNS - 1):
        if e.phi_deg is None or abs(e.phi_deg - target) <= FINE_TOL_DEG or slope == 0.0:
            break
        xn = None
        if k == 0:  # the coarse curve shifted by the mesh offset at the coarse root
            offset = e.phi_deg - stage.closest.phi_deg
            xn = _interpolate(stage.points, target - offset, x)
        if xn is None:
            xn = x - (e.phi_deg - target) / slope
        xn = _round(name, xn, lo, hi)
        if xn == x:
            break
        en = search(base, name, xn, h)
        if en.phi_deg is None:
            break
        if abs(xn - x) >= MIN_FINE_SLOPE_SPAN:
            slope = (en.phi_deg - e.phi_deg) / (xn - x)
        x, e = xn, en
        hist.append((x, e))
    fine_slope = None
    if len(hist) >= 2 and abs(hist[-1][0] - hist[-2][0]) >= MIN_FINE_SLOPE_SPAN:
        fine_slope = (hist[-1][1].phi_deg - hist[-2][1].phi_deg) / (hist[-1][0] - hist[-2][0])
    best = min((t for t in hist if t[1].phi_deg is not None),
               key=lambda t: abs(t[1].phi_deg - target), default=hist[-1])
    return best[1], fine_slope, best[0]


def _interpolate(points, value: float, near: float) -> float | None:
    """Where the coarse curve through the feasible ``points`` crosses ``value`` (the crossing
    nearest ``near``): a least-squares polynomial of degree min(3, n - 1) (phi is smooth in
    the parameter; on the swimmer a cubic through 5 points fits to 5e-4 deg), else the
    piecewise-linear curve; None if neither crosses."""
    import numpy as np

    feas = [(x, e.phi_deg) for x, e in points if e.phi_deg is not None]
    if len(feas) >= 3:
        xs = np.array([x for x, _ in feas])
        ys = np.array([y for _, y in feas])
        scale = max(float(np.ptp(xs)), 1e-12)
        coef = np.polyfit((xs - near) / scale, ys - value, min(3, len(feas) - 1))
        roots = [near + scale * float(r.real) for r in np.roots(coef) if abs(r.imag) < 1e-9]
        roots = [r for r in roots if xs.min() <= r <= xs.max()]
        if roots:
            return min(roots, key=lambda r: abs(r - near))
    best = None
    for (a, fa), (b, fb) in zip(feas, feas[1:]):
        if (fa - value) * (fb - value) <= 0 and fa != fb:
            x = a + (b - a) * (value - fa) / (fb - fa)
            if best is None or abs(x - near) < abs(best - near):
                best = x
    return best
