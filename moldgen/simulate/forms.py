"""The section FE's weak forms (skfem forms and their pointwise kernels): the variations of the
axisymmetric deformation gradient, the mixed u/p residual and tangent, and the follower
pressure's external work and load stiffness on the channel walls (moldgen.simulate.fe's
docstring has the kinematics). :class:`moldgen.simulate.fe.Model` assembles them by einsum;
tests/test_simulate_verify.py checks that against skfem's own assembly of these forms.
"""

from __future__ import annotations

import math

import numpy as np
from skfem import BilinearForm, Functional, LinearForm

from moldgen.simulate.constitutive_axi import AXI_COMP

#: (i, j) of the five non-zero components of F, in this order: rr, rz, zr, zz, tt
_COMP = AXI_COMP


TWO_PI = 2.0 * math.pi


def _arr(f):
    """The values of a skfem DiscreteField as a plain array view (no copy, no warning)."""
    return f.view(np.ndarray)


def _dF(v, r):
    """The five components of the F-variation of a vector test/trial field."""
    g = v.grad
    return (g[0][0], g[0][1], g[1][0], g[1][1], _arr(v)[0] / r)


# --- reference forms: the same volume terms as skfem forms (one call per pair of local dofs);
# Model assembles them with einsum, tests/test_simulate_verify.py checks both agree.
@BilinearForm
def _k_uu(u, v, w):
    du, dv = _dF(u, w.x[0]), _dF(v, w.x[0])
    A = _arr(w["A5"])
    out = 0.0
    for a in range(5):
        inner = A[a, 0] * du[0]
        for b in range(1, 5):
            inner = inner + A[a, b] * du[b]
        out = out + dv[a] * inner
    return out * TWO_PI * w.x[0]


@BilinearForm
def _k_up(p, v, w):
    dv = _dF(v, w.x[0])
    cof = _arr(w["cof5"])
    s = cof[0] * dv[0]
    for a in range(1, 5):
        s = s + cof[a] * dv[a]
    return p * s * TWO_PI * w.x[0]


@BilinearForm
def _k_pp(p, q, w):
    return -p * q / _arr(w["K"]) * TWO_PI * w.x[0]


@LinearForm
def _r_u(v, w):
    dv = _dF(v, w.x[0])
    P = _arr(w["P5"])
    s = P[0] * dv[0]
    for a in range(1, 5):
        s = s + P[a] * dv[a]
    return s * TWO_PI * w.x[0]


@LinearForm
def _r_p(q, w):
    return q * _arr(w["g"]) * TWO_PI * w.x[0]


def _cof2n(F, n):
    """cof2(F) N for the in-plane 2x2 F (components F[i][j]) and normal n."""
    return (F[1][1] * n[0] - F[1][0] * n[1], -F[0][1] * n[0] + F[0][0] * n[1])


def _facet_F(u):
    g = u.grad
    return ((1.0 + g[0][0], g[0][1]), (g[1][0], 1.0 + g[1][1]))


@LinearForm
def _g_ext(v, w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    c = _cof2n(_facet_F(u), w.n)
    return TWO_PI * r * (c[0] * _arr(v)[0] + c[1] * _arr(v)[1])


@BilinearForm
def _dg_ext(du, v, w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    c = _cof2n(_facet_F(u), w.n)
    g = du.grad
    cd = _cof2n(((g[0][0], g[0][1]), (g[1][0], g[1][1])), w.n)
    return TWO_PI * (_arr(du)[0] * (c[0] * _arr(v)[0] + c[1] * _arr(v)[1])
                     + r * (cd[0] * _arr(v)[0] + cd[1] * _arr(v)[1]))


@Functional
def _volume(w):
    u = w["u"]
    r = w.x[0] + _arr(u)[0]
    z = w.x[1] + _arr(u)[1]
    c = _cof2n(_facet_F(u), w.n)
    return -TWO_PI * r * z * c[1]
