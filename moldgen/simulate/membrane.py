"""The embedded sheet: axisymmetric membrane ("rebar") line elements along mesh edges, with the
tension-field law in each direction (moldgen.simulate.fe's docstring), whole or cut into
petals; and the hoop stiffness a petal keeps for a harmonic n (the stability analysis,
moldgen.simulate.stability).
"""

from __future__ import annotations

import math

import numpy as np

from moldgen.simulate.forms import TWO_PI

#: Gauss points per membrane edge (the trace is quadratic, the stretch an algebraic function)
MEMBRANE_GAUSS_POINTS = 4


def _tension_field(e, S: float, eps_c: float):
    """Energy density, force and its derivative of the tension-field law (per unit reference
    area of the sheet): n = S e for e >= -eps_c, -S eps_c below (wrinkled)."""
    wr = e < -eps_c
    w = np.where(wr, 0.5 * S * eps_c * eps_c - S * eps_c * (e + eps_c), 0.5 * S * e * e)
    n = np.where(wr, -S * eps_c, S * e)
    k = np.where(wr, 0.0, S)
    return w, n, k


class Membrane:
    """A membrane along the mesh edges joining consecutive ``nodes`` (any polyline), of
    in-plane stiffness ``stiffness`` (E*t, kPa mm) wrinkling at compressive strain
    ``wrinkle_strain``; see the module docstring. Residual and tangent are vectorised over
    the edges; ``dofs`` (n_edges, 6) are the P2 displacement dofs (r, z) of each edge's
    first vertex, midpoint and second vertex."""

    def __init__(self, mesh, ub, nodes, stiffness: float, wrinkle_strain: float = 0.0,
                 n_gauss: int = MEMBRANE_GAUSS_POINTS, petals: int = 0,
                 petal_radius: float | None = None):
        nodes = np.asarray(nodes, dtype=int)
        if nodes.ndim != 1 or len(nodes) < 2:
            raise ValueError("a membrane needs >= 2 nodes")
        a, b = nodes[:-1], nodes[1:]
        nv = mesh.p.shape[1]
        fkey = mesh.facets[0].astype(np.int64) * nv + mesh.facets[1]
        order = np.argsort(fkey)
        want = np.minimum(a, b).astype(np.int64) * nv + np.maximum(a, b)
        pos = np.minimum(np.searchsorted(fkey[order], want), len(order) - 1)
        f = order[pos]
        if not np.array_equal(fkey[f], want):
            raise ValueError("membrane nodes must be joined by mesh edges")
        nd, fd = ub.nodal_dofs, ub.facet_dofs
        self.dofs = np.stack([nd[0, a], nd[1, a], fd[0, f], fd[1, f], nd[0, b], nd[1, b]], 1)
        self.S, self.eps_c = float(stiffness), float(wrinkle_strain)
        X = mesh.p
        self.Xn = np.stack([X[:, a], 0.5 * (X[:, a] + X[:, b]), X[:, b]], axis=1)  # (2,3,e)
        s, w = np.polynomial.legendre.leggauss(n_gauss)
        self.N = np.array([0.5 * s * (s - 1.0), 1.0 - s * s, 0.5 * s * (s + 1.0)])  # (3, q)
        self.dN = np.array([s - 0.5, -2.0 * s, s + 0.5])
        self.Gv = np.einsum("cke,kq->ceq", self.Xn, self.dN)         # dX/ds (2, e, q)
        self.G = np.sqrt(self.Gv[0] ** 2 + self.Gv[1] ** 2)           # |dX/ds| (e, q)
        self.Rq = np.einsum("ke,kq->eq", self.Xn[0], self.N)          # reference radius
        if np.any(self.Rq <= 0.0):
            raise ValueError("membrane off the axis: r > 0 at its Gauss points")
        self.W = TWO_PI * self.Rq * self.G * w                         # 2 pi R dS weights
        self._rows = np.repeat(self.dofs, 6, axis=1).ravel()
        self._cols = np.tile(self.dofs, (1, 6)).ravel()
        #: a petal sheet: ``petals`` radial petals beyond ``petal_radius`` (slits, with gores,
        #: from the rim in to it): no hoop force there (a gore opens or closes); the harmonic
        #: stability analysis keeps the hoop stiffness a petal has within itself
        #: (:func:`petal_hoop_factor`)
        self.petals = int(petals) if petal_radius is not None else 0
        self.petal_radius = None if petal_radius is None else float(petal_radius)
        self._hoop = (np.ones_like(self.Rq) if petal_radius is None
                      else np.where(self.Rq > petal_radius, 0.0, 1.0))

    def law_s(self, e):
        """(w, n, dn/de) of the meridional direction."""
        return _tension_field(e, self.S, self.eps_c)

    def law_t(self, e, harmonic: int = 0):
        """(w, n, dn/de) of the hoop direction; in a petal zone the force is zero and the
        stiffness that of harmonic ``harmonic`` (0: the axisymmetric state's, zero)."""
        w, n, k = _tension_field(e, self.S, self.eps_c)
        if self.petal_radius is None:
            return w, n, k
        h = self._hoop
        rho = petal_hoop_factor(harmonic, self.petals)
        return w * h, n * h, k * h + (1.0 - h) * rho * self.S

    def _strains(self, u):
        un = u[self.dofs].reshape(-1, 3, 2).transpose(2, 1, 0)          # (2, 3, e)
        dg = np.einsum("cke,kq->ceq", un, self.dN)
        g = self.Gv + dg                                                 # dx/ds (2, e, q)
        ng = np.sqrt(g[0] ** 2 + g[1] ** 2)
        # |g| / |G| - 1 without the cancellation (the sheet's strains are ~1e-5 and S large)
        es = (2.0 * (self.Gv[0] * dg[0] + self.Gv[1] * dg[1]) + dg[0] ** 2 + dg[1] ** 2) / (
            self.G * (ng + self.G))
        et = np.einsum("ke,kq->eq", un[0], self.N) / self.Rq
        return g, ng, es, et

    def energy(self, u) -> float:
        _, _, es, et = self._strains(u)
        ws = self.law_s(es)[0]
        wt = self.law_t(et)[0]
        return float(np.sum(self.W * (ws + wt)))

    def terms(self, u, tangent: bool = True, n_geo=None, aux: list | None = None):
        """(e, 6) local residual (scattered by ``dofs``) and (e, 6, 6) local tangent (COO in
        the order of ``self._rows``/``self._cols``) or None. ``n_geo``: the meridional force
        at the Gauss points to use in the geometric stiffness instead of n(e(u)) (the
        mixed-integration-point Newton, see :func:`newton`); ``aux`` collects (de_s/du, n_s,
        dn_s/de) for its update."""
        g, ng, es, et = self._strains(u)
        _, ns, ks = self.law_s(es)
        _, nt, kt = self.law_t(et)
        gh = g / ng                                                     # unit tangent
        # de_s/du (e, q, 3 nodes, 2 comps) and de_t/du
        ds = np.einsum("ceq,kq,eq->eqkc", gh, self.dN, 1.0 / self.G)
        dt = np.zeros_like(ds)
        dt[..., 0] = (self.N.T[None, :, :] / self.Rq[:, :, None])
        ds = ds.reshape(ds.shape[0], ds.shape[1], 6)
        dt = dt.reshape(ds.shape)
        r = np.einsum("eq,eqi->ei", self.W * ns, ds) + np.einsum("eq,eqi->ei", self.W * nt, dt)
        if not tangent:
            return r, None
        K = (np.einsum("eq,eqi,eqj->eij", self.W * ks, ds, ds)
             + np.einsum("eq,eqi,eqj->eij", self.W * kt, dt, dt))
        # n_s d2e_s: dN_k dN_l / |G| (I - gh gh^T) / |g|
        P = np.eye(2)[:, :, None, None] - np.einsum("ceq,deq->cdeq", gh, gh)
        if aux is not None:
            aux[:] = [ds, ns, ks]
        c = self.W * (ns if n_geo is None else n_geo) / (self.G * ng)
        geo = np.einsum("eq,kq,lq,cdeq->ekcld", c, self.dN, self.dN, P)
        K = K + geo.reshape(K.shape)
        return r, K


def petal_hoop_factor(n: int, petals: int) -> float:
    """The fraction of the full sheet's hoop stiffness a petal sheet keeps for harmonic n:
    each petal (angular width 2 pi / N, bonded to the silicone) follows the hoop strain
    cos(n Theta) but its mean over the petal is free (the gore beside it opens or closes), so it
    is strained by the deviation from that mean: of the mean square, 1 - sinc^2(n pi / N), or,
    when 2n is a multiple of N (the petal means then depend on the mode's phase against the
    petals), its least value over the phase, 1 - 2 sinc^2(n pi / N); 0 for n = 0 (the
    axisymmetric state: the petals' hoop force is zero)."""
    if petals <= 0:
        return 1.0
    if n == 0:
        return 0.0
    x = n * math.pi / petals
    s2 = (math.sin(x) / x) ** 2
    return 1.0 - s2 * (2.0 if (2 * n) % petals == 0 else 1.0)
