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

import numpy as np
from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, FacetBasis, MeshTri

from moldgen.simulate.forms import TWO_PI, _arr, _dF
from moldgen.simulate.linsolve import Factorisation
from moldgen.simulate.hyperelastic import Material
from moldgen.simulate.membrane import Membrane
from moldgen.simulate.pressure import PressureLoad


class Model(PressureLoad, Factorisation):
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


