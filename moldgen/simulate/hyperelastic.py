"""Nearly incompressible hyperelastic silicone: the :class:`Material` record -- the energy
families, their homogeneous responses, Drucker stability, and their stress and tangent for the FE
(through the kernels of :mod:`.constitutive` and :mod:`.constitutive_axi`). The named materials
and the resolution of ``--material`` are :mod:`.material`'s, the material file
:mod:`.material_file`'s.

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
from moldgen.simulate.constitutive import _i1_dev, _ogden_dev
from moldgen.simulate.constitutive_axi import _cof_axi, _i1_axi, _i1_sin, _ogden_axi, _sin_coupling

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
