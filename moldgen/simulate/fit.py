"""Least-squares fits of the hyperelastic families of :mod:`moldgen.simulate.hyperelastic` to
incompressible uniaxial nominal-stress data, with 95 % confidence intervals.

Residuals are relative, r_i = P_model(l_i) / P_i - 1, so every strain band counts by its
relative error (an absolute fit of a curve rising 100x would ignore the small strains); rows
with P_i <= 0 carry no relative information and must be left out by the caller. Stability is
enforced by bounds where the family allows it (Yeoh: C_i0 >= 0; Ogden: mu_i alpha_i > 0 term by
term; Gent: Jm above the data's I1 - 3) and checked after the fit (Material.stability).

Confidence intervals: the Jacobian of the residuals at the optimum, cov = s^2 (J^T J)^-1 with
s^2 = sum r^2 / (n - p), half-width t_{0.975, n-p} sqrt(cov_kk) (the usual linearised
least-squares interval; exact for the linear families with Gaussian relative noise); mu0's by
the delta method. A constant at its stability bound is dropped and the fit repeated with fewer
terms (said in ``notes``); a constant whose interval exceeds its value is flagged as not
constrained by the data.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from moldgen.simulate.hyperelastic import Material

#: Fit families by name: (model, number of terms)
FAMILIES = {"neo-hookean": ("yeoh", 1), "yeoh2": ("yeoh", 2), "yeoh": ("yeoh", 3),
            "gent": ("gent", 1), "ogden1": ("ogden", 1), "ogden2": ("ogden", 2),
            "ogden3": ("ogden", 3)}
#: The family with one constant fewer, when the data do not constrain every constant.
FEWER = {"yeoh": "yeoh2", "yeoh2": "neo-hookean", "ogden3": "ogden2", "ogden2": "ogden1",
         "ogden1": "neo-hookean", "gent": "neo-hookean"}
#: Ogden exponents are searched in |alpha| within these bounds, from these starts (the
#: exponents of rubber fits lie in -5..10: Ogden 1972, Treloar data: 1.3, 5.0, -2.0)
OGDEN_ALPHA_BOUNDS = (0.05, 30.0)
OGDEN_STARTS = {1: [(1.0,), (2.0,), (4.0,), (8.0,), (-2.0,)],
                2: [(1.0, 3.0), (2.0, 5.0), (1.5, 8.0), (2.0, -2.0)],
                3: [(1.3, 5.0, -2.0), (1.0, 3.0, 6.0), (2.0, 4.0, 8.0)]}


@dataclass(frozen=True)
class Fit:
    family: str
    material: Material
    names: tuple[str, ...]
    values: tuple[float, ...]
    ci95: tuple[float, ...]            # half-widths, same units as values
    mu0_kpa: float
    mu0_ci95: float
    n: int
    rms_rel: float
    residuals_rel: tuple[float, ...]
    stretch_range: tuple[float, float]
    stability: dict
    notes: tuple[str, ...] = field(default=())

    @property
    def stable(self) -> bool:
        return bool(self.stability["stable"])

    def unconstrained(self) -> tuple[str, ...]:
        """Constants whose 95 % interval is wider than their value."""
        return tuple(k for k, v, h in zip(self.names, self.values, self.ci95)
                     if not (np.isfinite(h) and h < abs(v)))

    def to_dict(self) -> dict:
        return {"family": self.family, "model": self.material.label,
                "constants": {k: {"value": v, "ci95": h if np.isfinite(h) else None}
                              for k, v, h in zip(self.names, self.values, self.ci95)},
                "units": "moduli kPa, exponents and Jm dimensionless",
                "mu0_kpa": self.mu0_kpa,
                "mu0_ci95_kpa": self.mu0_ci95 if np.isfinite(self.mu0_ci95) else None,
                "points": self.n, "rms_relative": self.rms_rel,
                "stretch_range": list(self.stretch_range),
                "strain_range_percent": [100 * (s - 1) for s in self.stretch_range],
                "stable": self.stable, "stability": self.stability,
                "not_constrained": list(self.unconstrained()), "notes": list(self.notes)}


def _tval(dof: int) -> float:
    """Student's t quantile 0.975 (scipy.special: scipy.stats takes seconds to import)."""
    from scipy.special import stdtrit

    return float(stdtrit(max(dof, 1), 0.975))


def _intervals(jac, r, grad_mu0):
    n, p = jac.shape
    dof = n - p
    if dof <= 0:
        return (np.full(p, np.inf), np.inf)
    s2 = float(r @ r) / dof
    JtJ = jac.T @ jac
    try:
        cov = s2 * np.linalg.inv(JtJ)
        if not np.all(np.isfinite(cov)) or np.linalg.cond(JtJ) > 1e14:
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError:
        return (np.full(p, np.inf), np.inf)
    t = _tval(dof)
    half = t * np.sqrt(np.clip(np.diag(cov), 0.0, None))
    mu = t * float(np.sqrt(max(grad_mu0 @ cov @ grad_mu0, 0.0)))
    return half, mu


def _material(model, c, shape, max_stretch, name, source):
    return Material(name, tuple(float(v) for v in c), source, model=model,
                    shape=tuple(float(v) for v in shape), max_stretch=max_stretch)


def _fit_yeoh(lam, s, terms, notes):
    from scipy.optimize import lsq_linear

    x = lam * lam + 2.0 / lam - 3.0
    g = 2.0 * (lam - lam ** -2)
    while True:
        X = np.column_stack([g * (i + 1) * x ** i for i in range(terms)]) / s[:, None]
        sol = lsq_linear(X, np.ones_like(s), bounds=(0.0, np.inf), method="bvls")
        c = sol.x
        if terms > 1 and c[-1] <= 1e-12 * max(c[0], 1e-30):
            free = np.linalg.lstsq(X, np.ones_like(s), rcond=None)[0]
            notes.append(f"C{terms}0 at its stability bound 0 (unconstrained: "
                         f"C{terms}0 = {free[-1]:.3g} kPa, which loses convexity in I1 beyond "
                         f"the data): fitted with {terms - 1} term{'s' if terms > 2 else ''}")
            terms -= 1
            continue
        r = X @ c - 1.0
        grad = np.zeros(terms)
        grad[0] = 2.0
        return c, (), X, r, grad


def _fit_gent(lam, s, notes):
    from scipy.optimize import least_squares

    x = lam * lam + 2.0 / lam - 3.0
    g = lam - lam ** -2
    xmax = float(x.max())

    def res(q):
        mu, Jm = q
        return mu * Jm / (Jm - x) * g / s - 1.0

    mu_nh = float(np.sum(g / s) / np.sum((g / s) ** 2))
    best = None
    for k in (1.05, 1.5, 3.0, 10.0, 100.0):
        sol = least_squares(res, [mu_nh, k * xmax], bounds=([1e-9, xmax * (1 + 1e-6)],
                                                              [np.inf, 1e9]), x_scale="jac")
        if best is None or sol.cost < best.cost:
            best = sol
    q = best.x
    if q[1] > 1e8:
        notes.append("Jm at its upper bound: no stiffening in the data (Gent -> neo-Hookean)")
    return (q[0],), (q[1],), best.jac, best.fun, np.array([1.0, 0.0])


def _fit_ogden(lam, s, terms, notes):
    """Variable projection: for given exponents the moduli are a bounded linear least-squares
    problem (mu_i alpha_i >= 0); the exponents are searched from a grid of starts, then the
    full (mu, alpha) problem is polished for its Jacobian."""
    from scipy.optimize import least_squares, lsq_linear

    lo, hi = OGDEN_ALPHA_BOUNDS

    def basis(al):
        return np.column_stack([(lam ** (a - 1.0) - lam ** (-0.5 * a - 1.0)) / s for a in al])

    def inner(al):
        X = basis(al)
        sg = np.sign(al)
        sol = lsq_linear(X * sg, np.ones_like(s), bounds=(0.0, np.inf), method="bvls")
        return sg * sol.x, X @ (sg * sol.x) - 1.0

    def outer(al):
        return inner(al)[1]

    def res(q):
        return basis(q[terms:]) @ q[:terms] - 1.0

    best = None
    for al0 in OGDEN_STARTS[terms]:
        al0 = np.array(al0, float)
        lb = np.where(al0 > 0, lo, -hi)
        ub = np.where(al0 > 0, hi, -lo)
        sol = least_squares(outer, al0, bounds=(lb, ub), x_scale=1.0, max_nfev=400)
        if best is None or sol.cost < best[0]:
            best = (sol.cost, sol.x, lb, ub)
    _, al, lb_a, ub_a = best
    mu, _ = inner(al)
    sg = np.sign(al)
    lb = np.concatenate([np.where(sg > 0, 0.0, -np.inf), lb_a])
    ub = np.concatenate([np.where(sg > 0, np.inf, 0.0), ub_a])
    q0 = np.clip(np.concatenate([mu, al]), lb, ub)
    sol = least_squares(res, q0, bounds=(lb, ub), x_scale="jac")
    mu, al = sol.x[:terms], sol.x[terms:]
    if terms > 1 and np.any(np.abs(mu * al) < 1e-6 * np.abs(mu * al).max()):
        notes.append(f"an Ogden term at its stability bound mu alpha = 0: the data do not "
                     f"carry {terms} terms; fitted with {terms - 1}")
        return _fit_ogden(lam, s, terms - 1, notes)
    grad = np.concatenate([0.5 * al, 0.5 * mu])
    return tuple(mu), tuple(al), sol.jac, sol.fun, grad


def fit_constrained(family: str, stretch, nominal_kpa, **kw) -> Fit:
    """:func:`fit`, falling back to the family with fewer constants (FEWER) while some
    constant is not constrained by the data; the notes say so."""
    notes: list[str] = []
    while True:
        f = fit(family, stretch, nominal_kpa, **kw)
        bad = f.unconstrained()
        if not bad or family not in FEWER:
            break
        notes.append(f"{family}: {', '.join(bad)} not constrained by the data (95 % interval "
                     f"wider than the value): fell back to {FEWER[family]}")
        family = FEWER[family]
    return _with_note(f, "; ".join(notes)) if notes else f


def fit(family: str, stretch, nominal_kpa, *, name: str | None = None,
        source: str = "least-squares fit") -> Fit:
    """Fit ``family`` (neo-hookean, yeoh, gent, ogden2, ogden3) to uniaxial (stretch,
    nominal stress kPa) data with every nominal stress > 0. The material's fitted range is the
    largest stretch of the data."""
    model, terms = FAMILIES[family]
    lam = np.asarray(stretch, dtype=float)
    s = np.asarray(nominal_kpa, dtype=float)
    if lam.shape != s.shape or lam.ndim != 1 or np.any(s <= 0) or np.any(lam <= 1.0):
        raise ValueError("fit needs matching 1-D arrays with stretch > 1 and stress > 0")
    notes: list[str] = []
    if model == "yeoh":
        c, shape, jac, r, grad = _fit_yeoh(lam, s, terms, notes)
    elif model == "gent":
        c, shape, jac, r, grad = _fit_gent(lam, s, notes)
    else:
        c, shape, jac, r, grad = _fit_ogden(lam, s, terms, notes)
    mat = _material(model, c, shape, float(lam.max()), name or f"fit-{family}", source)
    half, mu_half = _intervals(np.asarray(jac), np.asarray(r), grad)
    names = tuple(mat.constants())
    if model == "ogden":   # constants() interleaves mu_i, alpha_i; the fit vector is (mu, alpha)
        n = len(c)
        order = [k for i in range(n) for k in (i, n + i)]
        half = half[order]
    values = tuple(mat.constants().values())
    fitobj = Fit(family=family, material=mat, names=names, values=values,
                 ci95=tuple(float(h) for h in half), mu0_kpa=mat.mu0, mu0_ci95=float(mu_half),
                 n=len(lam), rms_rel=float(np.sqrt(np.mean(np.asarray(r) ** 2))),
                 residuals_rel=tuple(float(v) for v in r),
                 stretch_range=(float(lam.min()), float(lam.max())),
                 stability=mat.stability(), notes=tuple(notes))
    bad = fitobj.unconstrained()
    if bad:
        fitobj = _with_note(fitobj, "not constrained by the data (95 % interval wider than the "
                            "value): " + ", ".join(bad))
    return fitobj


def _with_note(f: Fit, note: str) -> Fit:
    import dataclasses

    return dataclasses.replace(f, notes=f.notes + (note,))


def band_errors(mat: Material, stretch, nominal_kpa, bands) -> list[dict]:
    """Relative RMS and max |error| (%), and RMS in kPa, of ``mat`` per strain band
    ((lo, hi] in engineering strain)."""
    lam = np.asarray(stretch, float)
    s = np.asarray(nominal_kpa, float)
    e = lam - 1.0
    P = mat.uniaxial_nominal_stress(lam)
    out = []
    for lo, hi in bands:
        k = (e > lo) & (e <= hi)
        if not np.any(k):
            out.append({"band": (lo, hi), "n": 0})
            continue
        rel = P[k] / s[k] - 1.0
        out.append({"band": (lo, hi), "n": int(k.sum()),
                    "rms_rel_percent": float(100 * np.sqrt(np.mean(rel ** 2))),
                    "max_rel_percent": float(100 * np.max(np.abs(rel))),
                    "rms_kpa": float(np.sqrt(np.mean((P[k] - s[k]) ** 2)))})
    return out
