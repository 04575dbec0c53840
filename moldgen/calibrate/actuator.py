"""Calibrate the silicone from the bench: fit the material scale (one factor on every modulus of
the chosen material) -- and the sheet's stiffness where the data carry it -- to an actuator's
measured inflation curve, with the section FE of that design as built.

Data (CSV, a header row): ``input_volume_ml`` and/or ``pressure_kpa``, optionally ``phi_deg``
and ``dome_height_mm``. With a volume column the FE is volume-controlled (the syringe) and
compared on every other column; with pressure only, it is pressure-controlled and compared on
``phi_deg`` / ``dome_height_mm`` (at least one is then needed).

Fit: Gauss-Newton in the logarithm of each constant (positive by construction), Jacobian by
forward differences of the FE (:data:`FD_STEP`), residuals of each column divided by that
column's largest measured magnitude (so kPa, degrees and mm weigh alike). 95 % intervals from
the Jacobian at the solution: cov = s^2 (J^T J)^-1 with s^2 = SSR / (n - p) and Student's t of
n - p degrees of freedom (a linearised interval, exact only where the model is linear in the log
constants over the interval). A constant whose Jacobian column is below
:data:`MIN_RELATIVE_SENSITIVITY` of the material scale's is not constrained by the data: it is
left at its value and the result says so.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError

COLUMNS = ("input_volume_ml", "pressure_kpa", "phi_deg", "dome_height_mm")
OBSERVABLES = ("pressure_kpa", "phi_deg", "dome_height_mm")
#: Fewest data rows: one constant (or two) and an error estimate need n - p >= 2.
MIN_POINTS = 3
#: Forward-difference step in the log of a constant (2 %: far above the FE's Newton tolerance,
#: 1e-8 relative, so the difference is not noise).
FD_STEP = 0.02
MAX_ITER = 10
#: Converged when the log-step of every constant is below this (0.01 % relative).
STEP_TOL = 1e-4
#: A constant whose Jacobian column norm is below this fraction of the material scale's is not
#: determined by the data.
MIN_RELATIVE_SENSITIVITY = 1e-3
#: Plausible ranges of the measured columns; outside, a units warning (an actuator of this
#: kind works at 0-60 kPa (Tang & Yin drive theirs at 30-40 kPa) with at most ~100 mL of air;
#: a rim angle past 180 deg is impossible, one below 1.6 (rad) everywhere may be radians).
PRESSURE_PLAUSIBLE_KPA = (0.0, 200.0)
VOLUME_PLAUSIBLE_ML = (0.0, 500.0)
#: Simulated-curve points drawn in the picture.
CURVE_POINTS = 12


@dataclass(frozen=True)
class ActuatorData:
    """Measured rows, sorted by the control column (columns absent are None)."""

    columns: tuple[str, ...]
    input_volume_ml: tuple[float, ...] | None
    pressure_kpa: tuple[float, ...] | None
    phi_deg: tuple[float, ...] | None
    dome_height_mm: tuple[float, ...] | None
    source: str = ""

    @property
    def control(self) -> str:
        return "volume" if self.input_volume_ml is not None else "pressure"

    @property
    def loads(self) -> tuple[float, ...]:
        return self.input_volume_ml if self.control == "volume" else self.pressure_kpa

    @property
    def observed(self) -> tuple[str, ...]:
        return tuple(c for c in OBSERVABLES if getattr(self, c) is not None
                     and not (self.control == "pressure" and c == "pressure_kpa"))

    def __len__(self) -> int:
        return len(self.loads)


def read_csv(path: str | Path) -> ActuatorData:
    """Read and check an actuator CSV (one line per problem: SpecError naming the file)."""
    label = f"actuator data {path}"
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:  # csv.Error: a field over 128 KiB
        raise SpecError(label, "", "a readable UTF-8 CSV file", str(exc)) from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise SpecError(label, "empty", "a header row and data rows")
    header = [h.strip().lower() for h in rows[0]]
    unknown = [h for h in header if h not in COLUMNS]
    if unknown:
        raise SpecError(label, ",".join(unknown), "columns among " + ", ".join(COLUMNS))
    if "input_volume_ml" not in header and "pressure_kpa" not in header:
        raise SpecError(label, ",".join(header), "an input_volume_ml or pressure_kpa column")
    if "input_volume_ml" not in header and not ({"phi_deg", "dome_height_mm"} & set(header)):
        raise SpecError(label, ",".join(header), "phi_deg or dome_height_mm beside "
                        "pressure_kpa (pressure alone says nothing about the material)")
    if set(header) <= {"input_volume_ml"}:
        raise SpecError(label, ",".join(header), "a measured column beside input_volume_ml "
                        "(pressure_kpa, phi_deg or dome_height_mm)")
    data: dict[str, list[float]] = {h: [] for h in header}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise SpecError(f"{label} line {i}", ",".join(row), f"{len(header)} values")
        for h, cell in zip(header, row):
            try:
                v = float(cell)
            except ValueError:
                raise SpecError(f"{label} line {i} column {h}", cell.strip(),
                                "a number") from None
            if not math.isfinite(v):
                raise SpecError(f"{label} line {i} column {h}", cell.strip(),
                                "a finite number")
            if h in ("input_volume_ml", "pressure_kpa") and v < 0:
                raise SpecError(f"{label} line {i} column {h}", cell.strip(), ">= 0")
            data[h].append(v)
    n = len(rows) - 1
    if n < MIN_POINTS:
        raise SpecError(label, f"{n} rows", f"at least {MIN_POINTS} data rows (too few points "
                        "to fit a constant and estimate its interval)")
    control = "input_volume_ml" if "input_volume_ml" in data else "pressure_kpa"
    order = np.argsort(data[control], kind="stable")
    loads = [data[control][i] for i in order]
    if any(b <= a for a, b in zip(loads, loads[1:])):
        raise SpecError(f"{label} column {control}", "repeated values",
                        "distinct values (one row per load)")
    if loads[-1] <= 0:
        raise SpecError(f"{label} column {control}", "all zero", "some positive load")
    cols = {h: tuple(data[h][i] for i in order) for h in header}
    return ActuatorData(columns=tuple(header), input_volume_ml=cols.get("input_volume_ml"),
                        pressure_kpa=cols.get("pressure_kpa"), phi_deg=cols.get("phi_deg"),
                        dome_height_mm=cols.get("dome_height_mm"), source=str(path))


def data_warnings(data: ActuatorData) -> list[str]:
    """The honest limits of the data, one line each."""
    out = []
    if data.pressure_kpa is not None:
        p = max(data.pressure_kpa)
        lo, hi = PRESSURE_PLAUSIBLE_KPA
        if p > hi:
            out.append(f"pressure_kpa up to {p:g}: units look wrong (Pa or mbar given as kPa?)")
        elif 0 < p < 0.2 and data.control == "volume":
            out.append(f"pressure_kpa at most {p:g}: units look wrong (bar or MPa given as "
                       "kPa?)")
    if data.input_volume_ml is not None and max(data.input_volume_ml) > VOLUME_PLAUSIBLE_ML[1]:
        out.append(f"input_volume_ml up to {max(data.input_volume_ml):g}: units look wrong "
                   "(uL or mm^3 given as mL?)")
    if data.phi_deg is not None:
        a = max(abs(v) for v in data.phi_deg)
        if a > 180:
            out.append(f"|phi_deg| up to {a:g}: not an angle in degrees")
        elif 0 < a < 1.6 and len(data) >= MIN_POINTS:
            out.append(f"|phi_deg| at most {a:g}: radians given as degrees?")
    if data.control == "volume" and data.pressure_kpa is not None:
        p = np.asarray(data.pressure_kpa)
        dp = np.diff(p)
        k = int(np.argmax(p))
        if np.any(dp[:k] < 0) or np.any(dp[k:] > 0):
            out.append("pressure_kpa is not monotone in input_volume_ml (rises and falls "
                       "more than once): a leak or a reading error? the fit uses it as given")
    if data.control == "pressure":
        for c in ("phi_deg", "dome_height_mm"):
            v = getattr(data, c)
            if v is not None:
                d = np.sign(np.diff(v))
                d = d[d != 0]
                if d.size and np.any(d != d[0]):
                    out.append(f"{c} is not monotone in pressure_kpa")
    return out


@dataclass(frozen=True)
class Constant:
    name: str
    value: float
    low: float
    high: float
    unit: str
    start: float
    fitted: bool = True

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class ActuatorFit:
    spec: object
    data: ActuatorData
    base_material: object
    material: object                      # the fitted Material
    constants: tuple[Constant, ...]       # scale, mu0_kpa, (sheet)
    residual_rms: dict                    # per observed column, in its unit
    points: int
    dof: int
    iterations: int
    fe_runs: int
    mesh_mm: float
    curves: dict                          # load -> simulated columns at the fitted constants
    warnings: tuple[str, ...] = field(default=())
    notes: tuple[str, ...] = field(default=())
    elapsed_s: float = 0.0

    def constant(self, name: str) -> Constant:
        return next(c for c in self.constants if c.name == name)

    def to_dict(self) -> dict:
        return {"design": self.spec.name, "data": self.data.source,
                "control": self.data.control, "observed": list(self.data.observed),
                "points": self.points, "dof": self.dof,
                "base_material": self.base_material.to_dict(),
                "material": self.material.to_dict(),
                "constants": [c.to_dict() for c in self.constants],
                "mu0_kpa": self.material.mu0, "residual_rms": self.residual_rms,
                "iterations": self.iterations, "fe_runs": self.fe_runs,
                "mesh_mm": self.mesh_mm, "curves": self.curves,
                "warnings": list(self.warnings), "notes": list(self.notes),
                "elapsed_s": self.elapsed_s, "spec": self.spec.to_dict()}


def spec_from_report(path: str | Path):
    """The design of a build's report.json (its ``spec``)."""
    import json

    from moldgen.spec.designspec import FIELD_NAMES, spec_from_mapping

    try:
        rep = json.loads(Path(path).read_text())
        spec = rep["spec"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError("--design", str(path), "a build's report.json (with its 'spec')",
                        str(exc)) from None
    return spec_from_mapping({k: v for k, v in spec.items() if k in FIELD_NAMES})


class _Model:
    """The FE of the design as a function of the log constants: simulated columns at the
    measured loads (None where the FE did not reach them)."""

    def __init__(self, spec, data: ActuatorData, base, h: float, names: tuple[str, ...],
                 log: Callable[[str], None] | None):
        self.spec, self.data, self.base, self.h, self.names, self.log = (
            spec, data, base, h, names, log)
        self.runs = 0

    def at(self, q: np.ndarray):
        spec, mat = self.spec, self.base
        for name, v in zip(self.names, np.exp(q)):
            if name == "scale":
                mat = self.base.scaled(float(v))
            elif name == "sheet":
                spec = dataclasses.replace(spec, sheet_stiffness=float(v))
        return spec, mat

    def simulate(self, q: np.ndarray, loads=None):
        from moldgen.simulate.cache import simulate

        spec, mat = self.at(q)
        loads = list(self.data.loads if loads is None else loads)
        kw = {"volumes": loads} if self.data.control == "volume" else {"pressures": loads}
        t0 = time.perf_counter()
        sim = simulate(spec, material=mat, h=self.h, **kw)
        self.runs += 1
        if self.log:
            self.log(f"  {', '.join(f'{n} {v:.5g}' for n, v in zip(self.names, np.exp(q)))}: "
                     f"{len(sim.steps)} loads ({time.perf_counter() - t0:.1f} s)")
        return sim

    def columns(self, q: np.ndarray) -> dict | None:
        sim = self.simulate(q)
        key = "input_volume_ml" if self.data.control == "volume" else "pressure_kpa"
        out = {c: [] for c in OBSERVABLES}
        for load in self.data.loads:
            st = _step_at(sim, key, load)
            if st is None:
                return None
            for c in OBSERVABLES:
                out[c].append(getattr(st, c))
        return out


def _step_at(sim, key: str, load: float):
    for s in sim.steps:
        if abs(getattr(s, key) - load) <= 1e-9 * max(1.0, abs(load)):
            return s
    return None


def _residuals(data: ActuatorData, cols: dict, scales: dict) -> np.ndarray:
    parts = []
    for c in data.observed:
        parts.append((np.asarray(cols[c]) - np.asarray(getattr(data, c))) / scales[c])
    return np.concatenate(parts)


def calibrate_actuator(spec, data: ActuatorData, *, material=None,
                       h: float = C.SIM_DEFAULT_H_MM, fit_sheet: bool | None = None,
                       log: Callable[[str], None] | None = None) -> ActuatorFit:
    """Fit the material scale (and, with ``fit_sheet``, or by default when the design has a
    sheet, its stiffness) to ``data``. See the module docstring."""
    from scipy import stats

    from moldgen.spec.construction import construction
    from moldgen.simulate.material import DEFAULT_MATERIAL, Material, material as get_material

    t0 = time.perf_counter()
    base = (material if isinstance(material, Material)
            else get_material(material or DEFAULT_MATERIAL))
    sheet = construction(spec).sheet
    if fit_sheet and sheet is None:
        raise SpecError("--fit-sheet", "on", "a design with a sheet (--strain-limiter is none)")
    names = ["scale"]
    start = [1.0]
    if sheet is not None and fit_sheet is not False:
        names.append("sheet")
        start.append(sheet.stiffness_kpa_mm / 1e3)
    warnings = data_warnings(data)
    notes = []
    scales = {c: max(max(abs(v) for v in getattr(data, c)), 1e-12) for c in data.observed}
    n = len(data) * len(data.observed)
    model = _Model(spec, data, base, h, tuple(names), log)
    q = np.log(np.asarray(start, dtype=float))

    def resid(qq):
        cols = model.columns(qq)
        return None if cols is None else _residuals(data, cols, scales)

    r = resid(q)
    if r is None:
        raise SpecError("actuator data", f"up to {data.loads[-1]:g}",
                        "loads the FE of the design reaches with the starting material "
                        f"({base.name}): the simulation stops before the last measured load")
    if data.control == "volume" and "pressure_kpa" in data.observed:
        # predictor: the pressure at a given state scales with the moduli (the syringe's air
        # compression aside), so the least-squares ratio of measured to simulated pressure is
        # nearly the scale; taken if it lowers the misfit
        cols0 = model.columns(q)
        ps, pm = np.asarray(cols0["pressure_kpa"]), np.asarray(data.pressure_kpa)
        if float(ps @ ps) > 0:
            ratio = float(ps @ pm) / float(ps @ ps)
            if ratio > 0:
                q1 = q.copy()
                q1[0] += math.log(ratio)
                r1 = resid(q1)
                if r1 is not None and float(r1 @ r1) < float(r @ r):
                    q, r = q1, r1
    it = 0
    J = None
    free = list(range(len(names)))
    for it in range(1, MAX_ITER + 1):
        J = np.zeros((len(r), len(names)))
        for j in free:
            dq = q.copy()
            dq[j] += FD_STEP
            rj = resid(dq)
            if rj is None:
                dq[j] -= 2 * FD_STEP
                rj = resid(dq)
                J[:, j] = (r - rj) / FD_STEP if rj is not None else 0.0
            else:
                J[:, j] = (rj - r) / FD_STEP
        if len(free) > 1 and it == 1:
            norms = np.linalg.norm(J, axis=0)
            for j in list(free[1:]):
                if norms[j] < MIN_RELATIVE_SENSITIVITY * norms[0]:
                    free.remove(j)
                    notes.append(f"the data do not constrain the {names[j]} stiffness "
                                 f"(sensitivity {norms[j]:.2e} against {norms[0]:.2e} for "
                                 "the material scale): kept at "
                                 f"{math.exp(q[j]):g} N/mm")
        Jf = J[:, free]
        step, *_ = np.linalg.lstsq(Jf, -r, rcond=None)
        if np.max(np.abs(step)) < STEP_TOL:
            break
        accepted = False
        for _ in range(6):  # step halving: the FE may not reach the loads, or SSR may rise
            qn = q.copy()
            qn[free] += step
            rn = resid(qn)
            if rn is not None and float(rn @ rn) <= float(r @ r) * (1 + 1e-12):
                accepted = True
                break
            step = step / 2
        if not accepted:
            notes.append("Gauss-Newton step could not lower the misfit: stopped at the best "
                         "constants found")
            break
        q, r = qn, rn
    p = len(free)
    dof = n - p
    if dof < 1:
        raise SpecError("actuator data", f"{n} values", f"more than {p} measured values "
                        "(too few points for the fitted constants)")
    ssr = float(r @ r)
    Jf = J[:, free]
    try:
        cov = (ssr / dof) * np.linalg.inv(Jf.T @ Jf)
    except np.linalg.LinAlgError:
        cov = np.full((p, p), np.inf)
    t = float(stats.t.ppf(0.975, dof))
    fitted_spec, fitted_mat = model.at(q)
    consts = []
    for k, name in enumerate(names):
        if k in free:
            sd = math.sqrt(max(cov[free.index(k), free.index(k)], 0.0))
            lo, hi = math.exp(q[k] - t * sd), math.exp(q[k] + t * sd)
        else:
            lo = hi = math.exp(q[k])
        unit = "" if name == "scale" else "N/mm"
        consts.append(Constant(name, math.exp(q[k]), lo, hi, unit, start[k], k in free))
        if name == "scale":
            consts.append(Constant("mu0_kpa", fitted_mat.mu0, base.mu0 * lo, base.mu0 * hi,
                                   "kPa", base.mu0, True))
    if len(data) < 2 * p + 1:
        warnings.append(f"{len(data)} load points for {p} constant(s): the intervals are wide "
                        "and rest on the linearisation")
    cols = model.columns(q)
    rms = {c: float(np.sqrt(np.mean((np.asarray(cols[c]) - np.asarray(getattr(data, c))) ** 2)))
           for c in data.observed}
    curves = _curves(model, q, data)
    # the scaled base, renamed: its family, shape and fitted range are the base's
    fitted = dataclasses.replace(
        fitted_mat, name=f"{base.name}-calibrated",
        source=(f"{base.name} x {math.exp(q[0]):.4g} fitted by moldgen calibrate actuator to "
                f"{data.source} ({spec.name}, section FE mesh {h:g} mm)"))
    return ActuatorFit(spec=fitted_spec, data=data, base_material=base, material=fitted,
                       constants=tuple(consts), residual_rms=rms, points=len(data), dof=dof,
                       iterations=it, fe_runs=model.runs, mesh_mm=h, curves=curves,
                       warnings=tuple(warnings), notes=tuple(notes),
                       elapsed_s=time.perf_counter() - t0)


def _curves(model: _Model, q: np.ndarray, data: ActuatorData) -> dict:
    """The simulated curves at the fitted constants, from 0 to the last measured load."""
    top = data.loads[-1]
    loads = sorted(set(np.round(np.linspace(0.0, top, CURVE_POINTS + 1)[1:], 9).tolist())
                   | set(data.loads))
    sim = model.simulate(q, loads)
    out = {c: [getattr(s, c) for s in sim.steps] for c in COLUMNS}
    out["stopped"] = sim.stopped
    return out


# --- outputs ----------------------------------------------------------------------------------
def material_toml(fit: ActuatorFit) -> str:
    """``material.toml`` in the format :func:`moldgen.simulate.material.load_material` reads
    (``--material FILE``), the fit in its [fit] table (not read back)."""
    from moldgen.simulate.material import to_toml

    sc = fit.constant("scale")
    mu = fit.constant("mu0_kpa")
    extra = {"written_by": "moldgen calibrate actuator",
             "base_material": fit.base_material.name, "scale": sc.value,
             "scale_95_low": sc.low, "scale_95_high": sc.high, "mu0_kpa": mu.value,
             "mu0_kpa_95_low": mu.low, "mu0_kpa_95_high": mu.high, "design": fit.spec.name,
             "data": fit.data.source, "points": int(fit.points), "mesh_mm": fit.mesh_mm}
    for c in fit.constants:
        if c.name == "sheet":
            extra["sheet_stiffness_n_per_mm"] = c.value
            extra["sheet_stiffness_fitted"] = "yes" if c.fitted else "no"
    return to_toml(fit.material, extra)


def svg(fit: ActuatorFit) -> str:
    """Measured (dots) against simulated (line) curves, one panel per observed column."""
    data = fit.data
    xkey = "input_volume_ml" if data.control == "volume" else "pressure_kpa"
    xlabel = "input volume, mL" if xkey == "input_volume_ml" else "pressure, kPa"
    labels = {"pressure_kpa": "pressure, kPa", "phi_deg": "rim angle phi, deg",
              "dome_height_mm": "dome height, mm"}
    panels = list(data.observed)
    W, H, M = 360, 260, 52
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{W * len(panels)}" height="{H}" '
           'font-family="sans-serif" font-size="11">']
    for k, c in enumerate(panels):
        ox = k * W
        xs_m, ys_m = np.asarray(data.loads), np.asarray(getattr(data, c))
        xs_s, ys_s = np.asarray(fit.curves[xkey]), np.asarray(fit.curves[c])
        allx = np.concatenate([xs_m, xs_s, [0.0]])
        ally = np.concatenate([ys_m, ys_s, [0.0]])
        x0, x1 = _nice(allx.min(), allx.max())
        y0, y1 = _nice(ally.min(), ally.max())

        def X(v):
            return ox + M + (v - x0) / (x1 - x0) * (W - 1.5 * M)

        def Y(v):
            return H - M + (v - y0) / (y1 - y0) * -(H - 1.6 * M)
        out.append(f'<rect x="{X(x0):.1f}" y="{Y(y1):.1f}" width="{X(x1) - X(x0):.1f}" '
                   f'height="{Y(y0) - Y(y1):.1f}" fill="none" stroke="#444"/>')
        for v in np.linspace(x0, x1, 5):
            out.append(f'<line x1="{X(v):.1f}" y1="{Y(y0):.1f}" x2="{X(v):.1f}" '
                       f'y2="{Y(y0) + 4:.1f}" stroke="#444"/><text x="{X(v):.1f}" '
                       f'y="{Y(y0) + 16:.1f}" text-anchor="middle">{v:.3g}</text>')
        for v in np.linspace(y0, y1, 5):
            out.append(f'<line x1="{X(x0) - 4:.1f}" y1="{Y(v):.1f}" x2="{X(x0):.1f}" '
                       f'y2="{Y(v):.1f}" stroke="#444"/><text x="{X(x0) - 6:.1f}" '
                       f'y="{Y(v) + 4:.1f}" text-anchor="end">{v:.3g}</text>')
        out.append(f'<text x="{(X(x0) + X(x1)) / 2:.1f}" y="{H - 12}" '
                   f'text-anchor="middle">{xlabel}</text>')
        out.append(f'<text x="{X(x0):.1f}" y="{Y(y1) - 8:.1f}">{labels[c]}</text>')
        pts = " ".join(f"{X(a):.1f},{Y(b):.1f}" for a, b in zip(xs_s, ys_s))
        out.append(f'<polyline points="{pts}" fill="none" stroke="#c03" stroke-width="1.5"/>')
        for a, b in zip(xs_m, ys_m):
            out.append(f'<circle cx="{X(a):.1f}" cy="{Y(b):.1f}" r="3" fill="#036"/>')
    out.append(f'<text x="8" y="14">measured (dots) and section FE at the fitted material '
               f'(line): {fit.material.name}, mu0 = {fit.material.mu0:.4g} kPa</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def _nice(lo: float, hi: float) -> tuple[float, float]:
    if hi - lo <= 0:
        hi = lo + 1.0
    pad = 0.05 * (hi - lo)
    return lo - (pad if lo < 0 else 0.0), hi + pad
