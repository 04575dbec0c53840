"""The follower pressure on the channel walls, for :class:`moldgen.simulate.fe.Model`
(:class:`PressureLoad`): the walls' facets, their quadrature (taken once from skfem's FacetBasis),
the channel volume and its first and second variations; and the pressure dofs split across the
sheet (the hydrostatic pressure jumps across a stiff membrane).
"""

from __future__ import annotations

import numpy as np

from moldgen.simulate.forms import TWO_PI, _arr


class PressureLoad:
    """The channel pressure's terms (mixed into :class:`moldgen.simulate.fe.Model`)."""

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

    def channel_volume(self, u) -> float:
        if self._fac is None:
            return 0.0
        r, z, c = self._facet_fields(u)
        return float(np.sum(self._fac["W"] * (-r * z * c[1])))
