"""Inverse design: find a design that meets a target rim angle or cavity volume.

Only the vectorised closed-form model (:func:`moldgen.model.vectorised.predict_many`) runs in the
search — no CSG — so a search over theta alone takes milliseconds. The search is deterministic:

1. Evaluate the quantity on a fixed grid over the free parameters (theta always, within the
   paper's calibrated range; h_f and R_in/R on request). Grid nodes include the kinks of the
   calibrated peak position (theta = 0 and 1.5 deg), where the quantity has a corner.
2. Every sign change of ``value - target`` along the theta axis brackets a solution; each is
   refined with the Illinois variant of regula falsi on the closed form (``xtol`` below), so the achieved value meets
   the target to ~1e-9 relative, not to the grid spacing.
3. The reported design is the solution nearest the starting design (distance in free parameters
   normalised by their search ranges); the others are listed as alternatives.

Unreachable targets raise :class:`UnreachableTarget` with the closest achievable value and what
would have to change (the quantity is linear in the actuation strain, so the strain that would
reach it is exact under the model).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from moldgen.errors import MoldgenError, SpecError
from moldgen.spec.profiles import CALIBRATED_THETA_RANGE_DEG
from moldgen.spec.designspec import DesignSpec

QUANTITIES = {"angle": ("phi_deg", "deg"), "volume": ("cavity_volume_ml", "mL")}
FREE_NAMES = ("theta", "hf", "rin")

#: Grid points per free parameter (theta, then the others). 601 theta nodes put nodes exactly on
#: the calibration kinks (spacing 0.0075 deg); 2-D/3-D searches use coarser grids so that the
#: whole grid stays below ~4e5 model evaluations (under 0.5 s at >1e6 designs/s).
GRID_POINTS = {1: (601,), 2: (301, 121), 3: (151, 61, 41)}
#: theta is rounded to this (deg) in the reported design: far below any printable tilt
#: (0.0001 deg over 40 mm is 0.07 um) and it keeps names readable.
THETA_ROUND_DEG = 1e-4
THETA_DECIMALS = 4
#: Root tolerance (Illinois iteration) on the free parameter.
ROOT_XTOL = 1e-10
#: Search ranges of the optional free parameters. h_f: a strain-limiting layer thinner than
#: 0.5 mm tears when demoulded; thicker than the top layer it is no longer a "film".
HF_SEARCH_FRACTION_OF_HS = 1.0
HF_SEARCH_MIN_MM = 0.5
#: R_in/R up to 0.8: the stress-tested valid box of the mould pipeline.
RIN_SEARCH_MAX = 0.8
#: At most this many alternatives are listed.
MAX_ALTERNATIVES = 6


class UnreachableTarget(MoldgenError):
    """No design within the search ranges meets the target."""

    def __init__(self, message: str, closest: float, closest_spec: DesignSpec):
        super().__init__(message)
        self.closest = closest
        self.closest_spec = closest_spec


@dataclass(frozen=True)
class Candidate:
    theta: float
    h_f: float
    rin: float
    achieved: float

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class DesignResult:
    """The found design and how it meets the target (units: deg, mm, mL)."""

    spec: DesignSpec
    kind: str                  # "angle" or "volume"
    target: float
    achieved: float            # under ``spec.model``, at the rounded theta
    achieved_other_model: float
    sensitivity_per_deg: float  # d(quantity)/d(theta) at the solution, per degree
    alternatives: tuple[Candidate, ...]
    free: tuple[str, ...]
    warnings: tuple[str, ...]
    validity: str

    def to_dict(self) -> dict:
        name, unit = QUANTITIES[self.kind]
        other = "thin" if self.spec.model == "composite" else "composite"
        return {
            "target_kind": self.kind,
            "target": self.target,
            "unit": unit,
            "model": self.spec.model,
            "achieved": self.achieved,
            f"achieved_{other}": self.achieved_other_model,
            "error": self.achieved - self.target,
            "sensitivity_per_deg_theta": self.sensitivity_per_deg,
            "free": list(self.free),
            "theta": self.spec.theta,
            "h_f": self.spec.h_f,
            "rin": self.spec.rin,
            "alternatives": [c.as_dict() for c in self.alternatives],
            "warnings": list(self.warnings),
            "validity": self.validity,
            "spec": self.spec.to_dict(),
        }


def parse_free(text: str | None) -> tuple[str, ...]:
    """``"hf,rin"`` -> ("theta", "hf", "rin"); theta is always free."""
    names = ["theta"]
    for part in (text or "").split(","):
        part = part.strip().lower().replace("_", "")
        if not part:
            continue
        if part not in FREE_NAMES:
            raise SpecError("--free", text, "a comma list of hf, rin (theta is always free)")
        if part not in names:
            names.append(part)
    return tuple(names)


def _ranges(base: DesignSpec, free: Sequence[str]) -> dict[str, tuple[float, float]]:
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    out = {"theta": (lo, hi)}
    if "hf" in free:
        out["hf"] = (HF_SEARCH_MIN_MM, HF_SEARCH_FRACTION_OF_HS * base.h_s)
    if "rin" in free:
        out["rin"] = (0.0, RIN_SEARCH_MAX)
    return out


def _evaluate(base: DesignSpec, kind: str, model: str, theta, h_f, rin) -> np.ndarray:
    from moldgen.model.vectorised import predict_many, sheet_args

    many = predict_many(R=base.R, rin=rin, h_s=base.h_s, h_f=h_f, theta=theta,
                        strain=base.strain, nu=base.nu, E_f=base.E_f, E_s=base.E_s,
                        **sheet_args(base), profile=base.profile, validate=False)
    return np.asarray(many.get(QUANTITIES[kind][0], model), dtype=float)


def _check_base(base: DesignSpec) -> None:
    if base.profile not in ("auto", "calibrated", "uniform"):   # auto: the paper's DIC
        raise SpecError("--profile", base.profile, "calibrated or uniform for inverse design",
                        "the paper's fits and CSV tables do not depend on theta")


def _grid(base: DesignSpec, free: Sequence[str]) -> dict[str, np.ndarray]:
    ranges = _ranges(base, free)
    counts = GRID_POINTS[len(free)]
    axes = {}
    start = {"hf": base.h_f, "rin": base.rin}
    for name, n in zip(free, counts):
        lo, hi = ranges[name]
        axis = np.linspace(lo, hi, n)
        if name in start and lo <= start[name] <= hi:
            # the starting value is a node, so a solution at the start design is found exactly
            axis = np.unique(np.append(axis, start[name]))
        axes[name] = axis
    return axes


def _buildable(spec: DesignSpec) -> bool:
    """Whether the mould pipeline accepts this design (numpy-only layout check)."""
    try:
        from moldgen.geometry.layout import layout_from_spec
    except ImportError:  # pragma: no cover - geometry package always ships
        return True
    try:
        layout_from_spec(spec)
    except SpecError:
        return False
    return True


def find_design(base: DesignSpec, *, kind: str, target: float,
                free: Sequence[str] = ("theta",)) -> DesignResult:
    """Search the free parameters of ``base`` for designs whose ``kind`` quantity (angle in deg
    or volume in mL, under ``base.model``) equals ``target``. See the module docstring."""
    if kind not in QUANTITIES:
        raise SpecError("target", kind, "angle or volume")
    if not (math.isfinite(target) and target > 0):
        raise SpecError(f"--target-{kind}", target, "a positive finite number")
    free = tuple(free)
    _check_base(base)
    axes = _grid(base, free)
    mesh = dict(zip(free, np.meshgrid(*axes.values(), indexing="ij")))
    theta = mesh["theta"]
    h_f = mesh.get("hf", np.full_like(theta, base.h_f))
    rin = mesh.get("rin", np.full_like(theta, base.rin))
    g = _evaluate(base, kind, base.model, theta, h_f, rin) - target

    chosen: Candidate | None = None
    alternatives: list[Candidate] = []
    for c in _bracketed(base, free, axes["theta"], g, h_f, rin):
        r = _refine(base, kind, target, axes["theta"], c)
        if r is None or not _buildable(_spec_of(base, r)):
            continue
        if chosen is None:
            chosen = r
        elif r != chosen and r not in alternatives:
            alternatives.append(r)
        if len(alternatives) >= MAX_ALTERNATIVES:
            break
    if chosen is None:
        raise _unreachable(base, kind, target, free, g + target, theta, h_f, rin)
    return _result(base, kind, target, free, chosen, alternatives)


def _bracketed(base: DesignSpec, free: Sequence[str], th_axis: np.ndarray, g: np.ndarray,
               h_f: np.ndarray, rin: np.ndarray) -> list[Candidate]:
    """One candidate per sign change of ``g`` along the theta axis (axis 0; exact zeros once),
    at the linear interpolation of its zero, nearest the base design first (distance in free
    parameters normalised by their search ranges)."""
    s = np.sign(g)
    spans = {k: (hi - lo) or 1.0 for k, (lo, hi) in _ranges(base, free).items()}
    base_vals = {"theta": base.theta, "hf": base.h_f, "rin": base.rin}

    def distance(c: Candidate) -> float:
        now = {"theta": c.theta, "hf": c.h_f, "rin": c.rin}
        return sum(abs(now[k] - base_vals[k]) / spans[k] for k in free)

    approx = []
    for idx in np.argwhere((s[:-1] * s[1:] < 0) | (s[:-1] == 0)):
        i, rest = idx[0], tuple(idx[1:])
        g0, g1 = g[(i, *rest)], g[(i + 1, *rest)]
        t0, t1 = th_axis[i], th_axis[i + 1]
        t_lin = t0 if g0 == 0 else t0 + (t1 - t0) * g0 / (g0 - g1)
        approx.append(Candidate(float(t_lin), float(h_f[(i, *rest)]), float(rin[(i, *rest)]),
                                float("nan")))
    approx.sort(key=lambda c: (distance(c), c.theta, c.h_f, c.rin))
    return approx


def _refine(base: DesignSpec, kind: str, target: float, th_axis: np.ndarray,
            c: Candidate) -> Candidate | None:
    """The root in theta within one grid step of ``c`` (None if the step holds none), rounded
    to :data:`THETA_ROUND_DEG`."""
    def f(t: float) -> float:
        return float(_evaluate(base, kind, base.model, t, c.h_f, c.rin)) - target

    step = th_axis[1] - th_axis[0] if len(th_axis) > 1 else 1.0
    lo = max(th_axis[0], c.theta - step)
    hi = min(th_axis[-1], c.theta + step)
    flo, fhi = f(lo), f(hi)
    if flo == 0:
        t = lo
    elif fhi == 0:
        t = hi
    elif flo * fhi > 0:
        return None
    else:
        t = _illinois(f, lo, hi, flo, fhi)
    t = round(round(t / THETA_ROUND_DEG) * THETA_ROUND_DEG, THETA_DECIMALS)
    t = min(max(t, float(th_axis[0])), float(th_axis[-1]))
    return Candidate(float(t), c.h_f, c.rin, f(t) + target)


def _result(base: DesignSpec, kind: str, target: float, free: tuple[str, ...],
            chosen: Candidate, alternatives: list[Candidate]) -> DesignResult:
    """The chosen design, evaluated by the full model under both variants."""
    from moldgen.prediction import plate_prediction

    spec = _spec_of(base, chosen)
    pred = plate_prediction(spec)
    name, _ = QUANTITIES[kind]
    other = "thin" if base.model == "composite" else "composite"
    return DesignResult(spec=spec, kind=kind, target=target,
                        achieved=getattr(pred, f"{name}_{base.model}"),
                        achieved_other_model=getattr(pred, f"{name}_{other}"),
                        sensitivity_per_deg=_sensitivity(base, kind, base.model, spec),
                        alternatives=tuple(alternatives), free=free,
                        warnings=tuple(pred.warnings), validity=pred.validity)


def _illinois(f, a: float, b: float, fa: float, fb: float) -> float:
    """Root of ``f`` in the bracket [a, b] (fa * fb < 0) by the Illinois variant of regula falsi:
    superlinear on smooth functions, never leaves the bracket. (scipy.optimize's brentq would do,
    but importing scipy.optimize costs ~0.9 s per process, more than the whole search.)"""
    c = a
    for _ in range(200):
        c = b - fb * (b - a) / (fb - fa)
        fc = f(c)
        if fc == 0:
            return c
        if fc * fb < 0:   # root between b and c: the old b becomes the far end
            a, fa = b, fb
        else:             # root between a and c: keep a, halve its weight (Illinois step)
            fa = fa / 2
        b, fb = c, fc
        if abs(b - a) < ROOT_XTOL:
            return c
    return c


def _spec_of(base: DesignSpec, c: Candidate) -> DesignSpec:
    return dataclasses.replace(base, theta=c.theta, h_f=c.h_f, rin=c.rin, name="")


def _sensitivity(base: DesignSpec, kind: str, model: str, spec: DesignSpec) -> float:
    """Central difference of the closed form in theta (one-sided at the range ends and at the
    calibration kinks, where the derivative jumps), per degree."""
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    h = 1e-4
    t = spec.theta
    a, b = max(lo, t - h), min(hi, t + h)
    va, vb = (float(_evaluate(base, kind, model, x, spec.h_f, spec.rin)) for x in (a, b))
    return (vb - va) / (b - a)


def _unreachable(base: DesignSpec, kind: str, target: float, free: Sequence[str],
                 values: np.ndarray, theta, h_f, rin) -> UnreachableTarget:
    from moldgen.model.api import SMALL_SLOPE_WARN_RAD

    name, unit = QUANTITIES[kind]
    flat = values.ravel()
    i = int(np.argmin(np.abs(flat - target)))
    closest = float(flat[i])
    cspec = dataclasses.replace(base, theta=float(theta.ravel()[i]), h_f=float(h_f.ravel()[i]),
                                rin=float(rin.ravel()[i]), name="")
    vmin, vmax = float(np.min(flat)), float(np.max(flat))
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    label = "doming angle" if kind == "angle" else "cavity volume"
    parts = [f"target {label} {target:g} {unit} is not reachable under the {base.model} model: "
             f"with theta in [{lo:g}, {hi:g}] deg"]
    if "hf" in free:
        parts.append(f", h_f in [{HF_SEARCH_MIN_MM:g}, {base.h_s:g}] mm")
    if "rin" in free:
        parts.append(f", R_in/R in [0, {RIN_SEARCH_MAX:g}]")
    parts.append(f" it ranges {vmin:.4g}-{vmax:.4g} {unit} (closest {closest:.4g} {unit} at "
                 f"theta = {cspec.theta:.4g} deg")
    if "hf" in free:
        parts.append(f", h_f = {cspec.h_f:.4g} mm")
    if "rin" in free:
        parts.append(f", R_in/R = {cspec.rin:.4g}")
    parts.append(")")
    # The quantity is linear in the actuation strain (both models): exact scaling.
    if closest > 0:
        need = base.strain * target / closest
        if need <= 1.0:
            more = "more" if need > base.strain else "less"
            parts.append(f"; it would need --strain {need:.3g} (now {base.strain:g}: {more} "
                         "actuation, i.e. a different air input than the one calibrated)")
        else:
            parts.append(f"; even the strain would have to be {need:.3g} (> 1)")
    missing = [n for n in ("hf", "rin") if n not in free]
    if missing:
        parts.append(f", or free more parameters (--free {','.join(missing)})")
    if kind == "angle" and target > math.degrees(SMALL_SLOPE_WARN_RAD):
        parts.append(f"; note {target:g} deg is beyond the small-deflection range of the linear "
                     f"plate model (~{math.degrees(SMALL_SLOPE_WARN_RAD):.0f} deg)")
    return UnreachableTarget("".join(parts), closest, cspec)
