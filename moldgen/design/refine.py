"""Refine a design found with the composite model under a more complete tier (large, fe).

``moldgen design --model large`` searches with the vectorised composite closed form
(:func:`moldgen.design.inverse.find_design`, milliseconds for the whole grid) and then corrects theta so
that the requested tier meets the target: secant iterations started from the composite
sensitivity d(quantity)/d(theta), each a single evaluation of the tier, theta kept in the
calibrated range and rounded as in the search.
"""

from __future__ import annotations

import dataclasses
import math

from moldgen.design.inverse import QUANTITIES, THETA_DECIMALS, THETA_ROUND_DEG, DesignResult
from moldgen.spec.profiles import CALIBRATED_THETA_RANGE_DEG

#: Secant steps of the refinement; each costs one evaluation of the tier (large: ~0.1-0.3 s).
REFINE_MAX_ITER = 8
#: Stop when the tier meets the target to this relative error (far below the 5 % tier band).
REFINE_RTOL = 1e-4


def refine(result: DesignResult, tier: str) -> DesignResult:
    from moldgen.prediction import plate_prediction as predict

    name, _ = QUANTITIES[result.kind]
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    base = dataclasses.replace(result.spec, model=tier, name="")

    def at(theta: float):
        theta = round(round(theta / THETA_ROUND_DEG) * THETA_ROUND_DEG, THETA_DECIMALS)
        theta = min(max(theta, lo), hi)
        p = predict(dataclasses.replace(base, theta=theta, name=""))
        return theta, p, getattr(p, f"{name}_{tier}") - result.target

    t, p, f = at(result.spec.theta)
    slope = result.sensitivity_per_deg or 1.0
    notes = []
    bracket = None                      # (theta, f) on the other side of the root
    for _ in range(REFINE_MAX_ITER):
        if abs(f) <= REFINE_RTOL * abs(result.target):
            break
        if bracket is not None:         # regula falsi inside the bracket (never leaves it)
            tb, fb = bracket
            t_new = t - f * (tb - t) / (fb - f)
        else:
            t_new = t - f / slope
        t1, p1, f1 = at(t_new)
        if t1 == t:
            if bracket is None:
                notes.append(f"the {tier} model cannot meet the target inside the calibrated "
                             f"theta range [{lo:g}, {hi:g}] deg; closest theta = {t1:g} deg")
            break
        if f1 * f < 0:
            bracket = (t, f)
        elif bracket is None and f1 != f:
            slope = (f1 - f) / (t1 - t)
        t, p, f = t1, p1, f1
    spec = dataclasses.replace(base, theta=t, name="")
    if result.spec.name and not result.spec.name.startswith("R"):
        spec = dataclasses.replace(spec, name=result.spec.name)
    achieved = getattr(p, f"{name}_{tier}")
    if not math.isfinite(achieved) or abs(f) > REFINE_RTOL * abs(result.target) and not notes:
        notes.append(f"refinement under {tier} stopped {f:+.3g} from the target")
    return dataclasses.replace(
        result, spec=spec, achieved=achieved,
        achieved_other_model=getattr(p, f"{name}_composite"),
        warnings=tuple(p.warnings) + tuple(notes), validity=p.validity,
        alternatives=())
