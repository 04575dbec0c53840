"""``predict(spec)``: doming angle, dome profile and cavity volume of one design, both models."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from moldgen.model import closed_form as cf
from moldgen.spec.profiles import Profile, profile_for_spec
from moldgen.spec.designspec import EXTRA_MODEL_NAMES, LINEAR_MODEL_NAMES

#: Linear small-deflection plate theory takes rotation = slope; a warning is attached when the rim
#: slope of the reported model exceeds this (rad, ~20 deg: tan and the angle differ by 4 %).
SMALL_SLOPE_WARN_RAD = 0.35
#: Linear plate theory ignores mid-plane stretching, whose effect grows like (w/H)^2 with the
#: deflection w over the plate thickness H = h_s + h_f; once the dome height reaches half the
#: thickness it is no longer a small correction, so predictions beyond are flagged.
DOME_HEIGHT_WARN_FRACTION = 0.5
#: Points of the reported u_z(r) profile (Prediction.r_mm) from R_in to R.
PROFILE_POINTS = 101

VALIDITY = (
    "Linear small-deflection Kirchhoff plate theory (rotation = slope, so phi_deg = degrees of "
    "the rim slope; trustworthy for slopes well below ~20 deg), equal Poisson's ratio in both "
    "layers, channelled layer homogenised, free edges, no pressure load on the plate. The strain "
    "profiles are the paper's DIC fits at its 4 mL air input (peak strain ~0.2); --strain scales "
    "them linearly. 'thin' is the paper's thin-film model (Eq. 1-5, h_f << h_s); 'composite' is "
    "the same plate with the true neutral axis and both layers' stiffness.")

VALIDITY_LARGE = (
    " 'large': the same bilayer (laminate about its neutral plane: eigen-membrane strain and "
    "eigen-curvature from the profile) with large rotations and small strain (Reissner "
    "kinematics, exact trigonometry, stretching of the reference surface), solved as a BVP; its "
    "phi_deg is the rotation beta(R) of the neutral plane's tangent at the rim -- the angle a "
    "protractor measures -- and its heights/volumes are on the deformed neutral plane. Still "
    "plate theory (R/H ~ 3-4 in the paper's designs), still axisymmetric (see the bifurcation "
    "warning).")
VALIDITY_FE = (" 'fe': axisymmetric linear elasticity of the homogenised bilayer (small "
               "deflection); phi_deg is the rim slope of the composite neutral plane, height and "
               "volume on the strain-limiting face.")

MODELS = LINEAR_MODEL_NAMES             # the linear tiers, always computed (closed form)
EXTRA_TIERS = EXTRA_MODEL_NAMES         # computed only on request


@dataclass(frozen=True)
class Prediction:
    """Model output for one :class:`~moldgen.spec.designspec.DesignSpec`.

    Angles in degrees, lengths in mm, volumes in mL. ``*_thin`` is the paper's thin-film model,
    ``*_composite`` the finite-thickness bilayer; the unsuffixed values are those of ``model``.
    ``u_z`` is the height above the rim plane (u_z(R) = 0, >= 0 for expanding strain);
    ``cavity_volume_ml`` = int_{R_in}^R 2 pi r u_z dr (for an annulus it does not include the
    hole's cylinder pi R_in^2 u_z(R_in), reported as ``hole_cylinder_volume_ml``).
    """

    spec: Any
    model: str
    profile: str
    profile_description: str
    peak_r_over_R: float | None
    phi_deg_thin: float
    phi_deg_composite: float
    dome_height_mm_thin: float
    dome_height_mm_composite: float
    cavity_volume_ml_thin: float
    cavity_volume_ml_composite: float
    r_mm: np.ndarray = field(repr=False)
    u_z_mm_thin: np.ndarray = field(repr=False)
    u_z_mm_composite: np.ndarray = field(repr=False)
    warnings: tuple[str, ...] = ()
    validity: str = VALIDITY
    # --- on request only (None when not computed) ---
    phi_deg_large: float | None = None
    dome_height_mm_large: float | None = None
    cavity_volume_ml_large: float | None = None
    u_z_mm_large: np.ndarray | None = field(default=None, repr=False)
    phi_deg_fe: float | None = None
    dome_height_mm_fe: float | None = None
    cavity_volume_ml_fe: float | None = None
    fe: dict | None = field(default=None, repr=False)
    adhesion: dict | None = None
    gripper: dict | None = None
    bifurcation_ratio: float | None = None
    #: tier -> why its numbers are not a prediction (empty: valid). A tier outside its validity
    #: keeps its numbers in the JSON, with ``valid: false`` and these reasons; no summary or
    #: page shows them.
    invalid: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    def valid(self, tier: str) -> bool:
        return not self.invalid.get(tier)

    def tiers_computed(self) -> tuple[str, ...]:
        return (*MODELS, *(t for t in EXTRA_TIERS if getattr(self, f"phi_deg_{t}") is not None))

    def validity_by_tier(self) -> dict[str, dict[str, Any]]:
        """``{tier: {"valid": bool, "reasons": [...]}}`` of every computed tier."""
        return {t: {"valid": self.valid(t), "reasons": list(self.invalid.get(t, ()))}
                for t in self.tiers_computed()}

    def _pick(self, name: str):
        value = getattr(self, f"{name}_{self.model}", None)
        if value is None and name == "u_z_mm":   # fe reports no profile: the composite one
            return self.u_z_mm_composite
        return value

    @property
    def phi_deg(self) -> float:
        return self._pick("phi_deg")

    @property
    def dome_height_mm(self) -> float:
        return self._pick("dome_height_mm")

    @property
    def cavity_volume_ml(self) -> float:
        return self._pick("cavity_volume_ml")

    @property
    def u_z_mm(self) -> np.ndarray:
        return self._pick("u_z_mm")

    @property
    def hole_cylinder_volume_ml(self) -> float:
        """pi R_in^2 u_z(R_in) of the reported model (0 for a disk), mL."""
        return math.pi * self.spec.R_in ** 2 * self.dome_height_mm / 1000.0

    @property
    def composite_over_thin(self) -> float:
        """The ratio of the two models (the same for phi, height, volume and u_z)."""
        return self.phi_deg_composite / self.phi_deg_thin if self.phi_deg_thin else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """Flat, JSON-ready: the outputs, the resolved inputs, warnings and the validity note
        (plus, for the fe tier, its ``fe`` object with the two faces). Non-finite floats become
        None (strict JSON has no NaN)."""
        s = self.spec
        d = {
            "phi_deg": self.phi_deg,
            "phi_deg_thin": self.phi_deg_thin,
            "phi_deg_composite": self.phi_deg_composite,
            "dome_height_mm": self.dome_height_mm,
            "dome_height_mm_thin": self.dome_height_mm_thin,
            "dome_height_mm_composite": self.dome_height_mm_composite,
            "cavity_volume_ml": self.cavity_volume_ml,
            "cavity_volume_ml_thin": self.cavity_volume_ml_thin,
            "cavity_volume_ml_composite": self.cavity_volume_ml_composite,
            "hole_cylinder_volume_ml": self.hole_cylinder_volume_ml,
            "composite_over_thin": self.composite_over_thin,
            "model": self.model,
            "profile": self.profile,
            "profile_description": self.profile_description,
            "peak_r_over_R": self.peak_r_over_R,
            "R": s.R,
            "R_in": s.R_in,
            "rin": s.rin,
            "h_s": s.h_s,
            "h_f": s.h_f,
            "h_c": s.h_c,
            "theta": s.theta,
            "nu": s.nu,
            "strain": s.strain,
            "E_f": s.E_f,
            "E_s": s.E_s,
            "warnings": list(self.warnings),
            "validity": self.validity,
        }
        for tier in EXTRA_TIERS:
            if getattr(self, f"phi_deg_{tier}") is not None:
                for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
                    d[f"{q}_{tier}"] = getattr(self, f"{q}_{tier}")
        if self.fe is not None:
            d["fe"] = self.fe
        if self.adhesion is not None:           # flat: adhesion_force_n, cavity_pressure_kpa, ...
            d["adhesion_force_n"] = self.adhesion["adhesion_force_n"]
            d["cavity_pressure_kpa"] = self.adhesion["cavity_pressure_kpa"]
            for k, v in self.adhesion.items():
                if k not in ("adhesion_force_n", "cavity_pressure_kpa"):
                    d[f"adhesion_{k}"] = v
        if self.gripper is not None:            # flat: gripper_aperture_mm, gripper_...
            d["gripper_aperture_mm"] = self.gripper["aperture_closed_mm"]
            for k, v in self.gripper.items():
                d[f"gripper_{k}"] = v
        if self.bifurcation_ratio is not None:
            d["bifurcation_ratio"] = self.bifurcation_ratio
        d["tiers"] = self.validity_by_tier()
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in d.items()}


#: The thin-film model (Stoney-like) neglects the film's share of the membrane stiffness: past
#: this ratio of the film's E*t to the channelled layer's the composite factor differs from it by
#: more than ~30 % (closed_form.stack_curvature_factor: 0.73 x at 1/9, the paper's layers).
THIN_FILM_LIMIT = 0.1


def _scales(spec, model: str) -> float:
    return cf.spec_curvature_factor(model, spec)


def predict_profile(spec, profile: Profile, *, n_points: int = PROFILE_POINTS,
                    tiers: tuple[str, ...] = ()) -> Prediction:
    """Like :func:`predict` with an explicit :class:`~moldgen.spec.profiles.Profile`."""
    x0 = spec.rin
    h, e0, e1 = profile.segments(x0)
    phi_h, height_h, vol_h = (float(v) for v in cf.functionals(x0, h, e0, e1, spec.nu))
    x = np.linspace(x0, 1.0, n_points)
    x[-1] = 1.0
    u_h = cf.u_profile(x0, h, e0, e1, spec.nu, x)
    R = spec.R
    out: dict[str, Any] = {}
    for model in MODELS:
        c = _scales(spec, model)
        out[f"phi_deg_{model}"] = math.degrees(c * R * phi_h)
        out[f"dome_height_mm_{model}"] = c * R * R * height_h
        out[f"cavity_volume_ml_{model}"] = c * R ** 4 * vol_h / 1000.0
        u = c * R * R * u_h
        u.setflags(write=False)
        out[f"u_z_mm_{model}"] = u
    warnings = list(profile.warnings)
    from moldgen.model.direction import doming_warning

    direction = doming_warning(spec)
    if direction:
        warnings.append(direction)
    extra = {t for t in (*tiers, spec.model) if t in EXTRA_TIERS}
    validity = VALIDITY
    large = None
    if extra:
        from moldgen.model.tiers import extra_tiers

        more, more_warn, large = extra_tiers(spec, profile, extra, x * R)
        out.update(more)
        warnings.extend(more_warn)
        validity += (VALIDITY_LARGE if "large" in extra else "") + (
            VALIDITY_FE if "fe" in extra else "")
    from moldgen.model.devices import device_outputs

    out.update(device_outputs(spec, profile, out, warnings, large))
    invalid = _invalid_tiers(spec, profile, out)
    for model in MODELS:
        if model != spec.model or invalid.get(model):   # the reported tier's own range
            continue
        phi = abs(out[f"phi_deg_{model}"])
        if phi > math.degrees(SMALL_SLOPE_WARN_RAD):
            warnings.append(
                f"{model}: rim slope {phi:.1f} deg exceeds ~"
                f"{math.degrees(SMALL_SLOPE_WARN_RAD):.0f} deg: beyond the small-deflection range "
                "of the linear plate model, treat the numbers as indicative")
        height = out[f"dome_height_mm_{model}"]
        thickness = spec.h_s + spec.h_f
        if height > DOME_HEIGHT_WARN_FRACTION * thickness:
            warnings.append(
                f"{model}: dome height {height:.3g} mm exceeds {DOME_HEIGHT_WARN_FRACTION:g} x the "
                f"plate thickness ({thickness:g} mm): mid-plane stretching, which the linear "
                "plate model ignores, is no longer small; treat the numbers as indicative")
    if spec.model == "thin" and spec.h_f / spec.h_s > 0.1 and not invalid.get("thin"):
        ratio = out["phi_deg_composite"] / out["phi_deg_thin"] if out["phi_deg_thin"] else 1.0
        warnings.append(
            f"thin-film model with h_f/h_s = {spec.h_f / spec.h_s:.3g} (assumes h_f << h_s): "
            f"the composite model gives {ratio:.3g} x these values")
    r = x * R
    r.setflags(write=False)
    return Prediction(
        spec=spec, model=spec.model, profile=profile.name,
        profile_description=profile.description, peak_r_over_R=profile.peak_r_over_R,
        r_mm=r, warnings=tuple(warnings), validity=validity, invalid=invalid, **out)


#: A linear tier's rotation is its rim slope: past a quarter turn the number is no angle a
#: protractor could read (the thin tier with a sheet printed 84090 deg in 0.1.x).
MAX_LINEAR_PHI_DEG = 90.0


def _invalid_tiers(spec, profile, out: dict[str, Any]) -> dict[str, tuple[str, ...]]:
    """Tier -> the reasons its numbers are not a prediction for ``spec``: the thin-film limit,
    a slope past a quarter turn, the composite tier outside its 5 % band against the
    large-rotation plate (benchmarks/model_tiers.py), a disk past its bifurcation."""
    from moldgen.model.devices import tier_advice

    reasons: dict[str, list[str]] = {}
    if spec.strain_limiter != "none" and getattr(spec, "sheet_petals", 0):
        why = (f"the plate tiers take the sheet as whole (isotropic); a sheet cut into "
               f"{spec.sheet_petals} petals carries no hoop force beyond its root (the section "
               "FE models it; --sheet-petals 0 for a whole sheet)")
        for tier in (*MODELS, *(t for t in EXTRA_TIERS if out.get(f"phi_deg_{t}") is not None)):
            reasons.setdefault(tier, []).append(why)
    band = tier_advice(spec, profile, out)
    if band:
        reasons.setdefault("composite", []).extend(band)
    S, _, _ = cf.stack_args(spec)
    if S > 0 and S > THIN_FILM_LIMIT * spec.E_s * spec.h_s:
        reasons.setdefault("thin", []).append(
            f"the sheet's in-plane stiffness is {S / (spec.E_s * spec.h_s):.3g} x the "
            f"channelled layer's, far outside the thin-film limit ({THIN_FILM_LIMIT:g}: film << "
            "substrate)")
    for model in MODELS:
        phi = out[f"phi_deg_{model}"]
        if math.isfinite(phi) and abs(phi) > MAX_LINEAR_PHI_DEG:
            reasons.setdefault(model, []).append(
                f"rim slope {phi:.4g} deg: a linear plate's rotation is its slope, meaningless "
                f"past {MAX_LINEAR_PHI_DEG:g} deg")
    ratio = out.get("bifurcation_ratio")
    if ratio is not None and ratio >= 1.0:
        why = (f"mean curvature {ratio:.3g} x the free disk's bifurcation curvature (Masters & "
               "Salamon 1993 / Freund 2000): past the branch where an axisymmetric dome turns "
               "saddle or cylindrical, which no axisymmetric plate tier describes")
        for tier in (*MODELS, *(t for t in EXTRA_TIERS if out.get(f"phi_deg_{t}") is not None)):
            reasons.setdefault(tier, []).append(why)
    return {k: tuple(v) for k, v in reasons.items()}


def predict(spec, *, n_points: int = PROFILE_POINTS, tiers: tuple[str, ...] = ()) -> Prediction:
    """Predict phi, dome height, cavity volume and u_z(r) of ``spec`` (closed form, both models).

    ``tiers``: extra tiers to compute besides the linear ones ("large", "fe"); ``spec.model``
    is always computed. Adhesion holding force (plain disks) and gripper aperture (designs with
    assistors) come from the most complete plate tier computed (see :mod:`moldgen.model.devices`).
    Raises :class:`~moldgen.errors.ProfileError` for an unusable profile.
    """
    return predict_profile(spec, profile_for_spec(spec), n_points=n_points, tiers=tiers)
