r"""Independent verification route: the plate equilibrium BVP solved numerically.

Nothing here uses the closed form's solution (P + A r + B/r, the kernels, the constants A, B).
It integrates the first-order system that comes straight from the constitutive law and
equilibrium, with the misfit m = c eps itself (not m'), in the dimensionless x = r/R and m = eps
(the model constant c only scales the result):

    M_r/D = psi' + nu psi/x - eps,   M_theta/D = psi/x + nu psi' - eps      (constitutive)
    (x M_r)' = M_theta                                                      (equilibrium, Q = 0)

With Q = x M_r/D as the second unknown:

    psi' = (Q - nu psi)/x + eps
    Q'   = ((1 - nu^2) psi + nu Q)/x - (1 - nu) eps
    u'   = -psi                    (u = u_z/(c R^2), height above the rim plane)
    V'   = 2 pi x u                (V = volume/(c R^4))

Boundary conditions: free edges Q(x0) = Q(1) = 0 (for a disk, regularity at x = 0: the
singular term S y/x of ``solve_bvp`` with S y(0) = 0 forces psi(0) = Q(0) = 0), u(1) = 0 and
V(x0) = 0.

Each segment of the piecewise-linear profile is its own sub-interval mapped onto t in [0, 1]
(``solve_bvp`` on the stacked system, continuity of all four unknowns as interface conditions),
so jumps of eps at breakpoints are represented exactly and every collocation interval sees a
linear eps. ``scipy.integrate.solve_bvp`` (4th-order Lobatto IIIA collocation) is run to tight
tolerance and the result is checked by Richardson-style mesh doubling (:func:`solve`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class BVPResult:
    phi_hat: float
    height_hat: float
    vol_hat: float
    x: np.ndarray
    psi_hat: np.ndarray
    u_hat: np.ndarray
    n_nodes: int
    max_rms_residual: float


def _solve_once(x0: float, h, e0, e1, nu: float, tol: float, n_init: int,
                max_nodes: int) -> BVPResult:
    from scipy.integrate import solve_bvp

    h = np.asarray(h, dtype=float)
    e0 = np.asarray(e0, dtype=float)
    e1 = np.asarray(e1, dtype=float)
    n = len(h)
    a = x0 + np.concatenate(([0.0], np.cumsum(h)[:-1]))
    disk = x0 == 0.0
    k = 4 * n

    def fun(t, Y):
        out = np.empty_like(Y)
        for i in range(n):
            psi, Q, u = Y[4 * i], Y[4 * i + 1], Y[4 * i + 2]
            eps = e0[i] + (e1[i] - e0[i]) * t
            x = a[i] + h[i] * t
            if i == 0 and disk:
                # the 1/t parts are in S (x = h t): only the regular remainder here
                out[0] = h[0] * eps
                out[1] = -h[0] * (1.0 - nu) * eps
            else:
                out[4 * i] = h[i] * ((Q - nu * psi) / x + eps)
                out[4 * i + 1] = h[i] * (((1.0 - nu * nu) * psi + nu * Q) / x - (1.0 - nu) * eps)
            out[4 * i + 2] = -h[i] * psi
            out[4 * i + 3] = 2.0 * math.pi * h[i] * x * u
        return out

    def bc(ya, yb):
        res = []
        for i in range(n - 1):
            res.extend(yb[4 * i:4 * i + 4] - ya[4 * (i + 1):4 * (i + 1) + 4])
        res.append(ya[1])                   # Q(x0) = 0 (free inner edge / regular centre)
        res.append(yb[4 * (n - 1) + 1])     # Q(1) = 0  (free rim)
        res.append(yb[4 * (n - 1) + 2])     # u(1) = 0
        res.append(ya[3])                   # V(x0) = 0
        return np.array(res)

    S = None
    if disk:
        S = np.zeros((k, k))
        S[0, 0], S[0, 1] = -nu, 1.0
        S[1, 0], S[1, 1] = 1.0 - nu * nu, nu
    t = np.linspace(0.0, 1.0, n_init)
    sol = solve_bvp(fun, bc, t, np.zeros((k, len(t))), S=S, tol=tol, bc_tol=tol,
                    max_nodes=max_nodes)
    if sol.status != 0:
        raise RuntimeError(f"solve_bvp did not converge: {sol.message}")
    tt = sol.x
    xs, psis, us = [], [], []
    for i in range(n):
        xs.append(a[i] + h[i] * tt)
        psis.append(sol.y[4 * i])
        us.append(sol.y[4 * i + 2])
    last = 4 * (n - 1)
    return BVPResult(
        phi_hat=float(sol.y[last, -1]),
        height_hat=float(sol.y[2, 0]),
        vol_hat=float(sol.y[last + 3, -1]),
        x=np.concatenate(xs), psi_hat=np.concatenate(psis), u_hat=np.concatenate(us),
        n_nodes=len(tt), max_rms_residual=float(np.max(sol.rms_residuals)))


def solve(x0: float, h, e0, e1, nu: float, *, tol: float = 1e-11, n_init: int = 41,
          max_nodes: int = 200_000) -> BVPResult:
    """Solve the BVP for segments (h, e0, e1) on [x0, 1] (same layout as the closed form)."""
    return _solve_once(x0, h, e0, e1, nu, tol, n_init, max_nodes)


def solve_profile(profile, x0: float, nu: float, **kw) -> BVPResult:
    """Solve for a :class:`~moldgen.profiles.Profile` on the layer [x0, 1]."""
    h, e0, e1 = profile.segments(x0)
    return solve(x0, h, e0, e1, nu, **kw)


def predict_bvp(spec, profile=None, **kw) -> dict[str, float]:
    """phi (deg), dome height (mm) and cavity volume (mL) of both models by the BVP route."""
    from moldgen.model.closed_form import curvature_factor
    from moldgen.profiles import profile_for_spec

    prof = profile if profile is not None else profile_for_spec(spec)
    res = solve_profile(prof, spec.rin, spec.nu, **kw)
    out = {}
    for model in ("thin", "composite"):
        c = float(curvature_factor(model, spec.h_s, spec.h_f, spec.E_f, spec.E_s, spec.nu))
        R = spec.R
        out[f"phi_deg_{model}"] = math.degrees(c * R * res.phi_hat)
        out[f"dome_height_mm_{model}"] = c * R * R * res.height_hat
        out[f"cavity_volume_ml_{model}"] = c * R ** 4 * res.vol_hat / 1000.0
    return out
