"""Design by simulation: find the design whose moulds, as built, reach a target rim angle at a
given input volume or pressure -- under the section FE (:mod:`moldgen.simulate.run`), not the
plate model.

One FE run per evaluated design (``simulate(spec, volumes=[V])`` or ``pressures=[P]``; through
:mod:`moldgen.simulate.cache`, so a repeated design is read back). The search is 1-D at a time:

1. **Coarse mesh** (:data:`COARSE_H_MM`): phi at the start design and at both ends of the free
   parameter's range. A sign change of phi - target between adjacent points brackets a
   solution; the bracket nearest the start is refined by the Illinois variant of regula falsi
   (:func:`moldgen.design.inverse._illinois`'s iteration, at most
   :data:`.simsearch.MAX_COARSE_ITER` runs) to :data:`.simsearch.COARSE_TOL_DEG`. A design the
   FE cannot bring to the load (limit point, ballooning skin, no convergence, or a layout that
   does not fit) is infeasible; the feasible range is then bisected toward it
   (:data:`.simsearch.MAX_BOUNDARY_BISECTIONS`).
2. **Default mesh** (``h``): phi at the coarse root; the coarse-to-fine offset is nearly
   constant in the parameter (measured on the swimmer: 0.164 deg at theta = -1.5 and 0.165 at
   +1.5), so a Newton step with the coarse slope, then secant steps on the default mesh, meet
   the target to :data:`.simsearch.FINE_TOL_DEG` in one to three runs.

3. **As-built envelope** of the found design: :func:`moldgen.simulate.verdict.as_built` on the
   coarse mesh (its working-pressure run to ballooning costs ~3x a 4 mL run; on the swimmer
   at theta = 1.5 deg the envelope ends at 8.9 kPa on 1.5 mm against 8.4 kPa on 0.75 mm).

theta is always free, within :data:`.simparams.SIM_THETA_RANGE_DEG`; ``free`` adds h_f, h_c,
channel width, channel wall or the sheet's stiffness, searched in that order only when the
previous ones cannot reach the target (the design nearest the start: fewest parameters changed).
An unreachable target raises :class:`~moldgen.design.inverse.UnreachableTarget` naming the closest
design and what limits it (a range end, or the limit the FE ran into).

No warm start across designs: ``simulate()``'s API starts every run from the unloaded state
(a changed theta is a different mesh), so each evaluation pays its own continuation.

The free parameters and their ranges are :mod:`.simparams`, the result records
:mod:`.simresult`, the one-parameter coarse and fine searches :mod:`.simsearch`; this module is
the driver: input checks, the parameters in turn, the envelope, an unreachable target's message.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Sequence

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.design.inverse import UnreachableTarget
from moldgen.design.simparams import PARAMETERS, current_value, parameter_range
from moldgen.design.simresult import Load, SimDesignResult
from moldgen.design.simsearch import FINE_TOL_DEG, FESearch, Stage, coarse_stage, fine_stage
from moldgen.spec.designspec import DesignSpec

#: The coarse mesh of the bracketing phase, mm (2x the default element size: ~3k dofs for the
#: swimmer, 1-3 s per 4 mL run; phi within ~0.2 deg of the default mesh's, nearly constant).
COARSE_H_MM = 1.5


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
    from moldgen.simulate.section import check_elements, section_from_spec

    # the section FE's size bound, before any run (the coarse mesh is no finer than h)
    check_elements(section_from_spec(base, channel_face=channel_face), h)
    coarse_h = max(coarse_h, h)
    material = DEFAULT_MATERIAL if material is None else material
    free = tuple(free) or ("theta",)
    for name in free:
        parameter_range(base, name)  # validates (sheet needs a sheet)
    search = FESearch(load, material, channel_face, log)
    spec = base
    stages = []
    stage = None
    for name in free:
        if log:
            log(f"searching {name} (coarse mesh {coarse_h:g} mm)")
        stage = coarse_stage(search, spec, name, target, coarse_h)
        stages.append(stage)
        if stage.root is not None:
            break
        if stage.closest is not None:  # go on from the closest design of this stage
            spec = search.spec_at(spec, name, stage.closest.x)
    if stage is None or stage.root is None:
        raise _unreachable(base, spec, target, load, free, stages, coarse_h)
    if log:
        log(f"refining {stage.name} (default mesh {h:g} mm)")
    best, fine_slope, x = fine_stage(search, spec, stage, target, h)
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


def _theta_slope(stage: Stage) -> float:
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
    folds = [(x, why) for x, why in limits if why.startswith("bifurcation")]
    if folds:
        x, why = folds[0]
        parts.append(f"; the moulds as built stop doming before {load.label} ("
                     f"{PARAMETERS[stages[0].name][0] if stages else 'theta'} = {x:g}: "
                     f"{why.split(':')[0]}; beyond it the shape is no longer a dome): a lower "
                     "--at-pressure / --working-pressure would keep it one (the sheet's petal "
                     "count moves the fold by about 1 %, a whole sheet brings it down to a few "
                     "kPa: docs/simulate-validation.md, section 6)")
    elif load.kind == "pressure" and limits:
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
