"""Inertia and the eigenvalue nearest zero of a symmetric sparse matrix (one LDL^T), for the
harmonic stability analysis (moldgen.simulate.stability)."""

from __future__ import annotations

import numpy as np

#: inverse iterations for the eigenvalue nearest zero (the critical one is well separated:
#: the next is typically >10x larger near a crossing)
SCAN_INVERSE_ITERATIONS = 8


def _pivots(K):
    """(pivots, solve) of one LDL^T of the symmetric sparse K without pivoting under a
    fill-reducing symmetric ordering: QDLDL (AMD ordering; D of its factors) or, without qdldl
    or on a zero pivot, SuperLU with diag_pivot_thresh = 0 in symmetric mode (the pivots are
    U's diagonal)."""
    from scipy.sparse import triu
    from scipy.sparse.linalg import splu

    from moldgen.simulate.linsolve import _qdldl

    qd = _qdldl()
    if qd is not None:
        try:
            f = qd.Solver(triu(K, format="csc"), upper=True)
            d = f.factors()[1]
            if np.all(np.isfinite(d)) and np.all(d != 0):
                return d, f.solve
        except (ValueError, RuntimeError):
            pass
    lu = splu(K.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options=dict(SymmetricMode=True))
    if not np.array_equal(lu.perm_r, lu.perm_c):
        raise np.linalg.LinAlgError("the factorisation pivoted: no inertia")
    return lu.U.diagonal(), lu.solve


def factor_inertia(K):
    """(negative pivots, solve) of one LDL^T of the symmetric K (see :func:`inertia`)."""
    d, solve = _pivots(K)
    return int(np.sum(d < 0)), solve


def nearest_eigenvalue(K, solve, nu_free: int, iters: int | None = None) -> float:
    """The eigenvalue nearest zero of the pencil (K, M), M = identity on the first
    ``nu_free`` dofs: inverse iteration v <- K^-1 M v and the Rayleigh quotient."""
    iters = SCAN_INVERSE_ITERATIONS if iters is None else iters
    mask = np.zeros(K.shape[0])
    mask[:nu_free] = 1.0
    v = mask * np.random.default_rng(0).standard_normal(K.shape[0])
    for _ in range(iters):
        w = solve(mask * v)
        v = w / np.linalg.norm(mask * w)
    return float(v @ (K @ v)) / float(v @ (mask * v))


def inertia(K) -> tuple[int, int]:
    """(negative, positive) pivot counts of a symmetric sparse K by one LDL^T (:func:`_pivots`);
    Sylvester's law makes the counts K's inertia."""
    d, _ = _pivots(K)
    return int(np.sum(d < 0)), int(np.sum(d > 0))


def lowest_eigenvalue(K, nu_free: int, k: int = 3, sigma: float = 0.0, solve=None) -> float:
    """The algebraically lowest of the ``k`` eigenvalues nearest ``sigma`` of the pencil
    (K, M), M = identity on the first ``nu_free`` (displacement) dofs and 0 on the pressure
    ones -- the eigenvalues of K's displacement Schur complement. ``solve``: a solve with K
    already factored (sigma = 0 only; e.g. the LDL^T of :func:`factor_inertia`), else K -
    sigma M is factored here (SuperLU)."""
    from scipy.sparse import diags
    from scipy.sparse.linalg import LinearOperator, eigsh, splu

    nf = K.shape[0]
    mdiag = np.zeros(nf)
    mdiag[:nu_free] = 1.0
    M = diags(mdiag).tocsc()
    if solve is None or sigma != 0.0:
        solve = splu((K - sigma * M).tocsc()).solve
    op = LinearOperator(K.shape, matvec=solve, dtype=float)
    # a fixed start vector (in M's range): ARPACK's default is random, and the same design
    # must give the same report twice (it differed in the 11th digit)
    v0 = mdiag * np.random.default_rng(0).standard_normal(nf)
    vals = eigsh(K, k=k, M=M, sigma=sigma, OPinv=op, which="LM", return_eigenvectors=False,
                 tol=1e-8, v0=v0)
    return float(np.min(vals))
