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


# --- the revolved mesh -------------------------------------------------------------------------
def revolved(sec, h, sectors):
    """(MeshHex, modulus per element, sheet facets, channel-wall facets, rim bottom nodes at
    theta = 0 and pi/2) of a quarter of the section's structured grid revolved."""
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
    th = np.linspace(0.0, 0.5 * math.pi, sectors + 1)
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
    tt = b * (th[1] - th[0])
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
    return mesh, modulus, sheet, walls, (rim0, rim1)


# --- the 3-D model ---------------------------------------------------------------------------------
def _eps_M(n):
    """M[jKkL] = sum_J N_J e_zjk e_JKL (the z row of the cofactor's bilinear form, with N)."""
    eps = np.zeros((3, 3, 3))
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        eps[a, b, c], eps[a, c, b] = 1.0, -1.0
    return np.einsum("jk,JKL,Jfq->jKkLfq", eps[2], eps, n)


class Model3D:
    def __init__(self, sec, mat, h=4.0, sectors=4, tau=0.0):
        from skfem import Basis, ElementHex1, ElementHex2, ElementVector, FacetBasis

        mesh, modulus, sheet, walls, self.rim = revolved(sec, h, sectors)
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

    def assemble(self, x, P):
        """Residual (all dofs) and the tangent (free dofs, CSC)."""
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


def newton(model, x, P, tol=1e-8, max_iter=40):
    ref = None
    for it in range(max_iter):
        R, K = model.assemble(x, P)
        res = np.linalg.norm(R[model.free])
        ref = res if ref is None else ref
        if it and res <= tol * max(ref, 1.0):
            return x, it
        dx = np.zeros_like(x)
        dx[model.free] = _solve(K, -R[model.free])
        x = x + dx
    raise RuntimeError(f"no convergence at P = {P} (residual {res:.3g})")


def predicted(spec, h):
    """The section FE's first n = 2 critical pressure, pressure control, same grid (with the
    axis: the hole changes the centre only)."""
    from moldgen.simulate.run import simulate

    s = simulate(spec, pressures=[float(p) for p in np.arange(0.5, 6.01, 0.5)], h=h)
    if s.stopped:
        print(f"section FE stopped: {s.stopped}")
    return (s.stability["harmonics"]["2"] or {}).get("pressure_kpa")


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--template", default="swimmer")
    ap.add_argument("--h", type=float, default=4.0)
    ap.add_argument("--sectors", type=int, default=4)
    ap.add_argument("--tau", type=float, default=1e-5)
    ap.add_argument("--steps", type=int, default=8)
    ap.add_argument("--strain-limiter", default=None)
    ap.add_argument("--pmax", type=float, default=None,
                    help="the last pressure, kPa (default 0.9 of the predicted critical one)")
    a = ap.parse_args(argv)
    from moldgen.simulate.section import section_from_spec
    from moldgen.spec.designspec import load_template

    kw = {} if a.strain_limiter is None else {"strain_limiter": a.strain_limiter}
    spec = load_template(a.template, **kw)
    sec = section_from_spec(spec)
    mat = load_material("marechal-ogden2")
    t0 = time.perf_counter()
    Pc = predicted(spec, a.h)
    print(f"section FE, first n = 2 critical pressure (h = {a.h:g} mm): "
          + ("none within 6 kPa" if Pc is None else f"{Pc:.4g} kPa"))
    if Pc is None and a.pmax is None:
        raise SystemExit("no critical pressure predicted: give --pmax")
    pmax = a.pmax if a.pmax is not None else 0.9 * Pc
    m = Model3D(sec, mat, h=a.h, sectors=a.sectors, tau=a.tau)
    print(f"3-D: {m.mesh.t.shape[1]} Q2 hexahedra (a quarter, {a.sectors} sectors), "
          f"{m.nu + m.np_} dofs; channel volume x4 {4 * m.channel_volume(np.zeros(m.nu)):.1f} "
          f"mm^3 (section rings {sec.ring_volume_ml() * 1000:.1f})")
    x = np.zeros(m.nu + m.np_)
    rows = []
    for P in np.linspace(0.0, pmax, a.steps + 1):
        x, it = newton(m, x, float(P))
        amp = m.amplitude(x[: m.nu])
        rows.append((float(P), amp, it))
        print(f"  P = {P:.4g} kPa: a = {amp:.5g} mm ({it} Newton iterations)", flush=True)
    P = np.array([r[0] for r in rows])
    A = np.array([r[1] for r in rows])
    # Southwell: 1/a = (1 - P / P_c) / a0 -> a straight line, zero at P_c
    sel = P >= 0.3 * pmax / 0.9
    k, b = np.polyfit(P[sel], 1.0 / A[sel], 1)
    Pc3 = -b / k if k < 0 else float("inf")
    ref = f"the section FE's {Pc:.4g} kPa (ratio {Pc3 / Pc:.3f})" if Pc else "none predicted"
    print(f"3-D Southwell P_c = {Pc3:.4g} kPa against {ref}; a(last)/a(0) = "
          f"{A[-1] / A[0]:.3g}; {time.perf_counter() - t0:.0f} s")
    return Pc, Pc3, rows


if __name__ == "__main__":
    main()
