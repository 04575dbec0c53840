"""3-D benchmark of the harmonic stability analysis (issue 24): does a 3-D model of the same
section depart from the axisymmetric path where moldgen.simulate.stability predicts?

    python benchmarks/stability_3d.py [--template swimmer] [--h 4] [--sectors 4]

The section of the moulds as built (moldgen.simulate.section: rings, layers, the sheet) on its
structured grid is revolved into Q2 hexahedra (27 nodes; Q1 pressure: Taylor-Hood, the same
mixed u/p energy and material as the section FE, the general 3x3 stress and tangent), a quarter
of the disk with the mirror conditions of an n = 2 field on its two cut planes; the axis is
replaced by a 0.5 mm hole (revolved elements do not degenerate). Independent of the section
FE's kinematics and of the Fourier decomposition: Cartesian components, the 3-D deformation
gradient of each hexahedron, the follower pressure on the channel walls (V = -int z (cof F N)_z
dA, its load stiffness), and the sheet as a membrane on the hexahedra's faces at its height
(principal stretches of F's in-plane columns, the same tension-field law).

An n = 2 imperfection: a small body force f_z = tau cos(2 theta). Under pressure control the
cos(2 theta) amplitude a of the rim's bottom edge grows as a0 / (1 - P / P_c) near an n = 2
bifurcation of the perfect disk (its n = 2 stiffness falls linearly in P); the Southwell line
1/a against P gives the 3-D model's P_c. It is compared with the section FE's first n = 2
critical pressure on the same section grid (moldgen.simulate.bifurcation, pressure control).

``--petals N`` (default: the template's sheet, now 8 petals; 0: a whole sheet) models a petal
sheet explicitly: the quarter's sectors follow the cut outline (:func:`gore_layout`: gores on
the petal boundaries 2 pi k / N, i.e. on both mirror planes and at 45 deg for N = 8), the
membrane absent in the gore columns beyond the root radius. Pressure control marches in
``--steps`` steps (``--grow``: lengthened after quick convergence), cutting a step in half when
Newton does not converge within ``--max-iter`` iterations. The petal sheet's run (docs/
benchmarks.md): ``--petals 8 --petal-sectors 1 --steps 48 --max-iter 15 --accept 3e-3
--grow 1.5 --max-step 1.5`` (no line search: the flat stiff sheet's first Newton step raises
the residual ~500x and is right; a backtracking search on the residual norm crawls). The 8-fold pattern keeps the quarter valid:
the primary path holds n = 0, 8, 16, ... (cancelled by the rim amplitude), n = 2 couples with
n = 6, 10, ... only and stays a degenerate pair (no preferred phase against the petals).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from moldgen.simulate.membrane import _tension_field  # noqa: E402
from moldgen.simulate.material import load_material  # noqa: E402

HOLE_MM = 0.5
#: A petal sheet's gore columns are at least this wide (half angle, deg): a slit of zero width
#: would be tied across by the hexahedra's shared nodes (the real gore is narrower than this
#: inside r ~ 32 mm of the swimmer: 3.6 mm wide at the rim, 0.8 at r = 27, 0.24 at r = 22).
GORE_MIN_DEG = 1.5


# --- the revolved mesh -------------------------------------------------------------------------
def gore_layout(sec, petals, per_petal=2, gore_min_deg=GORE_MIN_DEG, taper=True):
    """The quarter's sector boundaries of a petal sheet cut as moldgen.fabrication.outline does: gores
    centred on the petal boundaries 2 pi k / N (0, 45 and 90 deg for N = 8: on both mirror
    planes), petals centred between. Returns (theta_j(r) for j = 0..S, the gore columns): a
    gore column is [c - d(r), c + d(r)] about a gore centre c (half of it at 0 and pi/2),
    d(r) = max(the gore's half angle w(r) / 2r, gore_min_deg), so the column's sector lines
    follow the V where it is wider than the minimum; each petal between is cut into per_petal
    equal sectors."""
    from moldgen.geometry.volumes import petal_gore_width

    if petals % 4:
        raise SystemExit(f"{petals} petals do not fit the quarter's mirror planes (need 4k)")
    r0, R = sec.sheet_petal_radius, sec.R
    dmin = math.radians(gore_min_deg)

    step = 2.0 * math.pi / petals
    d_axis = 0.25 * step if taper else dmin

    def half(r):
        r = np.asarray(r, dtype=float)
        w = np.array([petal_gore_width(float(x), r0, R, petals) for x in r.ravel()])
        d = np.maximum(0.5 * w.reshape(r.shape) / np.maximum(r, 1e-9), dmin)
        # inside the root the sheet is whole: the column's lines only shape the mesh, so
        # they open linearly to d_axis at the axis (no sliver hexahedra 0.01 mm wide there)
        return np.where(r < r0, dmin + (d_axis - dmin) * np.clip(1.0 - r / r0, 0.0, 1.0), d)

    k_last = petals // 4                     # gore centres k step, k = 0 .. k_last (pi / 2)
    bounds, gore_cols = [(0.0, 0.0, None)], []
    for k in range(k_last):
        c = k * step
        bounds.append((c, 1.0, None))                         # a gore's right edge
        gore_cols.append(len(bounds) - 2)
        bounds += [(c, 0.0, i / per_petal) for i in range(1, per_petal)]   # in the petal
        bounds.append((c + step, -1.0, None))                 # the next gore's left edge
    gore_cols.append(len(bounds) - 1)
    bounds.append((0.5 * math.pi, 0.0, None))

    def theta(j, r):
        c, sg, frac = bounds[j]
        d = half(r)
        if frac is None:
            return c + sg * d
        lo, hi = c + d, c + step - d
        return lo + frac * (hi - lo)

    return theta, len(bounds) - 1, gore_cols


def revolved(sec, h, sectors, petals=0, per_petal=2, gore_min_deg=None):
    """(MeshHex, modulus per element, sheet facets, channel-wall facets, rim bottom nodes at
    theta = 0 and pi/2, the sheet facets that lie in a gore column) of a quarter of the
    section's structured grid revolved: ``sectors`` equal sectors, or for ``petals`` > 0 the
    petal layout of :func:`gore_layout` (then ``sectors`` is ignored)."""
    from skfem import MeshHex, MeshHex2

    from moldgen.simulate.section import _levels, _radial_nodes, _rows

    r, in_channel = _radial_nodes(sec, h)
    levels, chan_seg = _levels(sec, r)
    Z, row_seg = _rows(levels, h)
    r = r.copy()
    if r[0] < HOLE_MM:
        r[0] = HOLE_MM
    nz, nr = Z.shape
    hole = in_channel[None, :] & (row_seg == chan_seg)[:, None]          # (nz-1, nr-1)
    if petals:
        theta_of, sectors, gore_cols = gore_layout(
            sec, petals, per_petal, GORE_MIN_DEG if gore_min_deg is None else gore_min_deg)
    else:
        th = np.linspace(0.0, 0.5 * math.pi, sectors + 1)
        gore_cols = []

        def theta_of(j, r):
            return th[j] + 0.0 * np.asarray(r, dtype=float)
    m = MeshHex.init_tensor(np.arange(nr, dtype=float), np.arange(sectors + 1, dtype=float),
                            np.arange(nz, dtype=float))
    cen = m.p[:, m.t].mean(axis=1)
    ci, ck = np.floor(cen[0]).astype(int), np.floor(cen[2]).astype(int)
    keep = ~hole[ck, ci]
    t = m.t[:, keep]
    used = np.unique(t)
    remap = -np.ones(m.p.shape[1], dtype=int)
    remap[used] = np.arange(len(used))
    idx = MeshHex2.from_mesh(MeshHex(m.p[:, used], remap[t]))
    # index space -> (r, theta, z): r and theta linear in their index, z bilinear in the
    # section's cell (exact for its quads), then the revolution: the Q2 geometry puts the
    # mid-nodes on the circles
    a, b, c = idx.doflocs
    i0 = np.minimum(np.floor(a).astype(int), nr - 2)
    k0 = np.minimum(np.floor(c).astype(int), nz - 2)
    fa, fc = a - i0, c - k0
    rr = (1 - fa) * r[i0] + fa * r[i0 + 1]
    zz = ((1 - fa) * (1 - fc) * Z[k0, i0] + fa * (1 - fc) * Z[k0, i0 + 1]
          + (1 - fa) * fc * Z[k0 + 1, i0] + fa * fc * Z[k0 + 1, i0 + 1])
    j0 = np.minimum(np.floor(b).astype(int), sectors - 1)
    fb = b - j0
    tt = np.zeros_like(b)
    for j in range(sectors):
        sel = j0 == j
        tt[sel] = ((1 - fb[sel]) * theta_of(j, rr[sel]) + fb[sel] * theta_of(j + 1, rr[sel]))
    mesh = MeshHex2(np.vstack([rr * np.cos(tt), rr * np.sin(tt), zz]), idx.t)
    zc = mesh.p[2, mesh.t].mean(axis=0)
    modulus = np.where(zc < sec.h_f, sec.E_ratio, 1.0)
    # facets: the sheet's (all nodes at its height), the channel walls (boundary, not outer)
    fz = mesh.p[2, mesh.facets]
    sheet = (np.flatnonzero(np.all(np.abs(fz - sec.sheet_z) < 1e-9, axis=0))
             if sec.sheet_z is not None else np.zeros(0, int))
    bf = mesh.boundary_facets()
    x = mesh.p[:, mesh.facets[:, bf]]
    rr = np.hypot(x[0], x[1])
    outer = (np.all(np.abs(rr - sec.R) < 1e-6, axis=0) | np.all(np.abs(rr - HOLE_MM) < 1e-6, axis=0)
             | np.all(np.abs(x[2]) < 1e-9, axis=0) | np.all(np.abs(x[2] - sec.H) < 1e-9, axis=0)
             | np.all(np.abs(x[1]) < 1e-9, axis=0) | np.all(np.abs(x[0]) < 1e-9, axis=0))
    walls = bf[~outer]
    rim0 = int(np.flatnonzero((np.abs(mesh.p[0] - sec.R) < 1e-9) & (np.abs(mesh.p[1]) < 1e-9)
                              & (np.abs(mesh.p[2]) < 1e-9))[0])
    rim1 = int(np.flatnonzero((np.abs(mesh.p[1] - sec.R) < 1e-9) & (np.abs(mesh.p[0]) < 1e-9)
                              & (np.abs(mesh.p[2]) < 1e-9))[0])
    # the sheet facets in a gore column (by their index-space sector)
    col = np.floor(b[mesh.facets[:, sheet]].mean(axis=0)).astype(int) if len(sheet) else sheet
    in_gore = np.isin(col, gore_cols)
    return mesh, modulus, sheet, walls, (rim0, rim1), in_gore


# --- the 3-D model ---------------------------------------------------------------------------------
def _eps_M(n):
    """M[jKkL] = sum_J N_J e_zjk e_JKL (the z row of the cofactor's bilinear form, with N)."""
    eps = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[a, b, c], eps[a, c, b] = 1.0, -1.0
    return np.einsum("jk,JKL,Jfq->jKkLfq", eps[2], eps, n)


class Model3D:
    def __init__(self, sec, mat, h=4.0, sectors=4, tau=0.0, petals=0, per_petal=2,
                 gore_min_deg=None):
        from skfem import Basis, ElementHex1, ElementHex2, ElementVector, FacetBasis

        mesh, modulus, sheet, walls, self.rim, in_gore = revolved(
            sec, h, sectors, petals=petals, per_petal=per_petal, gore_min_deg=gore_min_deg)
        self.petals = petals
        self.mesh, self.sec, self.mat = mesh, sec, mat
        self.ub = Basis(mesh, ElementVector(ElementHex2()), intorder=4)
        self.pb = Basis(mesh, ElementHex1(), quadrature=self.ub.quadrature)
        self.nu, self.np_ = self.ub.N, self.pb.N
        nq = self.ub.X.shape[-1]
        self.c = tuple(np.broadcast_to(ci * modulus[:, None], (len(modulus), nq)).copy()
                       for ci in mat.c)
        self.K = np.broadcast_to(mat.bulk * modulus[:, None], (len(modulus), nq)).copy()
        ub, pb = self.ub, self.pb
        # scalar Q2 values/gradients (27 per element) and the vector dofs of each
        comp = np.array([int(np.argmax([np.abs(np.asarray(b[0].view(np.ndarray))[c]).max()
                                        for c in range(3)])) for b in ub.basis])
        self._comp = comp
        self._G = np.array([b[0].grad[comp[i]] for i, b in enumerate(ub.basis)])   # (81,3,e,q)
        self._w = ub.dx
        self._Np = np.array([np.asarray(b[0].view(np.ndarray)) for b in pb.basis])  # (8,e,q)
        eu, ep = ub.element_dofs, pb.element_dofs
        k = eu.shape[0]
        self._uu = (np.repeat(eu, k, axis=0).ravel(), np.tile(eu, (k, 1)).ravel())
        self._up = (np.repeat(eu, 8, axis=0).ravel(), np.tile(ep, (k, 1)).ravel())
        self._pp = (np.repeat(ep, 8, axis=0).ravel(), np.tile(ep, (8, 1)).ravel())
        # the follower pressure's walls and the sheet
        self.fw = FacetBasis(mesh, ElementVector(ElementHex2()), facets=walls, intorder=4)
        self.fs = (FacetBasis(mesh, ElementVector(ElementHex2()), facets=sheet, intorder=4)
                   if len(sheet) else None)
        self._fw = self._facet_data(self.fw)
        self._fs = self._facet_data(self.fs) if self.fs is not None else None
        if self._fs is not None and petals:
            # the petal sheet: no membrane in a gore column beyond the root radius (the
            # section FE's rule at its quadrature points: r > petal_radius)
            Xs = self._fs["X"]
            beyond = np.hypot(Xs[0], Xs[1]) > sec.sheet_petal_radius
            self._fs["W"] = np.where(in_gore[:, None] & beyond, 0.0, self._fs["W"])
        self._Mz = _eps_M(np.asarray(self.fw.normals.view(np.ndarray)))
        if self.fs is not None:
            self.S, self.eps_c = sec.sheet_stiffness, sec.sheet_wrinkle_strain
        # the imperfection: f_z = tau cos(2 theta)
        X = np.asarray(ub.global_coordinates().view(np.ndarray))
        th = np.arctan2(X[1], X[0])
        fz = tau * np.cos(2.0 * th) * self._w
        self.f_imp = np.bincount(eu[comp == 2].ravel(),
                                 np.einsum("ieq,eq->ie", np.array(
                                     [np.asarray(ub.basis[i][0].view(np.ndarray))[2]
                                      for i in np.flatnonzero(comp == 2)]), fz).ravel(),
                                 self.nu)
        # Dirichlet: u_y = 0 on y = 0, u_x = 0 on x = 0, u_z = 0 at the rim's bottom (theta 0)
        P = mesh.p
        D = [ub.get_dofs(lambda x: np.abs(x[1]) < 1e-9).all("u^2"),
             ub.get_dofs(lambda x: np.abs(x[0]) < 1e-9).all("u^1"),
             ub.nodal_dofs[2, [self.rim[0]]]]
        self.D = np.unique(np.concatenate([np.asarray(d).ravel() for d in D]))
        self.free = np.setdiff1d(np.arange(self.nu + self.np_), self.D)
        del P

    def _facet_data(self, fb):
        comp = np.array([int(np.argmax([np.abs(np.asarray(b[0].view(np.ndarray))[c]).max()
                                        for c in range(3)])) for b in fb.basis])
        phi = np.array([np.asarray(b[0].view(np.ndarray))[comp[i]]
                        for i, b in enumerate(fb.basis)])                       # (81, f, q)
        G = np.array([b[0].grad[comp[i]] for i, b in enumerate(fb.basis)])      # (81, 3, f, q)
        return dict(comp=comp, phi=phi, G=G, dofs=fb.element_dofs, W=fb.dx,
                    X=np.asarray(fb.global_coordinates().view(np.ndarray)))

    # --- fields
    def _Fq(self, G, dofs, comp, u):
        ul = u[dofs]                                               # (81, e)
        F = np.zeros((3, 3) + G.shape[2:])
        for c in range(3):
            sel = comp == c
            F[c] = np.einsum("iJeq,ie->Jeq", G[sel], ul[sel])
        F[0, 0] += 1.0
        F[1, 1] += 1.0
        F[2, 2] += 1.0
        return F

    def assemble(self, x, P, tangent=True):
        """Residual (all dofs) and the tangent (free dofs, CSC); the residual only if not
        ``tangent``."""
        from scipy.sparse import coo_matrix

        u, pr = x[: self.nu], x[self.nu:]
        eu, ep = self.ub.element_dofs, self.pb.element_dofs
        comp, G, w = self._comp, self._G, self._w
        F = self._Fq(G, eu, comp, u)
        pq = np.einsum("ieq,ie->eq", self._Np, pr[ep])
        Pk, A, J, cof = self.mat.stress_tangent(F, self.c, pq)
        # residual: int P_cJ G_aJ, int (J - 1 - p / K) N
        ru_l = np.einsum("iJeq,iJeq,eq->ie", G, Pk[comp], w)
        ru = np.bincount(eu.ravel(), ru_l.ravel(), self.nu)
        rp = np.bincount(ep.ravel(), np.einsum("ieq,eq->ie", self._Np,
                                               (J - 1.0 - pq / self.K) * w).ravel(), self.np_)
        if not tangent:
            fv, _ = self._walls(u, P)
            ru = ru - P * fv - self.f_imp
            if self._fs is not None:
                ru = ru + self._sheet(u)[0]
            return np.concatenate([ru, rp])
        # tangent: K_ij = int G_iJ A[c_i J c_j L] G_jL
        kuu = np.zeros((81, 81) + w.shape[:1])
        for c in range(3):
            ic = np.flatnonzero(comp == c)
            Gw = G[ic] * w
            for d in range(3):
                jd = np.flatnonzero(comp == d)
                T = np.einsum("JLeq,jLeq->jJeq", A[c, :, d, :], G[jd])
                kuu[np.ix_(ic, jd)] = np.einsum("iJeq,jJeq->ije", Gw, T, optimize=True)
        kup = np.einsum("iJeq,iJeq,keq,eq->ike", G, cof[comp], self._Np, w, optimize=True)
        kpp = -np.einsum("ieq,jeq,eq->ije", self._Np, self._Np, w / self.K)
        rows = [self._uu[0], self._up[0], self.nu + self._up[1], self.nu + self._pp[0]]
        cols = [self._uu[1], self.nu + self._up[1], self._up[0], self.nu + self._pp[1]]
        vals = [kuu.ravel(), kup.ravel(), kup.ravel(), kpp.ravel()]
        fv, kf = self._walls(u, P)
        ru = ru - P * fv - self.f_imp
        fd = self._fw["dofs"]
        rows.append(np.repeat(fd, 81, axis=0).ravel())
        cols.append(np.tile(fd, (81, 1)).ravel())
        vals.append(kf.ravel())
        if self._fs is not None:
            rm, km = self._sheet(u)
            ru = ru + rm
            sd = self._fs["dofs"]
            rows.append(np.repeat(sd, 81, axis=0).ravel())
            cols.append(np.tile(sd, (81, 1)).ravel())
            vals.append(km.ravel())
        n = self.nu + self.np_
        K = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                       shape=(n, n)).tocsc()
        return np.concatenate([ru, rp]), K[self.free][:, self.free]

    def _walls(self, u, P):
        """dV/du and the load stiffness values -P d2V (81, 81, f) on the channel walls."""
        fw = self._fw
        comp, G, phi, W = fw["comp"], fw["G"], fw["phi"], fw["W"]
        F = self._Fq(G, fw["dofs"], comp, u)
        z = fw["X"][2] + np.einsum("ifq,if->fq", phi[comp == 2], u[fw["dofs"][comp == 2]])
        M = self._Mz
        cz = 0.5 * np.einsum("jKfq,jKkLfq,kLfq->fq", F, M, F)      # (cof F N)_z
        FM = np.einsum("jKfq,jKkLfq->kLfq", F, M)                 # d cz / dF
        dcz = np.einsum("kLfq,ikLfq->ifq", FM, _dF(G, comp))       # per dof
        dz = np.where((comp == 2)[:, None, None], phi, 0.0)
        g = -np.einsum("fq,ifq->if", W, dz * cz + z * dcz)
        fv = np.bincount(fw["dofs"].ravel(), g.ravel(), self.nu)
        dF = _dF(G, comp)
        q = np.einsum("ijKfq,jKkLfq,mkLfq->imfq", dF, M, dF, optimize=True)
        d2 = -(dz[:, None] * dcz[None] + dcz[:, None] * dz[None] + z * q)
        return fv, -P * np.einsum("fq,imfq->imf", W, d2)

    def _sheet(self, u):
        """The sheet's residual and tangent values at its facets (principal tension-field
        law of the in-plane columns of F)."""
        fs = self._fs
        comp, G, W = fs["comp"], fs["G"], fs["W"]
        F = self._Fq(G, fs["dofs"], comp, u)
        Fm = F[:, :2]                                                # (3, 2, f, q)
        C = np.einsum("iafq,ibfq->abfq", Fm, Fm)
        half = np.hypot(0.5 * (C[0, 0] - C[1, 1]), C[0, 1])
        c1, c2 = 0.5 * (C[0, 0] + C[1, 1]) + half, 0.5 * (C[0, 0] + C[1, 1]) - half
        ang = 0.5 * np.arctan2(2.0 * C[0, 1], C[0, 0] - C[1, 1])
        N1 = np.stack([np.cos(ang), np.sin(ang)])
        N2 = np.stack([-np.sin(ang), np.cos(ang)])
        lam1, lam2 = np.sqrt(c1), np.sqrt(c2)
        _, n1, k1 = _tension_field(lam1 - 1.0, self.S, self.eps_c)
        _, n2, k2 = _tension_field(lam2 - 1.0, self.S, self.eps_c)
        f1, f2 = n1 / (2 * lam1), n2 / (2 * lam2)
        g1 = k1 / (4 * lam1 ** 2) - n1 / (4 * lam1 ** 3)
        g2 = k2 / (4 * lam2 ** 2) - n2 / (4 * lam2 ** 3)
        gap = (lam1 - lam2) * (lam1 + lam2)
        D = np.where(np.abs(gap) > 1e-12, (f1 - f2) / np.where(gap == 0, 1.0, gap),
                     0.5 * (g1 + g2))
        S2 = f1 * np.einsum("afq,bfq->abfq", N1, N1) + f2 * np.einsum("afq,bfq->abfq", N2, N2)
        dF = _dF(G, comp)[:, :, :2]                                   # (81, 3, 2, f, q)
        P2 = 2.0 * np.einsum("iafq,abfq->ibfq", Fm, S2)               # (3, 2, f, q)
        r = np.einsum("fq,ibfq,jibfq->jf", W, P2, dF)
        rm = np.bincount(fs["dofs"].ravel(), r.ravel(), self.nu)
        # dC_ab of each dof in the principal frame: dC = dFm^T Fm + Fm^T dFm
        FN1 = np.einsum("iafq,afq->ifq", Fm, N1)
        FN2 = np.einsum("iafq,afq->ifq", Fm, N2)
        dN1 = np.einsum("jiafq,afq->jifq", dF, N1)
        dN2 = np.einsum("jiafq,afq->jifq", dF, N2)
        d11 = 2.0 * np.einsum("jifq,ifq->jfq", dN1, FN1)
        d22 = 2.0 * np.einsum("jifq,ifq->jfq", dN2, FN2)
        d12 = np.einsum("jifq,ifq->jfq", dN1, FN2) + np.einsum("jifq,ifq->jfq", dN2, FN1)
        geo = 2.0 * np.einsum("jiafq,abfq,kibfq->jkfq", dF, S2, dF, optimize=True)
        Kq = (geo + g1 * d11[:, None] * d11[None] + g2 * d22[:, None] * d22[None]
              + 2.0 * D * d12[:, None] * d12[None])
        return rm, np.einsum("fq,jkfq->jkf", W, Kq)

    def channel_volume(self, u):
        fw = self._fw
        F = self._Fq(fw["G"], fw["dofs"], fw["comp"], u)
        comp = fw["comp"]
        z = fw["X"][2] + np.einsum("ifq,if->fq", fw["phi"][comp == 2], u[fw["dofs"][comp == 2]])
        cz = 0.5 * np.einsum("jKfq,jKkLfq,kLfq->fq", F, self._Mz, F)
        return float(np.sum(fw["W"] * (-z * cz)))

    def amplitude(self, u):
        """The cos(2 theta) amplitude of the rim's bottom edge u_z: (u_z(0) - u_z(pi/2)) / 2."""
        nd = self.ub.nodal_dofs[2]
        return 0.5 * (u[nd[self.rim[0]]] - u[nd[self.rim[1]]])


def _dF(G, comp):
    """dF of every dof (81, 3, 3, f, q): e_c (x) grad phi."""
    out = np.zeros((G.shape[0], 3) + G.shape[1:])
    for i in range(G.shape[0]):
        out[i, comp[i]] = G[i]
    return out


def _solve(K, b):
    """K^-1 b: QDLDL (the quasi-definite u/p tangent; ~3x SuperLU here) or SuperLU."""
    from scipy.sparse import triu
    from scipy.sparse.linalg import splu

    try:
        import qdldl

        y = qdldl.Solver(triu(K, format="csc"), upper=True).solve(b)
        if np.all(np.isfinite(y)) and np.linalg.norm(K @ y - b) <= 1e-8 * np.linalg.norm(b):
            return y
    except (ImportError, ValueError, RuntimeError):
        pass
    return splu(K).solve(b)


def newton(model, x, P, tol=1e-8, max_iter=40, line_search=0, accept=None):
    """Newton at pressure P from x: converged when the residual falls by tol; with ``accept``
    also when it has fallen by ``accept`` and the rim amplitude changed by < 1e-5 of itself
    in the last iteration (the petal sheet: the stiff taut sheet next to the gore columns
    keeps Newton from its quadratic phase for many iterations at ~1e-3 of the first residual
    while the amplitude has settled)."""
    ref, a_old = None, None
    for it in range(max_iter):
        R, K = model.assemble(x, P)
        res = np.linalg.norm(R[model.free])
        if not np.isfinite(res) or (ref is not None and res > 1e6 * max(ref, 1.0)):
            break
        ref = res if ref is None else ref
        if it and res <= tol * max(ref, 1.0):
            return x, it
        a_new = model.amplitude(x[: model.nu])
        if (accept and it and res <= accept * ref
                and abs(a_new - a_old) <= 1e-5 * abs(a_new)):
            return x, it
        a_old = a_new
        dx = np.zeros_like(x)
        dx[model.free] = _solve(K, -R[model.free])
        if not line_search:
            x = x + dx
            continue
        # backtracking on the residual norm (the tension-field law's kinks: a full step from
        # the slack branch can overshoot the taut one by orders of magnitude)
        s = 1.0
        for _ in range(line_search):
            xt = x + s * dx
            rt = np.linalg.norm(model.assemble(xt, P, tangent=False)[model.free])
            if np.isfinite(rt) and rt < res:
                break
            s *= 0.5
        x = xt
    raise RuntimeError(f"no convergence at P = {P} (residual {res:.3g})")


def march(model, pmax, steps, max_iter=25, min_step=None, line_search=0, accept=None,
          grow=None, max_step=None, log=print):
    """Pressure control from 0 to pmax: ``steps`` equal steps, each cut in half (down to
    min_step) when Newton fails to converge within max_iter iterations, the next state
    predicted by linear extrapolation of the last two. Returns [(P, amplitude, iterations)]
    of every converged state and the pressure reached (pmax, or where the cutting gave up).
    With ``grow``: a step that converged within 6 iterations makes the next ``grow`` times
    longer (to max_step), a cut one shorter."""
    t0 = time.perf_counter()
    targets = list(np.linspace(0.0, pmax, steps + 1)[1:])
    min_step = min_step if min_step is not None else pmax / steps / 64
    x, _ = newton(model, np.zeros(model.nu + model.np_), 0.0)
    rows = [(0.0, model.amplitude(x[: model.nu]), 0)]
    log(f"  P = 0 kPa: a = {rows[0][1]:.5g} mm", flush=True)
    prev = None                                                 # (P, x) of the state before
    P = 0.0
    while targets:
        Pt = targets[0]
        dP = Pt - P
        guess = x if prev is None else x + (x - prev[1]) * (dP / (P - prev[0]))
        try:
            xn, it = newton(model, guess, float(Pt), max_iter=max_iter,
                            line_search=line_search, accept=accept)
        except (RuntimeError, np.linalg.LinAlgError, ValueError) as e:
            if dP <= min_step:
                log(f"  stopped at P = {P:.4g} kPa: {e}", flush=True)
                return rows, P
            targets.insert(0, P + 0.5 * dP)
            step = 0.5 * dP
            log(f"  cut the step at P = {Pt:.4g} kPa to {0.5 * dP:.3g} kPa", flush=True)
            continue
        targets.pop(0)
        prev, x, P = (P, x), xn, Pt
        if grow:
            step = min(dP * (grow if it <= 6 else 1.0), max_step or pmax)
            if P < pmax - 1e-12:
                targets = [min(P + step, pmax)]
        rows.append((float(P), model.amplitude(x[: model.nu]), it))
        log(f"  P = {P:.4g} kPa: a = {rows[-1][1]:.5g} mm ({it} Newton iterations, "
            f"{time.perf_counter() - t0:.0f} s)", flush=True)
    return rows, P


def predicted(spec, h, pmax=6.0, dp=0.5):
    """The section FE's first n = 2 critical pressure, pressure control (dp steps to pmax),
    same grid (with the axis: the hole changes the centre only); and its envelope's end (the
    limit point's pressure, None if it reached pmax)."""
    from moldgen.simulate.run import simulate

    s = simulate(spec, pressures=[float(p) for p in np.arange(dp, pmax + 1e-9, dp)], h=h)
    if s.stopped:
        print(f"section FE stopped: {s.stopped}")
    end = float(s.steps[-1].pressure_kpa) if s.stopped and s.steps else None
    return (s.stability["harmonics"]["2"] or {}).get("pressure_kpa"), end


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--template", default="swimmer")
    ap.add_argument("--h", type=float, default=4.0)
    ap.add_argument("--sectors", type=int, default=4,
                    help="equal sectors per quarter (a whole sheet)")
    ap.add_argument("--petals", type=int, default=None,
                    help="the sheet's petal count (default: the template's; 0: a whole sheet); "
                         "a petal sheet is modelled explicitly: gores without membrane")
    ap.add_argument("--petal-sectors", type=int, default=2, help="sectors across each petal")
    ap.add_argument("--gore-min-deg", type=float, default=GORE_MIN_DEG,
                    help="the gore columns' least half angle, deg")
    ap.add_argument("--tau", type=float, default=1e-5)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--max-iter", type=int, default=25,
                    help="Newton iterations before a step is cut in half")
    ap.add_argument("--line-search", type=int, default=0,
                    help="backtracking halvings a Newton step may take (0: full steps; the "
                         "petal sheet's first correction raises the residual ~500x, a line "
                         "search on its norm then crawls)")
    ap.add_argument("--accept", type=float, default=None,
                    help="also accept a Newton state whose residual fell by ACCEPT once the "
                         "rim amplitude settles (< 1e-5 relative change)")
    ap.add_argument("--grow", type=float, default=None,
                    help="lengthen a step that converged within 6 iterations by GROW")
    ap.add_argument("--max-step", type=float, default=None, help="with --grow, kPa")
    ap.add_argument("--predicted", type=float, default=None,
                    help="the section FE's n = 2 critical pressure, kPa, if known (skips "
                         "its run)")
    ap.add_argument("--fit-from", type=float, default=0.3,
                    help="Southwell fit over P >= this fraction of the predicted P_c")
    ap.add_argument("--strain-limiter", default=None)
    ap.add_argument("--pmax", type=float, default=None,
                    help="the last pressure, kPa (default 0.9 of the predicted critical one)")
    a = ap.parse_args(argv)
    from moldgen.simulate.section import section_from_spec
    from moldgen.spec.designspec import load_template

    kw = {} if a.strain_limiter is None else {"strain_limiter": a.strain_limiter}
    if a.petals is not None:
        kw["sheet_petals"] = a.petals
    spec = load_template(a.template, **kw)
    sec = section_from_spec(spec)
    petals = sec.sheet_petals if sec.sheet_z is not None else 0
    mat = load_material("marechal-ogden2")
    t0 = time.perf_counter()
    Pc, end = ((a.predicted, None) if a.predicted is not None
               else predicted(spec, a.h, *((30.0, 1.0) if petals else (6.0, 0.5))))
    print(f"section FE, first n = 2 critical pressure (h = {a.h:g} mm): "
          + ("none" if Pc is None else f"{Pc:.4g} kPa")
          + (f"; its envelope ends at {end:.4g} kPa" if end else ""))
    if Pc is None and a.pmax is None:
        raise SystemExit("no critical pressure predicted: give --pmax")
    pmax = a.pmax if a.pmax is not None else 0.9 * Pc
    m = Model3D(sec, mat, h=a.h, sectors=a.sectors, tau=a.tau, petals=petals,
                per_petal=a.petal_sectors, gore_min_deg=a.gore_min_deg)
    lay = (f"{petals} petals: gores on 0, 45, 90 deg, {a.petal_sectors} sectors a petal"
           if petals else f"{a.sectors} sectors")
    print(f"3-D: {m.mesh.t.shape[1]} Q2 hexahedra (a quarter, {lay}), "
          f"{m.nu + m.np_} dofs; channel volume x4 {4 * m.channel_volume(np.zeros(m.nu)):.1f} "
          f"mm^3 (section rings {sec.ring_volume_ml() * 1000:.1f})", flush=True)
    rows, reached = march(m, pmax, a.steps, max_iter=a.max_iter, line_search=a.line_search,
                          accept=a.accept, grow=a.grow, max_step=a.max_step)
    P = np.array([r[0] for r in rows])
    A = np.array([r[1] for r in rows])
    # Southwell: 1/a = (1 - P / P_c) / a0 -> a straight line, zero at P_c
    ref_p = Pc if Pc else pmax / 0.9
    sel = P >= a.fit_from * ref_p
    if sel.sum() < 2:
        sel = np.arange(len(P)) >= len(P) - 3
    k, b = np.polyfit(P[sel], 1.0 / A[sel], 1)
    Pc3 = -b / k if k < 0 else float("inf")
    # and the last two states' secant
    k2 = (1 / A[-1] - 1 / A[-2]) / (P[-1] - P[-2])
    Pc3_last = P[-1] - (1 / A[-1]) / k2 if k2 < 0 else float("inf")
    ref = f"the section FE's {Pc:.4g} kPa (ratio {Pc3 / Pc:.3f})" if Pc else "none predicted"
    print(f"3-D Southwell P_c = {Pc3:.4g} kPa (fit P >= {P[sel][0]:.3g}) against {ref}; "
          f"last two states' secant {Pc3_last:.4g} kPa; reached {reached:.4g} of {pmax:.4g} "
          f"kPa; a(last)/a(0) = {A[-1] / A[0]:.3g}; {time.perf_counter() - t0:.0f} s")
    return Pc, Pc3, rows


if __name__ == "__main__":
    main()
