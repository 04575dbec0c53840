"""Closed-form predictions for many designs at once (inverse design, catalogues, sweeps).

:func:`predict_many` takes numpy arrays (or scalars) that broadcast against each other and
returns arrays of the same broadcast shape -- both models, for the ``calibrated`` or
``uniform`` profile. It is the same closed form as :func:`moldgen.model.predict` (the tests
check they agree to 1e-13), with no Python loop over designs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.model import closed_form as cf
from moldgen.spec.profiles import peak_position
from moldgen.spec.construction import SHEETS, DEFAULT_STRAIN_LIMITER, sheet_material
from moldgen.spec.designspec import DesignSpec

_DEFAULT_SHEET = SHEETS[DEFAULT_STRAIN_LIMITER]


def sheet_args(spec) -> dict[str, float]:
    """``sheet_stiffness`` / ``sheet_thickness`` of :func:`predict_many` for ``spec``."""
    m = sheet_material(spec)
    return ({"sheet_stiffness": 0.0, "sheet_thickness": 0.0} if m is None else
            {"sheet_stiffness": m.stiffness_n_per_mm, "sheet_thickness": m.thickness_mm})

_VECTOR_PARAMS = ("R", "rin", "h_s", "h_f", "theta", "strain", "nu", "E_f", "E_s",
                  "sheet_stiffness", "sheet_thickness")


@dataclass(frozen=True)
class ManyPrediction:
    """Arrays of the broadcast input shape. Degrees, mm, mL (see :class:`Prediction`)."""

    phi_deg_thin: np.ndarray
    phi_deg_composite: np.ndarray
    dome_height_mm_thin: np.ndarray
    dome_height_mm_composite: np.ndarray
    cavity_volume_ml_thin: np.ndarray
    cavity_volume_ml_composite: np.ndarray
    #: r/R of the strain peak (calibrated), nan for uniform.
    peak_r_over_R: np.ndarray
    #: theta outside the calibrated range [-1.5, 3] deg (extrapolated peak position).
    outside_calibration: np.ndarray

    def as_dict(self) -> dict[str, np.ndarray]:
        return {f.name: getattr(self, f.name) for f in fields(self)}

    def get(self, quantity: str, model: str = "composite") -> np.ndarray:
        """e.g. ``get("phi_deg", "thin")``."""
        return getattr(self, f"{quantity}_{model}")


def _check(name: str, value: np.ndarray) -> None:
    meta = {f.name: f.metadata for f in fields(DesignSpec)}[name]
    rng, label = meta["range"], meta.get("cli") or name
    flat = value.ravel()
    ok = np.isfinite(flat)
    lo_ok = flat > rng.lo if rng.lo_open else flat >= rng.lo
    hi_ok = flat < rng.hi if rng.hi_open else flat <= rng.hi
    bad = ~(ok & lo_ok & hi_ok)
    if np.any(bad):
        i = int(np.argmax(bad))
        raise SpecError(label, float(flat[i]), f"{rng} (element {i} of the array)")


def predict_many(R=38.0, rin=0.0, h_s=9.0, h_f=1.0, theta=0.0, strain=0.2, nu=C.ECOFLEX_0050_NU,
                 E_f=C.ECOFLEX_0050_E_KPA, E_s=C.ECOFLEX_0050_E_KPA,
                 sheet_stiffness=_DEFAULT_SHEET.stiffness_n_per_mm,
                 sheet_thickness=_DEFAULT_SHEET.thickness_mm, *,
                 profile: str = "calibrated", validate: bool = True) -> ManyPrediction:
    """Vectorised closed form over designs.

    Every argument is a scalar or an array (mm, degrees, kPa; ``rin`` = R_in/R); they broadcast
    together. ``sheet_stiffness`` (N/mm, 0: no sheet) and ``sheet_thickness`` (mm) describe the
    strain limiter's sheet (default: the default construction's); :func:`sheet_args` gives
    them for a spec. ``profile`` is ``"calibrated"`` (triangle on [R_in, R], peak ``strain`` at the
    theta-interpolated position) or ``"uniform"`` (eps = ``strain``). ``validate`` checks every
    element against the :class:`~moldgen.spec.designspec.DesignSpec` ranges (SpecError naming the
    parameter); switch it off inside a search loop whose bounds are already valid.
    """
    args = dict(R=R, rin=rin, h_s=h_s, h_f=h_f, theta=theta, strain=strain, nu=nu, E_f=E_f,
                E_s=E_s, sheet_stiffness=sheet_stiffness, sheet_thickness=sheet_thickness)
    arr = {k: np.asarray(v, dtype=float) for k, v in args.items()}
    if validate:
        for k in _VECTOR_PARAMS:
            _check(k, arr[k])
    shape = np.broadcast_shapes(*(v.shape for v in arr.values()))
    if profile == "auto":   # the plate model without an FE run: the paper's DIC calibration
        profile = "calibrated"
    if profile not in ("calibrated", "uniform"):
        raise SpecError("profile", profile, "calibrated or uniform (vectorised closed form)")
    size = int(np.prod(shape))
    flat = {k: np.broadcast_to(v, shape).reshape(size) for k, v in arr.items()}
    keys = [f"{q}_{m}" for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml")
            for m in ("thin", "composite")]
    out = {k: np.empty(size) for k in keys}
    peak = np.empty(size)
    outside = np.empty(size, dtype=bool)
    # chunks that stay in cache: ~2x faster than whole-array temporaries at 1e6 designs
    for i in range(0, max(size, 1), _CHUNK):
        sl = slice(i, min(i + _CHUNK, size))
        part = _predict_flat({k: v[sl] for k, v in flat.items()}, profile)
        for k in keys:
            out[k][sl] = part[k]
        peak[sl], outside[sl] = part["peak"], part["outside"]
    res = {k: v.reshape(shape) for k, v in out.items()}
    return ManyPrediction(peak_r_over_R=peak.reshape(shape),
                          outside_calibration=outside.reshape(shape), **res)


_CHUNK = 16384


def _predict_flat(arr: dict[str, np.ndarray], profile: str) -> dict[str, np.ndarray]:
    R, x0, nu, strain = arr["R"], arr["rin"], arr["nu"], arr["strain"]
    width = 1.0 - x0
    n = len(R)
    if profile == "calibrated":
        rho, outside = peak_position(arr["theta"])
        h = np.empty((n, 2))
        h[:, 0] = rho * width
        h[:, 1] = (1.0 - rho) * width
        e0 = np.zeros((n, 2))
        e0[:, 1] = strain
        e1 = np.zeros((n, 2))
        e1[:, 0] = strain
        peak = x0 + rho * width
    else:
        h = width[:, None]
        e0 = e1 = strain[:, None]
        peak = np.full(n, np.nan)
        outside = np.zeros(n, dtype=bool)
    phi_h, height_h, vol_h = cf.functionals(x0, h, e0, e1, nu)
    out: dict[str, np.ndarray] = {"peak": peak, "outside": outside}
    for model in ("thin", "composite"):
        c = cf.stack_curvature_factor(model, arr["h_s"], arr["h_f"], arr["E_f"], arr["E_s"], nu,
                                      1e3 * arr["sheet_stiffness"], arr["sheet_thickness"],
                                      C.BOND_FILM_MM)
        cR = c * R
        out[f"phi_deg_{model}"] = np.degrees(cR * phi_h)
        out[f"dome_height_mm_{model}"] = cR * R * height_h
        out[f"cavity_volume_ml_{model}"] = cR * R ** 3 * vol_h * 1e-3
    return out


def throughput(n: int = 1_000_000, repeat: int = 3, seed: int = 0) -> float:
    """Measured designs per second of :func:`predict_many` (calibrated, random designs)."""
    import time

    rng = np.random.default_rng(seed)
    kw = dict(R=rng.uniform(10, 100, n), rin=rng.uniform(0, 0.9, n), h_s=rng.uniform(5, 15, n),
              h_f=rng.uniform(0.5, 4, n), theta=rng.uniform(-1.5, 3, n),
              strain=rng.uniform(0.05, 0.3, n), nu=rng.uniform(0.3, 0.5, n))
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        predict_many(**kw, validate=False)
        best = min(best, time.perf_counter() - t0)
    return n / best
