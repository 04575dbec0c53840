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

This module is the tier: the design's mesh lines, materials and misfit, the solve, the result.
The mesh lines are :mod:`.fe_mesh`, the weak forms and the solve :mod:`.fe_axisym`, and where
the composite plate stays within 5 % of this tier :mod:`.fe_band`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

import numpy as np

from moldgen.errors import MoldgenError, SpecError
from moldgen.model.fe_axisym import solve_axisymmetric
from moldgen.model.fe_mesh import r_lines, z_lines

#: Default element size as a fraction of the plate thickness H = h_s + h_f (0.5 mm at H = 10 mm),
#: from the measured convergence against time (benchmarks/model_fe.py, docs/model-fe.md): on
#: the swimmer the neutral-plane rim slope is within ~0.2 % of the finest mesh there (0.7 % at
#: H/10), face height and volume within ~1e-4, at well under a second per design (H/40 costs
#: ~5-8x more).
FE_MESH_SIZE_OVER_H = 0.05
#: Largest FE system solved (unknowns): the direct sparse solve grows faster than linearly --
#: 92,478 unknowns took 43 s on the shared 2-core machine (docs/model-fe.md, H/80) -- so a
#: design this far beyond (e.g. R = 1000 mm on a 1 mm plate) stops with a clear message
#: instead of running for many minutes or exhausting memory.
FE_MAX_DOFS = 200_000

FACES = ("strain_limiting", "channelled")


class FEMeshTooLargeError(MoldgenError):
    """The requested FE mesh would exceed FE_MAX_DOFS unknowns."""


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


def neutral_axis(h_s: float, h_f: float, E_f: float, E_s: float) -> float:
    """Height of the composite plate's neutral axis above the bottom face, mm (the reference
    surface of moldgen.model.closed_form.curvature_factor_composite)."""
    return (E_f * h_f * 0.5 * h_f + E_s * h_s * (h_f + 0.5 * h_s)) / (E_f * h_f + E_s * h_s)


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
