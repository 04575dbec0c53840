"""Why a section run stops: the limit point of the pressure (volume control), a ballooning skin
past the material's fitted stretch, a boundary that crosses itself (unresolved), and the
reason reported when a load step cannot be converged.
"""

from __future__ import annotations

import numpy as np

from moldgen import constants as C
from moldgen.simulate.state import Step, input_volume

#: A load step is halved after a failed Newton solve; below this fraction of the requested step
#: the continuation stops and reports the limit it reached.
SIM_MIN_STEP_FRACTION = 1.0 / 256.0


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


def _stretch_limit(prob) -> float:
    """The end of the material's fitted range (every Material carries it)."""
    return prob.model.material.max_stretch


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
