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
from typing import Callable, Sequence

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate.arclength import _through_fold
from moldgen.simulate.checks import StabilityChecks
from moldgen.simulate.material import DEFAULT_MATERIAL, Material, material as get_material
from moldgen.simulate.problem import _Path, _Problem
from moldgen.simulate.section import (Section, SectionMesh, check_elements, mesh_section,
                                      section_from_spec)
from moldgen.simulate.state import Simulation, boundary_loops, outline
from moldgen.simulate.stops import (SIM_MIN_STEP_FRACTION, _ballooning, _leading_face,
                                    _stop_reason, _stretch_limit, _unresolved)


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


def _check_targets(values: Sequence[float], name: str) -> list[float]:
    vals = [float(v) for v in values]
    if not vals or any(not math.isfinite(v) or v < 0 for v in vals):
        raise SpecError(name, ",".join(f"{v:g}" for v in vals), "non-negative finite values")
    if any(b <= a for a, b in zip(vals, vals[1:])):
        raise SpecError(name, ",".join(f"{v:g}" for v in vals), "increasing values")
    return vals


def _advance(prob: _Problem, path: _Path, target: float, total: float,
             progress: Callable[[float], None] | None,
             check: StabilityChecks | None = None) -> None:
    """Raise the load from path.lam to ``target`` in adaptive sub-steps (halved on failure,
    grown by 1.5 after an easy solve); sets path.stopped if it cannot get there, or when
    ``check`` (:class:`moldgen.simulate.checks.StabilityChecks`: called with the path and
    the step after each accepted sub-step, polled before each solve) returns a reason -- the
    path may then be back at an earlier state, whose step it returns."""
    gap = target - path.lam
    dl = gap
    while path.lam < target - 1e-12:
        if check is not None:
            reason, back = check.poll(path)
            if reason:            # a state tested meanwhile is unstable: the path is back there
                path.stopped = reason
                if back is not None:
                    path.steps.append(back)
                return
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
            path.stopped, step = check(path, step)
        if path.stopped:
            if step is not None:
                path.steps.append(step)
            return
        if it <= 4:
            dl *= 1.5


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
                             check: StabilityChecks | None = None) -> _Path:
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


def _volume_then_pressure(prob: _Problem, targets: list[float], then: list[float],
                          progress: Callable[[float], None] | None, checked: bool):
    """simulate's volume leg through ``targets``, then its pressure leg through ``then``;
    ``checked``: with the stability checks (:class:`StabilityChecks`, returned open: the
    scan goes on with its threads). Returns (path, H, known, checks) (None, None, None
    unchecked)."""
    half = (lambda f: progress(0.5 * f)) if progress else None
    rest = (lambda f: progress(0.5 + 0.5 * f)) if progress else None
    path = _continuation(prob, targets, half)
    H, known, check = None, None, None
    if path.stopped or not checked:
        if not path.stopped:
            path = _continue_under_pressure(dataclasses.replace(prob, control="pressure"),
                                            path, then, rest)
        return path, H, known, check
    from moldgen.simulate.stability import Harmonic

    H, known = Harmonic(prob.model), {}
    check = StabilityChecks(H, known)
    try:
        k = len(path.states) - 1
        V4 = path.states[k].input_volume_ml
        P4 = path.P

        def at_volume(bad: list[int]) -> str:
            return (f"bifurcation: the axisymmetric state at V_in = {V4:.4g} mL (P = "
                    f"{P4:.4g} kPa) is unstable against the harmonic(s) n = "
                    f"{', '.join(map(str, bad))}: the run does not go on under pressure")

        # the state at the last volume is tested (in the worker, while the pressure leg
        # starts from it); the leg's states every SIM_CHECK_EVERY-th -- the run stops at the
        # first unstable one (the envelope ends at the critical point before it, and the load
        # steps beyond it are not needed; the scan reuses the tests)
        path.stopped, _ = check.submit(path, k, None, at_volume)
        if not path.stopped:
            path = _continue_under_pressure(dataclasses.replace(prob, control="pressure"),
                                            path, then, rest, check)
        reason, back = check.resolve(path)          # the test still outstanding
        if reason:
            path.stopped = reason
            if back is not None:
                path.steps.append(back)
    except BaseException:
        check.close()
        raise
    return path, H, known, check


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
    the first critical point anyway). A mesh past the section FE's size bound
    (``SIM_MAX_ELEMENTS``, its memory) is refused, naming the finest size that fits."""
    from moldgen.simulate.newton import newton

    if (pressures is None) == (volumes is None):
        raise SpecError("--pressure/--volume", "both" if pressures else "neither",
                        "exactly one of --pressure or --volume")
    mat = material if isinstance(material, Material) else get_material(material)
    t0 = time.perf_counter()
    sec = section_from_spec(spec, channel_face=channel_face, bond=bond, top_roof=top_roof)
    check_elements(sec, h)      # before the mesh: a section past the FE's bound is refused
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
    check = None
    try:
        if then_pressures is not None and control == "volume":
            path, H, known, check = _volume_then_pressure(
                prob, targets, _check_targets(then_pressures, "then_pressures"), progress,
                stability and stop_at_bifurcation)
            control = "volume+pressure"
        else:
            path = _continuation(prob, targets, progress)
            H, known = None, None
        stab = None
        if stability:
            from moldgen.simulate.bifurcation import scan

            stab = scan(prob, path.states, H=H, known=known,
                        tests=None if check is None else check.tests)
    finally:
        if check is not None:
            check.close()
    return Simulation(spec=spec, section=sec, material=mat, mesh=mesh_info, control=control,
                      steps=tuple(path.steps), stopped=path.stopped, limit_point=path.limit,
                      snaps=tuple(path.snaps),
                      elapsed_s=time.perf_counter() - t0, notes=_notes(spec),
                      outline=outline(msh.p, loops), stability=stab)


