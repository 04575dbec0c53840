"""The 3-D constitutive kernels of the hyperelastic families (:mod:`.hyperelastic`): the
deformation gradient F -> the deviatoric first Piola stress P and its tangent A = dP/dF.

The I1 family (Yeoh, Gent) shares one code given dW/dI1bar and d2W/dI1bar2 (:func:`_i1_dev`);
Ogden uses the spectral decomposition of C = F^T F with the coincident-eigenvalue limits of the
divided differences (exact at F = I; :func:`_ogden_dev`).

Arrays: F has shape (3, 3, ...) -- the trailing axes are elements and quadrature points --
and the tangent (3, 3, 3, 3, ...). numpy only.
"""

from __future__ import annotations

import numpy as np


# --- kinematics -> stress and tangent ---------------------------------------------------------
def _inv_det(F):
    a = np.moveaxis(F, (0, 1), (-2, -1))
    J = np.linalg.det(a)
    Finv = np.moveaxis(np.linalg.inv(a), (-2, -1), (0, 1))
    return J, Finv


def _eye4(ndim):
    return np.einsum("ik,jl->ijkl", np.eye(3), np.eye(3)).reshape((3, 3, 3, 3) + (1,) * ndim)


def _i1_dev(F, dWfun):
    """Deviatoric P and A of any W(I1bar), given (dW, d2W) = dWfun(I1bar - 3)."""
    J, Finv = _inv_det(F)
    FiT = np.swapaxes(Finv, 0, 1)
    I1 = np.einsum("ij...,ij...->...", F, F)
    Jm23 = J ** (-2.0 / 3.0)
    dW, d2W = dWfun(Jm23 * I1 - 3.0)
    G = Jm23 * (2.0 * F - (2.0 / 3.0) * I1 * FiT)  # dI1bar/dF
    dG = (-(2.0 / 3.0) * np.einsum("ij...,kl...->ijkl...", G, FiT)
          + Jm23 * (2.0 * _eye4(F.ndim - 2) - (4.0 / 3.0) * np.einsum("ij...,kl...->ijkl...", FiT, F)
                    + (2.0 / 3.0) * I1 * np.einsum("il...,kj...->ijkl...", FiT, FiT)))
    P = dW * G
    A = d2W * np.einsum("ij...,kl...->ijkl...", G, G) + dW * dG
    return P, A, J, FiT


#: relative eigenvalue gap of C below which the divided difference (S_a - S_b)/(c_a - c_b) is
#: replaced by its coincident limit (second-order accurate in the gap: error ~ 1e-8 here)
_OGDEN_COINCIDENT = 1e-4


def _ogden_dev(F, mus, alphas):
    """Deviatoric P and A of the Ogden energy by the spectral decomposition of C.

    w(c1, c2, c3) = sum (mu/alpha) (g s - 3), g = (c1 c2 c3)^(-alpha/6), s = sum c_a^(alpha/2);
    S = sum_a 2 w_a N_a N_a; dS/dC = sum_ab 2 w_ab M_a M_b + sum_{a<b} (S_a - S_b)/(c_a - c_b)
    G_ab G_ab / 2 (M_a = N_a N_a, G_ab = N_a N_b + N_b N_a); pushed forward with f_a = F N_a:
    P = sum_a S_a f_a N_a, A_iJkL = d_ik S_JL + sum_ab 4 w_ab T_a T_b + sum_{a<b} dd_ab U_ab U_ab
    with T_a = f_a N_a, U_ab = f_a N_b + f_b N_a, dd_ab = (S_a - S_b)/(c_a - c_b) (its
    coincident limit 2 (w_aa - w_ab), symmetrised, when the gap is below _OGDEN_COINCIDENT).
    Computed with the points axis first (matmul) and returned in the (3, 3, ...) layout.
    """
    J, Finv = _inv_det(F)
    FiT = np.swapaxes(Finv, 0, 1)
    Fp = np.moveaxis(F, (0, 1), (-2, -1))                   # (..., 3, 3)
    cval, N = np.linalg.eigh(np.swapaxes(Fp, -1, -2) @ Fp)  # C = F^T F; N[..., :, a]
    # C cannot see an inverted element (J < 0): make it non-finite, as J^(-2/3) does in the
    # I1 family, so Newton rejects the state at once
    cval = np.where((J > 0)[..., None], cval, np.nan)
    ca = cval[..., :, None]                                 # (..., 3, 1): c_a
    cb = cval[..., None, :]                                 # (..., 1, 3): c_b
    eye3 = np.eye(3)
    wa = np.zeros(cval.shape)
    wab = np.zeros(cval.shape + (3,))
    for mu, al in zip(mus, alphas):
        mu = np.asarray(mu, float)[..., None] if np.ndim(mu) else mu
        g = np.prod(cval, axis=-1, keepdims=True) ** (-al / 6.0)
        ca1 = cval ** (al / 2.0 - 1.0)                      # c_a^(al/2 - 1)
        s = np.sum(ca1 * cval, axis=-1, keepdims=True)
        k = 0.5 * mu * g
        wa = wa + k * (ca1 - s / (3.0 * cval))
        q = (-(al / (6.0 * cb)) * (ca1[..., :, None] - s[..., None] / (3.0 * ca))
             - al * ca1[..., None, :] / (6.0 * ca)
             + eye3 * ((al / 2.0 - 1.0) * ca1[..., :, None] / ca + s[..., None] / (3.0 * ca * ca)))
        wab = wab + k[..., None] * q
    Sa = 2.0 * wa
    f = Fp @ N                                              # f[..., :, a] = F N_a
    T = (np.swapaxes(f, -1, -2)[..., :, :, None] * np.swapaxes(N, -1, -2)[..., :, None, :])
    T9 = T.reshape(T.shape[:-2] + (9,))                     # (..., 3, 9): T_a = f_a N_a
    Am = np.swapaxes(T9, -1, -2) @ ((4.0 * wab) @ T9)
    pairs = ((0, 1), (0, 2), (1, 2))
    U = []
    dd = []
    for a, b in pairs:
        fa, fb = f[..., :, a], f[..., :, b]
        Na, Nb = N[..., :, a], N[..., :, b]
        U.append((fa[..., :, None] * Nb[..., None, :] + fb[..., :, None] * Na[..., None, :])
                 .reshape(fa.shape[:-1] + (9,)))
        gap = cval[..., a] - cval[..., b]
        near = np.abs(gap) <= _OGDEN_COINCIDENT * (cval[..., a] + cval[..., b])
        lim = wab[..., a, a] + wab[..., b, b] - 2.0 * wab[..., a, b]
        dd.append(np.where(near, lim, (Sa[..., a] - Sa[..., b]) / np.where(near, 1.0, gap)))
    U = np.stack(U, axis=-2)                                # (..., 3, 9)
    dd = np.stack(dd, axis=-1)                              # (..., 3)
    Am = Am + np.swapaxes(U * dd[..., None], -1, -2) @ U
    S = np.einsum("...a,...ia,...ja->...ij", Sa, N, N)
    Am = Am.reshape(Am.shape[:-2] + (3, 3, 3, 3))
    Am = Am + eye3[:, None, :, None] * S[..., None, :, None, :]
    P = np.einsum("...a,...ai->...i", Sa, T9).reshape(Sa.shape[:-1] + (3, 3))
    P = np.moveaxis(P, (-2, -1), (0, 1))
    A = np.moveaxis(Am, (-4, -3, -2, -1), (0, 1, 2, 3))
    return P, A, J, FiT
