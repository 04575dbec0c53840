"""Solving with the section FE's tangent: LDL^T by QDLDL (its symbolic analysis reused over the
fixed pattern) or SuperLU with a reused ordering, the solve's residual checked, partial
pivoting as the fallback (:class:`Factorisation`, mixed into :class:`moldgen.simulate.fe.Model`).
"""

from __future__ import annotations

import numpy as np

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


class Factorisation:
    """The tangent's factorisation for :class:`moldgen.simulate.fe.Model` (its ``_ldl``,
    ``_perm``, ``_pivoting`` and ``_pattern`` state)."""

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
