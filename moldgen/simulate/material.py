"""Nearly incompressible hyperelastic silicone: the energy families, their stress and tangent,
their homogeneous responses, Drucker stability, and the named materials.

Mixed u/p energy W(F) = W_dev(Fbar) + p (J - 1) - p^2 / (2 K) (``p`` the pressure field of the
FE, ``K`` the bulk modulus), Fbar = J^(-1/3) F. Deviatoric families (``Material.model``):

- ``yeoh``: W = sum_i C_i0 (I1bar - 3)^i, ``c`` = (C10[, C20[, C30]]); with C10 alone it is the
  neo-Hookean solid (mu = 2 C10);
- ``gent``: W = -(mu Jm / 2) ln(1 - (I1bar - 3) / Jm), ``c`` = (mu,), ``shape`` = (Jm,);
- ``ogden``: W = sum_i (mu_i / alpha_i) (lbar1^alpha_i + lbar2^alpha_i + lbar3^alpha_i - 3),
  ``c`` = (mu_1, ..., mu_N), ``shape`` = (alpha_1, ..., alpha_N); mu0 = sum mu_i alpha_i / 2.

``c`` holds the moduli only (kPa; the FE scales them per element by E_f/E_s), ``shape`` the
dimensionless constants that do not scale. The I1 family shares one stress/tangent code given
dW/dI1bar and d2W/dI1bar2; Ogden uses the spectral decomposition of C = F^T F with the
coincident-eigenvalue limits of the divided differences (exact at F = I).

Arrays: F has shape (3, 3, ...) -- the trailing axes are elements and quadrature points --
and the tangent (3, 3, 3, 3, ...). numpy only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError

#: Yeoh (C10, C20, C30) of Ecoflex 00-50, kPa: least squares (non-negative constants) of the
#: incompressible uniaxial nominal stress on 0-100 % engineering strain of Marechal et al.'s Soft
#: Robotics Materials Database, ASTM D412 pull-to-failure (tests/data/ecoflex_0050_uniaxial.csv,
#: see tests/data/SOURCE.md; tests/test_simulate_material.py re-fits it). The unconstrained
#: three-term fit gives C30 = -0.156 kPa, which makes the energy lose convexity near I1 = 10
#: (uniaxial stretch ~3.1, reached in a ballooning channel), so the sign is constrained: the
#: optimum then has C30 = 0. RMS residual 0.69 kPa on stresses up to 41 kPa.
ECOFLEX_0050_YEOH_KPA = (10.269, 0.3908, 0.0)
ECOFLEX_0050_YEOH_SOURCE = ("Yeoh fit (0-100 % strain) to Marechal et al., Soft Robotics "
                            "Materials Database, Ecoflex 00-50 ASTM D412 uniaxial data (ODbL/DbCL)")
#: Fits over the WHOLE Marechal et al. Ecoflex 00-50 uniaxial curve (engineering strain
#: 4.5-1641 %, to failure; tests/data/ecoflex_0050_uniaxial.csv, ODbL/DbCL, see SOURCE.md):
#: name -> (family, moduli kPa, shape constants, max stretch of the fit, source). Produced by
#: moldgen.simulate.fit.fit (relative least squares, stability bounds) on every row with a
#: positive stress; tests/test_simulate_material.py refits them, docs/make_material.py
#: publishes their errors per strain band. Attribution (ODbL): "Contains information from the
#: Soft Robotics Materials Database, which is made available under the Open Database License;
#: its contents under the Database Contents License."
_MARECHAL_FULL = ("Marechal et al., Soft Robotics Materials Database, Ecoflex 00-50 ASTM D412 "
                  "uniaxial curve to failure (ODbL/DbCL)")
ECOFLEX_0050_FITS: dict = {
    "marechal-ogden2": ("ogden", (14.9044, 1.26378), (2.28453, 3.46872), 17.40909,
                        "Ogden N=2 fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
    "marechal-yeoh-full": ("yeoh", (12.5917, 0.091492), (), 17.40909,
                           "Yeoh fit (4.5-1641 % strain; C30 at its stability bound 0) to "
                           + _MARECHAL_FULL),
    "marechal-gent": ("gent", (33.4815,), (375.317,), 17.40909,
                      "Gent fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
    "marechal-neohookean-full": ("yeoh", (18.8508,), (), 17.40909,
                                 "neo-Hookean fit (4.5-1641 % strain) to " + _MARECHAL_FULL),
}
#: Neo-Hookean shear modulus of the same data and range, kPa (least squares).
ECOFLEX_0050_NH_MU_KPA = 22.41
ECOFLEX_0050_NH_SOURCE = "neo-Hookean fit (0-100 % strain) to the same Marechal et al. data"
#: SOROTOKI's Ecoflex 00-50 sample material (BJCaasenbrood/SorotokiCode,
#: src/fem/materials/samples/Ecoflex0050.m): Yeoh C1 = 0.0145 MPa, C2 = 0.0001 MPa, C3 = 0.
SOROTOKI_ECOFLEX_0050_YEOH_KPA = (14.5, 0.1, 0.0)
SOROTOKI_ECOFLEX_0050_SOURCE = "SOROTOKI Ecoflex0050 sample material (Yeoh C1 = 14.5 kPa)"
#: Smooth-On TDS: 100 % modulus 12 psi = 82.7 kPa as a neo-Hookean whose uniaxial nominal
#: stress at stretch 2 is 82.7 kPa: mu (2 - 1/4) = 82.7 -> mu = 47.3 kPa (about 2x the data).
SMOOTH_ON_TDS_NH_SOURCE = ("neo-Hookean matched to the Smooth-On TDS 100 % modulus (82.7 kPa "
                           "at stretch 2: mu = 47.3 kPa)")
#: Bulk/shear modulus ratio of the mixed u/p formulation: silicone rubbers have K ~ 1 GPa and
#: mu ~ 20 kPa (K/mu ~ 1e4-1e5, incompressible for all purposes here); 1e3 keeps J - 1 below
#: ~1e-3 at the pressures of interest while the Newton system stays well conditioned.
SIM_BULK_RATIO = 1000.0

MODELS = ("yeoh", "gent", "ogden")
#: The three homogeneous incompressible tests: principal stretches (l, l2(l), l3(l)).
MODES = ("uniaxial", "equibiaxial", "planar")


@dataclass(frozen=True)
class Material:
    """A hyperelastic material: ``model`` (see the module docstring), moduli ``c`` in kPa,
    dimensionless ``shape`` constants, the ``source`` of the constants and ``max_stretch``,
    the uniaxial stretch at the end of the fitted range (the simulation stops a face there)."""

    name: str
    c: tuple[float, ...]
    source: str
    #: bulk modulus K as a multiple of the initial shear modulus mu0
    bulk_ratio: float = SIM_BULK_RATIO
    model: str = "yeoh"
    shape: tuple[float, ...] = ()
    max_stretch: float = C.SIM_MAX_SURFACE_STRETCH

    def __post_init__(self):
        if self.model not in MODELS:
            raise SpecError("material model", self.model, "one of " + ", ".join(MODELS))
        n, m = len(self.c), len(self.shape)
        ok = {"yeoh": 1 <= n <= 3 and m == 0, "gent": n == 1 and m == 1,
              "ogden": 1 <= n <= 3 and m == n}[self.model]
        if not ok:
            raise SpecError("material constants", f"{self.model} c={self.c} shape={self.shape}",
                            "yeoh: 1-3 moduli; gent: mu and Jm; ogden: N = 1-3 (mu_i, alpha_i)")
        if not (self.max_stretch > 1.0):
            raise SpecError("material fitted range", self.max_stretch, "a stretch > 1")

    # --- description -----------------------------------------------------------------------
    @property
    def label(self) -> str:
        if self.model == "yeoh":
            return "neo-Hookean" if not any(self.c[1:]) else "Yeoh"
        return {"gent": "Gent", "ogden": f"Ogden N={len(self.c)}"}[self.model]

    def constants(self) -> dict[str, float]:
        """Named constants (moduli in kPa)."""
        if self.model == "yeoh":
            return {f"C{i + 1}0": float(v) for i, v in enumerate(self.c)}
        if self.model == "gent":
            return {"mu": float(self.c[0]), "Jm": float(self.shape[0])}
        out = {}
        for i, (mu, a) in enumerate(zip(self.c, self.shape), 1):
            out[f"mu{i}"], out[f"alpha{i}"] = float(mu), float(a)
        return out

    def describe(self) -> str:
        consts = ", ".join(f"{k} = {v:.4g}" for k, v in self.constants().items())
        return f"{self.label}, {consts} (moduli kPa)"

    @property
    def mu0(self) -> float:
        """Initial shear modulus, kPa."""
        if self.model == "yeoh":
            return 2.0 * self.c[0]
        if self.model == "gent":
            return float(self.c[0])
        return 0.5 * float(sum(m * a for m, a in zip(self.c, self.shape)))

    @property
    def bulk(self) -> float:
        return self.bulk_ratio * self.mu0

    @property
    def fitted_range(self) -> dict:
        return {"max_stretch": self.max_stretch,
                "max_strain_percent": 100.0 * (self.max_stretch - 1.0),
                "mode": "uniaxial"}

    def scaled(self, factor: float) -> "Material":
        """The same material with every modulus times ``factor`` (E_f/E_s of the spec)."""
        return Material(self.name, tuple(factor * x for x in self.c), self.source,
                        self.bulk_ratio, self.model, self.shape, self.max_stretch)

    def to_dict(self) -> dict:
        return {"name": self.name, "model": self.label, "family": self.model,
                "constants_kpa": self.constants(), "mu0_kpa": self.mu0,
                "bulk_modulus_kpa": self.bulk, "fitted_range": self.fitted_range,
                "source": self.source}

    # --- energy derivatives of the I1 family -----------------------------------------------
    def _dW(self, x, c):
        """dW/dI1bar and d2W/dI1bar2 at x = I1bar - 3 (moduli ``c`` may be arrays)."""
        if self.model == "yeoh":
            c = tuple(c) + (0.0,) * (3 - len(c))
            dW = c[0] + 2.0 * c[1] * x + 3.0 * c[2] * x * x
            d2W = 2.0 * c[1] + 6.0 * c[2] * x
            return dW, d2W
        Jm = self.shape[0]
        mu = c[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.where(x < Jm, Jm / (Jm - x), np.nan)   # locked chains: no state
        return 0.5 * mu * q, 0.5 * mu * q * q / Jm

    # --- homogeneous incompressible responses ------------------------------------------------
    def nominal_stress(self, mode: str, stretch):
        """Nominal (first Piola) stress along the stretch of an incompressible homogeneous
        ``mode`` (uniaxial, equibiaxial, planar), kPa."""
        lam = np.asarray(stretch, dtype=float)
        if self.model == "ogden":
            k = {"uniaxial": 0.5, "equibiaxial": 2.0, "planar": 1.0}[mode]
            return sum(m * (lam ** (a - 1.0) - lam ** (-k * a - 1.0))
                       for m, a in zip(self.c, self.shape))
        x = {"uniaxial": lam * lam + 2.0 / lam - 3.0,
             "equibiaxial": 2.0 * lam * lam + lam ** -4 - 3.0,
             "planar": lam * lam + lam ** -2 - 2.0}[mode]
        g = {"uniaxial": lam - lam ** -2, "equibiaxial": lam - lam ** -5,
             "planar": lam - lam ** -3}[mode]
        return 2.0 * self._dW(x, self.c)[0] * g

    def uniaxial_nominal_stress(self, stretch):
        """Nominal (engineering) stress of incompressible uniaxial tension, kPa."""
        return self.nominal_stress("uniaxial", stretch)

    def drucker_hessian(self, e1, e2):
        """Hessian of the incompressible energy in the principal log strains (e1, e2,
        e3 = -e1 - e2): d(tau) : d(eps) = de . H . de, so Drucker stability is H positive
        definite. Returns (H11, H12, H22)."""
        e1, e2 = np.broadcast_arrays(np.asarray(e1, float), np.asarray(e2, float))
        e3 = -e1 - e2
        if self.model == "ogden":
            H11 = sum(m * a * (np.exp(a * e1) + np.exp(a * e3)) for m, a in zip(self.c, self.shape))
            H22 = sum(m * a * (np.exp(a * e2) + np.exp(a * e3)) for m, a in zip(self.c, self.shape))
            H12 = sum(m * a * np.exp(a * e3) for m, a in zip(self.c, self.shape))
            return H11, H12, H22
        E1, E2, E3 = np.exp(2 * e1), np.exp(2 * e2), np.exp(2 * e3)
        dW, d2W = self._dW(E1 + E2 + E3 - 3.0, self.c)
        g1, g2 = 2 * (E1 - E3), 2 * (E2 - E3)
        return (d2W * g1 * g1 + dW * 4 * (E1 + E3), d2W * g1 * g2 + dW * 4 * E3,
                d2W * g2 * g2 + dW * 4 * (E2 + E3))

    def stability(self, beyond: float = 2.0, n: int = 600) -> dict:
        """Drucker stability (H positive definite) and d(nominal stress)/d(stretch) > 0 of the
        three homogeneous modes, in tension and compression.

        The fitted range of a mode is its states with I1 up to that of the fitted uniaxial
        stretch (the data's reach in strain); ``beyond`` extends the check to the I1 of
        ``beyond`` times that stretch. Per mode: ``first_unstable`` (the unstable stretch
        nearest 1, tension or compression; None if none in the checked range), and
        ``stable`` (over the fitted range of every mode) and ``stable_beyond``."""
        l_fit = self.max_stretch
        i1_fit = l_fit ** 2 + 2.0 / l_fit
        lb = beyond * l_fit
        i1_far = lb ** 2 + 2.0 / lb
        out: dict = {"i1_fitted": float(i1_fit), "i1_checked": float(i1_far)}
        stable = stable_far = True
        for mode in MODES:
            # tension and compression stretches of this mode up to I1 = i1_far
            lam = np.concatenate([np.geomspace(1.0 / lb, 1.0, n)[:-1], np.geomspace(1.0, lb, n)])
            e = np.log(lam)
            e1, e2 = {"uniaxial": (e, -e / 2), "equibiaxial": (e, e), "planar": (e, 0 * e)}[mode]
            i1 = np.exp(2 * e1) + np.exp(2 * e2) + np.exp(-2 * (e1 + e2))
            keep = i1 <= i1_far
            lam, e1, e2, i1 = lam[keep], e1[keep], e2[keep], i1[keep]
            with np.errstate(all="ignore"):
                H11, H12, H22 = self.drucker_hessian(e1, e2)
                P = self.nominal_stress(mode, lam)
            good = (H11 > 0) & (H11 * H22 - H12 * H12 > 0) & np.isfinite(H11)
            dP = np.diff(P)
            good[1:] &= dP > 0
            good[:-1] &= dP > 0
            bad = ~good
            first = float(lam[bad][np.argmin(np.abs(e1[bad]))]) if bad.any() else None
            in_fit = bool(np.any(bad & (i1 <= i1_fit)))
            stable &= not in_fit
            stable_far &= not bad.any()
            out[mode] = {"first_unstable_stretch": first,
                         "stable_fitted_range": not in_fit}
        out["stable"] = bool(stable)
        out["stable_beyond"] = bool(stable_far)
        return out

    # --- stress and tangent for the FE -----------------------------------------------------
    def stress_tangent(self, F, c, p):
        """First Piola stress P and tangent A = dP/dF of the mixed energy at fixed p, with
        moduli ``c`` (scalars or arrays broadcastable to F's trailing shape, per element).
        Also returns J and cof(F) = J F^-T (the p-coupling)."""
        if self.model == "ogden":
            Pd, Ad, J, FiT = _ogden_dev(F, c, self.shape)
        else:
            Pd, Ad, J, FiT = _i1_dev(F, lambda x: self._dW(x, c))
        cof = J * FiT
        dcof = J * (np.einsum("ij...,kl...->ijkl...", FiT, FiT)
                    - np.einsum("il...,kj...->ijkl...", FiT, FiT))
        return Pd + p * cof, Ad + p * dcof, J, cof

    def tangent_sin_axi(self, F5, c, p):
        """The tangent between the four components r-Theta, z-Theta, Theta-r, Theta-z (in this
        order; (4, 4, ...)) at an axisymmetric F given by ``F5``: what a non-axisymmetric
        perturbation (moldgen.simulate.stability) adds to :meth:`stress_tangent_axi`'s five.
        Equal to the general path's components (closed forms, no 3x3 linear algebra)."""
        if self.model == "ogden":
            As = _ogden_axi(F5, c, self.shape, sin=True)[3]
        else:
            As = _i1_sin(F5, lambda x: self._dW(x, c))
        return As + p * _sin_coupling(F5)

    def stress_tangent_axi(self, F5, c, p):
        """:meth:`stress_tangent` of an axisymmetric F = [[F_rr, F_rz, 0], [F_zr, F_zz, 0],
        [0, 0, F_tt]], given as its five components ``F5`` (5, ...) in the order rr, rz, zr,
        zz, tt: returns P5 (5, ...), A5 (5, 5, ...) (the tangent between those components;
        the others do not enter an axisymmetric FE), J and cof5. Equal to the general path's
        components to rounding (away from coincident eigenvalues of C, where both use the
        coincident limit, to its O(gap) accuracy); closed forms, no 3x3 linear algebra."""
        if self.model == "ogden":
            Pd, Ad, J = _ogden_axi(F5, c, self.shape)
        else:
            Pd, Ad, J = _i1_axi(F5, lambda x: self._dW(x, c))
        cof, dcof = _cof_axi(F5)
        return Pd + p * cof, Ad + p * dcof, J, cof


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
    """:func:`_i1_dev` in the five axisymmetric components: (P5, A5, J)."""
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
    """:func:`_ogden_dev` in the five axisymmetric components: (P5, A5, J).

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


def stress_tangent(F, c, p):
    """The Yeoh stress/tangent of ``c`` = (C10, C20, C30) (kept for callers of 0.1.x):
    equal to ``Material(..., c).stress_tangent(F, c, p)``."""
    return _YEOH_PROTO.stress_tangent(F, c, p)


_YEOH_PROTO = Material("yeoh", (1.0, 0.0, 0.0), "stress_tangent prototype")


def _named() -> dict[str, Material]:
    fitted = ECOFLEX_0050_FITS
    table = {}
    for name, (model, c, shape, max_stretch, source) in fitted.items():
        table[name] = Material(name, tuple(c), source, model=model, shape=tuple(shape),
                               max_stretch=max_stretch)
    table.update({
        # 0.1.x: fitted on 0-100 % strain (max_stretch 2, the 0.1.x stop criterion)
        "marechal-yeoh": Material("marechal-yeoh", ECOFLEX_0050_YEOH_KPA,
                                  ECOFLEX_0050_YEOH_SOURCE),
        "marechal-neohookean": Material("marechal-neohookean",
                                        (ECOFLEX_0050_NH_MU_KPA / 2, 0.0, 0.0),
                                        ECOFLEX_0050_NH_SOURCE),
        "sorotoki-yeoh": Material("sorotoki-yeoh", SOROTOKI_ECOFLEX_0050_YEOH_KPA,
                                  SOROTOKI_ECOFLEX_0050_SOURCE),
        "smooth-on-tds": Material("smooth-on-tds", (C.ECOFLEX_0050_E_KPA / (2 * 1.75), 0.0, 0.0),
                                  SMOOTH_ON_TDS_NH_SOURCE),
    })
    return table


MATERIALS: dict[str, Material] = _named()
DEFAULT_MATERIAL = C.ECOFLEX_0050_DEFAULT_FIT


def material(name: str) -> Material:
    """A named material or a material TOML file (:func:`load_material`)."""
    return load_material(name)


# --- material.toml ---------------------------------------------------------------------------
#: The keys of a material file's [material] table.
TOML_KEYS = ("name", "model", "constants", "units", "max_stretch", "source", "bulk_ratio")


def to_toml(mat: Material, extra: dict | None = None) -> str:
    """A ``material.toml`` that :func:`load_material` reads back to ``mat`` (floats written with
    repr, so exactly). ``extra`` adds a [fit] table of scalars/strings (not read back)."""
    def q(v: str) -> str:
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = ["# moldgen material file: --material FILE (simulate, predict, design, build)",
             "[material]", f"name = {q(mat.name)}", f"model = {q(mat.model)}",
             'units = "kPa"', f"max_stretch = {mat.max_stretch!r}",
             f"bulk_ratio = {mat.bulk_ratio!r}", f"source = {q(mat.source)}",
             "", "[material.constants]"]
    lines += [f"{k} = {v!r}" for k, v in mat.constants().items()]
    if extra:
        lines += ["", "[fit]"]
        for k, v in extra.items():
            val = q(v) if isinstance(v, str) else v if isinstance(v, int) else repr(float(v))
            lines.append(f"{k} = {val}")
    return "\n".join(lines) + "\n"


def _finite(v: int | float) -> bool:
    """A finite float, or an int a float can hold (TOML integers have any number of digits)."""
    try:
        return bool(np.isfinite(float(v)))
    except OverflowError:
        return False


def _from_table(t: dict, where: str) -> Material:
    def bad(what, value, allowed):
        return SpecError(f"--material {where}: {what}", value, allowed)

    unknown = sorted(set(t) - set(TOML_KEYS))
    if unknown:
        raise bad("key", unknown[0], "one of " + ", ".join(TOML_KEYS))
    model = t.get("model")
    if model not in MODELS:
        raise bad("model", model, "one of " + ", ".join(MODELS))
    if t.get("units", "kPa") != "kPa":
        raise bad("units", t.get("units"), '"kPa"')
    consts = t.get("constants")
    if not isinstance(consts, dict) or not consts:
        raise bad("constants", consts, "a [material.constants] table")
    for k, v in consts.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise bad(f"constants.{k}", v, "a finite number")
    names = {"yeoh": [f"C{i}0" for i in (1, 2, 3)], "gent": ["mu", "Jm"],
             "ogden": [f"{p}{i}" for i in (1, 2, 3) for p in ("mu", "alpha")]}[model]
    extra = sorted(set(consts) - set(names))
    if extra:
        raise bad("constant", extra[0], f"{model} constants " + ", ".join(names))
    if model == "yeoh":
        n = max(i for i in (1, 2, 3) if f"C{i}0" in consts) if "C10" in consts else 0
        if n == 0:
            raise bad("constants", sorted(consts), "C10 (and optionally C20, C30)")
        c, shape = tuple(float(consts.get(f"C{i}0", 0.0)) for i in range(1, n + 1)), ()
        if c[0] <= 0:
            raise bad("constants.C10", c[0], "> 0")
    elif model == "gent":
        if set(consts) != {"mu", "Jm"}:
            raise bad("constants", sorted(consts), "mu and Jm")
        c, shape = (float(consts["mu"]),), (float(consts["Jm"]),)
        if c[0] <= 0 or shape[0] <= 0:
            raise bad("constants", consts, "mu > 0 and Jm > 0")
    else:
        n = len(consts) // 2
        want = [f"{p}{i}" for i in range(1, n + 1) for p in ("mu", "alpha")]
        if sorted(consts) != sorted(want):
            raise bad("constants", sorted(consts), "mu1, alpha1[, mu2, alpha2[, mu3, alpha3]]")
        c = tuple(float(consts[f"mu{i}"]) for i in range(1, n + 1))
        shape = tuple(float(consts[f"alpha{i}"]) for i in range(1, n + 1))
    try:
        max_stretch = float(t.get("max_stretch", C.SIM_MAX_SURFACE_STRETCH))
        bulk_ratio = float(t.get("bulk_ratio", SIM_BULK_RATIO))
    except (TypeError, ValueError, OverflowError):  # OverflowError: a 400-digit integer
        raise bad("max_stretch/bulk_ratio", (t.get("max_stretch"), t.get("bulk_ratio")),
                  "numbers") from None
    if not (max_stretch > 1.0 and np.isfinite(max_stretch)):
        raise bad("max_stretch", max_stretch, "a stretch > 1 (the end of the fitted range)")
    if not bulk_ratio > 1.0:
        raise bad("bulk_ratio", bulk_ratio, "> 1")
    mat = Material(str(t.get("name", "material-file")), c, str(t.get("source", where)),
                   bulk_ratio, model, shape, max_stretch)
    if not mat.mu0 > 0:
        raise bad("constants", consts, "an initial shear modulus mu0 > 0")
    return mat


def load_material(name_or_path) -> Material:
    """A named material (``MATERIALS``) or a ``material.toml`` file ([material] table: model,
    units = "kPa", max_stretch, source, [material.constants]). Bad input: SpecError naming
    --material."""
    import os

    if isinstance(name_or_path, Material):
        return name_or_path
    key = str(name_or_path)
    if key in MATERIALS:
        return MATERIALS[key]
    if not (key.endswith(".toml") or os.sep in key or os.path.exists(key)):
        raise SpecError("--material", key, "one of " + ", ".join(MATERIALS)
                        + " or a material TOML file")
    from moldgen.spec.tomlfile import read_toml

    if not os.path.exists(key):
        raise SpecError("--material", key, "a named material or an existing TOML file")
    data = read_toml(key, "--material")  # unreadable, not UTF-8, not TOML: one line
    table = data.get("material")
    if not isinstance(table, dict):
        raise SpecError("--material", key, "a TOML file with a [material] table")
    return _from_table(table, key)
