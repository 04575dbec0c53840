r"""Large rotation of the axisymmetric bilayer plate (small strain), solved as a BVP.

Laminate
--------
The bilayer is reduced about its neutral plane z_n (where, for equal nu, stretching and bending
decouple): membrane stiffness A = sum E_k' h_k, bending stiffness D (about z_n), and from the
misfit eps(r/R) of the channelled layer an eigen-membrane strain eps_m = E_s h_s eps / sum E_k h_k
and an eigen-curvature m = c eps (c = :func:`~moldgen.model.closed_form.curvature_factor_composite`,
the composite model's constant), so that

    N_s = A[(e_s + nu e_th) - (1+nu) eps_m],   M_s = D[(k_s + nu k_th) - m]   (and s <-> th).

Reissner kinematics (``formulation="reissner"``)
-------------------------------------------------
Material radius rho of the flat reference surface; deformed radius r(rho), height z(rho), rotation
beta of the tangent (beta > 0: the surface falls outward, the dome of an expanding top layer):
r' = (1+e_s) cos beta, z' = -(1+e_s) sin beta, e_th = r/rho - 1, k_s = beta', k_th = sin beta/rho
(exact trigonometry; strains small, so the linear laminate law holds). Stationarity of the energy
with the kinematic constraints carried by multipliers H, V (horizontal and vertical force per unit
reference circumference) gives

    N_s = H cos beta - V sin beta
    (rho H)'   = N_th + p r z'          (p: pressure on the bottom face, a follower load)
    (rho V)'   = -p r r'
    (rho M_s)' = M_th cos beta + rho (1+e_s)(H sin beta + V cos beta).

(In the small-rotation limit the last line is (r M_r)' - M_th - r N_r psi = r V with psi = -w'.)
Free inner edge (or a regular centre) and a rim with M_s = H = 0 and z = 0: without pressure that
is the free plate (V = 0), with pressure it is the simply supported rim (the reaction is V(R)).

Föppl-von Kármán (``formulation="fvk"``)
-----------------------------------------
Independent variables and kinematics: radial displacement u(r) of the neutral plane, slope
psi = -w', e_r = u' + psi^2/2, e_th = u/r, k_r = psi', k_th = psi/r, (r N_r)' = N_th,
(r M_r)' = M_th + r (N_r psi + V), (r V)' = -p r (dead load). ``linear=True`` drops the two
nonlinear terms: the linear Kirchhoff plate (used for pressure on an annulus and in tests).

Numerics: x = rho/R; one collocation sub-interval per profile segment (eps is linear on each,
jumps at breakpoints are exact), stacked for ``scipy.integrate.solve_bvp`` with continuity at the
interfaces; a disk starts at x = LARGE_DISK_X0 with regularity (beta' = beta/x, r' = r/x); the
misfit (and pressure) scale is ramped by load continuation, halving the step on failure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from moldgen.errors import MoldgenError
from moldgen.model import closed_form as cf

#: A disk's BVP starts at r = LARGE_DISK_X0 * R with regularity conditions (beta' = beta/r,
#: r' = r/rho) instead of at the singular centre: the conditions hold to O(x0^2) = 1e-8 relative,
#: far below the collocation tolerance.
LARGE_DISK_X0 = 1e-4
#: Collocation tolerance of solve_bvp (relative residual and boundary conditions). 1e-6 keeps the
#: discretisation error of phi ~1e-7 relative (tests: large -> composite to 1e-3 at strain 1e-3
#: and its O(strain^2) rate), at ~0.1-0.3 s per design.
LARGE_BVP_TOL = 1e-6
#: First load-continuation step (fraction of the misfit): a quarter of the paper's 0.2 strain is a
#: rim rotation of a few degrees, where Newton converges from the flat plate; the step grows 1.5x
#: after every success and halves after a failure, down to LARGE_MIN_STEP.
LARGE_FIRST_STEP = 0.25
LARGE_MIN_STEP = 1.0 / 512
#: Profile segments shorter than this (in r/R) are dropped by the large tier: they carry no misfit
#: integral (< 1e-12 x the peak) and a collocation interval of that size only spoils the
#: conditioning; 1e-12 is far above the 1e-17 left by a peak clamped onto an edge.
LARGE_MIN_SEGMENT = 1e-12

FORMULATIONS = ("reissner", "fvk")


class LargeModelError(MoldgenError):
    """The large-rotation BVP did not converge (names the design and the load reached)."""


@dataclass(frozen=True)
class Laminate:
    """Stiffness of the bilayer about its neutral plane. E in kPa, lengths mm: A in kPa mm (=
    N/m), D in kPa mm^3 (= 1e-3 N mm)."""

    A: float
    D: float
    z_n: float              #: neutral plane above the bottom (strain-limiting) face, mm
    c: float                #: eigen-curvature per unit misfit, 1/mm (composite model)
    membrane: float         #: eigen-membrane strain per unit misfit

    @property
    def h_equivalent(self) -> float:
        """Thickness of the homogeneous plate with the same D/A, mm."""
        return math.sqrt(12.0 * self.D / self.A)


def laminate(spec) -> Laminate:
    """The stack as built (moldgen.spec.construction; the sheet a membrane ply) about its neutral
    plane (:func:`~moldgen.model.closed_form.stack_moments`)."""
    nu = spec.nu
    EA, z_n, D, _ = cf.stack_moments(spec.h_s, spec.h_f, spec.E_f, spec.E_s, *cf.stack_args(spec))
    EA, z_n, D = float(EA), float(z_n), float(D)
    return Laminate(A=EA / (1.0 - nu * nu), D=D / (1.0 - nu * nu), z_n=z_n,
                    c=cf.spec_curvature_factor("composite", spec),
                    membrane=spec.E_s * spec.h_s / EA)


@dataclass(frozen=True)
class LargeResult:
    """Solution on the reference surface. Angles rad, lengths mm, volume mL, pressure kPa."""

    formulation: str
    phi_rad: float              #: beta(R) (Reissner) or psi(R) (FvK): the rim rotation
    dome_height_mm: float       #: z at the centre (disk) or inner edge (annulus)
    cavity_volume_ml: float     #: int 2 pi r z dr over the deformed surface
    rim_u_r_mm: float           #: radial displacement of the rim (reference surface)
    pressure_kpa: float
    x: np.ndarray = field(repr=False)     #: material r/R of the samples
    z_mm: np.ndarray = field(repr=False)
    r_mm: np.ndarray = field(repr=False)  #: deformed radius of the samples
    rot_rad: np.ndarray = field(repr=False)
    n_nodes: int = 0
    steps: int = 0

    @property
    def phi_deg(self) -> float:
        return math.degrees(self.phi_rad)


_NS = 7  # states per segment


def _rhs_reissner(x, y, mh, em, lam, nu, ph):
    beta, P, r, G, z, W, _ = y
    sb, cb = np.sin(beta), np.cos(beta)
    H, V = G / x, W / x
    e_th = r / x - 1.0
    Ns = H * cb - V * sb
    e_s = Ns / lam - nu * e_th + (1.0 + nu) * em
    db = P / x - nu * sb / x + mh
    Mth = sb / x + nu * db - mh
    st = 1.0 + e_s
    Nth = lam * (e_th + nu * e_s - (1.0 + nu) * em)
    dr, dz = st * cb, -st * sb
    return np.array([db, Mth * cb + x * st * (H * sb + V * cb), dr, Nth + ph * r * dz, dz,
                     -ph * r * dr, 2.0 * math.pi * r * z * dr])


def _rhs_fvk(x, y, mh, em, lam, nu, ph, linear):
    psi, P, u, G, w, W, _ = y
    Nr, V = G / x, W / x
    e_th = u / x
    e_r = Nr / lam - nu * e_th + (1.0 + nu) * em
    dpsi = P / x - nu * psi / x + mh
    Mth = psi / x + nu * dpsi - mh
    Nth = lam * (e_th + nu * e_r - (1.0 + nu) * em)
    if linear:
        du, dP = e_r, Mth + x * V
    else:
        du, dP = e_r - 0.5 * psi * psi, Mth + x * (Nr * psi + V)
    return np.array([dpsi, dP, du, Nth, -psi, -ph * x, 2.0 * math.pi * x * w])


@dataclass(frozen=True)
class _Problem:
    x0: float               # start of the first segment (disk: LARGE_DISK_X0)
    disk: bool
    a: np.ndarray           # segment starts
    h: np.ndarray           # segment lengths
    e0: np.ndarray
    e1: np.ndarray
    lam: float
    nu: float
    c_hat: float            # c R (eigen-curvature per unit misfit, dimensionless)
    em_hat: float           # eigen-membrane strain per unit misfit
    p_hat: float            # R^3 / D: dimensionless pressure per kPa
    formulation: str
    linear: bool


def _problem(spec, profile, lam_: Laminate, formulation: str, linear: bool) -> _Problem:
    x0 = spec.rin
    h, e0, e1 = profile.segments(x0)
    a = x0 + np.concatenate(([0.0], np.cumsum(h)[:-1]))
    disk = x0 == 0.0
    start = LARGE_DISK_X0 if disk else x0
    # drop segments that are (numerically) empty or, on a disk, end before the start radius
    # (a calibrated peak clamped onto the centre leaves one of length ~1e-17)
    keep = (h > LARGE_MIN_SEGMENT) & (a + h > start)
    a, h, e0, e1 = a[keep].copy(), h[keep].copy(), e0[keep].copy(), e1[keep].copy()
    if disk:  # start the first segment at LARGE_DISK_X0 (eps there by interpolation)
        t = (start - a[0]) / h[0]
        e0[0] = e0[0] + (e1[0] - e0[0]) * t
        h[0] = a[0] + h[0] - start
        a[0] = start
    R = spec.R
    return _Problem(x0=start, disk=disk, a=a, h=h, e0=e0, e1=e1, lam=lam_.A * R * R / lam_.D,
                    nu=spec.nu, c_hat=lam_.c * R, em_hat=lam_.membrane,
                    p_hat=R ** 3 / lam_.D, formulation=formulation, linear=linear)


def _make(pb: _Problem, scale: float, pressure: float):
    n = len(pb.h)
    ph = pb.p_hat * pressure
    reissner = pb.formulation == "reissner"

    def fun(t, Y):
        out = np.empty_like(Y)
        for i in range(n):
            x = pb.a[i] + pb.h[i] * t
            eps = scale * (pb.e0[i] + (pb.e1[i] - pb.e0[i]) * t)
            y = Y[_NS * i:_NS * (i + 1)]
            if reissner:
                d = _rhs_reissner(x, y, pb.c_hat * eps, pb.em_hat * eps, pb.lam, pb.nu, ph)
            else:
                d = _rhs_fvk(x, y, pb.c_hat * eps, pb.em_hat * eps, pb.lam, pb.nu, ph,
                             pb.linear)
            out[_NS * i:_NS * (i + 1)] = pb.h[i] * d
        return out

    def bc(ya, yb):
        res = [yb[_NS * i:_NS * (i + 1)] - ya[_NS * (i + 1):_NS * (i + 2)] for i in range(n - 1)]
        y = ya[:_NS]
        x = pb.x0
        if pb.disk:
            eps = scale * pb.e0[0]
            mh, em = pb.c_hat * eps, pb.em_hat * eps
            rot, P, rad, G, _, W, vol = y
            if reissner:
                # beta' = beta/x and r' = r/x at the (regular) centre
                d = _rhs_reissner(x, y, mh, em, pb.lam, pb.nu, ph)
                start = [d[0] - rot / x, d[2] - rad / x, W + 0.5 * ph * rad * rad, vol]
            else:
                d = _rhs_fvk(x, y, mh, em, pb.lam, pb.nu, ph, pb.linear)
                start = [d[0] - rot / x, d[2] - rad / x, W + 0.5 * ph * x * x, vol]
        else:
            start = [y[1], y[3], y[5], y[6]]          # M_s = H = V = 0 at the free inner edge
        end = yb[_NS * (n - 1):]
        res.append(np.array(start))
        res.append(np.array([end[1], end[3], end[4]]))  # M_s = H = 0, z = 0 at the rim
        return np.concatenate(res)

    return fun, bc


def _initial(pb: _Problem, t: np.ndarray) -> np.ndarray:
    n = len(pb.h)
    Y = np.zeros((_NS * n, len(t)))
    if pb.formulation == "reissner":
        for i in range(n):
            Y[_NS * i + 2] = pb.a[i] + pb.h[i] * t   # r = rho
    return Y


def _rim_and_centre(pb: _Problem, sol, R: float) -> tuple[float, float, float, float]:
    n = len(pb.h)
    end = sol.y[_NS * (n - 1):, -1]
    start = sol.y[:_NS, 0]
    if pb.formulation == "reissner":
        u_r = (end[2] - 1.0) * R
    else:
        u_r = end[2] * R
    return float(end[0]), float(start[4] * R), float(end[6] * R ** 3 / 1000.0), float(u_r)


def solve_large(spec, profile=None, *, formulation: str = "reissner", pressure_kpa: float = 0.0,
                linear: bool = False, tol: float = LARGE_BVP_TOL, n_samples: int = 101,
                max_nodes: int = 20000) -> LargeResult:
    """Solve the plate of ``spec`` (its profile at ``spec.strain``) with a uniform pressure
    ``pressure_kpa`` on the bottom face (> 0 pushes the plate up). Raises
    :class:`LargeModelError` when continuation stalls."""
    from scipy.integrate import solve_bvp

    from moldgen.spec.profiles import profile_for_spec

    if formulation not in FORMULATIONS:
        raise ValueError(formulation)
    if linear and formulation != "fvk":
        raise ValueError("linear=True is the linear Kirchhoff limit of the fvk formulation")
    prof = profile if profile is not None else profile_for_spec(spec)
    pb = _problem(spec, prof, laminate(spec), formulation, linear)
    t = np.linspace(0.0, 1.0, 21)
    Y = _initial(pb, t)
    s, step, steps = 0.0, (1.0 if linear else LARGE_FIRST_STEP), 0
    sol = None
    while s < 1.0:
        target = min(1.0, s + step)
        fun, bc = _make(pb, target, pressure_kpa * target)
        trial = solve_bvp(fun, bc, t, Y, tol=tol, bc_tol=tol, max_nodes=max_nodes)
        steps += 1
        if trial.status == 0:
            sol, s = trial, target
            t, Y = trial.x, trial.y
            step = min(step * 1.5, 1.0)
        else:
            step *= 0.5
            if step < LARGE_MIN_STEP:
                raise LargeModelError(
                    f"large-rotation model ({formulation}) did not converge for {spec.name} at "
                    f"{s:.3g} x the misfit: {trial.message}")
    assert sol is not None
    R = spec.R
    phi, height, vol, u_r = _rim_and_centre(pb, sol, R)
    xs = np.linspace(pb.x0, 1.0, n_samples)
    xs[-1] = 1.0
    seg = np.clip(np.searchsorted(pb.a + pb.h, xs, side="left"), 0, len(pb.h) - 1)
    tt = np.clip((xs - pb.a[seg]) / pb.h[seg], 0.0, 1.0)
    yy = sol.sol(tt)
    rows = _NS * seg
    cols = np.arange(len(xs))
    rot, rad, z = yy[rows, cols], yy[rows + 2, cols], yy[rows + 4, cols]
    r_def = rad * R if formulation == "reissner" else (xs + rad) * R
    for arr in (xs, rot, r_def, z):
        arr.setflags(write=False)
    zmm = z * R
    zmm.setflags(write=False)
    return LargeResult(formulation=formulation, phi_rad=phi, dome_height_mm=height,
                       cavity_volume_ml=vol, rim_u_r_mm=u_r, pressure_kpa=pressure_kpa,
                       x=xs, z_mm=zmm, r_mm=r_def, rot_rad=rot, n_nodes=len(sol.x),
                       steps=steps)
