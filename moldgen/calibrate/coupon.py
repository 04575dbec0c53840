"""Calibration from the bench: material constants of the user's own silicone from a pulled test
coupon (``moldgen calibrate coupon FILE.csv``).

The CSV has a header row with ``extension_mm`` and ``force_n`` (or ``mass_g``: hung masses,
F = m g) and one row per reading. The coupon's narrow section (``gauge_mm`` between the gauge
marks, ``width_mm`` x ``thickness_mm``) gives the stretch l = 1 + extension / gauge and the
nominal stress F / (width thickness); the families of :mod:`moldgen.simulate.fit` are fitted to
them by the same relative least squares as the shipped constants (so the shipped curve given as
a coupon returns the shipped constants), with 95 % intervals from the Jacobian.

Every problem with the data is one :class:`CalibrationError` line: unreadable file, missing
column, text in a number, negative extension, too few points, force falling with extension,
stresses implying a modulus outside 1 kPa - 1.5 MPa (wrong units: MU0_PLAUSIBLE_KPA).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from moldgen import constants as C
from moldgen.spec import coupon as coupon_dims
from moldgen.errors import MoldgenError, shown
from moldgen.simulate.material import MATERIALS, Material

#: Standard gravity, m/s^2 (mass_g -> newtons).
G_N_PER_KG = 9.80665
#: Fewest usable readings (positive extension and force): each family has up to 4 constants and
#: its interval needs residual degrees of freedom.
MIN_POINTS = 5
#: A reading whose force is below this fraction of an earlier reading's (at smaller extension)
#: makes the data non-monotone (a slipping grip, unloading rows, swapped columns); smaller dips
#: are measurement noise.
MONOTONE_DROP = 0.10
#: Plausible initial shear moduli of the silicones these moulds are cast in, kPa: Ecoflex
#: 00-10 ~ 10 kPa, 00-50 ~ 20 kPa (docs/material.md), Dragon Skin 30 ~ 200 kPa, Sylgard 184
#: ~ 600 kPa (Smooth-On / Dow data sheets, E/3). A factor 102 (grams given as newtons, or
#: newtons given as grams) moves Ecoflex 00-50 (19 kPa) to 2 MPa or 0.19 kPa: both outside.
MU0_PLAUSIBLE_KPA = (1.0, 1.5e3)
#: The families fitted by default: neo-Hookean, Yeoh and the default material's family.
DEFAULT_FAMILIES = ("neo-hookean", "yeoh", "ogden2")
#: The family written to material.toml by default: that of the default material.
DEFAULT_FAMILY = {"yeoh": "yeoh", "gent": "gent", "ogden": "ogden2"}[
    MATERIALS[C.ECOFLEX_0050_DEFAULT_FIT].model]


class CalibrationError(MoldgenError):
    """Coupon data that cannot be calibrated: one line saying what and where."""


@dataclass(frozen=True)
class CouponData:
    stretch: np.ndarray
    nominal_kpa: np.ndarray
    rows: int
    notes: tuple[str, ...] = field(default=())


@dataclass(frozen=True)
class CouponCalibration:
    file: str
    gauge_mm: float
    width_mm: float
    thickness_mm: float
    data: CouponData
    fits: dict            # family -> moldgen.simulate.fit.Fit
    family: str           # the fit written to material.toml
    material: Material
    notes: tuple[str, ...] = field(default=())

    @property
    def mu0_kpa(self) -> float:
        return self.fits[self.family].mu0_kpa

    def to_dict(self) -> dict:
        chosen = self.fits[self.family]
        lam = self.data.stretch
        return {"file": self.file,
                "coupon": {"gauge_mm": self.gauge_mm, "width_mm": self.width_mm,
                           "thickness_mm": self.thickness_mm},
                "rows": self.data.rows, "points": int(len(lam)),
                "strain_range_percent": [float(100 * (lam.min() - 1)),
                                         float(100 * (lam.max() - 1))],
                "mu0_kpa": chosen.mu0_kpa,
                "mu0_ci95_kpa": (chosen.mu0_ci95 if np.isfinite(chosen.mu0_ci95) else None),
                "model": self.family, "material": self.material.to_dict(),
                "fits": {k: f.to_dict() for k, f in self.fits.items()},
                "ci_method": "linearised least squares: t(0.975, n-p) sqrt(diag(s^2 (J^T J)^-1))"
                             " of the relative residuals; mu0 by the delta method",
                "notes": list(self.data.notes + self.notes)}


def _number(text: str, col: str, line: int, path: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CalibrationError(f"{path} line {line}: {col} = {shown(text.strip())} is not a "
                               "number") from None
    if not np.isfinite(v):
        raise CalibrationError(f"{path} line {line}: {col} = {shown(text.strip())} is not "
                               "finite")
    return v


def read_coupon_csv(path: str, gauge_mm: float, width_mm: float,
                    thickness_mm: float) -> CouponData:
    """Readings -> (stretch, nominal stress kPa). Rows at zero extension are the reference;
    rows with force <= 0 at positive extension (load-cell offset, slack) are left out and
    counted in the notes."""
    for name, v in (("--gauge-mm", gauge_mm), ("--width-mm", width_mm),
                    ("--thickness-mm", thickness_mm)):
        if not (np.isfinite(v) and v > 0):
            raise CalibrationError(f"{name} = {v!r} is invalid: allowed a length > 0 mm")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except FileNotFoundError:
        raise CalibrationError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:  # csv.Error: a field over 128 KiB
        raise CalibrationError(f"{path}: cannot be read as a CSV text file ({exc})") from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise CalibrationError(f"{path}: empty file; expected a header extension_mm,force_n "
                               "(or mass_g)")
    header = [h.strip().lower() for h in rows[0]]
    if "extension_mm" not in header:
        raise CalibrationError(f"{path}: missing column extension_mm (columns: "
                               f"{shown(', '.join(header), 200) if header else 'none'})")
    if "force_n" in header:
        fcol, scale = "force_n", 1.0
    elif "mass_g" in header:
        fcol, scale = "mass_g", G_N_PER_KG / 1000.0
    else:
        raise CalibrationError(f"{path}: missing column force_n (or mass_g) (columns: "
                               f"{shown(', '.join(header), 200)})")
    ie, iff = header.index("extension_mm"), header.index(fcol)
    ext, force = [], []
    for k, r in enumerate(rows[1:], start=2):
        if len(r) <= max(ie, iff):
            raise CalibrationError(f"{path} line {k}: {len(r)} fields, expected "
                                   f"{len(header)} ({shown(', '.join(header), 200)})")
        e = _number(r[ie], "extension_mm", k, path)
        f = _number(r[iff], fcol, k, path)
        if e < 0:
            raise CalibrationError(f"{path} line {k}: extension_mm = {e:g} is negative "
                                   "(extension from the unloaded gauge length, >= 0)")
        ext.append(e)
        force.append(f * scale)
    ext_a, f_a = np.array(ext), np.array(force)
    order = np.argsort(ext_a, kind="stable")
    ext_a, f_a = ext_a[order], f_a[order]
    use = ext_a > 0
    notes = []
    low = use & (f_a <= 0)
    if low.any():
        notes.append(f"{int(low.sum())} reading(s) with force <= 0 at positive extension left "
                     "out (load-cell offset or slack coupon)")
    use &= f_a > 0
    if use.sum() < MIN_POINTS:
        raise CalibrationError(f"{path}: too few points: {int(use.sum())} readings with "
                               f"extension > 0 and force > 0, need at least {MIN_POINTS}")
    e_u, f_u = ext_a[use], f_a[use]
    run_max = np.maximum.accumulate(f_u)
    drop = f_u < (1.0 - MONOTONE_DROP) * run_max
    if drop.any():
        i = int(np.argmax(drop))
        j = int(np.argmax(f_u[:i + 1]))
        raise CalibrationError(
            f"{path}: non-monotone data: the force falls from {f_u[j]:.4g} N at "
            f"{e_u[j]:g} mm to {f_u[i]:.4g} N at {e_u[i]:g} mm (more than "
            f"{100 * MONOTONE_DROP:.0f} %); keep only the loading readings of one pull")
    if len(np.unique(e_u)) < MIN_POINTS:
        raise CalibrationError(f"{path}: too few points: {len(np.unique(e_u))} distinct "
                               f"extensions, need at least {MIN_POINTS}")
    lam = 1.0 + e_u / gauge_mm
    s = 1000.0 * f_u / (width_mm * thickness_mm)       # N/mm^2 = MPa -> kPa
    return CouponData(lam, s, rows=len(rows) - 1, notes=tuple(notes))


def calibrate_coupon(path: str, *, gauge_mm: float = coupon_dims.GAUGE_MM,
                     width_mm: float = coupon_dims.WIDTH_MM,
                     thickness_mm: float = coupon_dims.THICKNESS_MM,
                     families=DEFAULT_FAMILIES, family: str = DEFAULT_FAMILY,
                     name: str | None = None) -> CouponCalibration:
    """Fit ``families`` to the coupon CSV; ``family`` (fitted too if not listed) becomes the
    material, with fewer constants where the data do not constrain them (said in the notes)."""
    from moldgen.simulate.fit import FAMILIES, fit_constrained

    for fam in tuple(families) + (family,):
        if fam not in FAMILIES:
            raise CalibrationError(f"--model = {fam!r} is invalid: allowed one of "
                                   + ", ".join(FAMILIES))
    data = read_coupon_csv(path, gauge_mm, width_mm, thickness_mm)
    source = (f"moldgen calibrate coupon {Path(path).name} (gauge {gauge_mm:g} mm, "
              f"{width_mm:g} x {thickness_mm:g} mm)")
    mname = name or f"coupon-{Path(path).stem}"
    nh = fit_constrained("neo-hookean", data.stretch, data.nominal_kpa, name=mname,
                         source=source)
    lo, hi = MU0_PLAUSIBLE_KPA
    if not lo <= nh.mu0_kpa <= hi:
        hint = ("grams given as newtons? (x 102)" if nh.mu0_kpa > hi else
                "newtons given as grams, or millimetres given as metres?")
        raise CalibrationError(f"{path}: units look wrong: the readings imply mu0 = "
                               f"{nh.mu0_kpa:.4g} kPa, outside {lo:g}-{hi:g} kPa for a "
                               f"silicone; {hint}")
    fits = {}
    for fam in dict.fromkeys(tuple(families) + (family,)):
        fits[fam] = nh if fam == "neo-hookean" else fit_constrained(
            fam, data.stretch, data.nominal_kpa, name=mname, source=source)
    notes = []
    chosen = fits[family]
    if not chosen.stable:
        notes.append(f"{family}: not Drucker-stable over the fitted range "
                     f"({chosen.stability}); check before simulating")
    if data.stretch.max() < C.SIM_MAX_SURFACE_STRETCH:
        notes.append(f"the data reach {100 * (data.stretch.max() - 1):.0f} % strain: the "
                     "simulation stops a face there (the end of the fitted range); pull "
                     "further to simulate larger strains")
    return CouponCalibration(file=str(path), gauge_mm=gauge_mm, width_mm=width_mm,
                             thickness_mm=thickness_mm, data=data, fits=fits, family=family,
                             material=chosen.material, notes=tuple(notes))


def material_toml(cal: CouponCalibration) -> str:
    from moldgen.simulate.material_file import to_toml

    f = cal.fits[cal.family]
    extra = {"family": f.family, "file": cal.file, "points": f.n,
             "mu0_kpa": f.mu0_kpa, "rms_relative": f.rms_rel,
             "max_strain_percent": 100 * (f.stretch_range[1] - 1)}
    if np.isfinite(f.mu0_ci95):
        extra["mu0_ci95_kpa"] = f.mu0_ci95
    for k, h in zip(f.names, f.ci95):
        if np.isfinite(h):
            extra[f"{k}_ci95"] = h
    return to_toml(cal.material, extra)
