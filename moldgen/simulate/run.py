"""Load continuation of the section model and the reported quantities.

``simulate(spec, pressures=...)`` raises the channel pressure through the requested values with
adaptive sub-steps; ``simulate(spec, volumes=...)`` injects air volumes (isothermal syringe:
(P_atm + P) V_ch = P_atm (V_ch0 + V_in)) with the pressure as an unknown, so it follows the
solution past a pressure peak. Either way the run stops, with the reason in ``stopped``, when a
step cannot be converged even at SIM_MIN_STEP_FRACTION of the requested step, or when the
top or bottom face stretches past the end of the material's fitted range (a ballooning
skin; ``Material.max_stretch``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate.material import DEFAULT_MATERIAL, Material, material as get_material
from moldgen.simulate.section import Section, SectionMesh, mesh_section, section_from_spec

#: Newton convergence: residual below this fraction of the load's norm (and of the first
#: residual); 1e-8 is far below the 1e-3 accuracy the outputs are reported to.
SIM_NEWTON_RTOL = 1e-8
SIM_NEWTON_MAX_ITER = 25
#: A load step is halved after a failed Newton solve; below this fraction of the requested step
#: the continuation stops and reports the limit it reached.
SIM_MIN_STEP_FRACTION = 1.0 / 256.0


@dataclass(frozen=True)
class Step:
    pressure_kpa: float
    input_volume_ml: float
    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float
    channel_volume_ml: float
    max_stretch: float
    strain_top: tuple[tuple[float, ...], tuple[float, ...]]
    strain_bottom: tuple[tuple[float, ...], tuple[float, ...]]
    #: The deformed section's boundary, for pictures (not in to_dict): one closed polyline
    #: per loop (outer contour, then the channels), each ((r...), (z...)) in mm.
    outline: tuple = field(default=(), repr=False, compare=False)
    #: The deformed bottom face as the dome profile (not in to_dict): ((r...), (u_z...)) in mm,
    #: inner edge to rim, u_z above the rim's bottom corner (the dome height's definition).
    bottom_profile: tuple = field(default=(), repr=False, compare=False)

    def to_dict(self) -> dict:
        return {"pressure_kpa": self.pressure_kpa, "input_volume_ml": self.input_volume_ml,
                "phi_deg": self.phi_deg, "dome_height_mm": self.dome_height_mm,
                "cavity_volume_ml": self.cavity_volume_ml,
                "channel_volume_ml": self.channel_volume_ml, "max_stretch": self.max_stretch,
                "strain_top": {"r_over_R": list(self.strain_top[0]),
                               "eps_rr": list(self.strain_top[1])},
                "strain_bottom": {"r_over_R": list(self.strain_bottom[0]),
                                  "eps_rr": list(self.strain_bottom[1])}}


@dataclass(frozen=True)
class Simulation:
    spec: object
    section: Section
    material: Material
    mesh: dict
    control: str
    steps: tuple[Step, ...]
    stopped: str | None
    limit_point: dict | None = None
    #: snap-throughs passed under volume control (see run._through_fold); empty if none
    snaps: tuple = ()
    elapsed_s: float = 0.0
    notes: tuple[str, ...] = field(default=())
    #: The unloaded section's boundary, as :attr:`Step.outline` (for pictures; not in to_dict).
    outline: tuple = field(default=(), repr=False, compare=False)
    #: non-axisymmetric stability along the run (moldgen.simulate.bifurcation.scan): the first
    #: critical point of each harmonic n (None: none within the run), or None if not checked
    stability: dict | None = None

    def to_dict(self) -> dict:
        return {"spec": self.spec.to_dict() if hasattr(self.spec, "to_dict") else None,
                "material": self.material.to_dict(), "section": self.section.to_dict(),
                "mesh": self.mesh, "control": self.control, "stopped": self.stopped,
                "limit_point": self.limit_point, "snaps": list(self.snaps),
                "stability": self.stability,
                "elapsed_s": self.elapsed_s,
                "notes": list(self.notes), "steps": [s.to_dict() for s in self.steps]}

    def step_at(self, *, pressure_kpa=None, input_volume_ml=None) -> Step | None:
        for s in self.steps:
            if pressure_kpa is not None and abs(s.pressure_kpa - pressure_kpa) < 1e-9:
                return s
            if input_volume_ml is not None and abs(s.input_volume_ml - input_volume_ml) < 1e-9:
                return s
        return None


def build_model(sec: Section, msh: SectionMesh, mat: Material):
    from moldgen.simulate.fe import Model

    fix = int(msh.bottom_nodes[0])  # u_z = 0 at the inner bottom corner (rigid translation)
    membrane = None
    if sec.sheet_z is not None and len(msh.sheet_nodes) >= 2:
        membrane = (msh.sheet_nodes, sec.sheet_stiffness, sec.sheet_wrinkle_strain)
        if sec.sheet_petals:
            membrane += (sec.sheet_petals, sec.sheet_petal_radius)
    return Model(msh.p, msh.t, mat, modulus=msh.modulus, axis_fixed=sec.R_in == 0.0,
                 fix_uz_node=fix, membrane=membrane)


def _surface_strain(X: np.ndarray, x: np.ndarray, nodes: np.ndarray, R: float):
    dX = np.diff(X[:, nodes], axis=1)
    dx = np.diff(x[:, nodes], axis=1)
    eps = np.linalg.norm(dx, axis=0) / np.linalg.norm(dX, axis=0) - 1.0
    rm = 0.5 * (X[0, nodes[:-1]] + X[0, nodes[1:]]) / R
    return tuple(float(v) for v in rm), tuple(float(v) for v in eps)


def boundary_loops(t: np.ndarray) -> list[np.ndarray]:
    """The node loops of a triangle mesh's boundary (edges in one triangle only), each in
    the triangles' orientation, the longest (the outer contour) first."""
    e = np.hstack([t[[0, 1]], t[[1, 2]], t[[2, 0]]]).T          # directed edges
    key = np.sort(e, axis=1)
    _, inv, count = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    nxt = {int(a): int(b) for a, b in e[count[inv.ravel()] == 1]}
    loops = []
    while nxt:
        start, loop = next(iter(nxt)), []
        node = start
        while node in nxt:
            loop.append(node)
            node = nxt.pop(node)
        loops.append(np.array(loop))
    return sorted(loops, key=len, reverse=True)


def outline(xd: np.ndarray, loops: Sequence[np.ndarray]) -> tuple:
    """((r...), (z...)) of every loop at the node positions ``xd`` (2, n)."""
    return tuple((tuple(float(v) for v in xd[0, lp]), tuple(float(v) for v in xd[1, lp]))
                 for lp in loops)


def measure(model, msh: SectionMesh, sec: Section, x: np.ndarray, pressure: float,
            v_in_mm3: float, vch_mm3: float, loops: Sequence[np.ndarray] | None = None) -> Step:
    u = x[: model.nu]
    X = model.mesh.p
    xd = X + model.nodal_displacement(u)
    rim = msh.rim_nodes
    d = xd[:, rim[-1]] - xd[:, rim[0]]
    phi = math.degrees(math.atan2(d[0], d[1]))
    b = msh.bottom_nodes
    zb = xd[1, b]
    rb = xd[0, b]
    dome = float(zb[0] - zb[-1])
    cav = float(np.sum(math.pi * np.diff(rb ** 2) * (0.5 * (zb[1:] + zb[:-1]) - zb[-1])))
    return Step(pressure_kpa=float(pressure), input_volume_ml=float(v_in_mm3) / 1000.0,
                phi_deg=phi, dome_height_mm=dome, cavity_volume_ml=cav / 1000.0,
                channel_volume_ml=float(vch_mm3) / 1000.0,
                max_stretch=model.max_stretch(x),
                strain_top=_surface_strain(X, xd, msh.top_nodes, sec.R),
                strain_bottom=_surface_strain(X, xd, msh.bottom_nodes, sec.R),
                outline=outline(xd, boundary_loops(msh.t) if loops is None else loops),
                bottom_profile=(tuple(float(v) for v in rb),
                                tuple(float(v - zb[-1]) for v in zb)))


def input_volume(P: float, vch: float, vch0: float) -> float:
    """Air (at atmospheric pressure) pushed in to hold the channel at gauge pressure P."""
    return (C.ATMOSPHERE_KPA + P) / C.ATMOSPHERE_KPA * vch - vch0


def _check_targets(values: Sequence[float], name: str) -> list[float]:
    vals = [float(v) for v in values]
    if not vals or any(not math.isfinite(v) or v < 0 for v in vals):
        raise SpecError(name, ",".join(f"{v:g}" for v in vals), "non-negative finite values")
    if any(b <= a for a, b in zip(vals, vals[1:])):
        raise SpecError(name, ",".join(f"{v:g}" for v in vals), "increasing values")
    return vals


@dataclass(frozen=True)
class _Problem:
    """What every load step needs: the section, its mesh and FE model, the control mode, the
    unloaded channel volume (mm^3) and the Newton solver."""

    sec: Section
    msh: SectionMesh
    model: object
    control: str
    vch0: float
    newton: Callable
    #: the mesh's boundary loops (for Step.outline), found once per run
    loops: tuple = ()

    def channel_volume(self, x: np.ndarray) -> float:
        return self.model.channel_volume(x[: self.model.nu])

    def step(self, x: np.ndarray, P: float, vch: float | None = None) -> Step:
        """The reported quantities at the state (x, P)."""
        vch = self.channel_volume(x) if vch is None else vch
        return measure(self.model, self.msh, self.sec, x, P, input_volume(P, vch, self.vch0),
                       vch, self.loops or None)

    def volume_constraint(self, vtarget_ml: float):
        """The isothermal syringe's constraint at the input volume ``vtarget_ml`` for newton:
        g(x, P, f) -> (value, d/du, d/dP), scaled by the target (f: the pressure load vector,
        dV_ch/du)."""
        vt = vtarget_ml * 1000.0
        model, vch0 = self.model, self.vch0

        def g(xx, PP, f):
            vch = model.channel_volume(xx[: model.nu])
            val = input_volume(PP, vch, vch0) - vt
            gu = np.concatenate([(C.ATMOSPHERE_KPA + PP) / C.ATMOSPHERE_KPA * f,
                                 np.zeros(model.np_)])
            return val / max(vt, 1.0), gu / max(vt, 1.0), vch / C.ATMOSPHERE_KPA / max(vt, 1.0)
        return g

    def solve(self, x: np.ndarray, P: float, load: float):
        """Newton from (x, P) to the load parameter ``load``: (x, P, iterations), or None if
        it does not converge to a finite state."""
        try:
            if self.control == "pressure":
                xn, Pn, it = self.newton(self.model, x, load, rtol=SIM_NEWTON_RTOL,
                                         max_iter=SIM_NEWTON_MAX_ITER)
            else:
                xn, Pn, it = self.newton(self.model, x, P, rtol=SIM_NEWTON_RTOL,
                                         max_iter=SIM_NEWTON_MAX_ITER,
                                         volume_target=self.volume_constraint(load))
            ok = np.all(np.isfinite(xn))
        except (RuntimeError, FloatingPointError, ValueError, np.linalg.LinAlgError):
            ok = False
        return (xn, Pn, it) if ok else None


@dataclass
class _Path:
    """The continuation's state as it advances: the solution (x, P), the load parameter lam
    (pressure in kPa or input volume in mL), the (P, V_ch) history, the pressure peak so far,
    and what is reported (steps, why it stopped, the limit point)."""

    x: np.ndarray
    vch0: float
    P: float = 0.0
    lam: float = 0.0
    steps: list = field(default_factory=list)
    stopped: str | None = None
    limit: dict | None = None
    peak: dict = field(default_factory=lambda: {"P": 0.0, "V": 0.0})
    hist: list = field(default_factory=list)
    prev: tuple | None = None   # the previous converged (x, P, lam), for the predictor
    snaps: list = field(default_factory=list)   # the snap-throughs passed (volume control)
    #: every converged state (bifurcation.PathState), for the stability scan
    states: list = field(default_factory=list)

    def predict(self, load: float) -> tuple[np.ndarray, float]:
        """Secant predictor along the path: (x, P) extrapolated linearly in the load
        parameter from the last two converged states (the last one alone at the start)."""
        if self.prev is None or self.lam <= self.prev[2]:
            return self.x, self.P
        xp, Pp, lp = self.prev
        a = (load - self.lam) / (self.lam - lp)
        return self.x + a * (self.x - xp), self.P + a * (self.P - Pp)

    def accept(self, prob: _Problem, xn: np.ndarray, Pn: float, load: float,
               step: Step | None = None) -> float:
        """Move to a converged state; record the history and the pressure peak (and, under
        volume control, the limit point once the pressure falls, and the pressure's minimum
        after it). Returns V_ch (mm^3)."""
        self.prev = (self.x, self.P, self.lam)
        self.x, self.P, self.lam = xn, Pn, load
        P = self.P
        vch = prob.channel_volume(self.x)
        self.hist.append((P, vch))
        V = input_volume(P, vch, self.vch0) / 1000.0
        step = prob.step(self.x, P, vch) if step is None else step
        from moldgen.simulate.bifurcation import PathState

        self.states.append(PathState(self.x, P, load, prob.control, V, step.phi_deg,
                                     step.dome_height_mm, step.cavity_volume_ml))
        if self.limit is None and P > self.peak["P"]:
            self.peak = {"P": P, "V": V, "face": _leading_face(step)}
        elif prob.control == "volume" and self.limit is None and P < self.peak["P"] * (1 - 1e-6):
            self.limit = _limit_point(self.hist, self.vch0, self.peak)
        if self.limit is not None:
            lp = self.limit
            if lp["minimum"] is None or P < lp["minimum"]["pressure_kpa"]:
                lp["minimum"] = {"pressure_kpa": P, "input_volume_ml": V}
                lp["rises_again"] = None
            elif P > lp["minimum"]["pressure_kpa"] * (1 + 1e-3) and lp["rises_again"] is None:
                lp["rises_again"] = {"from_pressure_kpa": lp["minimum"]["pressure_kpa"],
                                     "from_input_volume_ml": lp["minimum"]["input_volume_ml"],
                                     "note": "the pressure rises again past this minimum (the "
                                             "ballooning skin stiffens)"}
        return vch


def _leading_face(step: Step) -> str:
    """The face (top: the channel roof, bottom: the floor) with the larger surface strain."""
    return "top" if max(step.strain_top[1]) >= max(step.strain_bottom[1]) else "bottom"


def _limit_point(hist, vch0: float, peak: dict) -> dict:
    """The pressure maximum: the vertex of the parabola P(V_in) through the accepted states
    around the largest pressure (the largest pressure itself if they do not bracket it)."""
    V = [input_volume(P, v, vch0) / 1000.0 for P, v in hist]
    Ps = [P for P, _ in hist]
    k = int(np.argmax(Ps))
    P_lim, V_lim = peak["P"], peak["V"]
    if 0 < k < len(Ps) - 1:
        a, b, c = np.polyfit(V[k - 1:k + 2], Ps[k - 1:k + 2], 2)
        if a < 0:
            v = -b / (2 * a)
            if V[k - 1] <= v <= V[k + 1]:
                P_lim, V_lim = float(np.polyval((a, b, c), v)), float(v)
    return {"pressure_kpa": P_lim, "input_volume_ml": V_lim, "face": peak["face"],
            "note": f"pressure maximum: beyond it the {peak['face']} face's skin (the channel "
                    f"{'roof' if peak['face'] == 'top' else 'floor'}) balloons -- the pressure "
                    f"falls as the injected volume rises (parabola through the states around "
                    f"the largest pressure reached)",
            "minimum": None, "rises_again": None}


def _ballooning(step: Step, P: float, limit: float = C.SIM_MAX_SURFACE_STRETCH) -> str | None:
    """The stop reason if the top or bottom face of ``step`` stretched past ``limit`` (the
    end of the material's fitted range), else None."""
    face, stretch = max((("top", 1.0 + max(step.strain_top[1])),
                         ("bottom", 1.0 + max(step.strain_bottom[1]))),
                        key=lambda t: t[1])
    if stretch <= limit:
        return None
    skin = "roof" if face == "top" else "floor"
    return (f"ballooning: the {face} face (the channel {skin}) stretched "
            f"{100 * (stretch - 1):.0f} % (limit "
            f"{100 * (limit - 1):.0f} %, the end of the material's "
            f"fitted range) at P = {P:.3g} kPa, V_in = {step.input_volume_ml:.3g}"
            " mL")


#: The deformed boundary is checked for crossings (contact, or a skin its elements no longer
#: resolve) once an element stretches past this, so the check (~4 ms a state) stays out of
#: ordinary runs: a crossing needs a skin thinned to a fraction of its elements' length or a
#: bulge reaching another surface; the first ones measured came at max stretch 7.3-9.5 (the
#: unreinforced swimmer and an R = 20 mm disk, meshes 0.5-1.5 mm; docs/simulate.md).
SIM_CROSSING_CHECK_STRETCH = 3.0


def _unresolved(step: Step) -> str | None:
    """The stop reason if the deformed section's boundary crosses itself, else None."""
    from moldgen.simulate.crossing import first_crossing

    if step.max_stretch <= SIM_CROSSING_CHECK_STRETCH:
        return None
    hit = first_crossing(step.outline)
    if hit is None:
        return None
    return (f"unresolved: the deformed section's boundary crosses itself at (r, z) = "
            f"({hit[0]:.3g}, {hit[1]:.3g}) mm at max stretch {step.max_stretch:.3g} -- a "
            f"skin meets another part of the section or the axis (contact is not modelled), "
            f"or it is too thin for its elements' length (try a smaller --mesh-size)")


def _stretch_limit(prob: _Problem) -> float:
    """The end of the material's fitted range (every Material carries it)."""
    return prob.model.material.max_stretch


def _advance(prob: _Problem, path: _Path, target: float, total: float,
             progress: Callable[[float], None] | None,
             check: Callable[[_Path], str | None] | None = None) -> None:
    """Raise the load from path.lam to ``target`` in adaptive sub-steps (halved on failure,
    grown by 1.5 after an easy solve); sets path.stopped if it cannot get there, or when
    ``check`` (called with the path after each accepted sub-step) returns a reason."""
    gap = target - path.lam
    dl = gap
    while path.lam < target - 1e-12:
        dl = min(dl, target - path.lam)
        trial = path.lam + dl
        solved = prob.solve(*path.predict(trial), trial)
        if solved is None:
            dl *= 0.5
            if dl < SIM_MIN_STEP_FRACTION * max(gap, 1e-9):
                if prob.control == "volume" and _through_fold(prob, path, target, progress,
                                                              total):
                    dl = target - path.lam
                    continue
                if not path.stopped:
                    path.stopped = _stop_reason(prob.control, path.lam, path.P, path.hist,
                                                prob.model)
                return
            continue
        xn, Pn, it = solved
        step = prob.step(xn, Pn)
        unresolved = _unresolved(step)
        if unresolved:         # bracket the last resolved state as a failed step would
            dl *= 0.5
            if dl < SIM_MIN_STEP_FRACTION * max(gap, 1e-9):
                path.stopped = unresolved
                return
            continue
        limit = _stretch_limit(prob)
        if _ballooning(step, Pn, limit):
            xn, Pn, trial, step = _refine_stop(prob, path, (xn, Pn, trial, step))
        path.accept(prob, xn, Pn, trial, step)
        if progress:
            progress(min(path.lam / total, 1.0))
        path.stopped = _ballooning(step, path.P, limit)
        if not path.stopped and check is not None:
            path.stopped = check(path)
        if path.stopped:
            path.steps.append(step)
            return
        if it <= 4:
            dl *= 1.5


#: the as-built verdict's pressure leg tests the stability of every this many accepted states
#: and stops at the first unstable one (simulate's stop_at_bifurcation)
SIM_CHECK_EVERY = 2


#: the load interval (relative) to which the point where a face passes the end of the fitted
#: range is bracketed (so the reported stop does not depend on the step sequence)
SIM_STOP_LOAD_RTOL = 0.01


def _refine_stop(prob: _Problem, path: _Path, hi):
    """Bisect the load between the last accepted state (not ballooning) and ``hi`` = (x, P,
    lam, step), which balloons, to SIM_STOP_LOAD_RTOL; the states below the limit found on
    the way are accepted into the path. Returns the ballooning state nearest the limit."""
    while hi[2] - path.lam > SIM_STOP_LOAD_RTOL * abs(hi[2]):
        mid = 0.5 * (path.lam + hi[2])
        a = (mid - path.lam) / (hi[2] - path.lam)
        solved = prob.solve(path.x + a * (hi[0] - path.x), path.P + a * (hi[1] - path.P), mid)
        if solved is None:
            break
        xm, Pm, _ = solved
        sm = prob.step(xm, Pm)
        if _ballooning(sm, Pm, _stretch_limit(prob)):
            hi = (xm, Pm, mid, sm)
        else:
            path.accept(prob, xm, Pm, mid, sm)
    return hi


#: Arc-length continuation past a fold of the input volume (volume control cannot pass it):
#: at most this many arc steps per fold, each step at least this fraction of the first one,
#: and a converged step may turn the path by at most 45 degrees (|z - z_1| <= sqrt(2) ds in
#: the scaled norm), else it is halved -- so the arc cannot jump to another branch.
SIM_ARC_MAX_STEPS = 400
SIM_ARC_MIN_STEP_FRACTION = 1e-4
SIM_ARC_MAX_TURN = math.sqrt(2.0)


def _through_fold(prob: _Problem, path: _Path, target: float,
                  progress: Callable[[float], None] | None, total: float) -> bool:
    """Volume control has failed at path.lam: follow the equilibrium path in (x, P) by
    pseudo-arclength continuation (Riks: the step's projection on the last secant is fixed;
    displacements and pressure scaled alike) until the input volume passes path.lam again.

    Under a syringe the volume is the load. If the path's volume first falls (a fold: one
    ring's skin balloons while the others deflate -- the two-balloon instability) the
    actuator snaps, at that volume, to the state where the path comes back to it; that state
    is found by volume control from the two arc states around it, accepted, and the snap is
    recorded in path.snaps. If the volume never falls, the arc just carried the path over a
    hard stretch and it lands where it first passes the volume again. Returns True once
    landed; False with path.stopped set (or unset, for the caller's generic reason)."""
    from moldgen.simulate.newton import newton

    if path.prev is None:
        return False
    model, nu = prob.model, prob.model.nu
    v_fold = path.lam
    x1, P1 = path.x, path.P
    x0, P0 = path.prev[0], path.prev[1]
    c = float(np.linalg.norm(x1[:nu])) / max(abs(P1), 1e-9)   # kPa -> displacement scale

    def dist(dx, dP):
        return math.sqrt(float(dx[:nu] @ dx[:nu]) + (c * dP) ** 2)

    ds = dist(x1 - x0, P1 - P0)
    if not ds > 0:
        return False
    ds_min = SIM_ARC_MIN_STEP_FRACTION * ds
    before = prob.step(x1, P1)
    v1, fell = v_fold, False
    v_low = v_fold
    for _ in range(SIM_ARC_MAX_STEPS):
        n = dist(x1 - x0, P1 - P0)
        tx, tP = (x1 - x0) / n, (P1 - P0) / n
        while True:
            def g(xx, PP, f, tx=tx, tP=tP, ds=ds, x1=x1, P1=P1):
                gu = np.zeros_like(xx)
                gu[:nu] = tx[:nu] / ds
                return ((float(tx[:nu] @ (xx - x1)[:nu]) + c * c * tP * (PP - P1) - ds) / ds,
                        gu, c * c * tP / ds)
            try:
                xn, Pn, it = newton(model, x1 + ds * tx, P1 + ds * tP, rtol=SIM_NEWTON_RTOL,
                                    max_iter=SIM_NEWTON_MAX_ITER, volume_target=g)
                ok = bool(np.all(np.isfinite(xn))) and dist(xn - x1, Pn - P1) <= \
                    SIM_ARC_MAX_TURN * ds
            except (RuntimeError, FloatingPointError, ValueError, np.linalg.LinAlgError):
                ok = False
            if ok:
                break
            ds *= 0.5
            if ds < ds_min:
                path.stopped = (f"no convergence past the fold of the input volume at "
                                f"{v_fold:.4g} mL (P = {path.P:.4g} kPa): the arc-length "
                                f"continuation stalled at V_in = {v1:.4g} mL, P = {P1:.4g} "
                                f"kPa")
                return False
        vn = input_volume(Pn, prob.channel_volume(xn), prob.vch0) / 1000.0
        stn = prob.step(xn, Pn)
        if vn < v_fold * (1.0 - 1e-9):
            fell = True
            v_low = min(v_low, vn)
        reason = _ballooning(stn, Pn, _stretch_limit(prob))
        if reason and (fell or vn <= v_fold):
            path.stopped = ("snap-through at V_in = " f"{v_fold:.4g} mL (P = {path.P:.4g} "
                            "kPa): on the unstable path beyond it " + reason.split(": ", 1)[1]
                            + " -- the state the actuator snaps to lies past the end of the "
                            "material's fitted range")
            path.snaps.append(_snap(before, None, v_fold, v_low))
            return False
        unresolved = _unresolved(stn)
        if unresolved:
            path.stopped = (f"snap-through at V_in = {v_fold:.4g} mL (P = {path.P:.4g} kPa): "
                            f"the unstable path beyond it is not resolved: "
                            f"{unresolved.split(': ', 1)[1]}")
            path.snaps.append(_snap(before, None, v_fold, v_low))
            return False
        if vn > v_fold:
            land = v_fold if fell else min(vn, target)
            a = (land - v1) / (vn - v1) if vn != v1 else 1.0
            solved = prob.solve(x1 + a * (xn - x1), P1 + a * (Pn - P1), land)
            if solved is None:            # land on the arc state itself
                land, (xl, Pl) = vn, (xn, Pn)
            else:
                xl, Pl, _ = solved
            step = prob.step(xl, Pl)
            unresolved = _unresolved(step)
            if unresolved:
                path.snaps.append(_snap(before, step, v_fold, v_low, resolved=False))
                path.stopped = (f"snap-through at V_in = {v_fold:.4g} mL (P = {path.P:.4g} "
                                f"kPa): the state it snaps to (P = {Pl:.4g} kPa, max stretch "
                                f"{step.max_stretch:.3g}) is not resolved: "
                                f"{unresolved.split(': ', 1)[1]}")
                return False
            path.accept(prob, xl, Pl, land, step)
            path.prev = (x1, P1, v1) if v1 < land else None
            if fell:
                path.snaps.append(_snap(before, step, v_fold, v_low))
            if progress:
                progress(min(path.lam / total, 1.0))
            path.stopped = _ballooning(step, Pl, _stretch_limit(prob))
            if path.stopped:
                path.steps.append(step)
                return False
            return True
        x0, P0, x1, P1, v1 = x1, P1, xn, Pn, vn
        if it <= 4:
            ds *= 1.5
    path.stopped = (f"no convergence past the fold of the input volume at {v_fold:.4g} mL: "
                    f"{SIM_ARC_MAX_STEPS} arc-length steps did not bring the path back to it")
    return False


def _ring_of(step: Step) -> float:
    """r/R of the largest surface strain of ``step`` (on the face that strains most): where the
    ballooning skin is."""
    r, e = step.strain_bottom if max(step.strain_bottom[1]) >= max(step.strain_top[1]) \
        else step.strain_top
    return float(r[int(np.argmax(e))])


def _snap(before: Step, after: Step | None, v_fold: float, v_low: float,
          resolved: bool = True) -> dict:
    """The report of one snap-through under volume control (``to``: the state it snaps to,
    None if not reached; ``resolved`` False if that state is not resolved, see _unresolved)."""
    out = {"input_volume_ml": v_fold, "from": {"pressure_kpa": before.pressure_kpa,
                                                 "phi_deg": before.phi_deg,
                                                 "max_stretch": before.max_stretch,
                                                 "peak_r_over_R": _ring_of(before)},
           "to": None, "path_volume_min_ml": v_low}
    if after is not None:
        out["to"] = {"pressure_kpa": after.pressure_kpa, "phi_deg": after.phi_deg,
                     "max_stretch": after.max_stretch, "peak_r_over_R": _ring_of(after),
                     "resolved": resolved}
        out["note"] = (f"snap-through at V_in = {v_fold:.4g} mL: the equilibrium path's input "
                       f"volume folds back (to {v_low:.4g} mL) -- one channel's skin "
                       f"balloons while the others deflate -- so under a syringe the "
                       f"actuator jumps, at this volume, from P = {before.pressure_kpa:.4g} "
                       f"to {after.pressure_kpa:.4g} kPa and phi {before.phi_deg:.3g} to "
                       f"{after.phi_deg:.3g} deg (arc-length continuation)")
    else:
        out["note"] = (f"snap-through at V_in = {v_fold:.4g} mL: the equilibrium path's input "
                       f"volume folds back (to {v_low:.4g} mL at least) -- one channel's skin "
                       f"balloons while the others deflate; the state it snaps to was not "
                       f"reached (see stopped)")
    return out


def _continuation(prob: _Problem, targets: list[float],
                  progress: Callable[[float], None] | None) -> _Path:
    """Follow the solution through ``targets``: one reported step at each target reached,
    and the state where the run stopped, if it did."""
    path = _Path(x=np.zeros(prob.model.nu + prob.model.np_), vch0=prob.vch0)
    path.hist.append((0.0, prob.vch0))
    from moldgen.simulate.bifurcation import PathState

    path.states.append(PathState(path.x, 0.0, 0.0, prob.control, 0.0, 0.0, 0.0, 0.0))
    total = targets[-1] if targets[-1] > 0 else 1.0
    for target in targets:
        _advance(prob, path, target, total, progress)
        if path.stopped:
            break
        path.steps.append(prob.step(path.x, path.P))
    if path.stopped and (not path.steps or path.steps[-1].pressure_kpa != path.P):
        path.steps.append(prob.step(path.x, path.P))
    if path.stopped and path.stopped.startswith("limit point") and path.limit is None:
        last = path.steps[-1]
        path.limit = {"pressure_kpa": path.P, "input_volume_ml": last.input_volume_ml,
                      "face": _leading_face(last),
                      "note": "pressure control stops at the pressure maximum (the last "
                              "converged pressure; --volume follows the solution past it)",
                      "minimum": None, "rises_again": None}
    return path


def _continue_under_pressure(prob: _Problem, path: _Path, targets: list[float],
                             progress: Callable[[float], None] | None,
                             check: Callable[[_Path], str | None] | None = None) -> _Path:
    """Go on from a volume-controlled path under pressure control (the load parameter is now
    the pressure, so the predictor's history carries over) through ``targets`` (kPa); ``check``
    as in :func:`_advance`."""
    path.lam = path.P
    if path.prev is not None:
        path.prev = (path.prev[0], path.prev[1], path.prev[1])
    total = targets[-1] if targets[-1] > 0 else 1.0
    for target in targets:
        if target <= path.P:
            continue
        _advance(prob, path, target, total, progress, check)
        if path.stopped:
            break
        path.steps.append(prob.step(path.x, path.P))
    if path.stopped and path.steps[-1].pressure_kpa != path.P:
        path.steps.append(prob.step(path.x, path.P))
    return path


def _notes(spec) -> tuple[str, ...]:
    notes = ("spiral modelled as concentric rings; inlet bend and port left out",
             "strain = engineering stretch - 1 of surface segments along the meridian "
             "(reference r/R at segment midpoints)",
             "phi = rotation of the rim face (positive: top face convex, the paper's doming); "
             "dome height = u_z(inner edge) - u_z(rim) of the bottom face")
    if spec.draft > 0:
        notes += (f"--draft {spec.draft:g} deg is not modelled (vertical channel walls)",)
    return notes


def simulate(spec, *, pressures: Sequence[float] | None = None,
             volumes: Sequence[float] | None = None, material: str | Material = DEFAULT_MATERIAL,
             h: float = C.SIM_DEFAULT_H_MM, channel_face: str = "bonded",
             bond: float | None = None, top_roof: float | None = None,
             progress: Callable[[float], None] | None = None,
             then_pressures: Sequence[float] | None = None,
             stability: bool = True, stop_at_bifurcation: bool = False) -> Simulation:
    """Run the section FE of ``spec`` through the requested pressures (kPa) or input volumes
    (mL); see the module docstring. ``then_pressures`` (with ``volumes``): having reached the
    last volume, the same continuation goes on under pressure control through these
    pressures (those above the pressure reached), each an exact pressure-controlled solve
    (control "volume+pressure": the as-built verdict's one run). ``stability``: scan the
    converged states for the first critical point of the harmonics n = 1-4
    (:mod:`moldgen.simulate.bifurcation`; ``Simulation.stability``). ``stop_at_bifurcation``
    (with ``then_pressures``): if the state at the last volume is already unstable, the run
    stops there instead of going on under pressure (the as-built verdict's envelope ends at
    the first critical point anyway)."""
    from moldgen.simulate.newton import newton

    if (pressures is None) == (volumes is None):
        raise SpecError("--pressure/--volume", "both" if pressures else "neither",
                        "exactly one of --pressure or --volume")
    mat = material if isinstance(material, Material) else get_material(material)
    t0 = time.perf_counter()
    sec = section_from_spec(spec, channel_face=channel_face, bond=bond, top_roof=top_roof)
    msh = mesh_section(sec, h)
    model = build_model(sec, msh, mat)
    mesh_info = {"size_mm": h, "nodes": int(msh.p.shape[1]), "elements": int(msh.t.shape[1]),
                 "dofs": int(model.nu + model.np_), "element": "Taylor-Hood P2/P1 triangles"}
    control = "pressure" if pressures is not None else "volume"
    targets = _check_targets(pressures if pressures is not None else volumes,
                             "--pressure" if pressures is not None else "--volume")
    vch0 = model.channel_volume(np.zeros(model.nu + model.np_)[: model.nu])
    loops = tuple(boundary_loops(msh.t))
    prob = _Problem(sec=sec, msh=msh, model=model, control=control, vch0=vch0, newton=newton,
                    loops=loops)
    if then_pressures is not None and control == "volume":
        then = _check_targets(then_pressures, "then_pressures")
        half = (lambda f: progress(0.5 * f)) if progress else None
        rest = (lambda f: progress(0.5 + 0.5 * f)) if progress else None
        path = _continuation(prob, targets, half)
        H, known, check = None, None, None
        if not path.stopped and stability and stop_at_bifurcation:
            from moldgen.simulate.bifurcation import unstable_harmonics
            from moldgen.simulate.stability import Harmonic

            H, known = Harmonic(model), {}
            k = len(path.states) - 1
            bad = unstable_harmonics(H, path.states[k], cache=known, k=k)
            if bad:
                path.stopped = (f"bifurcation: the axisymmetric state at V_in = "
                                f"{path.states[k].input_volume_ml:.4g} mL (P = {path.P:.4g} kPa) "
                                f"is unstable against the harmonic(s) n = "
                                f"{', '.join(map(str, bad))}: the run does not go on under "
                                "pressure")

            last_tested = [k]

            def check(p: _Path) -> str | None:
                # every SIM_CHECK_EVERY-th state the pressure leg accepts is tested (the scan
                # reuses the tests and bisects the others): the run stops at the first
                # unstable one -- the envelope ends at the critical point before it, and the
                # load steps beyond it are not needed
                k = len(p.states) - 1
                if k - last_tested[0] < SIM_CHECK_EVERY:
                    return None
                last_tested[0] = k
                bad = unstable_harmonics(H, p.states[k], cache=known, k=k)
                if not bad:
                    return None
                return (f"bifurcation: the axisymmetric state at P = {p.P:.4g} kPa (V_in = "
                        f"{p.states[k].input_volume_ml:.4g} mL) is unstable against the "
                        f"harmonic(s) n = {', '.join(map(str, bad))}: the run stops there")
        if not path.stopped:
            path = _continue_under_pressure(dataclasses.replace(prob, control="pressure"),
                                            path, then, rest, check)
        control = "volume+pressure"
    else:
        path = _continuation(prob, targets, progress)
        H, known = None, None
    stab = None
    if stability:
        from moldgen.simulate.bifurcation import scan

        stab = scan(prob, path.states, H=H, known=known)
    return Simulation(spec=spec, section=sec, material=mat, mesh=mesh_info, control=control,
                      steps=tuple(path.steps), stopped=path.stopped, limit_point=path.limit,
                      snaps=tuple(path.snaps),
                      elapsed_s=time.perf_counter() - t0, notes=_notes(spec),
                      outline=outline(msh.p, loops), stability=stab)


def _stop_reason(control: str, lam: float, P: float, hist, model) -> str:
    unit = "kPa" if control == "pressure" else "mL"
    comp = ""
    ballooning = False
    if len(hist) >= 3:
        (p0, v0), (p1, v1) = hist[0], hist[1]
        (pa, va), (pb, vb) = hist[-2], hist[-1]
        c0 = (v1 - v0) / max(p1 - p0, 1e-12)
        c1 = (vb - va) / max(pb - pa, 1e-12)
        ratio = c1 / c0 if c0 > 0 else float("inf")
        comp = (f"; dV_ch/dP rose from {c0 / 1000:.3g} to {c1 / 1000:.3g} mL/kPa "
                f"({ratio:.1f}x)")
        ballooning = ratio > 3.0
    if control == "pressure" and ballooning:
        return (f"limit point: no equilibrium beyond P = {P:.4g} kPa (the pressure-volume "
                f"curve flattens{comp}): the channel balloons; --volume follows it past the "
                f"peak")
    return (f"no convergence beyond {lam:.4g} {unit} (P = {P:.4g} kPa) even with steps of "
            f"{SIM_MIN_STEP_FRACTION:g} of the requested one{comp}")
