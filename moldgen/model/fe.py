r"""Axisymmetric linear-elastic finite elements of the homogenised bilayer (``--model fe``).

The independent check of plate theory: the (r, z) cross-section [R_in, R] x [0, H], H = h_f + h_s,
z from the bottom face, solved as a 3-D axisymmetric elastic body instead of a Kirchhoff plate.

Problem
-------
* Bottom (strain-limiting) layer z in [0, h_f], modulus E_f; top (channelled, homogenised) layer
  z in [h_f, H], modulus E_s; one Poisson's ratio nu (as in the plate models).
* Eigenstrain in the top layer only: eps*_rr = eps*_tt = eps(r/R), eps*_zz = eps*_rz = 0 -- an
  isotropic *in-plane* expansion, exactly the misfit the composite plate carries (its eigen-moment
  E'(1+nu) eps is that of an in-plane eigenstrain under plane stress; an eps*_zz would only
  thicken the layer, which plate theory cannot see). ``eps`` is the piecewise-linear
  :class:`~moldgen.spec.profiles.Profile`, unchanged through the thickness. The choice matters for
  the faces, not for the reference surface: with eps*_zz = eps as well (``eigenstrain=
  "isotropic"``) the templates' neutral-plane phi moves by < 1 % but the strain-limiting face's
  rim slope by -12 to -44 % and its volume by -14 to -23 % (docs/model-fe.md, section 5), since
  a misfit varying along r makes the thickening incompatible. How much the inflated channel
  layer really thickens is not known from the paper; the plate tiers assume it does not matter.
* Every surface traction-free (no pressure); the rigid z-translation is removed by fixing u_z at
  one node (all reported heights are differences), and u_r = 0 on the axis of a disk.
* Mixed displacement/pressure: sigma = 2 mu dev(eps(u) - eps*) + p I, p = K tr(eps(u) - eps*),
  with 1/K = 3 (1 - 2 nu)/E finite on the whole range nu in [0, 0.5] (no 1/lambda), so the
  incompressible limit neither locks nor divides by zero. Taylor-Hood Q2/Q1 (biquadratic u,
  bilinear continuous p, inf-sup stable) on a structured rectangle mesh; Q2 reproduces pure
  spherical bending exactly, so elongated elements away from the edges do not lock in shear.

Mesh
----
Horizontal mesh lines at z = 0, h_f, z_n (the composite neutral axis), H; each layer split into
max(FE_MIN_ROWS, ceil(thickness / h)) rows (the thin strain-limiting layer needs several).
Radially the element size is h within about H of a free edge (the rim, and the inner edge of an
annulus, where the edge layer sits) and grows linearly with the distance to FE_ASPECT h; the
profile's breakpoints are mesh nodes (eps has kinks/jumps there).
``h`` = ``mesh_size`` (mm); the default is chosen in FE_MESH_SIZE_OVER_H.

Outputs
-------
On a mesh line the Q2 field's trace is the quadratic through the line's vertex and mid-edge
nodes, so (all three exact functionals of the discrete solution):
* rim slope -du_z/dr at r = R: the derivative of the last element's quadratic trace;
* dome height u_z(R_in or 0) - u_z(R) of the line;
* cavity volume int 2 pi r (u_z - u_z(R)) dr: Simpson's rule per element, exact for r x quadratic.
``phi_deg`` is the slope on the neutral plane z = z_n (the plate models' reference surface), in
degrees of the slope as in the linear plate tiers; ``dome_height_mm``/``cavity_volume_ml`` are on
the strain-limiting face z = 0 (the cavity's wall). Both faces are in ``faces``.

skfem (scikit-fem, BSD) is imported inside the functions only; ``moldgen predict``'s default
path never loads this module.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from moldgen.errors import MoldgenError, SpecError

#: Default element size as a fraction of the plate thickness H = h_s + h_f (0.5 mm at H = 10 mm),
#: from the measured convergence against time (benchmarks/model_fe.py, docs/model-fe.md): on
#: the swimmer the neutral-plane rim slope is within ~0.2 % of the finest mesh there (0.7 % at
#: H/10), face height and volume within ~1e-4, at well under a second per design (H/40 costs
#: ~5-8x more).
FE_MESH_SIZE_OVER_H = 0.05
#: Largest radial element length, in units of the mesh size, far from the free edges: Q2
#: represents spherical bending exactly, so elongated elements in the plate-like interior cost no
#: accuracy there, while the edge layer (~H wide) keeps square elements.
FE_ASPECT = 4.0
#: Fewest element rows per layer interval (0..h_f, h_f..z_n, z_n..H): the strain-limiting face
#: sits on the thin bottom layer, whose through-thickness field needs several Q2 rows (measured:
#: with one row its face height moved by 0.4 % between two meshes on a uniform misfit, with four
#: by < 1e-4 relative).
FE_MIN_ROWS = 4
#: Mesh lines of the thickness (layer interface, neutral axis) closer than this are merged, mm:
#: a neutral axis that falls within 1 um of the interface needs no sliver row of its own.
FE_MIN_ROW_MM = 1e-3
#: Gauss order of the FE quadrature: the integrands are polynomials of degree <= 5 in (r, z) up
#: to the hoop terms u_r v_r / r, which order 6 integrates to far below the discretisation error.
FE_INTORDER = 6
#: Largest FE system solved (unknowns): the direct sparse solve grows faster than linearly --
#: 92,478 unknowns took 43 s on the shared 2-core machine (docs/model-fe.md, H/80) -- so a
#: design this far beyond (e.g. R = 1000 mm on a 1 mm plate) stops with a clear message
#: instead of running for many minutes or exhausting memory.
FE_MAX_DOFS = 200_000
#: Where the composite plate stays within 5 % of the FE tier (phi, dome height and cavity volume,
#: all three): the largest H/R = (h_s + h_f)/R of the measured map in benchmarks/model_fe.py
#: (docs/model-fe.md; grid H/R = 1/32, 1/16, 1/10, 1/8, 1/6, 1/5, 1/4, 1/3, 1/2; E_f = E_s,
#: nu = 0.49), below which every grid point is inside. "edge_free": the misfit vanishes at the
#: free edges (calibrated triangles at theta = -1.5...3, the printed fits); "edge_loaded": it
#: reaches them (uniform), where the rim-slope edge layer decays only like H/R. Measured at
#: h_f/h_s = 1/9 (swimmer, gripper layers); the worst profile of each class is used.
FE_BAND_MAX_H_OVER_R = {
    "edge_free_disk": 1 / 5,       # calibrated -1.5, 1.5, 3 and paper-s1 -1.5: limit 1/5
    "edge_free_annulus": 1 / 6,    # calibrated 0 at R_in/R = 0.5: 4.1 % at 1/6, 5.9 % at 1/5
    "edge_loaded_disk": 1 / 16,    # uniform: 3.4 % at 1/16, 5.6 % at 1/10
    "edge_loaded_annulus": 1 / 16,  # uniform at R_in/R = 0.5: the same to 0.1 %
}
#: The same at h_f/h_s >= 1/3 (the adhesion actuator's layers), where the band is wider
#: (measured: calibrated -1.5 limit 1/4, calibrated 3 limit 1/3, calibrated 0 at R_in/R = 0.5
#: limit 1/4, uniform disk limit 1/8). The uniform annulus was not mapped at 1/3: the disk's
#: value is used, as the two agreed to 0.1 % at 1/9. Films thinner than 1/9 were not mapped.
FE_BAND_MAX_H_OVER_R_THICK_FILM = {
    "edge_free_disk": 1 / 4,
    "edge_free_annulus": 1 / 4,
    "edge_loaded_disk": 1 / 8,
    "edge_loaded_annulus": 1 / 8,
}
FE_BAND_THICK_FILM_RATIO = 1 / 3
#: A profile counts as edge-loaded when its misfit at a free edge exceeds this fraction of its
#: peak: the printed fits end at |eps| < 1e-3 (< 1 % of their peak ~0.2), uniform at 100 %.
FE_BAND_EDGE_LOADED_FRACTION = 0.1

FACES = ("strain_limiting", "channelled")


class FEUnavailableError(MoldgenError):
    """``--model fe`` without scikit-fem installed."""


class FEMeshTooLargeError(MoldgenError):
    """The requested FE mesh would exceed FE_MAX_DOFS unknowns."""


def _skfem():
    try:
        import skfem
    except ImportError:
        raise FEUnavailableError(
            "--model fe needs scikit-fem, which is not installed: pip install "
            "'scikit-fem>=12,<13'") from None
    return skfem


@dataclass(frozen=True)
class FEFace:
    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float


@dataclass(frozen=True)
class FEResult:
    """FE outputs of one design (mm, degrees, mL); see the module docstring for definitions."""

    phi_deg: float
    dome_height_mm: float
    cavity_volume_ml: float
    faces: Mapping[str, FEFace]
    neutral_plane: FEFace
    z_neutral_mm: float
    mesh_size_mm: float
    dofs: int
    elements: int
    elapsed_s: float
    r_mm: np.ndarray = field(repr=False)
    u_z_mm: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object ``fe``."""
        return {
            "phi_deg": self.phi_deg,
            "dome_height_mm": self.dome_height_mm,
            "cavity_volume_ml": self.cavity_volume_ml,
            "faces": {k: asdict(v) for k, v in self.faces.items()},
            "neutral_plane": {"z_mm": self.z_neutral_mm, **asdict(self.neutral_plane)},
            "mesh_size_mm": self.mesh_size_mm,
            "dofs": self.dofs,
            "elements": self.elements,
            "elapsed_s": self.elapsed_s,
            "element": "axisymmetric Taylor-Hood Q2/Q1 (u/p), structured rectangles",
        }


# --- geometry ---------------------------------------------------------------------------------
def neutral_axis(h_s: float, h_f: float, E_f: float, E_s: float) -> float:
    """Height of the composite plate's neutral axis above the bottom face, mm (the reference
    surface of moldgen.model.closed_form.curvature_factor_composite)."""
    return (E_f * h_f * 0.5 * h_f + E_s * h_s * (h_f + 0.5 * h_s)) / (E_f * h_f + E_s * h_s)


def z_lines(bounds, h: float) -> np.ndarray:
    """Nodes through the thickness: each interval of the sorted ``bounds`` split uniformly into
    max(FE_MIN_ROWS, ceil(length / h)) rows (intervals shorter than FE_MIN_ROW_MM are merged
    away)."""
    b = np.unique(np.asarray(bounds, dtype=float))
    keep = [b[0]]
    for v in b[1:]:
        if v - keep[-1] > FE_MIN_ROW_MM:
            keep.append(v)
    keep[-1] = b[-1]
    out = [np.array([keep[0]])]
    for lo, hi in zip(keep[:-1], keep[1:]):
        n = max(FE_MIN_ROWS, math.ceil((hi - lo) / h - 1e-9))
        out.append(np.linspace(lo, hi, n + 1)[1:])
    return np.concatenate(out)


def r_lines(r0: float, R: float, h: float, H: float, *, edges, breakpoints=()) -> np.ndarray:
    """Radial nodes on [r0, R]: spacing h * min(FE_ASPECT, 1 + d/H), d the distance to the
    nearest free edge in ``edges``; breakpoints become nodes (the nearest node moves there)."""
    xs = np.linspace(r0, R, 4001)
    d = np.min(np.abs(xs[:, None] - np.asarray(edges, dtype=float)[None, :]), axis=1)
    density = 1.0 / (h * np.minimum(FE_ASPECT, 1.0 + d / H))
    s = np.concatenate(([0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(xs))))
    n = max(2, math.ceil(s[-1] - 1e-9))
    r = np.interp(np.linspace(0.0, s[-1], n + 1), s, xs)
    r[0], r[-1] = r0, R
    fixed = np.zeros(len(r), bool)
    fixed[[0, -1]] = True
    for b in sorted(float(v) for v in breakpoints):
        if not r0 < b < R:
            continue
        i = int(np.argmin(np.abs(r - b)))
        if abs(r[i] - b) <= 1e-9 * R:  # already a node (to round-off)
            fixed[i] = True
        elif not fixed[i]:
            r[i], fixed[i] = b, True  # b lies between r[i-1] and r[i+1]: order kept
        else:
            j = int(np.searchsorted(r, b))
            r, fixed = np.insert(r, j, b), np.insert(fixed, j, True)
    return r


# --- the axisymmetric solver ------------------------------------------------------------------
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


# --- functionals of a trace -----------------------------------------------------------------
def line_functionals(r: np.ndarray, u_z: np.ndarray) -> tuple[float, float, float]:
    """(rim slope -du_z/dr at r[-1] [rad], u_z(r[0]) - u_z(r[-1]) [mm], volume [mm^3]) of a
    Q2 trace: r = vertex, mid-edge, vertex, ... (odd length)."""
    v = u_z - u_z[-1]
    h = r[-1] - r[-3]
    slope = -(v[-3] - 4.0 * v[-2] + 3.0 * v[-1]) / h
    f = 2.0 * math.pi * r * v
    a, m, b = f[0:-1:2], f[1::2], f[2::2]
    vol = float(np.sum((r[2::2] - r[0:-1:2]) / 6.0 * (a + 4.0 * m + b)))
    return float(slope), float(v[0]), vol


def _face(r, u_z) -> FEFace:
    s, hgt, vol = line_functionals(r, u_z)
    return FEFace(phi_deg=math.degrees(s), dome_height_mm=hgt, cavity_volume_ml=vol / 1000.0)


def default_mesh_size(spec) -> float:
    return FE_MESH_SIZE_OVER_H * (spec.h_s + spec.h_f)


def solve_fe(spec, profile, *, mesh_size: float | None = None,
             eigenstrain: str = "in_plane", extra_z: tuple[float, ...] = ()) -> FEResult:
    """FE of ``spec`` with the misfit ``profile`` (a moldgen.spec.profiles.Profile of x = r/R).

    ``eigenstrain``: "in_plane" (eps*_rr = eps*_tt = eps, the composite plate's misfit; the
    default) or "isotropic" (also eps*_zz = eps: the layer thickens as well), for comparison.
    ``extra_z``: more mesh lines through the thickness (mm above the bottom face), beyond the
    material boundaries the mesh always has (comparisons on one mesh).
    """
    if eigenstrain not in ("in_plane", "isotropic"):
        raise SpecError("eigenstrain", eigenstrain, "in_plane or isotropic")
    t0 = time.perf_counter()
    h = default_mesh_size(spec) if mesh_size is None else float(mesh_size)
    if not (math.isfinite(h) and h > 0):
        raise SpecError("mesh_size", mesh_size, "a positive length in mm")
    R, r0, hs, hf = spec.R, spec.R_in, spec.h_s, spec.h_f
    H = hs + hf
    from moldgen.model import closed_form as cf

    S, t, film = cf.stack_args(spec)
    _, zn, _, _ = cf.stack_moments(hs, hf, spec.E_f, spec.E_s, S, t, film)
    zn = float(zn)
    film = min(film, hf)
    zp = hf - film  # the strain-limiting layer's top: the bond film (and the sheet) above it
    edges = [R] if r0 == 0.0 else [r0, R]
    seg_h, _, _ = profile.segments(spec.rin)
    brk = spec.rin + np.cumsum(seg_h)[:-1]
    rn = r_lines(r0, R, h, H, edges=edges, breakpoints=brk * R)
    # mesh lines at every material boundary: the strain-limiting layer's top (where E_f meets
    # the bond film's E_s) and the sheet's faces
    bounds = [0.0, hf, zn, H] + ([zp] if (S > 0 or spec.E_f != spec.E_s) else []) + (
        [zp + t] if S > 0 else []) + list(extra_z)
    zs = z_lines(bounds, h)
    dofs = 2 * (2 * len(rn) - 1) * (2 * len(zs) - 1) + len(rn) * len(zs)
    if dofs > FE_MAX_DOFS:
        raise FEMeshTooLargeError(
            f"mesh_size = {h:g} mm gives {dofs} FE unknowns on this {R:g} x {H:g} mm section "
            f"(limit {FE_MAX_DOFS}): pass a coarser mesh_size, at least "
            f"{h * math.sqrt(dofs / FE_MAX_DOFS):.3g} mm")
    zn_line = zs[int(np.argmin(np.abs(zs - zn)))]
    Ef, Es = spec.E_f, spec.E_s

    # the sheet as an equivalent thin layer (E_s + S/t over its thickness: the membrane
    # stiffness S at its height, plus bending S t^2/12 that the plate tiers leave out)
    Esheet = Es + (S / t if S > 0 else 0.0)

    def modulus(r, z):
        return np.where(z < zp, Ef, np.where((z < zp + t) & (S > 0), Esheet, Es))

    def eigen(r, z):
        e = np.where(z > hf, profile(r / R), 0.0)
        return e, e, (e if eigenstrain == "isotropic" else np.zeros_like(e))

    sol = solve_axisymmetric(rn, zs, modulus, spec.nu, eigen)
    # a plain dict (not a MappingProxy): the result must pickle for the process-pool catalogue
    faces = {"strain_limiting": _face(*sol.trace(0.0)[::2]),
             "channelled": _face(*sol.trace(zs[-1])[::2])}
    neutral = _face(*sol.trace(zn_line)[::2])
    r, _, uz = sol.trace(0.0)
    uz = uz - uz[-1]
    for a in (r, uz):
        a.setflags(write=False)
    sl = faces["strain_limiting"]
    return FEResult(
        phi_deg=neutral.phi_deg, dome_height_mm=sl.dome_height_mm,
        cavity_volume_ml=sl.cavity_volume_ml, faces=faces, neutral_plane=neutral,
        z_neutral_mm=float(zn_line), mesh_size_mm=h, dofs=sol.dofs, elements=sol.elements,
        elapsed_s=time.perf_counter() - t0, r_mm=r, u_z_mm=uz)


# --- where the composite plate is good enough ---------------------------------------------------
def fe_band(spec, profile=None) -> float:
    """The largest thickness ratio H/R (H = h_s + h_f) up to which the composite plate's phi,
    dome height and cavity volume were measured within 5 % of this FE, for ``spec``'s kind of
    design: disk or annulus, and a misfit that vanishes at the free edges (every calibrated
    triangle and printed fit) or reaches them (uniform, or a table whose edge value exceeds
    FE_BAND_EDGE_LOADED_FRACTION of its peak), at the swimmer's film ratio h_f/h_s = 1/9 or at
    >= 1/3 (wider). Source: the map of benchmarks/model_fe.py (docs/model-fe.md),
    FE_BAND_MAX_H_OVER_R*. Both tiers are linear: independent of the strain.

    Design is outside composite's 5 % band when (h_s + h_f) / R > fe_band(spec).
    """
    if profile is None:
        from moldgen.spec.profiles import profile_for_spec

        profile = profile_for_spec(spec)
    _, e0, e1 = profile.segments(spec.rin)
    peak = float(max(np.max(np.abs(e0)), np.max(np.abs(e1))))
    edge = abs(float(e1[-1]))
    if spec.is_annulus:
        edge = max(edge, abs(float(e0[0])))
    loaded = peak > 0 and edge > FE_BAND_EDGE_LOADED_FRACTION * peak
    key = ("edge_loaded" if loaded else "edge_free") + ("_annulus" if spec.is_annulus else "_disk")
    thick = spec.h_f / spec.h_s >= FE_BAND_THICK_FILM_RATIO - 1e-12
    return (FE_BAND_MAX_H_OVER_R_THICK_FILM if thick else FE_BAND_MAX_H_OVER_R)[key]
