"""Linearised stability of the axisymmetric state against circumferential harmonics.

Semi-analytical (Fourier) prestressed eigen-analysis on the section mesh (Zienkiewicz & Taylor,
*The Finite Element Method*, Vol. 2, the "semi-analytical" method; COMSOL's prestressed
eigenfrequency per azimuthal mode, Abaqus CAXA, BOSOR5). A perturbation of harmonic n of the
axisymmetric equilibrium (x, P) is

    du = (a(R, Z) cos n Theta, b(R, Z) sin n Theta, c(R, Z) cos n Theta)   (u_r, u_theta, u_z),
    dp = q(R, Z) cos n Theta,

a, b, c on the same P2 triangles as the section FE (b: one more P2 field), q on its P1 pressure
dofs. Its second variation of the total potential, integrated over Theta, is the quadratic form
of K_n, symmetric, assembled from

- the solid: dF : A : dF with the 3-D tangent A = dP/dF of the mixed u/p energy at the base
  state (closed forms: ``Material.stress_tangent_axi`` for the five components below,
  ``Material.tangent_sin_axi`` for the four, equal to the general 3x3 path's, which the tests
  check), dF = Grad du in the cylindrical
  basis: the five components rr, rz, zr, zz, tt go with cos n Theta, the four r-Theta, z-Theta,
  Theta-r, Theta-z with sin n Theta, and the two groups do not couple at an axisymmetric state;
  plus 2 dp cof(F) : dF - dp^2 / K;
- the follower pressure on the channel walls: -P d2V, V = -int z (cof F N)_z dA (Nanson; exact
  for the closed channel surface), its second variation in harmonic form;
- the sheet (:class:`moldgen.simulate.membrane.Membrane`) as a 3-D membrane: C = [[a.a, a.b],
  [a.b, b.b]] of its tangents a = dx/dS, b = dx/(R dTheta), energy sum_i w(sqrt(c_i) - 1) over
  the principal values of C with the tension-field law w of each direction (the axisymmetric
  model's law, which it reproduces exactly: at a base state C is diagonal); its shear modulus
  on dC_st is the divided difference 2 (f'(c_s) - f'(c_t)) / (c_s - c_t), f(c) = w(sqrt(c) - 1)
  -- S/2 for the taut sheet (an isotropic sheet without Poisson coupling), less when the hoop
  has wrinkled (the relaxed energy of tension-field theory). A petal sheet (``Membrane.petals``
  beyond ``Membrane.petal_radius``) is orthotropic there: no hoop force, its meridional law,
  shear S/2, and the hoop stiffness of :func:`petal_hoop_factor` in harmonic n. The terms on
  the walls and the sheet are in :mod:`moldgen.simulate.harmonic_terms`.

Axis (R = 0) conditions for a regular field: n = 0: a = b = 0; n = 1: c = 0 and a + b = 0 (b
eliminated, b = -a); n >= 2: a = b = c = 0. Rigid modes: n = 1 carries the translation
(a, b, c) = (1, -1, 0) and the tilt (Z, -Z, -R), zero modes of K_1 of the free, pressurised
body: they are removed by fixing a and c at the outer bottom corner (statically determinate, so
the spectrum of the rest is unchanged). The perturbation of n >= 1 leaves the channel volume
unchanged (int cos n Theta = 0), so the syringe's volume control does not enter K_n.

Stability: the u block of K_n is positive definite on the free dofs and the p block negative
definite, so the state is stable against harmonic n iff K_n has exactly n_p negative
eigenvalues (Sylvester: inertia(K) = inertia(K_pp) + inertia(Schur complement)). The count is
read off one sparse LDL^T (QDLDL, its symbolic analysis kept per pattern; SuperLU with a
symmetric ordering and no pivoting without it: :mod:`moldgen.simulate.spectrum`), and the
eigenvalue of the pencil (K_n, diag(I_u, 0)) nearest zero -- the displacement Schur
complement's -- by inverse iteration on the same factors (ARPACK shift-invert when the inertia
says a negative one is not the nearest). :mod:`moldgen.simulate.bifurcation` scans a run.

Units: mm, kPa, mN. numpy/scipy (skfem through the model).
"""

from __future__ import annotations

import threading

import numpy as np

from moldgen.simulate.harmonic_terms import WallAndSheet
from moldgen.simulate.membrane import petal_hoop_factor
from moldgen.simulate.spectrum import (factor_inertia, inertia, lowest_eigenvalue,  # noqa: F401
                                       nearest_eigenvalue)
from moldgen.simulate.stability_const import COS_COMP, HARMONICS, SIN_COMP  # noqa: F401

#: Memory kept for the harmonics' strain-displacement arrays (MB; see Harmonic._cached).
B_CACHE_MB = 400.0

__all__ = ["COS_COMP", "HARMONICS", "SIN_COMP", "Harmonic", "factor_inertia", "inertia",
           "lowest_eigenvalue", "nearest_eigenvalue", "petal_hoop_factor"]


class Harmonic(WallAndSheet):
    """The harmonic tangents K_n of one :class:`moldgen.simulate.fe.Model` (any n).

    Dofs: the model's (u_r, u_z) dofs, then one u_theta dof per u_r dof (``nu_t`` of them),
    then the model's pressure dofs: ``n_dofs`` in all."""

    def __init__(self, model):
        self.model = m = model
        ub = m.ub
        nu = m.nu
        rdofs = np.sort(np.concatenate([ub.nodal_dofs[0], ub.facet_dofs[0]]))
        self.theta_of = -np.ones(nu, dtype=np.int64)
        self.theta_of[rdofs] = nu + np.arange(len(rdofs))
        self.nu_t = len(rdofs)
        self.nu3 = nu + self.nu_t
        self.n_dofs = self.nu3 + m.np_
        # local dofs per element: 12 (r, z) of the model then 6 theta
        ed = ub.element_dofs                                   # (12, e)
        comp = np.array([0 if np.abs(np.asarray(b[0].view(np.ndarray))[0]).max() > 0 else 1
                         for b in ub.basis])
        self._comp = comp
        rloc = np.flatnonzero(comp == 0)
        self._edofs = np.vstack([ed, self.theta_of[ed[rloc]]])  # (18, e)
        # scalar P2 values and gradients of the 6 local functions (from the r-dofs)
        self._phi = np.array([np.asarray(ub.basis[j][0].view(np.ndarray))[0] for j in rloc])
        self._dphi = np.array([ub.basis[j][0].grad[0] for j in rloc])   # (6, 2, e, q)
        self._R = np.asarray(ub.global_coordinates().view(np.ndarray))[0]
        self._scalar_of = np.array([list(rloc).index(j) if comp[j] == 0 else
                                    list(rloc).index(j - 1) for j in range(12)])
        k = self._edofs.shape[0]
        self._rows = np.repeat(self._edofs, k, axis=0).ravel()
        self._cols = np.tile(self._edofs, (k, 1)).ravel()
        self._facets()
        self._axis_and_rigid()
        self._mstate = None
        self._Bcache = {}
        self._index = None
        self._patterns = {}
        self._ldl = {}
        # the lazily made caches are shared by the threads that test harmonics at once
        # (moldgen.simulate.checks: different n at a time, each n then its own LDL^T)
        self._lock = threading.RLock()
        #: set by moldgen.simulate.checks.HarmonicTests when two threads test at once: one
        #: LDL^T per n, else one per pattern (n >= 2 share it: a long section's factors
        #: take ~0.1-0.25 GB each)
        self.concurrent = False

    # --- strain-displacement of harmonic n ------------------------------------------------
    def _cached(self, key, make):
        """``make()``, kept in ``_Bcache`` (most recent last) while the kept arrays fit in
        B_CACHE_MB: every harmonic's B's on a template's section (a few MB each, reused at
        every state the scan tests), only the latest on a long one (R = 1000 mm: ~0.7 GB per
        harmonic, which kept for n = 1-4 took the run's peak past 3 GB)."""
        def nbytes(v):
            return v.nbytes if isinstance(v, np.ndarray) else sum(nbytes(u) for u in v)

        with self._lock:
            if key in self._Bcache:
                value = self._Bcache.pop(key)
            else:
                value = make()
            self._Bcache[key] = value
            while len(self._Bcache) > 1 and sum(map(nbytes, self._Bcache.values())) > \
                    B_CACHE_MB * 1e6:
                del self._Bcache[next(iter(self._Bcache))]
        return value

    def harmonic_bytes(self) -> int:
        """The memory one harmonic's strain-displacement arrays take (its B's in the two
        layouts of :meth:`_Bt` as well), bytes."""
        ne, nq = self._R.shape
        return 3 * (18 * 5 + 18 * 4) * ne * nq * 8

    def _B(self, n: int):
        """(18, 5, e, q) cos-group and (18, 4, e, q) sin-group dF of the local dofs."""
        return self._cached(n, lambda: self._make_B(n))

    def _make_B(self, n: int):
        phi, dphi, R = self._phi, self._dphi, self._R
        ne, nq = R.shape
        Bc = np.zeros((18, 5, ne, nq))
        Bs = np.zeros((18, 4, ne, nq))
        for j in range(12):
            s = self._scalar_of[j]
            if self._comp[j] == 0:        # u_r
                Bc[j, 0], Bc[j, 1], Bc[j, 4] = dphi[s, 0], dphi[s, 1], phi[s] / R
                Bs[j, 0] = -n * phi[s] / R
            else:                         # u_z
                Bc[j, 2], Bc[j, 3] = dphi[s, 0], dphi[s, 1]
                Bs[j, 1] = -n * phi[s] / R
        for s in range(6):                # u_theta
            j = 12 + s
            Bc[j, 4] = n * phi[s] / R
            Bs[j, 0] = -phi[s] / R
            Bs[j, 2], Bs[j, 3] = dphi[s, 0], dphi[s, 1]
        return Bc, Bs

    def _Bt(self, n: int):
        """The B's of harmonic n in the batched layouts: (e, q, k, 18) and, weighted by the
        quadrature, (e, 18, q k); and the cos group's (18, 5, e, q)."""
        def make():
            w = self.model._dxr
            ne, nq = w.shape
            Bt, Bwt = [], []
            B = self._B(n)
            for Bk, k in zip(B, (5, 4)):
                b = np.ascontiguousarray(Bk.transpose(2, 3, 1, 0))
                Bt.append(b)
                Bwt.append(np.ascontiguousarray(
                    (b * w[:, :, None, None]).reshape(ne, nq * k, 18).transpose(0, 2, 1)))
            return (Bt, Bwt, B[0])
        return self._cached(("t", n), make)

    def _blocks(self, x):
        """The material tangent's cos block A5 (5, 5, e, q), sin block (4, 4, e, q) and cof's
        cos group (5, e, q) at the base state (closed forms: Material.stress_tangent_axi and
        tangent_sin_axi); a model with an eigenstrain (``model.harmonic_blocks``) supplies
        its own."""
        m = self.model
        if hasattr(m, "harmonic_blocks"):
            return m.harmonic_blocks(x)
        u, pr = m.split(x)
        F5 = m._F5(u)
        pq = np.einsum("ieq,ie->eq", m._N, pr[m._ep])
        _, A5, _, cof5 = m.material.stress_tangent_axi(F5, m.c, pq)
        return A5, m.material.tangent_sin_axi(F5, m.c, pq), cof5

    # --- assembly ------------------------------------------------------------------------------
    def material_state(self, x):
        """What K_n needs of the state x for every n: the cos/sin blocks of A (e, q, 5, 5)
        and (e, q, 4, 4) and cof's cos group (5, e, q); cached for the last x."""
        with self._lock:            # once per state, whichever thread asks first
            if self._mstate is not None and self._mstate[0] is x:
                return self._mstate[1]
            Acc, Ass, cof5 = self._blocks(x)
            out = (np.ascontiguousarray(Acc.transpose(2, 3, 0, 1)),
                   np.ascontiguousarray(Ass.transpose(2, 3, 0, 1)), cof5)
            self._mstate = (x, out)
            return out

    def local(self, x, pressure: float, n: int):
        """The element blocks (uu (18, 18, e), up (18, 3, e), pp (3, 3, e)) of harmonic n."""
        m = self.model
        Acc, Ass, cof5 = self.material_state(x)
        Bt, Bwt, Bc = self._Bt(n)
        ne, nq = m._dxr.shape
        kuu = 0.0
        for B, BwT, A, k in ((Bt[0], Bwt[0], Acc, 5), (Bt[1], Bwt[1], Ass, 4)):
            TB = np.matmul(A, B)                                          # (e, q, k, 18)
            kuu = kuu + np.matmul(BwT, TB.reshape(ne, nq * k, 18))
        kuu = kuu.transpose(1, 2, 0)
        bc = np.einsum("iaeq,aeq,eq->eqi", Bc, cof5, m._dxr)
        kup = np.matmul(bc.transpose(0, 2, 1), m._Nt).transpose(1, 2, 0)
        if m._kpp is None:
            m._kpp = -np.einsum("ieq,jeq,eq->ije", m._Ndx, m._N, 1.0 / m.K)
        return kuu, kup, m._kpp

    def _coo(self, x, pressure: float, n: int):
        """(rows, cols, values) of K_n over all dofs (the index arrays fixed, cached)."""
        m = self.model
        u = x[: m.nu]
        kuu, kup, kpp = self.local(x, pressure, n)
        vals = [kuu.ravel(), kup.ravel(), kup.ravel(), kpp.ravel()]
        if self._fac is not None:
            vals.append(self._facet_terms(u, pressure, n).ravel())
        md = None
        if m.membrane is not None:
            km, md = self._membrane_terms(u, n)
            vals.append(km.ravel())
        with self._lock:
            if self._index is None:
                self._index = self._coo_index(md)
        return self._index[0], self._index[1], np.concatenate(vals)

    def _coo_index(self, md):
        """The (rows, cols) of :meth:`_coo`'s values, fixed for the mesh (``md``: the sheet's
        local dofs, or None)."""
        m = self.model
        ep = m._ep + self.nu3
        eu = self._edofs
        rows = [self._rows, np.repeat(eu, 3, axis=0).ravel(), np.tile(ep, (18, 1)).ravel(),
                np.repeat(ep, 3, axis=0).ravel()]
        cols = [self._cols, np.tile(ep, (18, 1)).ravel(), np.repeat(eu, 3, axis=0).ravel(),
                np.tile(ep, (3, 1)).ravel()]
        if self._fac is not None:
            rows.append(self._fac["rows"])
            cols.append(self._fac["cols"])
        if md is not None:
            rows.append(np.repeat(md, 9, axis=0).ravel())
            cols.append(np.tile(md, (9, 1)).ravel())
        return np.concatenate(rows), np.concatenate(cols)

    def matrix(self, x, pressure: float, n: int, free: bool = True):
        """K_n (CSC): over all ``n_dofs`` (``free=False``) or restricted to the free dofs of
        harmonic n (the axis conditions and, for n = 1, the rigid modes' supports; T^T K T with
        T the reduction, summed straight into a fixed CSC pattern)."""
        from scipy.sparse import coo_matrix, csc_matrix

        rows, cols, vals = self._coo(x, pressure, n)
        if not free:
            return coo_matrix((vals, (rows, cols)), shape=(self.n_dofs, self.n_dofs)).tocsc()
        pt = self._free_pattern(n, rows, cols)
        data = np.bincount(pt["slot"], vals * pt["sign"], pt["nnz"] + 1)[:-1]
        return csc_matrix((data, pt["indices"], pt["indptr"]), shape=(pt["n"], pt["n"]))

    def _free_pattern(self, n: int, rows, cols) -> dict:
        """The CSC pattern of the free dofs of harmonic n and every COO value's slot (dropped
        values go to one slot past the end) and sign (the n = 1 tie b = -a)."""
        key = min(n, 2)
        with self._lock:
            if key not in self._patterns:
                self._patterns[key] = self._make_pattern(n, rows, cols)
            return self._patterns[key]

    def _make_pattern(self, n: int, rows, cols) -> dict:
        T = self.reduction(n).tocsr()
        nf = T.shape[1]
        f = -np.ones(self.n_dofs, dtype=np.int64)
        sg = np.zeros(self.n_dofs)
        r, c = T.nonzero()
        f[r] = c
        sg[r] = np.asarray(T[r, c]).ravel()
        fr, fc = f[rows], f[cols]
        keep = (fr >= 0) & (fc >= 0)
        k = fc[keep] * nf + fr[keep]
        uk, inv = np.unique(k, return_inverse=True)
        slot = np.full(len(rows), len(uk), dtype=np.intp)
        slot[keep] = inv.ravel()
        upper = (uk % nf) <= (uk // nf)
        pt = dict(slot=slot, sign=sg[rows] * sg[cols], nnz=len(uk), n=nf,
                  indices=(uk % nf).astype(np.int32),
                  indptr=np.searchsorted(uk // nf, np.arange(nf + 1)).astype(np.int32),
                  upper=upper, uindices=(uk[upper] % nf).astype(np.int32),
                  uindptr=np.searchsorted((uk // nf)[upper], np.arange(nf + 1)).astype(np.int32))
        return pt

    # --- conditions ---------------------------------------------------------------------------
    def _axis_and_rigid(self):
        m = self.model
        X = m.mesh.p
        ub = m.ub
        on_axis = m.mesh.facets_satisfying(lambda x: np.abs(x[0]) < 1e-9)
        if len(on_axis) and abs(X[0].min()) < 1e-9:
            d = ub.get_dofs(on_axis)
            self._axis_r = np.unique(d.all("u^1"))
            self._axis_z = np.unique(d.all("u^2"))
        else:
            self._axis_r = self._axis_z = np.zeros(0, int)
        # the outer bottom corner: the n = 1 supports
        corner = int(np.flatnonzero((np.abs(X[0] - X[0].max()) < 1e-9)
                                    & (np.abs(X[1] - X[1].min()) < 1e-9))[0])
        self._corner = (int(ub.nodal_dofs[0, corner]), int(ub.nodal_dofs[1, corner]))
        self._T = {}
        self._nu_free = {}

    def reduction(self, n: int):
        """T (n_dofs x n_free): full dofs = T @ free dofs (axis conditions, n = 1 supports)."""
        key = min(n, 2)
        with self._lock:
            if key not in self._T:
                self._T[key], self._nu_free[key] = self._make_reduction(key)
            return self._T[key]

    def _make_reduction(self, key: int):
        from scipy.sparse import coo_matrix

        fixed = []
        tie = {}
        ar, az = self._axis_r, self._axis_z
        at = self.theta_of[ar]
        if key == 0:
            fixed += [self.model.D, at, [self.theta_of[self._corner[0]]]]
        elif key == 1:
            fixed += [az, list(self._corner)]
            tie = dict(zip(at.tolist(), ar.tolist()))       # b = -a on the axis
        else:
            fixed += [ar, az, at]
        fixed = np.unique(np.concatenate([np.asarray(f, dtype=np.int64) for f in fixed]))
        keep = np.setdiff1d(np.arange(self.n_dofs), np.concatenate([fixed, list(tie)]).astype(
            np.int64))
        col = -np.ones(self.n_dofs, dtype=np.int64)
        col[keep] = np.arange(len(keep))
        rows = list(keep)
        cols = list(range(len(keep)))
        vals = [1.0] * len(keep)
        for t, r in tie.items():
            if col[r] >= 0:
                rows.append(t)
                cols.append(col[r])
                vals.append(-1.0)
        T = coo_matrix((vals, (rows, cols)), shape=(self.n_dofs, len(keep))).tocsc()
        return T, int(np.sum(keep < self.nu3))

    # --- the tests of a state --------------------------------------------------------------------
    def unstable_modes(self, x, pressure: float, n: int) -> int:
        """The number of negative eigenvalues of K_n's displacement Schur complement (0:
        stable against harmonic n), by the inertia of one sparse LDL^T."""
        return inertia(self.matrix(x, pressure, n))[0] - self.model.np_

    def test(self, x, pressure: float, n: int) -> tuple[int, float]:
        """(unstable modes, the eigenvalue of (K_n, diag(I_u, 0)) nearest zero) from one
        LDL^T of K_n: its inertia, then inverse iteration (SCAN_INVERSE_ITERATIONS solves)."""
        K = self.matrix(x, pressure, n)
        neg, solve = self._factor(K, n)
        k = neg - self.model.np_
        mu = nearest_eigenvalue(K, solve, self.nu3_free(n))
        if k > 0 and mu > 0:      # the negative one is not the nearest: ask ARPACK for it
            try:
                mu = min(mu, lowest_eigenvalue(K, self.nu3_free(n), k=min(k + 3, 8),
                                                solve=solve))
            except Exception:     # noqa: BLE001 -- keep the inertia's verdict
                pass
        return k, mu

    def _factor(self, K, n: int):
        """factor_inertia of a :meth:`matrix` K_n, QDLDL's symbolic analysis kept (numeric
        refactorisations after the first)."""
        from scipy.sparse import csc_matrix

        from moldgen.simulate.linsolve import _qdldl

        qd = _qdldl()
        pt = self._patterns.get(min(n, 2))
        # one factorisation per n while two threads test harmonics at once (n >= 2 share
        # the pattern, then not the factors), else one per pattern
        key = n if self.concurrent else min(n, 2)
        if qd is None or pt is None or self._ldl.get(key) is False:
            return factor_inertia(K)
        U = csc_matrix((K.data[pt["upper"]], pt["uindices"], pt["uindptr"]), shape=K.shape)
        try:
            if key in self._ldl:
                self._ldl[key].update(U, upper=True)
            else:
                self._ldl[key] = qd.Solver(U, upper=True)
            d = self._ldl[key].factors()[1]
        except (ValueError, RuntimeError):
            self._ldl[key] = False
            return factor_inertia(K)
        if not (np.all(np.isfinite(d)) and np.all(d != 0)):
            return factor_inertia(K)
        return int(np.sum(d < 0)), self._ldl[key].solve

    def lowest(self, x, pressure: float, n: int, k: int = 3) -> float:
        """The lowest eigenvalue of (K_n, diag(I_u, 0)) near zero (shift-invert ARPACK)."""
        return lowest_eigenvalue(self.matrix(x, pressure, n), self.nu3_free(n), k=k)

    def nu3_free(self, n: int) -> int:
        """The number of free displacement dofs of harmonic n (they come first)."""
        self.reduction(n)
        return self._nu_free[min(n, 2)]
