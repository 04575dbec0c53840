"""Calibrate the silicone from the bench: fit the material scale (one factor on every modulus of
the chosen material) -- and the sheet's stiffness where the data carry it -- to an actuator's
measured inflation curve, with the section FE of that design as built.

Fit: Gauss-Newton in the logarithm of each constant (positive by construction), Jacobian by
forward differences of the FE (:data:`FD_STEP`), residuals of each column divided by that
column's largest measured magnitude (so kPa, degrees and mm weigh alike). 95 % intervals from
the Jacobian at the solution: cov = s^2 (J^T J)^-1 with s^2 = SSR / (n - p) and Student's t of
n - p degrees of freedom (a linearised interval, exact only where the model is linear in the log
constants over the interval). A constant whose Jacobian column is below
:data:`MIN_RELATIVE_SENSITIVITY` of the material scale's is not constrained by the data: it is
left at its value and the result says so.

The measured data are read and checked by :mod:`.actuator_data`; the fit's files (material.toml,
the picture) are made by :mod:`.actuator_files`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from moldgen import constants as C
from moldgen.calibrate.actuator_data import COLUMNS, OBSERVABLES, ActuatorData, data_warnings
from moldgen.errors import SpecError

#: Forward-difference step in the log of a constant (2 %: far above the FE's Newton tolerance,
#: 1e-8 relative, so the difference is not noise).
FD_STEP = 0.02
MAX_ITER = 10
#: Converged when the log-step of every constant is below this (0.01 % relative).
STEP_TOL = 1e-4
#: A constant whose Jacobian column norm is below this fraction of the material scale's is not
#: determined by the data.
MIN_RELATIVE_SENSITIVITY = 1e-3
#: Simulated-curve points drawn in the picture.
CURVE_POINTS = 12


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
