"""The axisymmetric linear-elastic solver of the FE tier (:mod:`.fe`): the mixed u/p weak forms
(Taylor-Hood Q2/Q1, each form weighted by r), their assembly on a tensor mesh, the fixed dofs,
the sparse solve, and the nodal solution with its traces on mesh lines.

skfem (scikit-fem, BSD) is imported inside the functions only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from moldgen.errors import MoldgenError

#: Gauss order of the FE quadrature: the integrands are polynomials of degree <= 5 in (r, z) up
#: to the hoop terms u_r v_r / r, which order 6 integrates to far below the discretisation error.
FE_INTORDER = 6


class FEUnavailableError(MoldgenError):
    """``--model fe`` without scikit-fem installed."""


def _skfem():
    try:
        import skfem
    except ImportError:
        raise FEUnavailableError(
            "--model fe needs scikit-fem, which is not installed: pip install "
            "'scikit-fem>=12,<13'") from None
    return skfem


@dataclass(frozen=True)
class AxiSolution:
    """Nodal solution on a tensor Q2 mesh: locations and values of every u_r/u_z dof, p."""

    loc: np.ndarray        # (2, n) locations of the scalar Q2 dofs (r, z)
    u_r: np.ndarray
    u_z: np.ndarray
    p: np.ndarray
    dofs: int
    elements: int

    def trace(self, z0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(r, u_r, u_z) on the mesh line z = z0, sorted by r: vertices and mid-edge nodes."""
        on = np.abs(self.loc[1] - z0) <= 1e-9 * max(1.0, abs(z0))
        if not np.any(on):
            raise ValueError(f"z = {z0} is not a mesh line")
        order = np.argsort(self.loc[0, on], kind="stable")
        return (self.loc[0, on][order], self.u_r[on][order], self.u_z[on][order])


Eigen = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _strain(u, r):
    """(rr, tt, zz, rz) components of the axisymmetric strain of a vector field."""
    g = u.grad
    return g[0][0], u[0] / r, g[1][1], 0.5 * (g[0][1] + g[1][0])


def _dev_dot(a, b):
    """dev(a) : dev(b) of two strains given as (rr, tt, zz, rz)."""
    ta = (a[0] + a[1] + a[2]) / 3.0
    tb = (b[0] + b[1] + b[2]) / 3.0
    return ((a[0] - ta) * (b[0] - tb) + (a[1] - ta) * (b[1] - tb)
            + (a[2] - ta) * (b[2] - tb) + 2.0 * a[3] * b[3])


@dataclass(frozen=True)
class _WeakForms:
    """The u/p mixed problem's forms (each weighted by r): a(u, v) = 2 mu dev eps(u) : dev
    eps(v), b(u, q) = q tr eps(u), c(p, q) = p q / K, and the eigenstrain's loads f_u, f_p."""

    a_uu: Any
    b_up: Any
    c_pp: Any
    f_u: Any
    f_p: Any


def _weak_forms(modulus: Callable, nu: float, eigenstrain: Eigen) -> _WeakForms:
    from skfem import BilinearForm, LinearForm

    def mu_k(x):
        E = modulus(x[0], x[1])
        mu = E / (2.0 * (1.0 + nu))
        inv_k = 3.0 * (1.0 - 2.0 * nu) / E
        return mu, inv_k

    def eig(x):
        err, ett, ezz = eigenstrain(x[0], x[1])
        return err, ett, ezz, np.zeros_like(err)

    @BilinearForm
    def a_uu(u, v, w):
        r = w.x[0]
        mu, _ = mu_k(w.x)
        return 2.0 * mu * _dev_dot(_strain(u, r), _strain(v, r)) * r

    @BilinearForm
    def b_up(u, q, w):
        r = w.x[0]
        e = _strain(u, r)
        return q * (e[0] + e[1] + e[2]) * r

    @BilinearForm
    def c_pp(p, q, w):
        _, inv_k = mu_k(w.x)
        return inv_k * p * q * w.x[0]

    @LinearForm
    def f_u(v, w):
        r = w.x[0]
        mu, _ = mu_k(w.x)
        return 2.0 * mu * _dev_dot(eig(w.x), _strain(v, r)) * r

    @LinearForm
    def f_p(q, w):
        e = eig(w.x)
        return q * (e[0] + e[1] + e[2]) * w.x[0]

    return _WeakForms(a_uu=a_uu, b_up=b_up, c_pp=c_pp, f_u=f_u, f_p=f_p)


def _fixed_dofs(ub, loc: np.ndarray, r_nodes: np.ndarray, z_nodes: np.ndarray) -> np.ndarray:
    """u_z at the node nearest (r_nodes[-1], z_nodes[0]); u_r on the axis of a disk."""
    ir, iz = ub.split_indices()
    fixed = [iz[int(np.argmin((loc[0] - r_nodes[-1]) ** 2 + (loc[1] - z_nodes[0]) ** 2))]]
    if r_nodes[0] == 0.0:
        fixed.extend(ir[loc[0] == 0.0])
    return np.asarray(fixed, dtype=np.int64)


def solve_axisymmetric(r_nodes, z_nodes, modulus: Callable, nu: float,
                       eigenstrain: Eigen) -> AxiSolution:
    """Linear elasticity on [r_nodes] x [z_nodes] with eigenstrain, traction-free everywhere.

    ``modulus(r, z)`` -> E and ``eigenstrain(r, z)`` -> (eps*_rr, eps*_tt, eps*_zz), both at
    quadrature points (never on an element boundary, so a layer index by z is unambiguous).
    u_z = 0 at the node (r_nodes[-1], z_nodes[0]); u_r = 0 on r = 0 if r_nodes[0] == 0.
    """
    _skfem()  # a clear error if scikit-fem is missing
    from skfem import (Basis, ElementQuad1, ElementQuad2, ElementVector, MeshQuad, asm, bmat,
                       condense, solve)

    r_nodes = np.asarray(r_nodes, float)
    z_nodes = np.asarray(z_nodes, float)
    mesh = MeshQuad.init_tensor(r_nodes, z_nodes)
    ub = Basis(mesh, ElementVector(ElementQuad2()), intorder=FE_INTORDER)
    pb = Basis(mesh, ElementQuad1(), quadrature=ub.quadrature)
    forms = _weak_forms(modulus, nu, eigenstrain)
    A = asm(forms.a_uu, ub)
    B = asm(forms.b_up, ub, pb)
    Cm = asm(forms.c_pp, pb)
    K = bmat([[A, B.T], [B, -Cm]], "csr")
    F = np.concatenate([asm(forms.f_u, ub), asm(forms.f_p, pb)])
    ir, iz = ub.split_indices()
    loc = ub.doflocs[:, ir]
    x = solve(*condense(K, F, D=_fixed_dofs(ub, loc, r_nodes, z_nodes)))
    return AxiSolution(loc=loc, u_r=x[ir], u_z=x[iz], p=x[ub.N:], dofs=int(K.shape[0]),
                       elements=int(mesh.nelements))
