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
linear eps. ``scipy.integrate.solve_bvp`` (4th-order Lobatto IIIA collocation) is run once, to
tight tolerance (``tol`` for the collocation residual and the boundary conditions); a run that
does not converge raises.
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


@dataclass(frozen=True)
class _System:
    """The stacked first-order system of all segments, each mapped onto t in [0, 1].

    Segment i covers x = a[i] + h[i] t and owns the state rows ``off[i]:off[i + 1]``: (psi, Q,
    u, V), except a disk's first segment, which owns five, (chi, M, e, u, V) (see
    :meth:`_centre_rhs`).
    """

    h: np.ndarray
    e0: np.ndarray
    e1: np.ndarray
    nu: float
    a: np.ndarray  #: segment start radii
    disk: bool
    off: tuple[int, ...]  #: state offsets of the segments; off[-1] is the state size

    @classmethod
    def of(cls, x0: float, h, e0, e1, nu: float) -> "_System":
        h = np.asarray(h, dtype=float)
        e0 = np.asarray(e0, dtype=float)
        e1 = np.asarray(e1, dtype=float)
        a = x0 + np.concatenate(([0.0], np.cumsum(h)[:-1]))
        disk = x0 == 0.0
        off = [0]
        for i in range(len(h)):
            off.append(off[-1] + (5 if (i == 0 and disk) else 4))
        return cls(h=h, e0=e0, e1=e1, nu=nu, a=a, disk=disk, off=tuple(off))

    @property
    def n(self) -> int:
        return len(self.h)

    @property
    def size(self) -> int:
        return self.off[-1]

    def _is_centre(self, i: int) -> bool:
        return i == 0 and self.disk

    def fun(self, t, Y):
        """d/dt of the stacked state (``solve_bvp``'s ``fun``)."""
        out = np.empty_like(Y)
        for i in range(self.n):
            if self._is_centre(i):
                self._centre_rhs(out, Y, t)
            else:
                self._segment_rhs(out, Y, t, i)
        return out

    def _centre_rhs(self, out, Y, t) -> None:
        """A disk's first segment. chi = psi/x, M = M_r/D, e = eps; x = h t. Singular parts
        are in S (:meth:`singular_term`):
        chi' = (M + e - (1+nu) chi)/x,  M' = -(1-nu) chi',  e' = eps slope."""
        h, j = self.h, self.off[0]
        x = self.a[0] + h[0] * t
        out[j] = 0.0
        out[j + 1] = 0.0
        out[j + 2] = self.e1[0] - self.e0[0]
        chi, u = Y[j], Y[j + 3]
        out[j + 3] = -h[0] * x * chi                   # u' = -psi = -x chi
        out[j + 4] = 2.0 * math.pi * h[0] * x * u

    def _segment_rhs(self, out, Y, t, i: int) -> None:
        """Segment i in (psi, Q, u, V), the system of the module docstring scaled by h[i]."""
        h, e0, e1, nu, j = self.h, self.e0, self.e1, self.nu, self.off[i]
        x = self.a[i] + h[i] * t
        psi, Q, u = Y[j], Y[j + 1], Y[j + 2]
        eps = e0[i] + (e1[i] - e0[i]) * t
        out[j] = h[i] * ((Q - nu * psi) / x + eps)
        out[j + 1] = h[i] * (((1.0 - nu * nu) * psi + nu * Q) / x - (1.0 - nu) * eps)
        out[j + 2] = -h[i] * psi
        out[j + 3] = 2.0 * math.pi * h[i] * x * u

    def end_values(self, y, i: int, x):
        """(psi, Q, u, V) of segment i from its state y at radius x."""
        j = self.off[i]
        if self._is_centre(i):
            return np.array([x * y[j], x * y[j + 1], y[j + 3], y[j + 4]])
        return y[j:j + 4]

    def bc(self, ya, yb):
        """Continuity at the interfaces, then the edge conditions (``solve_bvp``'s ``bc``)."""
        a, h, n, nu = self.a, self.h, self.n, self.nu
        res = []
        for i in range(n - 1):
            xb = a[i] + h[i]
            res.extend(self.end_values(yb, i, xb) - self.end_values(ya, i + 1, xb))
        last_psi_q_u_v = self.end_values(yb, n - 1, 1.0)
        if self.disk:
            res.append(ya[2] - self.e0[0])                           # e(0) = eps(0)
            res.append(ya[1] + ya[2] - (1.0 + nu) * ya[0])           # regular centre
            res.append(ya[4])                                        # V(0) = 0
        else:
            res.append(ya[1])                                        # Q(x0) = 0: free edge
            res.append(ya[3])                                        # V(x0) = 0
        res.append(last_psi_q_u_v[1])                                # Q(1) = 0: free rim
        res.append(last_psi_q_u_v[2])                                # u(1) = 0
        return np.array(res)

    def singular_term(self):
        """``solve_bvp``'s S (the 1/x parts of a disk's centre segment), None for an annulus."""
        if not self.disk:
            return None
        nu, k = self.nu, self.size
        S = np.zeros((k, k))
        S[0, :3] = [-(1.0 + nu), 1.0, 1.0]
        S[1, :3] = [(1.0 - nu) * (1.0 + nu), -(1.0 - nu), -(1.0 - nu)]
        return S

    def result(self, sol) -> BVPResult:
        """The rim slope, centre height, volume and the psi, u profiles of a converged solution."""
        tt = sol.x
        xs, psis, us = [], [], []
        for i in range(self.n):
            x = self.a[i] + self.h[i] * tt
            j = self.off[i]
            if self._is_centre(i):
                psis.append(x * sol.y[j])
                us.append(sol.y[j + 3])
            else:
                psis.append(sol.y[j])
                us.append(sol.y[j + 2])
            xs.append(x)
        rim = self.end_values(sol.y[:, -1], self.n - 1, 1.0)
        u_in = sol.y[3, 0] if self.disk else sol.y[2, 0]
        v_rim = rim[3]
        return BVPResult(
            phi_hat=float(rim[0]), height_hat=float(u_in), vol_hat=float(v_rim),
            x=np.concatenate(xs), psi_hat=np.concatenate(psis), u_hat=np.concatenate(us),
            n_nodes=len(tt), max_rms_residual=float(np.max(sol.rms_residuals)))


def _solve_once(x0: float, h, e0, e1, nu: float, tol: float, n_init: int,
                max_nodes: int) -> BVPResult:
    from scipy.integrate import solve_bvp

    system = _System.of(x0, h, e0, e1, nu)
    t = np.linspace(0.0, 1.0, n_init)
    y0 = np.zeros((system.size, len(t)))
    sol = solve_bvp(system.fun, system.bc, t, y0, S=system.singular_term(), tol=tol,
                    bc_tol=tol, max_nodes=max_nodes)
    if sol.status != 0:
        raise RuntimeError(f"solve_bvp did not converge: {sol.message}")
    return system.result(sol)


def solve(x0: float, h, e0, e1, nu: float, *, tol: float = 1e-11, n_init: int = 41,
          max_nodes: int = 200_000) -> BVPResult:
    """Solve the BVP for segments (h, e0, e1) on [x0, 1] (same layout as the closed form)."""
    return _solve_once(x0, h, e0, e1, nu, tol, n_init, max_nodes)


def solve_profile(profile, x0: float, nu: float, **kw) -> BVPResult:
    """Solve for a :class:`~moldgen.spec.profiles.Profile` on the layer [x0, 1]."""
    h, e0, e1 = profile.segments(x0)
    return solve(x0, h, e0, e1, nu, **kw)


def predict_bvp(spec, profile=None, **kw) -> dict[str, float]:
    """phi (deg), dome height (mm) and cavity volume (mL) of both models by the BVP route."""
    from moldgen.model.closed_form import spec_curvature_factor
    from moldgen.spec.profiles import profile_for_spec

    prof = profile if profile is not None else profile_for_spec(spec)
    res = solve_profile(prof, spec.rin, spec.nu, **kw)
    out = {}
    for model in ("thin", "composite"):
        c = spec_curvature_factor(model, spec)
        R = spec.R
        out[f"phi_deg_{model}"] = math.degrees(c * R * res.phi_hat)
        out[f"dome_height_mm_{model}"] = c * R * R * res.height_hat
        out[f"cavity_volume_ml_{model}"] = c * R ** 4 * res.vol_hat / 1000.0
    return out
