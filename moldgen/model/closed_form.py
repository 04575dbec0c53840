r"""Exact solution of the axisymmetric bilayer plate for piecewise-linear misfit strain.

Model (derivation also in docs/paper-reproduction.md)
----------------------------------------------------
Kirchhoff plate, slope psi(r) = du/dr, eigen-moment M*(r) = D m(r) from the misfit, free edges.
Equilibrium  psi'' + psi'/r - psi/r^2 = m'  gives  psi = P(r) + A r + B/r  with
P(r) = (1/r) int_{R_in}^r eta m(eta) d eta, and M_r = D[psi' + nu psi/r - m] = 0 at r = R_in, R
gives, with J = int_{R_in}^R eta m d eta,
    A = (1-nu)/(1+nu) J/(R^2 - R_in^2),   B = J R_in^2/(R^2 - R_in^2),
    phi = psi(R) = 2 J R / ((1+nu)(R^2 - R_in^2)).
The two models differ only by the constant in m(r) = c eps(r/R) (:func:`curvature_factor`).

Dimensionless form
------------------
With x = r/R, x0 = R_in/R and m = c eps(x): psi = c R psi_hat(x), u_z = c R^2 u_hat(x),
V = c R^4 V_hat, where (y = x0^2, d = 1 - y, c_nu = (1-nu)/(2(1+nu)), J_hat = int s eps ds)
    psi_hat(x) = I1(x)/x + (1-nu)/(1+nu) J_hat x/d + J_hat y/(d x),   I1(x) = int_{x0}^x s eps ds
    phi_hat    = 2 J_hat / ((1+nu) d)
    u_hat(x)   = int_x^1 psi_hat
               = I1(x) ln(1/x) + int_x^1 s eps ln(1/s) ds + J_hat [c_nu (1-x^2) + y ln(1/x)]/d
    V_hat/2pi  = int_{x0}^1 x u_hat dx = 1/2 int_{x0}^1 s eps k(s) ds + J_hat [c_nu d/4 + y k0/(2d)]
with k(s) = int_s^1 (xi^2 - y)/xi dxi >= 0 and k0 = k(x0). Every term is non-negative for
eps >= 0, so nothing cancels between terms.

Each segment [a, b] (eps linear from e0 to e1) is integrated in the local variable v = 1 - s/b,
v in [0, tau], tau = (b - a)/b:
    int_a^b s eps ln(b/s) ds            = b^2 int_0^tau (1-v) eps B(v) dv,       B = -ln(1-v)
    int_a^b s eps [k(s) - k(b)] ds      = b^4 int_0^tau (1-v) eps [A(v) + eta B(v)] dv,
    A(v) = v - v^2/2 + ln(1-v),  eta = (b^2 - y)/b^2.
These moments have closed forms (polynomials and logs); for tau < MODEL_SERIES_TAU, where the
closed forms cancel, their Taylor series (exact to < 1e-19 relative) are used instead. So the
result carries no quadrature error and stays accurate for R_in/R -> 1 (segments much shorter
than their radius) as well as R_in/R -> 0 (tau -> 1, logs of tiny ratios).

Everything here is numpy-vectorised over leading axes (many designs at once).
"""

from __future__ import annotations

import math

import numpy as np


#: Local segment integrals switch from their closed form to a Taylor series below this
#: tau = (segment length)/(segment end radius): the closed form loses ~1/tau^2 digits to
#: cancellation (< 1e-13 relative at tau = 0.125) and the series (24 terms) is below 1e-19
#: relative for tau <= 0.125.
MODEL_SERIES_TAU = 0.125

#: Number of Taylor terms of the local moments (see MODEL_SERIES_TAU).
_N_TERMS = 24
_KMAX = _N_TERMS + 4


def _coeffs() -> dict[str, np.ndarray]:
    """Taylor coefficients c[k] (power tau^k) of the local moment weights."""
    def mb(j: int) -> np.ndarray:  # M_Bj(tau) = int_0^tau (1-v) v^j B(v) dv
        c = np.zeros(_KMAX + 2)
        c[j + 2] += 1.0 / (j + 2)
        for n in range(2, _N_TERMS + 2):
            if n + j + 1 <= _KMAX + 1:
                c[n + j + 1] -= 1.0 / (n * (n - 1) * (n + j + 1))
        return c

    def ma(j: int) -> np.ndarray:  # M_Aj(tau) = int_0^tau (1-v) v^j A(v) dv
        c = np.zeros(_KMAX + 2)
        c[j + 3] -= 1.0 / (j + 3)
        c[j + 4] += (2.0 / 3.0) / (j + 4)
        for n in range(4, _N_TERMS + 4):
            if n + j + 1 <= _KMAX + 1:
                c[n + j + 1] += 1.0 / (n * (n - 1) * (n + j + 1))
        return c

    def shift(c: np.ndarray) -> np.ndarray:  # c(tau)/tau
        assert c[0] == 0.0
        return np.append(c[1:], 0.0)

    out = {}
    for name, f in (("B", mb), ("A", ma)):
        m0, m1 = f(0), f(1)
        out[name + "1"] = shift(m1)          # weight of e0 (value at s = a, v = tau)
        out[name + "0"] = m0 - shift(m1)     # weight of e1 (value at s = b, v = 0)
    a_pt = np.zeros(_KMAX + 2)               # A(tau) = -tau^2 - sum_{n>=3} tau^n / n
    a_pt[2] = -1.0
    for n in range(3, _KMAX + 2):
        a_pt[n] = -1.0 / n
    out["Apt"] = a_pt
    # np.polyval wants the highest power first
    return {k: v[::-1].copy() for k, v in out.items()}


_C = _coeffs()


def _series(name: str, tau: np.ndarray) -> np.ndarray:
    return np.polyval(_C[name], tau)


def _ln_inv(b: np.ndarray) -> np.ndarray:
    """ln(1/b) for b > 0 (0 where b <= 0). libm's log is accurate to an ulp of the result, also
    for b near 1 (b itself is the exact input there)."""
    return -np.log(np.where(b > 0, b, 1.0))


def _local_moments(a, b, h, x0, bx0):
    """Per-segment weights, arrays of the broadcast shape of the inputs.

    ``bx0`` = b - x0 (the cumulative segment length, exact where b ~ x0).
    Returns (wB1, wB0, wV1, wV0, kappa): the e0/e1 weights of b^-2 int (s eps ln(b/s)) and of
    b^-4 int s eps (k(s) - k(b)), and kappa = int_a^b (xi^2 - y)/xi dxi.
    """
    y = x0 * x0
    b = np.where(b > 0, b, 1.0)
    tau = h / b                              # 0 <= tau <= 1; 0 for empty segments
    bb = b * b
    q = x0 / b                               # <= 1; no under/overflow for tiny b
    eta_c = q * q                            # 1 - eta = y/b^2
    # closed forms (evaluated everywhere, replaced by the series where tau is small)
    w0 = a / b                               # = 1 - tau
    pos = w0 > 0
    lw = np.log(np.where(pos, w0, 1.0))      # ln(a/b); only used where a > 0
    w2 = w0 * w0
    w2lw = w2 * lw                           # 0 where a = 0 (lw = 0 there)
    mb0 = (1.0 - w2) * 0.25 + w2lw * 0.5     # int_{w0}^1 w (-ln w) dw
    mb1 = mb0 - ((1.0 - w2 * w0) / 9.0 + w2lw * w0 / 3.0)
    t2 = tau * tau
    p0 = t2 * (0.5 - 0.5 * tau + 0.125 * t2)                   # int (1-v)(v - v^2/2)
    p1 = t2 * tau * (1.0 / 3.0 - 0.375 * tau + 0.1 * t2)       # int (1-v) v (v - v^2/2)
    inv_t = 1.0 / np.where(tau > 0, tau, 1.0)
    kv1 = (p1 - eta_c * mb1) * inv_t                            # (M_A1 + eta M_B1)/tau
    wV0 = (p0 - eta_c * mb0) - kv1
    wB1 = mb1 * inv_t
    wB0 = mb0 - wB1
    wV1 = kv1
    kap = bb * tau * (1.0 - 0.5 * tau) + y * lw
    small = tau < MODEL_SERIES_TAU
    if np.any(small):
        t = tau[small]
        bs = np.broadcast_to(b, tau.shape)[small]
        # eta = (b - x0)(b + x0)/b^2 from the cumulative length: no cancellation at b ~ x0
        et = ((np.broadcast_to(bx0, tau.shape)[small] / bs)
              * (1.0 + np.broadcast_to(q, tau.shape)[small]))
        b1, b0 = _series("B1", t), _series("B0", t)
        wB1[small], wB0[small] = b1, b0
        wV1[small] = _series("A1", t) + et * b1
        wV0[small] = _series("A0", t) + et * b0
        kap[small] = bs * bs * (_series("Apt", t) - et * np.log1p(-t))
    return wB1, wB0, wV1, wV0, kap


def _sum(a: np.ndarray) -> np.ndarray:
    """Sum over the (short) last axis. numpy's reduction over a length-2 inner axis is ~10x
    slower than adding the columns; the vectorised many-design path has 1-2 segments."""
    n = a.shape[-1]
    if n > 16:
        return np.sum(a, axis=-1)
    out = a[..., 0].copy()
    for i in range(1, n):
        out += a[..., i]
    return out


def _cumsum(a: np.ndarray, reverse: bool = False) -> np.ndarray:
    """Inclusive cumulative sum over the last axis (from the end if ``reverse``)."""
    n = a.shape[-1]
    if n > 16:
        return (np.cumsum(a[..., ::-1], axis=-1)[..., ::-1] if reverse
                else np.cumsum(a, axis=-1))
    out = np.empty_like(a)
    order = range(n - 1, -1, -1) if reverse else range(n)
    prev = None
    for i in order:
        out[..., i] = a[..., i] if prev is None else out[..., prev] + a[..., i]
        prev = i
    return out


def _layout(x0, h):
    """Left/right ends a, b of the segments from x0 and the lengths h (last axis), and
    b - x0 (the cumulative length)."""
    cum = _cumsum(h)
    before = np.zeros_like(cum)                  # exclusive sum (no cum - h cancellation)
    before[..., 1:] = cum[..., :-1]
    x0e = np.expand_dims(x0, -1)
    return x0e + before, x0e + cum, cum


def _x0_terms(x0, nu):
    """d = 1 - x0^2, y = x0^2, L0 = y ln(1/x0)/d, c_nu."""
    x0 = np.asarray(x0, dtype=float)
    y = x0 * x0
    d = (1.0 - x0) * (1.0 + x0)
    L0 = np.where(x0 > 0, y * _ln_inv(x0) / np.where(d > 0, d, 1.0), 0.0)
    c_nu = (1.0 - nu) / (2.0 * (1.0 + nu))
    return y, d, L0, c_nu


def functionals(x0, h, e0, e1, nu):
    """Dimensionless rim slope, dome height and cavity volume for segments on [x0, 1].

    ``h``, ``e0``, ``e1``: (..., n) segment lengths (in r/R, summing to 1 - x0) and end values
    of eps; ``x0``, ``nu``: broadcastable to (...). Returns ``(phi_hat, height_hat, vol_hat)``:
    phi = c R phi_hat [rad], dome height u_z(R_in) = c R^2 height_hat, V = c R^4 vol_hat,
    with m = c eps the curvature misfit (see :func:`curvature_factor`).
    """
    x0 = np.asarray(x0, dtype=float)
    nu = np.asarray(nu, dtype=float)
    h, e0, e1 = (np.asarray(v, dtype=float) for v in (h, e0, e1))
    a, b, bx0 = _layout(x0, h)
    y, d, L0, c_nu = _x0_terms(x0, nu)
    wB1, wB0, wV1, wV0, kap = _local_moments(a, b, h, np.expand_dims(x0, -1), bx0)
    S = h * (a * (e0 + e1) * 0.5 + h * (e0 + 2.0 * e1) / 6.0)      # int_a^b s eps ds
    b2 = b * b
    W = _ln_inv(b) * S + b2 * (e0 * wB1 + e1 * wB0)                 # int_a^b s eps ln(1/s) ds
    Z = b2 * b2 * (e0 * wV1 + e1 * wV0)                               # int s eps (k(s) - k(b))
    # k(b_i) = sum_{j > i} kappa_j (exclusive sum from the rim)
    k_b = np.zeros_like(kap)
    k_b[..., :-1] = _cumsum(kap, reverse=True)[..., 1:]
    k0 = _sum(kap)
    J = _sum(S)
    d_safe = np.where(d > 0, d, 1.0)
    phi = 2.0 * J / ((1.0 + nu) * d_safe)
    height = _sum(W) + (c_nu + L0) * J
    vol = 2.0 * math.pi * (0.5 * _sum(k_b * S + Z)
                           + J * (0.25 * c_nu * d + 0.5 * y * k0 / d_safe))
    return phi, height, vol


def _refine(x0: float, h, e0, e1, xq):
    """Split the segments at the query points xq (sorted, in [x0, 1]); returns refined (h, e0,
    e1) and, for each query point, the index of the refined node it sits on (node i = left end
    of refined segment i; node n = the rim)."""
    h, e0, e1 = (np.asarray(v, dtype=float) for v in (h, e0, e1))
    a = x0 + np.concatenate(([0.0], np.cumsum(h)[:-1]))
    b = a + h
    b[-1] = 1.0
    nodes = np.sort(np.concatenate((a, [1.0], np.clip(xq, x0, 1.0))))
    nodes = nodes[np.concatenate(([True], nodes[1:] != nodes[:-1]))]  # unique, without numpy.ma
    seg = np.clip(np.searchsorted(b, 0.5 * (nodes[:-1] + nodes[1:]), side="left"), 0, len(h) - 1)
    lo, hi = nodes[:-1], nodes[1:]

    def val(xv, i):
        t = np.where(h[i] > 0, (xv - a[i]) / np.where(h[i] > 0, h[i], 1.0), 0.0)
        return e0[i] + (e1[i] - e0[i]) * np.clip(t, 0.0, 1.0)

    rh = hi - lo
    # exact lengths where a refined segment is an original one
    rh = np.where((lo == a[seg]) & (hi == b[seg]), h[seg], rh)
    re0, re1 = val(lo, seg), val(hi, seg)
    idx = np.searchsorted(nodes, np.clip(xq, x0, 1.0))
    return rh, re0, re1, idx


def u_profile(x0: float, h, e0, e1, nu: float, xq):
    """u_hat(x) = u_z/(c R^2) at the sorted points xq in [x0, 1] (one design)."""
    xq = np.asarray(xq, dtype=float)
    rh, re0, re1, idx = _refine(x0, h, e0, e1, xq)
    a, b, bx0 = _layout(np.asarray(x0, dtype=float), rh)
    y, d, L0, c_nu = _x0_terms(x0, nu)
    wB1, wB0, _, _, _ = _local_moments(a, b, rh, np.asarray(x0, dtype=float), bx0)
    S = rh * (a * (re0 + re1) * 0.5 + rh * (re0 + 2.0 * re1) / 6.0)
    W = _ln_inv(b) * S + b * b * (re0 * wB1 + re1 * wB0)
    I1 = np.concatenate(([0.0], np.cumsum(S)))              # at nodes 0..n
    T = np.concatenate((np.cumsum(W[::-1])[::-1], [0.0]))   # int_{node}^1 s eps ln(1/s)
    J = I1[-1]
    nodes = np.concatenate((a, [1.0]))
    xn = nodes[idx]
    lnx = _ln_inv(xn)
    first = np.where(xn > 0, I1[idx] * lnx, 0.0)
    hole = np.where(xn > 0, y * lnx, 0.0)
    d_safe = d if d > 0 else 1.0
    u = first + T[idx] + J * (c_nu * (1.0 - xn) * (1.0 + xn) + hole) / d_safe
    u = np.where(idx == len(rh), 0.0, u)  # exactly zero at the rim
    return u


def slope_profile(x0: float, h, e0, e1, nu: float, xq):
    """psi_hat(x) = psi/(c R) at the sorted points xq in [x0, 1] (one design).

    At x = 0 (disk centre) psi = 0; near it P(x) = I1(x)/x ~ eps(0) x/2 has no 0/0.
    """
    xq = np.asarray(xq, dtype=float)
    rh, re0, re1, idx = _refine(x0, h, e0, e1, xq)
    a, _, _ = _layout(np.asarray(x0, dtype=float), rh)
    S = rh * (a * (re0 + re1) * 0.5 + rh * (re0 + 2.0 * re1) / 6.0)
    I1 = np.concatenate(([0.0], np.cumsum(S)))
    J = I1[-1]
    nodes = np.concatenate((a, [1.0]))
    xn = nodes[idx]
    y, d, _, _ = _x0_terms(x0, nu)
    d_safe = d if d > 0 else 1.0
    xs = np.where(xn > 0, xn, 1.0)
    alpha = (1.0 - nu) / (1.0 + nu) * J / d_safe
    # P(x) = I1(x)/x with the last segment's part divided before it is formed, so tiny x
    # (disk centre) neither underflows nor divides 0/0
    k = np.maximum(idx - 1, 0)
    ratio = rh[k] / xs
    last = ratio * (a[k] * (re0[k] + re1[k]) * 0.5 + rh[k] * (re0[k] + 2.0 * re1[k]) / 6.0)
    P = np.where(idx > 0, I1[k] / xs + last, 0.0)
    psi = np.where(xn > 0, P + J * y / d_safe / xs + alpha * xn, 0.0)
    return psi


# --- stiffness: the constant c in m(r) = c eps(r/R) ---------------------------------------------
def curvature_factor_thin(h_s, h_f, E_f, E_s, nu):
    """The paper's thin-film model (Eq. 1-5): m = 6 (1+nu) (E_f' h_f)/(E_s' h_s^2) eps, with
    E' = E/(1-nu^2) (equal nu, so E_f'/E_s' = E_f/E_s). Units 1/mm."""
    return 6.0 * (1.0 + np.asarray(nu)) * (np.asarray(E_f) / np.asarray(E_s)) * h_f / (
        np.asarray(h_s) ** 2)


def curvature_factor_composite(h_s, h_f, E_f, E_s, nu):
    """True bilayer: bottom layer h_f (z in [0, h_f]), top layer h_s (expanding) above it.

    Neutral axis z_n = sum E_k h_k zbar_k / sum E_k h_k; D = sum E_k'[h_k^3/12 + h_k(zbar_k -
    z_n)^2]; M* = E_s'(1+nu) eps h_s (zbar_s - z_n); m = M*/D. For E_f = E_s this is
    6 (1+nu) eps h_s h_f/(h_s+h_f)^3. Units 1/mm.
    """
    h_s, h_f, E_f, E_s, nu = (np.asarray(v, dtype=float) for v in (h_s, h_f, E_f, E_s, nu))
    zf, zs = 0.5 * h_f, h_f + 0.5 * h_s
    EA = E_f * h_f + E_s * h_s
    # zbar_s - z_n and zbar_f - z_n without cancellation
    ds = E_f * h_f * (zs - zf) / EA
    df = -E_s * h_s * (zs - zf) / EA
    Dn = E_f * (h_f ** 3 / 12.0 + h_f * df * df) + E_s * (h_s ** 3 / 12.0 + h_s * ds * ds)
    return (1.0 + nu) * E_s * h_s * ds / Dn


def curvature_factor(model: str, h_s, h_f, E_f, E_s, nu):
    """The two-ply factors above (the bottom layer all E_f, no sheet)."""
    if model == "thin":
        return curvature_factor_thin(h_s, h_f, E_f, E_s, nu)
    if model == "composite":
        return curvature_factor_composite(h_s, h_f, E_f, E_s, nu)
    raise ValueError(model)


# --- the layer stack as built (moldgen.spec.construction) ----------------------------------------------
def stack_moments(h_s, h_f, E_f, E_s, S, t, film):
    """Laminate of the stack as built, per (1 - nu^2): E_f [0, p], E_s [p, h_f] (the sheet's
    own thickness, wetted through, and the bond film), E_s [h_f, h_f + h_s] (the channelled
    layer, which carries the misfit), and a membrane ply of stiffness S (kPa mm) at
    z = p + t/2, p = h_f - film. Returns (EA, z_n, D about z_n, zbar_s - z_n); arrays
    broadcast. The sheet's bending stiffness (S t^2/12, < 1e-3 of the plate's) is left out:
    a membrane."""
    h_s, h_f, E_f, E_s, S, t, film = (np.asarray(v, dtype=float)
                                      for v in (h_s, h_f, E_f, E_s, S, t, film))
    film = np.minimum(film, h_f)
    p = h_f - film
    zm = p + 0.5 * t
    zf, zb, zs = 0.5 * p, p + 0.5 * film, h_f + 0.5 * h_s
    EA = E_f * p + E_s * film + E_s * h_s + S
    # distances from the top layer's centroid (no cancellation for a thin bottom)
    dz_n = (E_f * p * (zs - zf) + E_s * film * (zs - zb) + S * (zs - zm)) / EA  # zs - z_n
    z_n = zs - dz_n
    D = (E_f * (p ** 3 / 12.0 + p * (zf - z_n) ** 2)
         + E_s * (film ** 3 / 12.0 + film * (zb - z_n) ** 2)
         + E_s * (h_s ** 3 / 12.0 + h_s * dz_n ** 2) + S * (zm - z_n) ** 2)
    return EA, z_n, D, dz_n


def stack_curvature_factor(model: str, h_s, h_f, E_f, E_s, nu, S, t, film):
    """c in m = c eps for the stack as built (see :func:`stack_moments`).

    composite: M*/D about the true neutral axis, M* = E_s'(1+nu) h_s (zbar_s - z_n).
    thin (the paper's thin-film limit, Stoney-like): 6 (1+nu) N_f / (E_s h_s^2) with N_f the
    membrane stiffness of everything under the channelled layer (E_f p + E_s film + S); it
    holds while N_f << E_s h_s, so a sheet (N_f / E_s h_s ~ 500 for paper) puts it far outside
    its limit -- predict says so. With S = 0 and E_f = E_s both equal the two-ply factors."""
    if model == "composite":
        _, _, D, dz = stack_moments(h_s, h_f, E_f, E_s, S, t, film)
        return (1.0 + np.asarray(nu)) * np.asarray(E_s) * np.asarray(h_s) * dz / D
    if model == "thin":
        h_f = np.asarray(h_f, dtype=float)
        film = np.minimum(np.asarray(film, dtype=float), h_f)
        Nf = np.asarray(E_f) * (h_f - film) + np.asarray(E_s) * film + np.asarray(S)
        return 6.0 * (1.0 + np.asarray(nu)) * Nf / (np.asarray(E_s) * np.asarray(h_s) ** 2)
    raise ValueError(model)


def stack_args(spec) -> tuple[float, float, float]:
    """(S kPa mm, t mm, film mm) of ``spec``'s construction for :func:`stack_curvature_factor`."""
    from moldgen.spec.construction import construction

    c = construction(spec)
    if c.sheet is None:
        return 0.0, 0.0, c.film_mm
    return c.sheet.stiffness_kpa_mm, c.sheet.material.thickness_mm, c.film_mm


def spec_curvature_factor(model: str, spec) -> float:
    """c of ``spec`` as built (its strain limiter and bond film)."""
    return float(stack_curvature_factor(model, spec.h_s, spec.h_f, spec.E_f, spec.E_s, spec.nu,
                                        *stack_args(spec)))
