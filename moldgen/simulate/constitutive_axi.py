"""The axisymmetric specialisation of the constitutive kernels (:mod:`.constitutive`): an
axisymmetric F = [[F_rr, F_rz, 0], [F_zr, F_zz, 0], [0, 0, F_tt]] given as its five components
F5 = (F_rr, F_rz, F_zr, F_zz, F_tt) -> P5, the tangent A5 between those five, and the tangent of
the sin group (r-Theta, z-Theta, Theta-r, Theta-z) a non-axisymmetric perturbation adds. Closed
forms, no 3x3 linear algebra; equal to the general path's components. numpy only.
"""

from __future__ import annotations

import numpy as np

from moldgen.simulate.constitutive import _OGDEN_COINCIDENT

# --- the axisymmetric specialisation: F5 = (F_rr, F_rz, F_zr, F_zz, F_tt) ----------------------
#: the (i, J) index pairs of the five components of an axisymmetric F (r = 0, z = 1, t = 2)
AXI_COMP = ((0, 0), (0, 1), (1, 0), (1, 1), (2, 2))


def _cof_axi(F5):
    """cof(F) = J F^-T in the five components and its derivative (5, 5, ...): with F_in the
    in-plane block [[a, b], [c, d]] and t = F_tt, cof = (t d, -t c, -t b, t a, a d - b c)."""
    a, b, c, d, t = F5
    cof = np.stack([t * d, -t * c, -t * b, t * a, a * d - b * c])
    dcof = np.zeros((5, 5) + a.shape)
    dcof[0, 3] = dcof[3, 0] = t
    dcof[1, 2] = dcof[2, 1] = -t
    dcof[0, 4] = dcof[4, 0] = d
    dcof[1, 4] = dcof[4, 1] = -c
    dcof[2, 4] = dcof[4, 2] = -b
    dcof[3, 4] = dcof[4, 3] = a
    return cof, dcof


def _i1_axi(F5, dWfun):
    """:func:`.constitutive._i1_dev` in the five axisymmetric components: (P5, A5, J)."""
    a, b, c, d, t = F5
    det2 = a * d - b * c
    J = t * det2
    FiT = np.stack([d / det2, -c / det2, -b / det2, a / det2, 1.0 / t])
    I1 = a * a + b * b + c * c + d * d + t * t
    Jm23 = J ** (-2.0 / 3.0)
    dW, d2W = dWfun(Jm23 * I1 - 3.0)
    G = Jm23 * (2.0 * F5 - (2.0 / 3.0) * I1 * FiT)
    # FiT_iL FiT_kJ for (iJ, kL) among the five: nonzero only within the in-plane block
    # (rr-rr: FiT_rr^2, rr-zz: FiT_rz FiT_zr, ...) and tt-tt
    X = np.zeros((5, 5) + a.shape)
    ip = ((0, 0), (0, 1), (1, 0), (1, 1))
    F2 = {(0, 0): FiT[0], (0, 1): FiT[1], (1, 0): FiT[2], (1, 1): FiT[3]}
    for m, (i, j) in enumerate(ip):
        for n, (k, l) in enumerate(ip):
            X[m, n] = F2[(i, l)] * F2[(k, j)]
    X[4, 4] = FiT[4] * FiT[4]
    eye = np.eye(5).reshape((5, 5) + (1,) * a.ndim)
    dG = (-(2.0 / 3.0) * G[:, None] * FiT[None, :]
          + Jm23 * (2.0 * eye - (4.0 / 3.0) * FiT[:, None] * F5[None, :]
                    + (2.0 / 3.0) * I1 * X))
    return dW * G, d2W * G[:, None] * G[None, :] + dW * dG, J


def _i1_sin(F5, dWfun):
    """The deviatoric tangent of the I1 family between the four components r-Theta, z-Theta,
    Theta-r, Theta-z at an axisymmetric F (4, 4, ...): G and FiT have none of them, so only
    dW Jm23 (2 I + (2/3) I1 X) remains, X_iJkL = FiT_iL FiT_kJ."""
    a, b, c, d, t = F5
    det2 = a * d - b * c
    J = t * det2
    I1 = a * a + b * b + c * c + d * d + t * t
    Jm23 = J ** (-2.0 / 3.0)
    dW, _ = dWfun(Jm23 * I1 - 3.0)
    k = dW * Jm23
    A = np.zeros((4, 4) + a.shape)
    for m in range(4):
        A[m, m] = 2.0 * k
    X = _sin_coupling(F5) / -det2 / t        # FiT_tt [[0, B], [B^T, 0]], B = FiT_in
    return A + (2.0 / 3.0) * k * I1 * X


def _sin_coupling(F5):
    """-J FiT_tt [[0, B], [B^T, 0]] with B = FiT_in (rows r-Theta, z-Theta; columns Theta-r,
    Theta-z): the sin-group block of d cof / dF, = [[0, C], [C^T, 0]], C = [[-d, c], [b, -a]]."""
    a, b, c, d, _ = F5
    X = np.zeros((4, 4) + a.shape)
    C = ((-d, c), (b, -a))
    for i in range(2):
        for j in range(2):
            X[i, 2 + j] = X[2 + j, i] = C[i][j]
    return X


def _ogden_axi(F5, mus, alphas, sin: bool = False):
    """:func:`.constitutive._ogden_dev` in the five axisymmetric components: (P5, A5, J).

    C = F^T F is block diagonal: the in-plane 2x2 block C_in (eigenvalues c1 >= c2 in closed
    form, c2 = det(F_in)^2 / c1 without cancellation; eigenvectors N1 = (cos th, sin th), N2 =
    (-sin th, cos th), th = atan2(2 C_rz, C_rr - C_zz) / 2) and the hoop c3 = F_tt^2, N3 =
    e_theta. Of the terms of the general tangent, the pairs (1, 3), (2, 3) (U_a3 = f_a e_t +
    t e_t N_a) have no component among the five, so A5 = the in-plane block of d_ik S_JL +
    sum_ab 4 w_ab T_a T_b + dd_12 U_12 U_12, its coupling 4 w_a3 T_a t to tt, and S_3 + 4 w_33
    t^2 at tt-tt; dd_12 takes the coincident limit below _OGDEN_COINCIDENT as in the general
    path."""
    a, b, c, d, t = F5
    det2 = a * d - b * c
    J = t * det2
    Crr, Crz, Czz = a * a + c * c, a * b + c * d, b * b + d * d
    half = np.hypot(0.5 * (Crr - Czz), Crz)
    c1 = 0.5 * (Crr + Czz) + half
    c2 = det2 * det2 / c1
    c3 = t * t
    bad = ~(J > 0)      # an inverted element: non-finite, as in the general path
    if bad.any():
        c1, c2, c3 = (np.where(bad, np.nan, x) for x in (c1, c2, c3))
    th = 0.5 * np.arctan2(2.0 * Crz, Crr - Czz)
    cs, sn = np.cos(th), np.sin(th)
    N = ((cs, sn), (-sn, cs))                     # N1, N2 in (R, Z)
    cv = (c1, c2, c3)
    lc = tuple(np.log(x) for x in cv)
    lJ2 = lc[0] + lc[1] + lc[2]                   # log(c1 c2 c3) = log J^2
    w = [0.0, 0.0, 0.0]
    ww = {}
    for mu, al in zip(mus, alphas):
        k = 0.5 * mu * np.exp((-al / 6.0) * lJ2)
        ca1 = tuple(np.exp((al / 2.0 - 1.0) * x) for x in lc)    # c_a^(al/2 - 1)
        s = ca1[0] * c1 + ca1[1] * c2 + ca1[2] * c3
        X = tuple(ca1[i] - s / (3.0 * cv[i]) for i in range(3))
        for i in range(3):
            w[i] = w[i] + k * X[i]
        for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)):
            q = -(al / 6.0) * (X[i] / cv[j] + ca1[j] / cv[i])
            if i == j:
                q = q + (al / 2.0 - 1.0) * ca1[i] / cv[i] + s / (3.0 * cv[i] * cv[i])
            ww[i, j] = ww.get((i, j), 0.0) + k * q
    S1, S2, S3 = 2.0 * w[0], 2.0 * w[1], 2.0 * w[2]
    # f_a = F_in N_a; T_a = f_a N_a (rr, rz, zr, zz); U12 = f1 N2 + f2 N1
    f = [(a * n[0] + b * n[1], c * n[0] + d * n[1]) for n in N]
    T = [(fa[0] * n[0], fa[0] * n[1], fa[1] * n[0], fa[1] * n[1]) for fa, n in zip(f, N)]
    U = (f[0][0] * N[1][0] + f[1][0] * N[0][0], f[0][0] * N[1][1] + f[1][0] * N[0][1],
         f[0][1] * N[1][0] + f[1][1] * N[0][0], f[0][1] * N[1][1] + f[1][1] * N[0][1])
    gap = c1 - c2
    near = np.abs(gap) <= _OGDEN_COINCIDENT * (c1 + c2)
    dd = np.where(near, ww[0, 0] + ww[1, 1] - 2.0 * ww[0, 1],
                  (S1 - S2) / np.where(near, 1.0, gap))
    # S_in = S1 N1 N1 + S2 N2 N2 (in R, Z)
    SRR = S1 * N[0][0] * N[0][0] + S2 * N[1][0] * N[1][0]
    SRZ = S1 * N[0][0] * N[0][1] + S2 * N[1][0] * N[1][1]
    SZZ = S1 * N[0][1] * N[0][1] + S2 * N[1][1] * N[1][1]
    P = np.stack([S1 * T[0][m] + S2 * T[1][m] for m in range(4)] + [S3 * t])
    A = np.empty((5, 5) + a.shape)
    w11, w12, w22 = 4.0 * ww[0, 0], 4.0 * ww[0, 1], 4.0 * ww[1, 1]
    for m in range(4):
        for n in range(m, 4):
            A[m, n] = (w11 * T[0][m] * T[0][n] + w22 * T[1][m] * T[1][n]
                       + w12 * (T[0][m] * T[1][n] + T[1][m] * T[0][n]) + dd * U[m] * U[n])
        A[m, 4] = 4.0 * t * (ww[0, 2] * T[0][m] + ww[1, 2] * T[1][m])
    A[4, 4] = S3 + 4.0 * ww[2, 2] * t * t
    # d_ik S_JL: rr-rr S_RR, rr-rz S_RZ, rz-rz S_ZZ, zr-zr S_RR, zr-zz S_RZ, zz-zz S_ZZ
    A[0, 0] += SRR
    A[0, 1] += SRZ
    A[1, 1] += SZZ
    A[2, 2] += SRR
    A[2, 3] += SRZ
    A[3, 3] += SZZ
    for m in range(5):
        for n in range(m):
            A[m, n] = A[n, m]
    if not sin:
        return P, A, J
    # the sin group (r-Theta, z-Theta, Theta-r, Theta-z): d_ik S_JL (S3 on the first two, the
    # in-plane S on the last two) + sum_{a = 1, 2} dd_a3 U_a3 U_a3, U_a3 = f_a e_t + t e_t N_a
    As = np.zeros((4, 4) + a.shape)
    As[0, 0] += S3
    As[1, 1] += S3
    As[2, 2] += SRR
    As[2, 3] += SRZ
    As[3, 2] += SRZ
    As[3, 3] += SZZ
    for i, Sa in ((0, S1), (1, S2)):
        gap = cv[i] - c3
        near = np.abs(gap) <= _OGDEN_COINCIDENT * (cv[i] + c3)
        dd3 = np.where(near, ww[i, i] + ww[2, 2] - 2.0 * ww[i, 2],
                       (Sa - S3) / np.where(near, 1.0, gap))
        u = (f[i][0], f[i][1], t * N[i][0], t * N[i][1])
        for m in range(4):
            for n in range(4):
                As[m, n] = As[m, n] + dd3 * u[m] * u[n]
    return P, A, J, As
