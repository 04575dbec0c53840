"""Strain profiles eps_m(r): the actuation misfit of the channelled top layer along the radius.

Every profile -- the paper's printed fits, the calibrated triangle, uniform, a CSV table -- is one
:class:`Profile`: a piecewise-linear function of x = r/R given by its breakpoints and, for each
segment, its values at the two ends. Values at a breakpoint may differ between the two segments
that meet there (a jump): the paper's printed fits have small jumps (~1e-3) at their breakpoints,
and they are kept exactly as printed. Storing end values instead of ``a + b x`` coefficients keeps
zero-length segments (a calibrated peak clamped onto an edge) harmless and lets the closed form
(:mod:`moldgen.model.closed_form`) integrate each segment in local coordinates.

Units and scaling
-----------------
The paper prints its fits with r in mm for the R = 38 mm actuators (Fig S1, and Fig S3, whose
fits cross zero at r = 38 mm too although the adhesion actuator has R = 28 mm). We store them as
functions of x = r/R by multiplying each slope coefficient by 38 mm, so a profile scales with R:
the fit for theta = -1.5 reads eps = 0.00619 r (r <= 0.85 R), -0.0351 r + 1.333 (r > 0.85 R) with
r in mm; here it is eps = 0.23522 x, -1.3338 x + 1.333.

Annulus
-------
- ``calibrated``: the triangle is mapped onto the layer [R_in, R] through rho = (r - R_in)/(R -
  R_in): zero at both edges of the layer, peak at rho = rho_peak(theta). (The channel spiral spans
  the layer, so the peak sits at the same fraction of the spiral.)
- ``paper-s1``/``paper-s3``: used on [R_in, R] as the same functions of r/R (clipped, not
  remapped), since the fits were measured on disks.
- ``uniform``: eps = strain on the layer.
- CSV: must cover [R_in/R, 1]; it is clipped to the layer.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from moldgen import constants as C
from moldgen.errors import ProfileError, shown

#: Calibrated theta range of the paper's strain fits (Fig S1, S3), degrees.
CALIBRATED_THETA_RANGE_DEG = (-1.5, 3.0)
#: A paper-fit profile (paper-s1/paper-s3) is selected when |theta - theta_fit| <= this, deg: the
#: fits are printed for theta = -1.5, 0, 1.5, 3 exactly; 1e-9 only absorbs float parsing.
PROFILE_THETA_MATCH_TOL_DEG = 1e-9
#: A CSV profile "covers" the layer [R_in/R, 1] if its first/last r_over_R is within this of the
#: layer edges (a table written with 10 significant digits still counts); the gap is bridged by
#: holding the end value, which changes phi by < 1e-9 relative.
PROFILE_COVER_TOL = 1e-9

#: The R (mm) at which the paper prints its strain fits, r in mm.
PAPER_FIT_R_MM = 38.0

#: The paper's fits exactly as printed: theta -> (breakpoint r/R, (c0, c1) inner, (c0, c1) outer)
#: with eps = c0 + c1 * r, r in mm at R = 38 mm; inner for r <= break*R, outer for r > break*R.
PAPER_S1: dict[float, tuple[float, tuple[float, float], tuple[float, float]]] = {
    -1.5: (0.85, (0.0, 0.00619), (1.333, -0.0351)),
    0.0: (0.70, (0.0, 0.00752), (0.667, -0.0175)),
    1.5: (0.50, (0.0, 0.0105), (0.4, -0.0105)),
}
PAPER_S3: dict[float, tuple[float, tuple[float, float], tuple[float, float]]] = {
    0.0: (0.70, (0.0, 0.00752), (0.667, -0.0175)),
    1.5: (0.50, (0.0, 0.0105), (0.4, -0.0105)),
    3.0: (0.20, (0.0, 0.0263), (0.25, -0.00658)),
}
PAPER_FITS = {"paper-s1": PAPER_S1, "paper-s3": PAPER_S3}

#: Peak position r/R of every printed fit (each is a triangle with peak ~0.2), by theta (deg).
CALIBRATION_THETA = (-1.5, 0.0, 1.5, 3.0)
CALIBRATION_PEAK = (0.85, 0.70, 0.50, 0.20)


@dataclass(frozen=True)
class Profile:
    """Piecewise-linear eps(x), x = r/R, on the segments [x[i], x[i+1]].

    ``e0[i]``/``e1[i]`` are the values at the left/right end of segment i. ``x`` is
    non-decreasing; segments of zero length are allowed and contribute nothing.
    """

    name: str
    x: np.ndarray
    e0: np.ndarray
    e1: np.ndarray
    description: str = ""
    warnings: tuple[str, ...] = ()
    peak_r_over_R: float | None = field(default=None)

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        e0 = np.asarray(self.e0, dtype=float)
        e1 = np.asarray(self.e1, dtype=float)
        if x.ndim != 1 or len(x) < 2 or e0.shape != (len(x) - 1,) or e1.shape != e0.shape:
            raise ProfileError(f"profile '{self.name}': malformed segments")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(e0)) and np.all(np.isfinite(e1))):
            raise ProfileError(f"profile '{self.name}': non-finite breakpoint or value")
        if np.any(np.diff(x) < 0) or x[0] < 0 or x[-1] > 1:
            raise ProfileError(f"profile '{self.name}': breakpoints must be sorted in [0, 1]")
        for name, arr in (("x", x), ("e0", e0), ("e1", e1)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    # --- evaluation -----------------------------------------------------------------------
    def __call__(self, xq: float | np.ndarray) -> np.ndarray:
        """eps at x = r/R. At a breakpoint the left segment's value is used ("r <= ..."),
        except at the first breakpoint. Outside [x[0], x[-1]] the end values are held."""
        xq = np.asarray(xq, dtype=float)
        n = len(self.e0)
        i = np.clip(np.searchsorted(self.x, xq, side="left") - 1, 0, n - 1)
        a, b = self.x[i], self.x[i + 1]
        h = b - a
        t = np.divide(np.clip(xq, a, b) - a, h, out=np.zeros_like(xq, dtype=float), where=h > 0)
        return self.e0[i] + (self.e1[i] - self.e0[i]) * t

    def segments(self, x0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segments clipped to the layer [x0, 1]: (h, e0, e1), h the lengths in r/R, first
        segment starting at x0, zero-length segments dropped. Raises if not covered."""
        if x0 < self.x[0] - PROFILE_COVER_TOL or self.x[-1] < 1.0 - PROFILE_COVER_TOL:
            raise ProfileError(
                f"profile '{self.name}' covers r/R in [{self.x[0]:g}, {self.x[-1]:g}] but the "
                f"layer is [{x0:g}, 1]")
        hs, e0s, e1s = [], [], []
        for i in range(len(self.e0)):
            a, b = float(self.x[i]), float(self.x[i + 1])
            if i == len(self.e0) - 1:
                b = 1.0  # within PROFILE_COVER_TOL of 1
            if b <= x0 or b <= a:
                continue
            lo = max(a, x0)
            if i == 0 and a > x0:  # within PROFILE_COVER_TOL below the table start
                lo = x0
            ea, eb = float(self.e0[i]), float(self.e1[i])
            if lo > a:  # clip the left end: interpolate on the original segment
                ea = ea + (eb - ea) * (lo - a) / (b - a)
            hs.append(b - lo)
            e0s.append(ea)
            e1s.append(eb)
        return np.array(hs), np.array(e0s), np.array(e1s)

    def breakpoints(self) -> np.ndarray:
        """Interior breakpoints (r/R), for quadrature and mesh placement."""
        return self.x[1:-1].copy()

    def linear_coefficients(self) -> list[tuple[float, float, float, float]]:
        """[(x_left, x_right, c0, c1)] with eps = c0 + c1 x on each non-empty segment."""
        out = []
        for a, b, e0, e1 in zip(self.x[:-1], self.x[1:], self.e0, self.e1):
            if b > a:
                c1 = (e1 - e0) / (b - a)
                out.append((float(a), float(b), float(e0 - c1 * a), float(c1)))
        return out


# --- named profiles -----------------------------------------------------------------------------
def paper_fit(name: str, theta: float) -> Profile:
    """One of the paper's printed fits (``paper-s1`` or ``paper-s3``), selected by theta."""
    table = PAPER_FITS[name]
    for th, (brk, inner, outer) in table.items():
        if abs(theta - th) <= PROFILE_THETA_MATCH_TOL_DEG:
            break
    else:
        allowed = ", ".join(f"{t:g}" for t in table)
        raise ProfileError(
            f"--theta = {theta:g} has no printed fit in profile '{name}': allowed --theta "
            f"{allowed} (or use --profile calibrated for any theta)")
    k = PAPER_FIT_R_MM
    c_in = (inner[0], inner[1] * k)
    c_out = (outer[0], outer[1] * k)
    x = np.array([0.0, brk, 1.0])
    e0 = np.array([c_in[0], c_out[0] + c_out[1] * brk])
    e1 = np.array([c_in[0] + c_in[1] * brk, c_out[0] + c_out[1]])
    fig = "S1" if name == "paper-s1" else "S3"
    desc = (f"Fig {fig} fit for theta = {th:g} deg as printed: eps = {inner[0]:g} + {inner[1]:g} r "
            f"(r <= {brk:g} R), {outer[0]:g} + {outer[1]:g} r (r > {brk:g} R), r in mm at "
            f"R = {k:g} mm, scaled with R as a function of r/R")
    return Profile(name, x, e0, e1, desc)


def peak_position(theta: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Peak position rho_peak(theta) in [0, 1] of the calibrated triangle, and a flag
    ``outside`` (theta outside the calibrated range; linear extrapolation, then clamped).

    Piecewise-linear through (theta, r/R) = (-1.5, 0.85), (0, 0.7), (1.5, 0.5), (3, 0.2), the
    peaks of the printed fits. Vectorised.
    """
    th = np.asarray(theta, dtype=float)
    t, p = np.array(CALIBRATION_THETA), np.array(CALIBRATION_PEAK)
    inner = np.interp(th, t, p)
    lo = p[0] + (p[1] - p[0]) / (t[1] - t[0]) * (th - t[0])
    hi = p[-1] + (p[-1] - p[-2]) / (t[-1] - t[-2]) * (th - t[-1])
    rho = np.where(th < t[0], lo, np.where(th > t[-1], hi, inner))
    lo_th, hi_th = CALIBRATED_THETA_RANGE_DEG
    outside = (th < lo_th) | (th > hi_th)
    return np.clip(rho, 0.0, 1.0), outside


def theta_warning(theta: float, rho: float) -> str:
    lo, hi = CALIBRATED_THETA_RANGE_DEG
    return (f"theta = {theta:g} deg is outside the calibrated range [{lo:g}, {hi:g}] deg of the "
            f"paper's strain fits: peak position extrapolated linearly and clamped to the layer "
            f"(peak at {rho:.4g} of the way from the inner edge to the rim)")


def calibrated(theta: float, strain: float, rin: float = 0.0) -> Profile:
    """Triangle on the layer [rin, 1]: 0 at both edges, ``strain`` at rho_peak(theta)."""
    rho_a, out_a = peak_position(theta)
    rho, outside = float(rho_a), bool(out_a)
    warns = (theta_warning(theta, rho),) if outside else ()
    xp = rin + rho * (1.0 - rin)
    x = np.array([rin, xp, 1.0])
    e0 = np.array([0.0, strain])
    e1 = np.array([strain, 0.0])
    desc = (f"calibrated triangle: 0 at r/R = {rin:g} and 1, peak {strain:g} at r/R = {xp:.6g} "
            f"(rho = {rho:.6g} of the layer, interpolated in theta = {theta:g} deg)")
    return Profile("calibrated", x, e0, e1, desc, warns, peak_r_over_R=xp)


def uniform(strain: float, rin: float = 0.0) -> Profile:
    return Profile("uniform", np.array([rin, 1.0]), np.array([strain]), np.array([strain]),
                   f"uniform eps = {strain:g}")


def from_table(r_over_R: Sequence[float], strain: Sequence[float], name: str = "table") -> Profile:
    """Piecewise-linear interpolation of a table (continuous)."""
    x = np.asarray(r_over_R, dtype=float)
    e = np.asarray(strain, dtype=float)
    return Profile(name, x, e[:-1], e[1:], f"table {name} ({len(x)} rows)")


def from_csv(path: str, rin: float = 0.0) -> Profile:
    """Read a CSV with header ``r_over_R,strain`` (piecewise-linear, covering [rin, 1])."""
    def bad(problem: str) -> ProfileError:
        return ProfileError(f"--profile {path}: {problem}")

    if not os.path.isfile(path):
        raise bad("file not found")
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [row for row in csv.reader(fh) if row and any(c.strip() for c in row)]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise bad(f"cannot be read ({exc.__class__.__name__}: {exc})") from None
    if not rows:
        raise bad("empty file; expected a header 'r_over_R,strain' and at least 2 rows")
    header = [c.strip() for c in rows[0]]
    if "r_over_R" not in header or "strain" not in header:
        raise bad(f"missing column(s): header is {shown(','.join(header))}, expected "
                  "'r_over_R,strain'")
    ir, ie = header.index("r_over_R"), header.index("strain")
    xs, es = [], []
    for lineno, row in enumerate(rows[1:], start=2):
        if len(row) <= max(ir, ie):
            raise bad(f"line {lineno}: expected {len(header)} columns, got {len(row)}")
        try:
            xv, ev = float(row[ir]), float(row[ie])
        except ValueError:
            raise bad(f"line {lineno}: non-numeric value in {shown(row)}") from None
        if not (math.isfinite(xv) and math.isfinite(ev)):
            raise bad(f"line {lineno}: NaN or infinite value in {shown(row)}")
        xs.append(xv)
        es.append(ev)
    if len(xs) < 2:
        raise bad(f"{len(xs)} data row(s); at least 2 are needed")
    for i, xv in enumerate(xs):
        if not 0.0 <= xv <= 1.0:
            raise bad(f"line {i + 2}: r_over_R = {xv:g} is outside [0, 1]")
    for i in range(1, len(xs)):
        if xs[i] == xs[i - 1]:
            raise bad(f"line {i + 2}: duplicate r_over_R = {xs[i]:g}")
        if xs[i] < xs[i - 1]:
            raise bad(f"line {i + 2}: r_over_R not sorted ({xs[i]:g} after {xs[i - 1]:g})")
    tol = PROFILE_COVER_TOL
    if xs[0] > rin + tol or xs[-1] < 1.0 - tol:
        raise bad(f"covers r/R in [{xs[0]:g}, {xs[-1]:g}] but must cover the layer "
                  f"[{rin:g}, 1]")
    prof = from_table(xs, es, name=path)
    return Profile(path, prof.x, prof.e0, prof.e1, f"CSV table {path} ({len(xs)} rows)")


def profile_for(name: str, *, theta: float, strain: float, rin: float) -> Profile:
    """Resolve a profile name (or CSV path) for one design."""
    if name == "calibrated":
        return calibrated(theta, strain, rin)
    if name == "uniform":
        return uniform(strain, rin)
    if name in PAPER_FITS:
        return paper_fit(name, theta)
    if name.lower().endswith(".csv"):
        return from_csv(name, rin)
    raise ProfileError(f"--profile = {name!r} is invalid: allowed calibrated, uniform, "
                       "paper-s1, paper-s3 or a path to a .csv file")


def resolved_profile_name(spec) -> str:
    """``spec.profile`` with ``auto`` resolved: the section FE's simulated top-surface strain at
    4 mL where the strain-limiting layer carries a sheet (the paper's DIC strain was measured on
    unreinforced actuators, and bends the far stiffer reinforced laminate 15x too far:
    docs/simulate-validation.md, sections 1 and 4), the paper's DIC calibration without one."""
    if spec.profile != "auto":
        return spec.profile
    return "calibrated" if spec.strain_limiter == "none" else "simulated"


def profile_for_spec(spec, *, sim=None, step=None) -> Profile:
    """The plate model's misfit profile of ``spec`` (``sim``/``step``: a section simulation and
    its 4 mL step to read a simulated profile from, instead of running one).

    ``auto`` is the simulated profile only where ``sim`` is given (moldgen.prediction passes
    the as-built run's own): the plate models run no FE of their own for it, and without one
    ``auto`` is the paper's DIC calibration -- the plate model as the paper wrote it."""
    name = resolved_profile_name(spec)
    if spec.profile == "auto" and sim is None:
        name = "calibrated"
    if name == "simulated":
        if sim is None:  # the spec layer runs no FE: the caller gives the run
            raise ProfileError("--profile = simulated needs the section FE's run: "
                               "moldgen.prediction.plate_profile runs it (the plate models "
                               "run no FE of their own)")
        return from_simulation(spec, sim, step=step)
    return profile_for(name, theta=spec.theta, strain=spec.strain, rin=spec.rin)


def from_simulation(spec, sim, *, step=None, volume_ml: float | None = None) -> Profile:
    """The ``simulated`` profile read from a section simulation ``sim`` (a
    :class:`moldgen.simulate.state.Simulation`): its ``step`` (default its last) top-surface
    radial strain, held flat to the layer's edges; ``volume_ml`` (default 4 mL) is the input
    volume it was asked for, and a run that stopped short of it says so in a warning."""
    volume_ml = C.SIM_PROFILE_VOLUME_ML if volume_ml is None else volume_ml
    st = sim.steps[-1] if step is None else step
    r = np.asarray(st.strain_top[0])
    e = np.asarray(st.strain_top[1])
    xs = np.concatenate(([spec.rin], r, [1.0]))
    es = np.concatenate(([e[0]], e, [e[-1]]))
    tab = from_table(xs, es, name="simulated")
    warn = ()
    if abs(st.input_volume_ml - volume_ml) > 1e-6:
        warn = (f"simulation stopped at {st.input_volume_ml:.3g} mL before {volume_ml:g} mL "
                f"({sim.stopped}); the profile is the last converged one",)
    desc = (f"simulated top-surface strain at V_in = {st.input_volume_ml:.3g} mL "
            f"(P = {st.pressure_kpa:.3g} kPa; {sim.material.name}, mesh "
            f"{sim.mesh['size_mm']:g} mm, channel on the {sim.section.channel_face} face)")
    return Profile("simulated", tab.x, tab.e0, tab.e1, desc, warnings=warn,
                   peak_r_over_R=float(r[int(np.argmax(e))]))
