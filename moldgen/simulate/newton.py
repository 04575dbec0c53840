"""Newton iterations of the section FE at a fixed pressure, or at a volume constraint with the
pressure as an unknown (a bordered solve), on any model with ``residual_and_state``,
``tangent``, ``factor``, ``free``, ``D`` and the mixed-integration-point hooks
(:class:`moldgen.simulate.fe.Model`).
"""

from __future__ import annotations

import math

import numpy as np

#: a Newton iteration whose residual grows past this factor of the best so far is abandoned
#: (the step is cut by the continuation instead of spending the remaining iterations)
DIVERGENCE_FACTOR = 1e3


def newton(model, x0: np.ndarray, pressure: float, *, rtol: float, max_iter: int,
           volume_target=None):
    """Newton iterations at fixed ``pressure`` (or, with ``volume_target=(g, dg)`` a callable
    constraint on (u, P), with the pressure as an unknown: bordered solve). Returns
    (x, pressure, iterations) or raises FloatingPointError / RuntimeError on failure."""
    x = x0.copy()
    x[model.D] = 0.0  # homogeneous Dirichlet conditions
    P = pressure
    I = model.free
    ref = None
    best = math.inf
    model.mip_start()
    for it in range(1, max_iter + 1):
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            R, f, cache = model.residual_and_state(x, P)
        if not np.all(np.isfinite(R)):
            raise FloatingPointError("non-finite residual")
        res = np.linalg.norm(R[I])
        scale = max(np.linalg.norm(P * f), 1e-12)
        if ref is None:
            ref = max(res, scale)
        cons = 0.0
        if volume_target is not None:
            gval, gu, gP = volume_target(x, P, f)
            cons = abs(gval)
        if it > 1 and res <= rtol * max(ref, scale, 1.0) and cons <= 1e-9:
            return x, P, it - 1
        if it > 2 and res > DIVERGENCE_FACTOR * best:
            raise RuntimeError("Newton diverged")
        if it > 1:  # (from the first correction on: a start at rest has no residual)
            best = min(best, res)
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            solve = model.factor(model.tangent(cache))
        dx = np.zeros_like(x)
        if volume_target is None:
            dx[I] = solve(-R[I])
            dP = 0.0
        else:
            x1 = solve(-R[I])
            fI = np.concatenate([f, np.zeros(model.np_)])[I]
            x2 = solve(fI)
            guI = gu[I]
            dP = (-gval - guI @ x1) / (guI @ x2 + gP)
            dx[I] = x1 + dP * x2
        if not np.all(np.isfinite(dx)):
            raise FloatingPointError("singular tangent")
        model.mip_update(cache, dx[: model.nu])
        x = x + dx
        P = P + dP
    raise RuntimeError("Newton did not converge")
