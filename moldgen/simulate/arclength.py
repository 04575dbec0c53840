"""Through a fold under volume control: pseudo-arclength continuation (Riks) when the syringe's
volume step cannot be converged, the snap-through it finds (the two-balloon instability) and
its record.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from moldgen.simulate.problem import SIM_NEWTON_MAX_ITER, SIM_NEWTON_RTOL, _Path, _Problem
from moldgen.simulate.state import Step, input_volume
from moldgen.simulate.stops import _ballooning, _stretch_limit, _unresolved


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
