"""Verification of the harmonic stability analysis against plate theory: a free bilayer disk
with a uniform misfit (eigen)strain in its top layer domes, and leaves the spherical branch for
the cylindrical one (harmonic n = 2) at the critical curvature of Masters & Salamon's
uniform-curvature Ritz energy,

    b kappa^2 = 1 - nu,   b = A (1 - nu^2) R^4 / (192 D)

(C. B. Masters, N. J. Salamon, "Geometrically nonlinear stress-deflection relations for thin
film/substrate systems", Int. J. Eng. Sci. 31 (1993) 915-925; L. B. Freund, "Substrate
curvature due to thin film mismatch strain in the nonlinear deformation range", J. Mech. Phys.
Solids 48 (2000) 1159-1174; moldgen.model.loads.bifurcation), A = sum E_i h_i / (1 - nu^2)
and D the bending stiffness about the neutral plane, kappa the curvature (here phi/R, the rim
rotation over the radius, the load-conjugate measure moldgen.model.loads uses).

How far the two should agree: the Ritz energy is a one-term approximation that holds the
curvature uniform over the disk. The exact (plate or 3-D) solution's curvature is not uniform
at large deflection: the hoop membrane force concentrates in an edge layer of width ~
sqrt(R H), and Freund (2000) shows the non-uniformity growing along the branch; Masters &
Salamon compared their estimate with 3-D FE (J. Appl. Mech., 1994) and found the two to part
in that edge region. A difference of the order of 10 % on kappa_c is therefore expected, not
rounding: the 15 % tolerance is the issue's. Measured (this FE, R/H = 20, two nearly
incompressible layers, nu = 0.4995, E_bottom/E_top = 4; mesh-converged to 0.03 %): the FE's
kappa_c is 11.1 % above the Ritz value for h_bottom/H = 0.5 and 11.4 % for 0.25.
(References from the literature as cited in moldgen.model.loads and issue 24; the page
numbers above are from memory.)

The misfit enters the section FE as a multiplicative eigenstrain F = F_e (1 + alpha) I in the
top layer (W per reference volume J0 W(F_e), J0 = (1 + alpha)^3; the mixed u/p pressure
constrains J_e), in a Model subclass of this test only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from moldgen.simulate.fe import Model
from moldgen.simulate.newton import newton
from moldgen.simulate.material import load_material
from moldgen.simulate.stability import Harmonic


class MisfitModel(Model):
    """The section FE with an isotropic eigenstrain alpha per element (``self.alpha``)."""

    def set_misfit(self, alpha_el):
        nq = self._dxr.shape[1]
        self._s = np.broadcast_to(1.0 + np.asarray(alpha_el, float)[:, None],
                                  (len(alpha_el), nq)).copy()
        if not hasattr(self, "_K0"):
            self._K0 = self.K.copy()
        self.K = self._K0 / self._s ** 3          # -J0/K0 = -1/K_eff
        self._kpp = None

    def state5(self, x):
        u, pr = self.split(x)
        pq = np.einsum("ieq,ie->eq", self._N, pr[self._ep])
        s = self._s
        P5, A5, J, cof5 = self.material.stress_tangent_axi(self._F5(u) / s, self.c, pq)
        return s ** 2 * P5, s * A5, J, s ** 2 * cof5, pq

    def residual_and_state(self, x, pressure: float):
        P5, A, J, cof5, pq = self.state5(x)
        g = self._s ** 3 * (J - 1.0) - pq / self.K
        ru, rp, _ = self._local(P5, None, cof5, g, False)
        return np.concatenate([ru, rp]), np.zeros(self.nu), (A, cof5, None, None, [])

    def harmonic_blocks(self, x):
        u, pr = self.split(x)
        pq = np.einsum("ieq,ie->eq", self._N, pr[self._ep])
        s = self._s
        F5e = self._F5(u) / s
        _, A5, _, cof5 = self.material.stress_tangent_axi(F5e, self.c, pq)
        return s * A5, s * self.material.tangent_sin_axi(F5e, self.c, pq), s ** 2 * cof5


def disk(R, h1, h2, nr, n1, n2):
    """Structured triangles of the (r, z) rectangle [0, R] x [0, h1 + h2], rows at h1; per
    element the layer (0 bottom, 1 top)."""
    r = np.linspace(0.0, R, nr + 1)
    z = np.concatenate([np.linspace(0.0, h1, n1 + 1), np.linspace(h1, h1 + h2, n2 + 1)[1:]])
    Rg, Zg = np.meshgrid(r, z)
    p = np.vstack([Rg.ravel(), Zg.ravel()])
    idx = np.arange(len(z) * len(r)).reshape(len(z), len(r))
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, 1:], idx[1:, :-1]
    t = np.hstack([np.vstack([a.ravel(), b.ravel(), c.ravel()]),
                   np.vstack([a.ravel(), c.ravel(), d.ravel()])])
    layer = (p[1, t].mean(axis=0) > h1).astype(int)
    return p, t, layer, idx


def ms_critical_curvature(R, h1, h2, E1, E2, nu):
    """Masters & Salamon / Freund: kappa_c = sqrt((1 - nu) / b)."""
    Es = np.array([E1, E2]) / (1.0 - nu * nu)
    zs = np.array([[0.0, h1], [h1, h1 + h2]])
    A = float(np.sum(Es * (zs[:, 1] - zs[:, 0])))
    zn = float(np.sum(Es * (zs[:, 1] ** 2 - zs[:, 0] ** 2) / 2.0)) / A
    D = float(np.sum(Es * ((zs[:, 1] - zn) ** 3 - (zs[:, 0] - zn) ** 3) / 3.0))
    b = A * (1.0 - nu * nu) * R ** 4 / (192.0 * D)
    return math.sqrt((1.0 - nu) / b)


def fe_critical_curvature(R, h1, h2, E_ratio, nr=60, nz=(3, 3), n=2, d_alpha=1e-3):
    """kappa = phi/R where the lowest eigenvalue of K_n crosses zero as the top layer's misfit
    grows (linear interpolation between the two states around it)."""
    mat = load_material("marechal-neohookean")
    p, t, layer, idx = disk(R, h1, h2, nr, *nz)
    m = MisfitModel(p, t, mat, modulus=np.where(layer == 0, E_ratio, 1.0),
                    pressure_facets=np.zeros(0, dtype=int), fix_uz_node=int(idx[0, 0]))
    H = Harmonic(m)
    x = np.zeros(m.nu + m.np_)
    rim = idx[:, -1]
    prev = None
    alpha = 0.0
    while alpha < 0.2:
        step = d_alpha
        while True:
            m.set_misfit(np.where(layer == 1, alpha + step, 0.0))
            try:
                x, _, _ = newton(m, x, 0.0, rtol=1e-9, max_iter=30)
                break
            except (RuntimeError, FloatingPointError):
                step *= 0.5
                assert step > 1e-3 * d_alpha
        alpha += step
        xd = m.mesh.p + m.nodal_displacement(x[: m.nu])
        d = xd[:, rim[-1]] - xd[:, rim[0]]
        kappa = math.atan2(d[0], d[1]) / R
        mu = H.test(x, 0.0, n)[1]
        if prev is not None and mu < 0 < prev[1]:
            f = prev[1] / (prev[1] - mu)
            return prev[0] + f * (kappa - prev[0]), m
        prev = (kappa, mu)
    raise AssertionError("no crossing")


@pytest.mark.parametrize("h1", [0.5, 0.25])
def test_bilayer_disk_bifurcates_at_the_masters_salamon_curvature(h1):
    R, H, E_ratio = 20.0, 1.0, 4.0
    kc_fe, m = fe_critical_curvature(R, h1, H - h1, E_ratio)
    mu0 = m.material.mu0
    K = m._K0.max() / E_ratio
    nu = (3 * K - 2 * mu0) / (2 * (3 * K + mu0))
    kc_ms = ms_critical_curvature(R, h1, H - h1, E_ratio, 1.0, nu)
    print(f"h1/H = {h1}: kappa_c R^2/H FE {kc_fe * R * R / H:.4g}, MS {kc_ms * R * R / H:.4g}, "
          f"ratio {kc_fe / kc_ms:.4f}")
    assert kc_fe == pytest.approx(kc_ms, rel=0.15)
