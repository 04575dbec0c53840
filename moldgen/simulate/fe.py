"""Axisymmetric finite-strain FE of a section: mixed u/p (Taylor-Hood P2/P1) with follower
pressure on the channel walls, Newton with the consistent tangent.

Kinematics in (r, z) with the hoop stretch: F = [[1 + u_r,r, u_r,z, 0], [u_z,r, 1 + u_z,z, 0],
[0, 0, 1 + u_r / r]]; volumes and areas carry the 2 pi r of the revolution. Only the five
non-zero components of F enter (rr, rz, zr, zz, tt).

Pressure P on the channel walls, in the deformed configuration: its virtual work is P dV_ch,
with dV_ch = -2 pi int r cof2(F) N . du dS (N the reference normal out of the silicone, cof2
the 2-D cofactor, r the current radius) -- the load stiffness is P d2V_ch, symmetric.

Embedded sheet (:class:`Membrane`): axisymmetric membrane ("rebar") line elements along a
polyline of mesh edges, sharing the P2 displacement trace of the solid (quadratic on each edge
in its two vertex dofs and its mid-edge dof), total Lagrangian, meridional stretch
lam_s = |dx/dS| and hoop stretch lam_t = r / R. Each direction carries an uncoupled
tension-field law of the engineering strain e = lam - 1 (the sheet's Poisson coupling is left
out): force per unit width n(e) = S e for e >= -eps_c and -S eps_c below (the sheet wrinkles on
the silicone at eps_c; the energy is C1), work 2 pi R dS.

Units: mm, kPa, mN. skfem is imported here only.
"""

from __future__ import annotations

import math

import numpy as np

from skfem import (Basis, BilinearForm, ElementTriP1, ElementTriP2, ElementVector, FacetBasis,
                   Functional, LinearForm, MeshTri)

from moldgen.simulate.material import AXI_COMP, Material

#: (i, j) of the five non-zero components of F, in this order: rr, rz, zr, zz, tt
_COMP = AXI_COMP
TWO_PI = 2.0 * math.pi


def _arr(f):
    """The values of a skfem DiscreteField as a plain array view (no copy, no warning)."""
    return f.view(np.ndarray)


def _dF(v, r):
    """The five components of the F-variation of a vector test/trial field."""
    g = v.grad
    return (g[0][0], g[0][1], g[1][0], g[1][1], _arr(v)[0] / r)


# --- reference forms: the same volume terms as skfem forms (one call per pair of local dofs);
# Model assembles them with einsum, tests/test_simulate_verify.py checks both agree.
@BilinearForm
def _k_uu(u, v, w):
    du, dv = _dF(u, w.x[0]), _dF(v, w.x[0])
    A = _arr(w["A5"])
    out = 0.0
    for a in range(5):
        inner = A[a, 0] * du[0]
        for b in range(1, 5):
            inner = inner + A[a, b] * du[b]
        out = out + dv[a] * inner
    return out * TWO_PI * w.x[0]


@BilinearForm
def _k_up(p, v, w):
    dv = _dF(v, w.x[0])
    cof = _arr(w["cof5"])
    s = cof[0] * dv[0]
    for a in range(1, 5):
        s = s + cof[a] * dv[a]
    return p * s * TWO_PI * w.x[0]


@BilinearForm
def _k_pp(p, q, w):
    return -p * q / _arr(w["K"]) * TWO_PI * w.x[0]


@LinearForm
def _r_u(v, w):
    dv = _dF(v, w.x[0])
    P = _arr(w["P5"])
    s = P[0] * dv[0]
    for a in range(1, 5):
        s = s + P[a] * dv[a]
    return s * TWO_PI * w.x[0]


@LinearForm
def _r_p(q, w):
    return q * _arr(w["g"]) * TWO_PI * w.x[0]


def _cof2n(F, n):
    """cof2(F) N for the in-plane 2x2 F (components F[i][j]) and normal n."""
    return (F[1][1] * n[0] - F[1][0] * n[1], -F[0][1] * n[0] + F[0][0] * n[1])


def _facet_F(u):
    g = u.grad
    return ((1.0 + g[0][0], g[0][1]), (g[1][0], 1.0 + g[1][1]))


@LinearForm
def _g_ext(v, w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    c = _cof2n(_facet_F(u), w.n)
    return TWO_PI * r * (c[0] * _arr(v)[0] + c[1] * _arr(v)[1])


@BilinearForm
def _dg_ext(du, v, w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    c = _cof2n(_facet_F(u), w.n)
    g = du.grad
    cd = _cof2n(((g[0][0], g[0][1]), (g[1][0], g[1][1])), w.n)
    return TWO_PI * (_arr(du)[0] * (c[0] * _arr(v)[0] + c[1] * _arr(v)[1])
                     + r * (cd[0] * _arr(v)[0] + cd[1] * _arr(v)[1]))


@Functional
def _volume(w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    z = w.x[1] + _arr(u)[1]
    c = _cof2n(_facet_F(u), w.n)
    return -TWO_PI * r * z * c[1]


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
        #: (moldgen.simulate.stability.petal_hoop_factor)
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
        from moldgen.simulate.stability import petal_hoop_factor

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


class Model:
    """Discretisation of one meshed section: bases, dofs, and residual/tangent assembly."""

    def __init__(self, p: np.ndarray, t: np.ndarray, material: Material,
                 modulus: np.ndarray | None = None, pressure_facets=None,
                 axis_fixed: bool = True, fix_uz_node: int | None = None, intorder: int = 4,
                 membrane: tuple | None = None):
        self.mesh = MeshTri(np.ascontiguousarray(p, dtype=float), np.ascontiguousarray(t))
        self.ub = Basis(self.mesh, ElementVector(ElementTriP2()), intorder=intorder)
        self.pb = Basis(self.mesh, ElementTriP1(), quadrature=self.ub.quadrature)
        self.nu, self.np_ = self.ub.N, self.pb.N
        self._ep = self.pb.element_dofs
        if membrane is not None:
            self._split_pressure(np.asarray(membrane[0], dtype=int))
        self._precompute()
        self.material = material
        mod = np.ones(self.mesh.t.shape[1]) if modulus is None else np.asarray(modulus, float)
        self.c = tuple(ci * mod[:, None] for ci in material.c)
        nq = self.ub.X.shape[-1]
        self.c = tuple(np.broadcast_to(ci, (len(mod), nq)).copy() for ci in self.c)
        self.K = np.broadcast_to(material.bulk * mod[:, None], (len(mod), nq)).copy()
        if pressure_facets is None:
            pressure_facets = self.interior_hole_facets()
        self.pressure_facets = pressure_facets
        self.fb = (FacetBasis(self.mesh, ElementVector(ElementTriP2()), facets=pressure_facets,
                              intorder=intorder) if len(pressure_facets) else None)
        self._facet_precompute()
        # Dirichlet dofs
        dofs = []
        if axis_fixed:
            on_axis = self.mesh.facets_satisfying(lambda x: np.abs(x[0]) < 1e-9)
            if len(on_axis):
                dofs.append(self.ub.get_dofs(on_axis).all("u^1"))
        if fix_uz_node is not None:
            dofs.append(self.ub.nodal_dofs[1, [fix_uz_node]])
        self.D = np.unique(np.concatenate(dofs)) if dofs else np.array([], int)
        self.free = np.setdiff1d(np.arange(self.nu + self.np_), self.D)
        #: the embedded sheet: ``membrane = (nodes, stiffness, wrinkle_strain[, petals,
        #: petal_radius])``
        self.membrane = (Membrane(self.mesh, self.ub, *membrane[:3],
                                  petals=(membrane[3] if len(membrane) > 3 else 0),
                                  petal_radius=(membrane[4] if len(membrane) > 4 else None))
                         if membrane is not None else None)
        self.membrane_nodes = (np.asarray(membrane[0], dtype=int) if membrane is not None
                               else np.zeros(0, int))

    def _split_pressure(self, nodes: np.ndarray) -> None:
        """Discontinuous pressure across the membrane: the hydrostatic pressure jumps across
        a stiff sheet (its hoop force balances a jump of the normal stress), which a continuous
        P1 pressure can only smear over one element (O(h) error, measured on the reinforced
        tube of tests/test_simulate_verify.py). The elements on the left of the polyline
        (seen along it; above a sheet laid out with increasing r) get their own pressure dofs
        at its nodes."""
        m = self.mesh
        a, b = m.p[:, nodes[:-1]], m.p[:, nodes[1:]]
        centroid = m.p[:, m.t].mean(axis=1)                              # (2, nel)
        ep = self._ep.copy()
        new = {}
        for k, n in enumerate(nodes):
            els = np.flatnonzero((m.t == n).any(axis=0))
            # the membrane edges at this node and the side of each element's centroid
            e = [j for j in (k - 1, k) if 0 <= j < len(nodes) - 1]
            d = centroid[:, els, None] - a[:, None, e]
            t = (b - a)[:, e]
            cross = t[0][None, :] * d[1] - t[1][None, :] * d[0]          # (els, edges)
            near = np.argmin(np.linalg.norm(centroid[:, els, None] - 0.5 * (a + b)[:, None, e],
                                            axis=0), axis=1)
            left = cross[np.arange(len(els)), near] > 0
            if not left.any() or left.all():
                continue
            new[n] = self.np_ + len(new)
            for el in els[left]:
                ep[m.t[:, el] == n, el] = new[n]
        self._ep = ep
        self.np_ += len(new)

    def _precompute(self) -> None:
        """Total Lagrangian: the F-variations of the basis functions, the quadrature weights
        (with 2 pi r) and the sparsity pattern are fixed, so the volume terms are assembled
        over all elements at once (batched matrix products) instead of one form call per pair
        of local dofs, and the tangent's values go straight into a fixed CSC pattern."""
        r = _arr(self.ub.global_coordinates())[0]
        self._dxr = self.ub.dx * TWO_PI * r                         # (nel, nq)
        self._B = np.array([np.array(_dF(phi[0], r)) for phi in self.ub.basis])  # (12,5,e,q)
        self._N = np.array([_arr(phi[0]) for phi in self.pb.basis])  # (3, e, q)
        # (e, q, 5, 12) layouts for the batched products
        self._Bt = np.ascontiguousarray(self._B.transpose(2, 3, 1, 0))
        self._Bwt = self._Bt * self._dxr[:, :, None, None]
        self._Ndx = self._N * self._dxr
        self._Bw = self._B * self._dxr
        eu, ep = self.ub.element_dofs, self._ep
        self._uu = (np.repeat(eu, eu.shape[0], axis=0).ravel(), np.tile(eu, (eu.shape[0], 1)).ravel())
        self._up = (np.repeat(eu, ep.shape[0], axis=0).ravel(), np.tile(ep, (eu.shape[0], 1)).ravel())
        self._pp = (np.repeat(ep, ep.shape[0], axis=0).ravel(), np.tile(ep, (ep.shape[0], 1)).ravel())
        self._Nt = np.ascontiguousarray(self._N.transpose(1, 2, 0))   # (e, q, 3)
        self._kpp = None
        self._pattern = None
        self._mip = None
        self._perm = None
        self._ldl = None
        self._pivoting = False

    def _local(self, P5, A5, cof5, g, tangent: bool):
        """Volume residuals over the dofs and the local tangent blocks (kuu (e,12,12) etc)."""
        eu, ep = self.ub.element_dofs, self._ep
        ru = np.bincount(eu.ravel(), np.einsum("iaeq,aeq->ie", self._Bw, P5).ravel(),
                         self.nu)
        rp = np.bincount(ep.ravel(), np.einsum("ieq,eq->ie", self._Ndx, g).ravel(), self.np_)
        if not tangent:
            return ru, rp, None
        return ru, rp, self._local_tangent(A5, cof5)

    def _volume_terms(self, P5, A5, cof5, g, tangent: bool):
        """The volume terms as sparse blocks (for the test against skfem's form assembly)."""
        from scipy.sparse import coo_matrix

        ru, rp, k = self._local(P5, A5, cof5, g, tangent)
        if not tangent:
            return ru, rp, None, None, None
        kuu, kup, kpp = k
        Kuu = coo_matrix((kuu.ravel(), self._uu), shape=(self.nu, self.nu)).tocsr()
        Kup = coo_matrix((kup.ravel(), self._up), shape=(self.nu, self.np_)).tocsr()
        Kpp = coo_matrix((kpp.ravel(), self._pp), shape=(self.np_, self.np_)).tocsr()
        return ru, rp, Kuu, Kup, Kpp

    # --- the fixed sparsity pattern of the free-dof tangent -------------------------------
    def _coo_index(self):
        """Rows and columns (global dofs) of every tangent value, in the order assemble()
        concatenates the values: uu, up, pu, pp, membrane, channel-wall facets."""
        nu = self.nu
        rows = [self._uu[0], self._up[0], nu + self._up[1], nu + self._pp[0]]
        cols = [self._uu[1], nu + self._up[1], self._up[0], nu + self._pp[1]]
        if self.membrane is not None:
            rows.append(self.membrane._rows)
            cols.append(self.membrane._cols)
        if self._fac is not None:
            rows.append(self._fac["rows"])
            cols.append(self._fac["cols"])
        return np.concatenate(rows), np.concatenate(cols)

    def _build_pattern(self) -> None:
        rows, cols = self._coo_index()
        n = self.nu + self.np_
        g2f = -np.ones(n, dtype=np.int64)
        g2f[self.free] = np.arange(len(self.free))
        fr, fc = g2f[rows], g2f[cols]
        keep = (fr >= 0) & (fc >= 0)
        nf = len(self.free)
        key = fc[keep] * nf + fr[keep]                   # CSC order: by column, then row
        ukey, inv = np.unique(key, return_inverse=True)
        indptr = np.searchsorted(ukey // nf, np.arange(nf + 1)).astype(np.int32)
        # the upper triangle (row <= column) in the same CSC order, for the LDL^T
        upper = (ukey % nf) <= (ukey // nf)
        uindptr = np.searchsorted((ukey // nf)[upper], np.arange(nf + 1)).astype(np.int32)
        # every value's slot in the CSC data; those of Dirichlet rows/columns go to one extra
        # slot past the end (dropped), so the values need no boolean selection
        slot = np.full(len(keep), len(ukey), dtype=np.intp)
        slot[keep] = inv.ravel()
        self._pattern = dict(free=self.free.copy(), slot=slot, nnz=len(ukey),
                             indices=(ukey % nf).astype(np.int32), indptr=indptr, n=nf,
                             upper=upper, uindices=(ukey[upper] % nf).astype(np.int32),
                             uindptr=uindptr)

    def _free_matrix(self, vals):
        from scipy.sparse import csc_matrix

        if self._pattern is None or not np.array_equal(self._pattern["free"], self.free):
            self._build_pattern()
            self._perm = None
            self._ldl = None
        pt = self._pattern
        data = np.bincount(pt["slot"], vals, pt["nnz"] + 1)[:-1]
        return csc_matrix((data, pt["indices"], pt["indptr"]), shape=(pt["n"], pt["n"]))

    # --- the channel walls: follower pressure, its load stiffness, the channel volume ----
    def _facet_precompute(self) -> None:
        """Facet quadrature data of the channel walls (values, gradients, normals, 2 pi dx)
        taken once from skfem's FacetBasis; the terms are then evaluated by einsum."""
        fb = self.fb
        if fb is None:
            self._fac = None
            return
        phi = np.array([_arr(b[0]) for b in fb.basis])                # (12, 2, f, q)
        grad = np.array([b[0].grad for b in fb.basis])               # (12, 2, 2, f, q)
        n = _arr(fb.normals)                                          # (2, f, q)
        # cof2(grad phi_j) n, constant per basis function
        cd = np.stack([grad[:, 1, 1] * n[0] - grad[:, 1, 0] * n[1],
                       -grad[:, 0, 1] * n[0] + grad[:, 0, 0] * n[1]], axis=1)
        ed = fb.element_dofs                                          # (12, f)
        k = ed.shape[0]
        self._fac = dict(phi=phi, grad=grad, n=n, cd=cd, dofs=ed,
                         X=_arr(fb.global_coordinates()), W=TWO_PI * fb.dx,
                         rows=np.repeat(ed, k, axis=0).ravel(),
                         cols=np.tile(ed, (k, 1)).ravel())

    def _facet_fields(self, u):
        fc = self._fac
        ul = u[fc["dofs"]]                                            # (12, f)
        uq = np.einsum("icfq,if->cfq", fc["phi"], ul)
        gq = np.einsum("icdfq,if->cdfq", fc["grad"], ul)
        n = fc["n"]
        # cof2(F) N with F = I + grad u
        c = np.stack([(1.0 + gq[1, 1]) * n[0] - gq[1, 0] * n[1],
                      -gq[0, 1] * n[0] + (1.0 + gq[0, 0]) * n[1]])
        r = fc["X"][0] + uq[0]
        z = fc["X"][1] + uq[1]
        return r, z, c

    def _facet_terms(self, u, pressure: float, tangent: bool):
        """f = dV_ch/du over the nu dofs, and the load stiffness values P d2V_ch (or None)."""
        fc = self._fac
        r, _, c = self._facet_fields(u)
        cv = np.einsum("cfq,icfq->ifq", c, fc["phi"])                  # c . phi_i
        g = np.einsum("fq,ifq->if", fc["W"] * r, cv)
        f = -np.bincount(fc["dofs"].ravel(), g.ravel(), self.nu)
        if not tangent:
            return f, None
        kf = (np.einsum("fq,jfq,ifq->ijf", fc["W"], fc["phi"][:, 0], cv)
              + np.einsum("fq,jcfq,icfq->ijf", fc["W"] * r, fc["cd"], fc["phi"]))
        return f, pressure * kf

    # ---------------------------------------------------------------------------------------
    def interior_hole_facets(self) -> np.ndarray:
        """Boundary facets not on the section's outer boundary (the channel walls)."""
        m = self.mesh
        bf = m.boundary_facets()
        x = m.p[:, m.facets[:, bf]]
        r0, r1 = m.p[0].min(), m.p[0].max()
        z0, z1 = m.p[1].min(), m.p[1].max()
        tol = 1e-9
        outer = ((np.abs(x[0] - r0) < tol).all(0) | (np.abs(x[0] - r1) < tol).all(0)
                 | (np.abs(x[1] - z0) < tol).all(0) | (np.abs(x[1] - z1) < tol).all(0))
        return bf[~outer]

    # --- fields at quadrature points ------------------------------------------------------
    def _F(self, u):
        ul = u[self.ub.element_dofs]                                  # (12, e)
        g = np.einsum("iaeq,ie->aeq", self._B, ul)                    # rr, rz, zr, zz, tt
        F = np.zeros((3, 3) + g.shape[1:])
        F[0, 0] = 1.0 + g[0]
        F[0, 1] = g[1]
        F[1, 0] = g[2]
        F[1, 1] = 1.0 + g[3]
        F[2, 2] = 1.0 + g[4]
        return F

    def split(self, x):
        return x[: self.nu], x[self.nu:]

    def state(self, x):
        """Stress, tangent, J at the quadrature points of state x = [u, p]."""
        u, pr = self.split(x)
        F = self._F(u)
        pq = np.einsum("ieq,ie->eq", self._N, pr[self._ep])
        P, A, J, cof = self.material.stress_tangent(F, self.c, pq)
        return F, P, A, J, cof, pq

    def _F5(self, u):
        """The five components of F (rr, rz, zr, zz, tt) at the quadrature points (5, e, q)."""
        g = np.einsum("iaeq,ie->aeq", self._B, u[self.ub.element_dofs])
        g[0] += 1.0
        g[3] += 1.0
        g[4] += 1.0
        return g

    def state5(self, x):
        """:meth:`state` in the five axisymmetric components, by the material's closed-form
        axisymmetric path: (P5, A5, J, cof5, pq)."""
        u, pr = self.split(x)
        pq = np.einsum("ieq,ie->eq", self._N, pr[self._ep])
        P5, A5, J, cof5 = self.material.stress_tangent_axi(self._F5(u), self.c, pq)
        return P5, A5, J, cof5, pq

    def residual_and_state(self, x, pressure: float):
        """The residual R and the load vector f at x, and what the tangent needs (reused by
        :meth:`tangent`, so a Newton iteration evaluates the material once)."""
        u, pr = self.split(x)
        P5, A, J, cof5, pq = self.state5(x)
        ru, rp, _ = self._local(P5, None, cof5, J - 1.0 - pq / self.K, False)
        mem = None
        aux = []
        if self.membrane is not None:
            mr, mK = self.membrane.terms(u, True, n_geo=self._mip, aux=aux)
            ru = ru + np.bincount(self.membrane.dofs.ravel(), mr.ravel(), self.nu)
            mem = mK
        f = np.zeros(self.nu)
        kf = None
        if self._fac is not None:
            f, kf = self._facet_terms(u, pressure, True)
        R = np.concatenate([ru - pressure * f, rp])
        return R, f, (A, cof5, mem, kf, aux)

    def tangent(self, cache):
        """The free-dof tangent (CSC, fixed pattern) from residual_and_state's cache."""
        A5, cof5, mem, kf, _ = cache
        kuu, kup, kpp = self._local_tangent(A5, cof5)
        vals = [kuu.ravel(), kup.ravel(), kup.ravel(), kpp.ravel()]
        if mem is not None:
            vals.append(mem.ravel())
        if kf is not None:
            vals.append(kf.ravel())
        return self._free_matrix(np.concatenate(vals))

    def _local_tangent(self, A5, cof5):
        ne, nq = self._dxr.shape
        At = np.ascontiguousarray(A5.transpose(2, 3, 0, 1))          # (e, q, 5, 5)
        T = np.matmul(At, self._Bt)                                   # (e, q, 5, 12)
        kuu = np.matmul(self._Bwt.reshape(ne, nq * 5, 12).transpose(0, 2, 1),
                        T.reshape(ne, nq * 5, 12))                    # (e, 12, 12)
        # kup_ij = sum_q (Bw_i . cof) N_j
        bc = np.einsum("eqai,aeq->eqi", self._Bwt, cof5)              # (e, q, 12)
        kup = np.matmul(bc.transpose(0, 2, 1), self._Nt).transpose(1, 2, 0)
        if self._kpp is None:   # constant: -int N_i N_j / K
            self._kpp = -np.einsum("ieq,jeq,eq->ije", self._Ndx, self._N, 1.0 / self.K)
        return kuu.transpose(1, 2, 0), kup, self._kpp

    def assemble(self, x, pressure: float, tangent: bool = True):
        """Residual (and the tangent over the free dofs, CSC) of the equilibrium at channel
        pressure ``pressure``, plus the channel-volume gradient f = dV/du (the load per unit
        pressure)."""
        R, f, cache = self.residual_and_state(x, pressure)
        return R, f, (self.tangent(cache) if tangent else None)

    def factor(self, K):
        """Factor the free-dof tangent K (symmetric; quasi-definite -- u block positive
        definite, p block negative definite -- in the stable range) without pivoting: LDL^T
        by QDLDL (:func:`_qdldl`; its AMD ordering and symbolic factorisation computed once
        for the fixed pattern, then numeric refactorisations) or, without qdldl, SuperLU LU
        with the ordering (minimum degree on K + K^T) computed once and reused; falling back to
        SuperLU's partial pivoting for good when a solve is not accurate. Returns solve(b)."""
        from scipy.sparse.linalg import splu

        if self._pivoting:
            lu = splu(K)
            return lu.solve
        qd = None if self._ldl is False else _qdldl()
        if qd is not None:
            U = self._upper(K)
            try:
                if self._ldl is None:
                    self._ldl = qd.Solver(U, upper=True)
                else:
                    self._ldl.update(U, upper=True)
            except (ValueError, RuntimeError):   # a zero pivot: SuperLU from now on
                self._ldl = False
                return self.factor(K)
            return self._checked(K, self._ldl.solve)
        opts = dict(SymmetricMode=True)
        if self._perm is None:
            lu = splu(K, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options=opts)
            pc = lu.perm_c
            self._perm = np.empty_like(pc)
            self._perm[pc] = np.arange(len(pc))
        q = self._perm
        try:
            lu = splu(K[q][:, q], permc_spec="NATURAL", diag_pivot_thresh=0.0, options=opts)
        except RuntimeError:
            self._pivoting = True
            return self.factor(K)

        def solve(b):
            y = np.empty_like(b)
            y[q] = lu.solve(b[q])
            return y
        return self._checked(K, solve)

    def _upper(self, K):
        """The upper triangle of K (CSC): sliced from the fixed pattern's values when K is
        :meth:`_free_matrix`'s (no sort), else by scipy."""
        from scipy.sparse import csc_matrix, triu

        pt = self._pattern
        if (pt is not None and K.format == "csc" and K.shape == (pt["n"], pt["n"])
                and K.nnz == pt["nnz"] and np.array_equal(K.indptr, pt["indptr"])
                and np.array_equal(K.indices, pt["indices"])):
            return csc_matrix((K.data[pt["upper"]], pt["uindices"], pt["uindptr"]),
                              shape=K.shape)
        return triu(K, format="csc")

    def _checked(self, K, solve):
        """``solve`` with its residual checked: an inaccurate solve (a tiny pivot without
        pivoting) switches this model to SuperLU's partial pivoting for good."""
        from scipy.sparse.linalg import splu

        def checked(b):
            y = solve(b)
            res = K @ y - b
            if not (np.all(np.isfinite(y)) and np.linalg.norm(res) <= 1e-8 * np.linalg.norm(b)):
                self._pivoting = True
                return splu(K).solve(b)
            return y
        return checked

    def mip_start(self) -> None:
        """A new Newton solve: the membrane's geometric stiffness from n(e(u)) at first."""
        self._mip = None

    def mip_update(self, cache, du) -> None:
        """After a Newton correction du: the meridional membrane force at the Gauss points
        linearised along it, n + dn/de de/du du, which the next tangent's geometric term
        uses (Magisano, Leonetti & Garcea, IJNME 109 (2017) 1237: the mixed-integration-point
        Newton; the residual stays the exact one, so the converged state is unchanged). An
        inextensible sheet otherwise makes the Newton path creep: the floor over a channel
        hardens like a string and each iteration removes only part of the overshoot."""
        aux = cache[4]
        if self.membrane is None or not aux:
            return
        ds, ns, ks = aux
        de = np.einsum("eqi,ei->eq", ds, du[self.membrane.dofs])
        self._mip = ns + ks * de

    def channel_volume(self, u) -> float:
        if self._fac is None:
            return 0.0
        r, z, c = self._facet_fields(u)
        return float(np.sum(self._fac["W"] * (-r * z * c[1])))

    def max_stretch(self, x) -> float:
        """The largest principal stretch at the quadrature points: the largest eigenvalue of
        the in-plane block of C (closed form) or the hoop c3 = F_tt^2."""
        a, b, c, d, t = self._F5(self.split(x)[0])
        Crr, Crz, Czz = a * a + c * c, a * b + c * d, b * b + d * d
        c1 = 0.5 * (Crr + Czz) + np.hypot(0.5 * (Crr - Czz), Crz)
        return float(np.sqrt(max(c1.max(), (t * t).max())))

    def nodal_displacement(self, u):
        """(2, n_vertices) displacement at the mesh vertices."""
        return u[self.ub.nodal_dofs]


def _qdldl():
    """The qdldl module (QDLDL, Apache-2.0: an LDL^T factorisation for quasi-definite
    matrices with reusable symbolic analysis, half the work of an LU of the symmetric
    tangent), or None when it is not installed (SuperLU is used instead). MOLDGEN_SOLVER=superlu
    forces SuperLU (for comparisons)."""
    import os

    if os.environ.get("MOLDGEN_SOLVER", "").lower() == "superlu":
        return None
    try:
        import qdldl
    except ImportError:
        return None
    return qdldl


#: a Newton iteration whose residual grows past this factor of the best so far is abandoned
#: (the step is cut by the continuation instead of spending the remaining iterations)
DIVERGENCE_FACTOR = 1e3


def newton(model: Model, x0: np.ndarray, pressure: float, *, rtol: float, max_iter: int,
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

