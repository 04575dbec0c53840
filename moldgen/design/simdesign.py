"""Design by simulation: find the design whose moulds, as built, reach a target rim angle at a
given input volume or pressure -- under the section FE (:mod:`moldgen.simulate.run`), not the
plate model.

One FE run per evaluated design (``simulate(spec, volumes=[V])`` or ``pressures=[P]``; through
:mod:`moldgen.simulate.cache`, so a repeated design is read back). The search is 1-D at a time:

1. **Coarse mesh** (:data:`COARSE_H_MM`): phi at the start design and at both ends of the free
   parameter's range. A sign change of phi - target between adjacent points brackets a
   solution; the bracket nearest the start is refined by the Illinois variant of regula falsi
   (:func:`moldgen.design.inverse._illinois`'s iteration, at most :data:`MAX_COARSE_ITER` runs) to
   :data:`COARSE_TOL_DEG`. A design the FE cannot bring to the load (limit point, ballooning
   skin, no convergence, or a layout that does not fit) is infeasible; the feasible range is
   then bisected toward it (:data:`MAX_BOUNDARY_BISECTIONS`).
2. **Default mesh** (``h``): phi at the coarse root; the coarse-to-fine offset is nearly
   constant in the parameter (measured on the swimmer: 0.164 deg at theta = -1.5 and 0.165 at
   +1.5), so a Newton step with the coarse slope, then secant steps on the default mesh, meet
   the target to :data:`FINE_TOL_DEG` in one to three runs.

3. **As-built envelope** of the found design: :func:`moldgen.simulate.verdict.as_built` on the
   coarse mesh (its working-pressure run to ballooning costs ~3x a 4 mL run; on the swimmer
   at theta = 1.5 deg the envelope ends at 8.9 kPa on 1.5 mm against 8.4 kPa on 0.75 mm).

theta is always free, within :data:`SIM_THETA_RANGE_DEG`; ``free`` adds h_f, h_c, channel width,
channel wall or the sheet's stiffness, searched in that order only when the previous ones
cannot reach the target (the design nearest the start: fewest parameters changed).
An unreachable target raises :class:`~moldgen.design.inverse.UnreachableTarget` naming the closest
design and what limits it (a range end, or the limit the FE ran into).

No warm start across designs: ``simulate()``'s API starts every run from the unloaded state
(a changed theta is a different mesh), so each evaluation pays its own continuation.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.design.inverse import UnreachableTarget
from moldgen.spec.designspec import DesignSpec

#: The theta window of the simulation search, deg: the paper's tilts (-1.5, +1.5 deg) three
#: times over. The plate model's window (inverse: the calibrated profile's -1.5..3 deg) does not
#: apply: the FE takes the tilt from the geometry, not from a calibrated profile. A design
#: whose channel no longer fits the layer at some theta is infeasible there (layout check).
SIM_THETA_RANGE_DEG = (-4.5, 4.5)
#: The coarse mesh of the bracketing phase, mm (2x the default element size: ~3k dofs for the
#: swimmer, 1-3 s per 4 mL run; phi within ~0.2 deg of the default mesh's, nearly constant).
COARSE_H_MM = 1.5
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

#: name -> (spec field, unit, rounding of the reported value)
PARAMETERS = {
    "theta": ("theta", "deg", 1e-3),
    "hf": ("h_f", "mm", 1e-3),
    "hc": ("h_c", "mm", 1e-3),
    "channel_width": ("channel_width", "mm", 1e-3),
    "channel_wall": ("channel_wall", "mm", 1e-3),
    "sheet": ("sheet_stiffness", "N/mm", 1e-2),
}
_ALIASES = {"hf": "hf", "h_f": "hf", "hc": "hc", "h_c": "hc", "channelwidth": "channel_width",
            "width": "channel_width", "channel_width": "channel_width",
            "channelwall": "channel_wall", "wall": "channel_wall",
            "channel_wall": "channel_wall", "sheet": "sheet", "sheetstiffness": "sheet",
            "sheet_stiffness": "sheet", "theta": "theta"}
#: Sheet stiffness window, N/mm: from a soft fabric (silk ~70, moldgen.spec.construction.SHEETS)
#: down a decade, up to 2.5x paper's 400.
SHEET_RANGE_N_PER_MM = (5.0, 1000.0)
#: Channel width and wall: the layout's minimum up to this, mm.
CHANNEL_MAX_MM = 10.0


def parse_free(text: str | None) -> tuple[str, ...]:
    """``"hf,sheet"`` -> ("theta", "hf", "sheet"); theta is always free (first)."""
    names = ["theta"]
    for part in (text or "").split(","):
        key = part.strip().lower().replace("-", "_")
        if not key:
            continue
        name = _ALIASES.get(key) or _ALIASES.get(key.replace("_", ""))
        if name is None:
            raise SpecError("--free", text, "a comma list of hf, hc, channel_width, "
                            "channel_wall, sheet (theta is always free)")
        if name not in names:
            names.append(name)
    return tuple(names)


def parameter_range(base: DesignSpec, name: str) -> tuple[float, float]:
    if name == "theta":
        return SIM_THETA_RANGE_DEG
    if name == "hf":
        return (C.BOND_FILM_MM + 0.2, base.h_s)
    if name == "hc":
        return (C.MIN_CHANNEL_MM, base.h_s - C.MIN_SILICONE_ROOF_MM)
    if name == "channel_width":
        return (C.MIN_CHANNEL_MM, CHANNEL_MAX_MM)
    if name == "channel_wall":
        return (C.MIN_SILICONE_WALL_MM, CHANNEL_MAX_MM)
    if name == "sheet":
        if base.strain_limiter == "none":
            raise SpecError("--free", "sheet", "a design with a sheet (--strain-limiter is none)")
        return SHEET_RANGE_N_PER_MM
    raise SpecError("--free", name, ", ".join(PARAMETERS))


def current_value(spec: DesignSpec, name: str) -> float:
    if name == "sheet":
        from moldgen.spec.construction import construction

        sheet = construction(spec).sheet
        return sheet.stiffness_kpa_mm / 1e3 if sheet is not None else 0.0
    return float(getattr(spec, PARAMETERS[name][0]))


@dataclass(frozen=True)
class Load:
    """The load the target is met at: ``kind`` "volume" (mL) or "pressure" (kPa)."""

    kind: str
    value: float

    @property
    def label(self) -> str:
        return f"{self.value:g} mL" if self.kind == "volume" else f"{self.value:g} kPa"

    def kwargs(self) -> dict:
        return {"volumes": [self.value]} if self.kind == "volume" else {"pressures": [self.value]}


@dataclass(frozen=True)
class Evaluation:
    """One FE run: parameter value, mesh, phi at the load (None: not reached) and why not."""

    parameter: str
    x: float
    h: float
    phi_deg: float | None
    pressure_kpa: float | None
    input_volume_ml: float | None
    limit: str | None
    elapsed_s: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class SimDesignResult:
    spec: DesignSpec
    target: float
    load: Load
    achieved: float               # default mesh, at the reported design
    pressure_kpa: float
    input_volume_ml: float
    parameter: str                # the parameter that met the target
    sensitivity: float            # d phi / d parameter at the solution (per its unit)
    sensitivity_mesh_mm: float
    dphi_dtheta: float            # d phi / d theta, deg per deg
    free: tuple[str, ...]
    mesh_mm: float
    coarse_mesh_mm: float
    material: str
    evaluations: tuple[Evaluation, ...]
    envelope: dict | None
    elapsed_s: float
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict:
        field_, unit, _ = PARAMETERS[self.parameter]
        return {"by": "simulate", "target_kind": "angle", "target": self.target, "unit": "deg",
                "at": {"kind": self.load.kind, "value": self.load.value,
                       "unit": "mL" if self.load.kind == "volume" else "kPa"},
                "achieved": self.achieved, "error": self.achieved - self.target,
                "pressure_kpa": self.pressure_kpa, "input_volume_ml": self.input_volume_ml,
                "parameter": self.parameter, "parameter_field": field_,
                "value": current_value(self.spec, self.parameter),
                "sensitivity": {"per": unit, "value": self.sensitivity,
                                "mesh_mm": self.sensitivity_mesh_mm},
                "sensitivity_per_deg_theta": self.dphi_dtheta,
                "free": list(self.free), "theta": self.spec.theta, "h_f": self.spec.h_f,
                "h_c": self.spec.h_c, "mesh_mm": self.mesh_mm,
                "coarse_mesh_mm": self.coarse_mesh_mm, "material": self.material,
                "fe_runs": len(self.evaluations),
                "evaluations": [e.to_dict() for e in self.evaluations],
                "as_built": self.envelope, "elapsed_s": self.elapsed_s,
                "notes": list(self.notes), "spec": self.spec.to_dict()}


class _Search:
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
            ev = Evaluation(name, x, h, st.phi_deg if reached else None,
                            st.pressure_kpa if st else None, st.input_volume_ml if st else None,
                            None if reached else (sim.stopped or "load not reached"),
                            time.perf_counter() - t0)
        self.evaluations.append(ev)
        if self.log:
            val = f"phi {ev.phi_deg:+.3f} deg" if ev.phi_deg is not None else ev.limit
            self.log(f"  {name} = {x:.4g} {PARAMETERS[name][1]}, mesh {h:g} mm: {val} "
                     f"({ev.elapsed_s:.1f} s)")
        return ev


def _round(name: str, x: float, lo: float, hi: float) -> float:
    step = PARAMETERS[name][2]
    x = round(round(x / step) * step, 6)
    return min(max(x, lo), hi)


@dataclass
class _Stage:
    """The coarse outcome of one parameter's search."""

    name: str
    root: float | None = None
    slope: float | None = None
    closest: Evaluation | None = None
    limited_by: str = ""
    points: list = field(default_factory=list)


def _coarse(search: _Search, base: DesignSpec, name: str, target: float,
            h: float) -> _Stage:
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
    stage = _Stage(name)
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


def _fine(search: _Search, base: DesignSpec, stage: _Stage, target: float, h: float):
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


def find_design_by_simulation(base: DesignSpec, *, target: float,
                              at_volume: float | None = None, at_pressure: float | None = None,
                              free: Sequence[str] = ("theta",), material=None,
                              h: float = C.SIM_DEFAULT_H_MM, coarse_h: float = COARSE_H_MM,
                              channel_face: str = "bonded", envelope: bool = True,
                              log: Callable[[str], None] | None = None) -> SimDesignResult:
    """The design nearest ``base`` whose section FE gives rim angle ``target`` (deg) at the
    input volume ``at_volume`` (mL) or the pressure ``at_pressure`` (kPa). See the module
    docstring."""
    from moldgen.simulate.material import DEFAULT_MATERIAL

    t0 = time.perf_counter()
    if not math.isfinite(target):
        raise SpecError("--target-angle", target, "a finite angle in degrees")
    if (at_volume is None) == (at_pressure is None):
        raise SpecError("--at-volume/--at-pressure", None, "exactly one of the two with "
                        "--by simulate")
    load = (Load("volume", float(at_volume)) if at_volume is not None
            else Load("pressure", float(at_pressure)))
    if not (math.isfinite(load.value) and load.value > 0):
        raise SpecError(f"--at-{load.kind}", load.value, "a positive finite number")
    lo_h, hi_h = C.SIM_MESH_SIZE_RANGE_MM
    for opt, v in (("--mesh-size", h), ("--coarse-mesh-size", coarse_h)):
        if not (lo_h <= v <= hi_h):
            raise SpecError(opt, v, f"an element size in [{lo_h:g}, {hi_h:g}] mm")
    coarse_h = max(coarse_h, h)
    material = DEFAULT_MATERIAL if material is None else material
    free = tuple(free) or ("theta",)
    for name in free:
        parameter_range(base, name)  # validates (sheet needs a sheet)
    search = _Search(load, material, channel_face, log)
    spec = base
    stages = []
    stage = None
    for name in free:
        if log:
            log(f"searching {name} (coarse mesh {coarse_h:g} mm)")
        stage = _coarse(search, spec, name, target, coarse_h)
        stages.append(stage)
        if stage.root is not None:
            break
        if stage.closest is not None:  # go on from the closest design of this stage
            spec = search.spec_at(spec, name, stage.closest.x)
    if stage is None or stage.root is None:
        raise _unreachable(base, spec, target, load, free, stages, coarse_h)
    if log:
        log(f"refining {stage.name} (default mesh {h:g} mm)")
    best, fine_slope, x = _fine(search, spec, stage, target, h)
    found = search.spec_at(spec, stage.name, x)
    notes = []
    if best.phi_deg is None:
        raise _unreachable(base, spec, target, load, free, stages, coarse_h,
                           extra=f"; on the {h:g} mm mesh: {best.limit}")
    if abs(best.phi_deg - target) > FINE_TOL_DEG:
        notes.append(f"the default mesh meets the target to {best.phi_deg - target:+.3f} deg "
                     f"only (tolerance {FINE_TOL_DEG:g}; phi may jump with {stage.name}: "
                     "the ring count or the mesh changes)")
    sens = fine_slope if fine_slope is not None else stage.slope
    sens_h = h if fine_slope is not None else coarse_h
    dtheta = sens if stage.name == "theta" else (stages[0].slope or _theta_slope(stages[0]))
    env = None
    if envelope:
        from moldgen.simulate.verdict import as_built

        if log:
            log(f"as-built envelope (mesh {coarse_h:g} mm)")
        env = as_built(found, material=material, h=coarse_h).to_dict()
    return SimDesignResult(
        spec=dataclasses.replace(found, name=""), target=float(target), load=load,
        achieved=best.phi_deg, pressure_kpa=best.pressure_kpa,
        input_volume_ml=best.input_volume_ml, parameter=stage.name, sensitivity=sens or 0.0,
        sensitivity_mesh_mm=sens_h, dphi_dtheta=dtheta or 0.0, free=free, mesh_mm=h,
        coarse_mesh_mm=coarse_h, material=material if isinstance(material, str)
        else material.name, evaluations=tuple(search.evaluations), envelope=env,
        elapsed_s=time.perf_counter() - t0, notes=tuple(notes))


def _theta_slope(stage: _Stage) -> float:
    feas = [(x, e.phi_deg) for x, e in stage.points if e.phi_deg is not None]
    if len(feas) < 2:
        return 0.0
    (a, fa), (b, fb) = feas[0], feas[-1]
    return (fb - fa) / (b - a)


def _unreachable(base, spec, target, load, free, stages, h, extra="") -> UnreachableTarget:
    parts = [f"target phi {target:g} deg at {load.label} is not reachable by the section FE "
             f"(mesh {h:g} mm)"]
    closest = None
    for st in stages:
        lo, hi = parameter_range(base, st.name)
        vals = [e.phi_deg for _, e in st.points if e.phi_deg is not None]
        rng = (f"phi {min(vals):.3f} to {max(vals):.3f} deg" if vals else "no design reaching "
               "the load")
        parts.append(f"; {st.name} in [{lo:g}, {hi:g}] {PARAMETERS[st.name][1]} gives {rng} "
                     f"(limited by {st.limited_by})")
        if st.closest is not None:
            closest = st.closest
    if closest is not None:
        parts.append(f"; closest: phi {closest.phi_deg:.3f} deg at theta = {spec.theta:g} deg, "
                     f"h_f = {spec.h_f:g}, h_c = {spec.h_c:g} mm"
                     + (f", sheet {current_value(spec, 'sheet'):g} N/mm"
                        if spec.strain_limiter != "none" else ""))
    limits = [(e.x, e.limit) for st in stages for _, e in st.points
              if e.phi_deg is None and e.limit]
    if load.kind == "pressure" and limits:
        x, why = limits[0]
        parts.append(f"; the moulds as built do not reach {load.label} ({why.split(':')[0]} at "
                     f"{PARAMETERS[stages[0].name][0] if stages else 'theta'} = {x:g}: "
                     f"{why.split(':', 1)[-1].strip()[:120]}): a thicker roof (lower --hc or "
                     "higher --hs), a calibrated stiffer batch (moldgen calibrate coupon, then "
                     "--material) or a lower --at-pressure / --working-pressure would get there")
    missing = [n for n in PARAMETERS if n not in free and n != "theta"]
    if missing:
        parts.append(f"; or free more parameters (--free {','.join(missing)})")
    parts.append(extra)
    value = closest.phi_deg if closest is not None else float("nan")
    return UnreachableTarget("".join(parts), value, dataclasses.replace(spec, name=""))
