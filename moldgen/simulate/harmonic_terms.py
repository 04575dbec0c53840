"""The wall and sheet terms of the harmonic tangent K_n (moldgen.simulate.stability): the
follower pressure's load stiffness -P d2V and the sheet's second variation in harmonic form
(see that module's docstring for the formulation). A mixin of :class:`Harmonic`."""

from __future__ import annotations

import numpy as np

from moldgen.simulate.stability_const import COS_COMP, SIN_COMP


class WallAndSheet:
    """K_n's terms on the channel walls and the sheet (needs Harmonic's ``model``,
    ``theta_of``)."""

    # --- the channel walls ----------------------------------------------------------------
    def _facets(self):
        m = self.model
        fc = m._fac
        if fc is None:
            self._fac = None
            return
        comp = np.array([0 if np.abs(fc["phi"][j, 0]).max() > 0 else 1 for j in range(12)])
        rl = np.flatnonzero(comp == 0)
        phi = fc["phi"][rl, 0]                       # (6, f, q)
        dphi = fc["grad"][rl, 0]                     # (6, 2, f, q)
        sc = np.array([list(rl).index(j) if comp[j] == 0 else list(rl).index(j - 1)
                       for j in range(12)])
        dofs = np.vstack([fc["dofs"], self.theta_of[fc["dofs"][rl]]])   # (18, f)
        n = fc["n"]
        # M (9, 9): (cof-bilinear X(A, B) N)_z = A_flat . M . B_flat, X_iJ = e_ijk e_JKL A_jK B_kL
        eps = np.zeros((3, 3, 3))
        for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
            eps[i, j, k], eps[i, k, j] = 1.0, -1.0
        # in the (r, z, theta) order the orientation is that of (e_r, e_z, e_theta): it
        # enters the cofactor squared, so either sign gives the same X
        Nv = np.stack([n[0], n[1], np.zeros_like(n[0])])            # (3, f, q)
        Mz = np.einsum("jk,JKL,Jfq->jKkLfq", eps[1], eps, Nv)       # i = z (index 1)
        k = dofs.shape[0]
        ci = [3 * i + J for i, J in COS_COMP]
        si = [3 * i + J for i, J in SIN_COMP]
        M9 = Mz.reshape((9, 9) + Mz.shape[4:])
        self._fac = dict(phi=phi, dphi=dphi, sc=sc, comp=comp, dofs=dofs, M=Mz,
                         Mcc=M9[ci][:, ci], Mss=M9[si][:, si], ci=ci, si=si, dF={},
                         X=fc["X"], W=fc["W"] * fc["X"][0],
                         rows=np.repeat(dofs, k, axis=0).ravel(),
                         cols=np.tile(dofs, (k, 1)).ravel())

    def _facet_dF(self, n: int):
        """dx (18, 3, f, q) and dF (18, 3, 3, f, q) of the local dofs at the wall points, the
        cos parts (index 0) and sin parts (index 1) stacked first: (2, 18, ...)."""
        fa = self._fac
        phi, dphi, R = fa["phi"], fa["dphi"], fa["X"][0]
        shp = phi.shape[1:]
        dx = np.zeros((2, 18, 3) + shp)
        dF = np.zeros((2, 18, 3, 3) + shp)
        for j in range(12):
            s = fa["sc"][j]
            c = fa["comp"][j]             # 0: u_r, 1: u_z
            dx[0, j, c] = phi[s]
            dF[0, j, c, 0], dF[0, j, c, 1] = dphi[s, 0], dphi[s, 1]
            if c == 0:
                dF[0, j, 2, 2] = phi[s] / R
            dF[1, j, c, 2] = -n * phi[s] / R
        for s in range(6):
            j = 12 + s
            dx[1, j, 2] = phi[s]
            dF[0, j, 2, 2] = n * phi[s] / R
            dF[1, j, 0, 2] = -phi[s] / R
            dF[1, j, 2, 0], dF[1, j, 2, 1] = dphi[s, 0], dphi[s, 1]
        return dx, dF

    def _facet_terms(self, u, pressure: float, n: int):
        """-P d2V of harmonic n at the local dofs (18, 18, f)."""
        m, fa = self.model, self._fac
        fc = m._fac
        ul = u[fc["dofs"]]
        uq = np.einsum("icfq,if->cfq", fc["phi"], ul)
        gq = np.einsum("icdfq,if->cdfq", fc["grad"], ul)
        R = fa["X"][0]
        F0 = np.zeros((3, 3) + R.shape)
        F0[0, 0], F0[0, 1] = 1.0 + gq[0, 0], gq[0, 1]
        F0[1, 0], F0[1, 1] = gq[1, 0], 1.0 + gq[1, 1]
        F0[2, 2] = 1.0 + uq[0] / R
        z = fa["X"][1] + uq[1]
        if n not in fa["dF"]:
            dx, dF = self._facet_dF(n)
            d9 = dF.reshape((2, 18, 9) + dF.shape[4:])
            fa["dF"][n] = (dx, d9[0][:, fa["ci"]], d9[1][:, fa["si"]])
        dx, dFc, dFs = fa["dF"][n]
        # dc_z[G] = X(F0, G)_z . N = F0 . M . G (cos part only: F0 has no theta-odd entries);
        # the bilinear part pairs cos with cos and sin with sin components
        F9 = F0.reshape((9,) + F0.shape[2:])[fa["ci"]]
        dcz = np.einsum("afq,abfq,ibfq->ifq", F9, fa["Mcc"], dFc)
        q = (np.einsum("iafq,abfq,mbfq->imfq", dFc, fa["Mcc"], dFc, optimize=True)
             + np.einsum("iafq,abfq,mbfq->imfq", dFs, fa["Mss"], dFs, optimize=True))
        d2v = -(dx[0, :, 1][:, None] * dcz[None, :] + dcz[:, None] * dx[0, :, 1][None, :]
                + z * q)
        return -pressure * np.einsum("fq,imfq->imf", fa["W"], d2v)

    # --- the sheet ---------------------------------------------------------------------------
    def _membrane_terms(self, u, n: int):
        """The sheet's second variation at its local dofs (9, 9, e): (r, z) x 3 nodes then the
        3 theta dofs."""
        mb = self.model.membrane
        g, _, es, et = mb._strains(u)
        lam_s, lam_t = 1.0 + es, 1.0 + et
        _, ns, ks = mb.law_s(es)
        _, nt, kt = mb.law_t(et, n)
        a0 = g / mb.G                                                   # dx/dS (2, e, q)
        R = mb.Rq
        fs1 = ns / (2.0 * lam_s)
        ft1 = nt / (2.0 * lam_t)
        fs2 = ks / (4.0 * lam_s ** 2) - ns / (4.0 * lam_s ** 3)
        ft2 = kt / (4.0 * lam_t ** 2) - nt / (4.0 * lam_t ** 3)
        dc = (es - et) * (lam_s + lam_t)
        with np.errstate(divide="ignore", invalid="ignore"):
            dd = np.where(np.abs(dc) > 1e-13, 2.0 * (fs1 - ft1) / np.where(dc == 0, 1, dc),
                          fs2 + ft2)
        if getattr(mb, "petal_radius", None) is not None:
            dd = np.where(R > mb.petal_radius, 0.5 * mb.S, dd)
        N, dN = mb.N, mb.dN                                              # (3, q)
        ne, nq = R.shape
        # local perturbations: 9 dofs (r0, z0, r1, z1, r2, z2, t0, t1, t2)
        da = np.zeros((2, 9, 3, ne, nq))      # [cos/sin, dof, comp (r, z, theta)]
        db = np.zeros((2, 9, 3, ne, nq))
        for k in range(3):
            d = dN[k][None, :] / mb.G
            Nk = N[k][None, :] / R
            da[0, 2 * k, 0] = d
            da[0, 2 * k + 1, 1] = d
            da[1, 6 + k, 2] = d
            db[0, 2 * k, 2] = Nk
            db[0, 6 + k, 2] = n * Nk
            db[1, 2 * k, 0] = -n * Nk
            db[1, 6 + k, 0] = -Nk
            db[1, 2 * k + 1, 1] = -n * Nk
        dCss = 2.0 * (a0[0] * da[0, :, 0] + a0[1] * da[0, :, 1])       # cos (9, e, q)
        dCtt = 2.0 * lam_t * db[0, :, 2]                                 # cos
        dCst = a0[0] * db[1, :, 0] + a0[1] * db[1, :, 1] + lam_t * da[1, :, 2]   # sin
        d2ss = 2.0 * (np.einsum("icek,jcek->ijek", da[0], da[0])
                      + np.einsum("icek,jcek->ijek", da[1], da[1]))
        d2tt = 2.0 * (np.einsum("icek,jcek->ijek", db[0], db[0])
                      + np.einsum("icek,jcek->ijek", db[1], db[1]))
        W = mb.W
        K = (np.einsum("ek,ijek->ije", W * fs1, d2ss) + np.einsum("ek,ijek->ije", W * ft1, d2tt)
             + np.einsum("ek,iek,jek->ije", W * fs2, dCss, dCss)
             + np.einsum("ek,iek,jek->ije", W * ft2, dCtt, dCtt)
             + np.einsum("ek,iek,jek->ije", W * dd, dCst, dCst))
        dofs = np.concatenate([mb.dofs.T, self.theta_of[mb.dofs[:, [0, 2, 4]]].T])  # (9, e)
        return K, dofs
