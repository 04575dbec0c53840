"""Time per evaluation against error for the doming model's routes, and vectorised throughput.

    python benchmarks/model.py [--quick]

Routes, on the same plate problem and the same strain profiles (the paper's printed fits
``paper-s1``/``paper-s3`` at their theta, the ``calibrated`` triangle, disk and annulus):

* closed form -- ``moldgen.model.predict(spec)`` (the whole API call: profile, both models,
  101-point u_z profile) and its core ``closed_form.functionals`` on given segments;
* adaptive quadrature -- ``moldgen.model.quadrature.predict_callable`` (scipy ``quad`` on each
  smooth piece) at several ``epsrel``, with a plain-Python eps(x) and with the Profile object;
* BVP -- ``moldgen.model.bvp.predict_bvp`` (scipy ``solve_bvp``) at several tolerances and
  initial mesh sizes.

Errors: each route against the closed form; the closed form itself against a high-precision
reference (mpmath, 30 digits: psi(x) of the plate solution integrated by tanh-sinh quadrature on
each smooth piece) and against the BVP at its tightest tolerance (fully independent route). The
relative error of a route is the largest over phi, dome height and cavity volume of both the
thin and the composite model (the two differ by one constant factor, so their relative errors
agree to rounding; both are computed and the max is shown).

Times are the best of 5 loops in one process; compare the ratios (x closed form), not the
absolute values, on a shared machine. Heavy imports happen inside functions.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import best_time, fmt_err, fmt_time, machine, table, versions  # noqa: E402

QUANTITIES = ("phi_deg", "dome_height_mm", "cavity_volume_ml")
MODELS = ("thin", "composite")

#: (label, spec overrides) -- the paper's geometry (R = 38, h_s = 9, h_f = 1) unless stated.
CASES = [
    ("paper-s1 th=-1.5", dict(profile="paper-s1", theta=-1.5)),
    ("paper-s1 th=0", dict(profile="paper-s1", theta=0.0)),
    ("paper-s1 th=+1.5", dict(profile="paper-s1", theta=1.5)),
    ("paper-s3 th=0", dict(profile="paper-s3", theta=0.0)),
    ("paper-s3 th=+1.5", dict(profile="paper-s3", theta=1.5)),
    ("paper-s3 th=+3 (R=28,hf=3)", dict(profile="paper-s3", theta=3.0, R=28.0, h_f=3.0)),
    ("calibrated th=-1.5", dict(profile="calibrated", theta=-1.5)),
    ("calibrated th=+3", dict(profile="calibrated", theta=3.0)),
    ("calibrated th=0 rin=0.5", dict(profile="calibrated", theta=0.0, rin=0.5)),
    ("uniform rin=0.5", dict(profile="uniform", rin=0.5)),
]

QUAD_EPSREL = (1e-4, 1e-8, 1e-12)
#: (tol, n_init) of solve_bvp; max_nodes bounds the cost of a setting that does not converge.
BVP_SETTINGS = ((1e-4, 41), (1e-6, 41), (1e-8, 41), (1e-10, 41), (1e-8, 11), (1e-8, 161))
BVP_TIGHT = (1e-11, 41)
BVP_MAX_NODES = 20_000


def _specs():
    from moldgen.spec.designspec import DesignSpec

    return [(label, DesignSpec(**kw)) for label, kw in CASES]


def _scale(spec):
    """Per model: factors from (phi_hat, height_hat, vol_hat) to (deg, mm, mL)."""
    from moldgen.model.closed_form import spec_curvature_factor

    out = {}
    for m in MODELS:
        c = spec_curvature_factor(m, spec)
        R = spec.R
        out[m] = (math.degrees(c * R), c * R * R, c * R ** 4 / 1000.0)
    return out


def _dimensional(spec, hats) -> dict[str, float]:
    out = {}
    for m, (a, b, c) in _scale(spec).items():
        out[f"phi_deg_{m}"] = a * float(hats[0])
        out[f"dome_height_mm_{m}"] = b * float(hats[1])
        out[f"cavity_volume_ml_{m}"] = c * float(hats[2])
    return out


def _rel_err(got: dict, ref: dict) -> float:
    worst = 0.0
    for q in QUANTITIES:
        for m in MODELS:
            k = f"{q}_{m}"
            worst = max(worst, abs(got[k] / ref[k] - 1.0))
    return worst


# --- reference: mpmath at 30 digits -----------------------------------------------------------
def mp_reference(spec, dps: int = 30) -> dict[str, float] | None:
    """phi, height, volume from psi_hat(x) = I1(x)/x + A x + B/x integrated in mpmath.

    I1 (the integral of s eps of a linear piece) is exact polynomial arithmetic in mpmath; the
    height int psi and the volume pi int (x^2 - x0^2) psi use tanh-sinh quadrature on each piece
    between breakpoints -- none of the closed form's segment moments or Taylor series.
    """
    try:
        import mpmath
    except ImportError:
        return None
    from moldgen.spec.profiles import profile_for_spec

    mp = mpmath.mp
    old = mp.dps
    mp.dps = dps
    try:
        prof = profile_for_spec(spec)
        h, e0, e1 = prof.segments(spec.rin)
        x0 = mpmath.mpf(spec.rin)
        nu = mpmath.mpf(spec.nu)
        a = [x0]
        for hi in h[:-1]:
            a.append(a[-1] + mpmath.mpf(float(hi)))
        b = a[1:] + [mpmath.mpf(1)]
        segs = [(a[i], b[i], mpmath.mpf(float(e0[i])), mpmath.mpf(float(e1[i])))
                for i in range(len(h))]

        def seg_I(lo, hi, ea, eb, x):
            """int_lo^x s eps(s) ds on one linear piece (eps = ea at lo, eb at hi)."""
            L = hi - lo
            k = (eb - ea) / L
            c0 = ea - k * lo  # eps = c0 + k s
            return c0 * (x * x - lo * lo) / 2 + k * (x ** 3 - lo ** 3) / 3

        J = sum(seg_I(lo, hi, ea, eb, hi) for lo, hi, ea, eb in segs)
        y = x0 * x0
        d = 1 - y
        alpha = (1 - nu) / (1 + nu) * J / d
        beta = J * y / d
        cum = [mpmath.mpf(0)]
        for lo, hi, ea, eb in segs:
            cum.append(cum[-1] + seg_I(lo, hi, ea, eb, hi))

        height = mpmath.mpf(0)
        vol = mpmath.mpf(0)
        for i, (lo, hi, ea, eb) in enumerate(segs):
            def psi(x, i=i, lo=lo, hi=hi, ea=ea, eb=eb):
                return (cum[i] + seg_I(lo, hi, ea, eb, x)) / x + alpha * x + beta / x
            height += mpmath.quad(psi, [lo, hi])
            vol += mpmath.quad(lambda x: (x * x - y) * psi(x), [lo, hi])
        vol *= mpmath.pi
        phi = 2 * J / ((1 + nu) * d)
        return _dimensional(spec, (float(phi), float(height), float(vol)))
    finally:
        mp.dps = old


# --- routes -------------------------------------------------------------------------------------
def _python_eps(prof):
    """A plain-Python scalar eps(x) of the profile (what a user-supplied callable looks like)."""
    pieces = prof.linear_coefficients()

    def eps(x: float) -> float:
        for lo, hi, c0, c1 in pieces:
            if x <= hi:
                return c0 + c1 * x
        lo, hi, c0, c1 = pieces[-1]
        return c0 + c1 * x

    return eps


def routes(spec):
    """[(route, setting, callable returning the dimensional dict)] for one spec."""
    from moldgen.model import predict
    from moldgen.model import bvp
    from moldgen.model import closed_form as cf
    from moldgen.model import quadrature as quad
    from moldgen.spec.profiles import profile_for_spec

    prof = profile_for_spec(spec)
    seg = prof.segments(spec.rin)
    eps_py = _python_eps(prof)
    brk = list(prof.breakpoints())

    def cf_api():
        p = predict(spec)
        return {f"{q}_{m}": getattr(p, f"{q}_{m}") for q in QUANTITIES for m in MODELS}

    def cf_core():
        return _dimensional(spec, cf.functionals(spec.rin, *seg, spec.nu))

    out = [("closed form", "predict(spec)", cf_api),
           ("closed form", "functionals (core)", cf_core)]
    for er in QUAD_EPSREL:
        out.append(("quad", f"epsrel={er:g}",
                    lambda er=er: quad.predict_callable(spec, eps_py, brk, epsrel=er)))
    out.append(("quad", "epsrel=1e-12, Profile obj",
                lambda: quad.predict_callable(spec, prof, brk, epsrel=1e-12)))
    for tol, n0 in BVP_SETTINGS:
        out.append(("bvp", f"tol={tol:g} n_init={n0}",
                    lambda tol=tol, n0=n0: bvp.predict_bvp(spec, prof, tol=tol, n_init=n0,
                                                           max_nodes=BVP_MAX_NODES)))
    return out


def _time_route(fn, slow: bool, repeat: int) -> float:
    if slow:
        ts = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts)
    return best_time(fn, repeat=repeat)


def bench_routes(quick: bool = False) -> str:
    from moldgen.model import bvp

    specs = _specs()
    repeat = 3 if quick else 5
    # per (route, setting): times and errors over the cases
    acc: dict[tuple[str, str], dict[str, list]] = {}
    per_case = []
    for label, spec in specs:
        cf_val = None
        ref_mp = mp_reference(spec)
        tight = bvp.predict_bvp(spec, tol=BVP_TIGHT[0], n_init=BVP_TIGHT[1])
        for route, setting, fn in routes(spec):
            try:
                val = fn()
                err_msg = ""
            except Exception as exc:  # a BVP setting that does not converge
                val, err_msg = None, f"{type(exc).__name__}"
            slow = route == "bvp"
            t = _time_route(fn, slow, 1 if slow else repeat) if val is not None else math.nan
            if cf_val is None:
                cf_val = val  # the first route is the closed form (predict)
            d = acc.setdefault((route, setting), {"t": [], "e_cf": [], "e_mp": [], "fail": []})
            d["t"].append(t)
            d["e_cf"].append(_rel_err(val, cf_val) if val is not None else math.nan)
            d["e_mp"].append(_rel_err(val, ref_mp) if (val is not None and ref_mp) else math.nan)
            if err_msg:
                d["fail"].append(label)
        per_case.append((label, spec, cf_val, ref_mp, tight))

    t_cf = _nanmedian(acc[("closed form", "predict(spec)")]["t"])
    rows = []
    for (route, setting), d in acc.items():
        t = _nanmedian(d["t"])
        fails = f"{len(d['fail'])}/{len(specs)}" if d["fail"] else ""
        rows.append([route, setting, fmt_time(t), f"{t / t_cf:.3g}",
                     fmt_err(_nanmax(d["e_cf"])), fmt_err(_nanmax(d["e_mp"])), fails])
    lines = [
        f"Routes over {len(specs)} cases ({', '.join(l for l, _ in specs)}):",
        "median time per evaluation (best of loops; BVP: best of 1), ratio to predict(spec),",
        "max relative error over phi, dome height, cavity volume, thin and composite, all cases.",
        "",
        table(["route", "setting", "t/eval", "x predict", "err vs closed form",
               "err vs mpmath", "failed"], rows, "llrrrrr"),
        "",
    ]
    rows2 = []
    for label, spec, cf_val, ref_mp, tight in per_case:
        rows2.append([label, f"{cf_val['phi_deg_thin']:.4f}", f"{cf_val['phi_deg_composite']:.4f}",
                      f"{cf_val['dome_height_mm_composite']:.4f}",
                      f"{cf_val['cavity_volume_ml_composite']:.4f}",
                      fmt_err(_rel_err(cf_val, ref_mp)) if ref_mp else "n/a",
                      fmt_err(_rel_err(cf_val, tight))])
    lines += [
        "Closed form per case (R = 38, h_s = 9, h_f = 1, nu = 0.49 unless stated): values and its",
        f"max relative error against mpmath (30 digits) and against the BVP at tol = {BVP_TIGHT[0]:g}.",
        "",
        table(["case", "phi thin (deg)", "phi comp (deg)", "height comp (mm)", "V comp (mL)",
               "err vs mpmath", "err vs BVP 1e-11"], rows2, "lrrrrrr"),
    ]
    return "\n".join(lines)


def _nanmedian(xs):
    ys = sorted(x for x in xs if x == x)
    if not ys:
        return math.nan
    n = len(ys)
    return ys[n // 2] if n % 2 else 0.5 * (ys[n // 2 - 1] + ys[n // 2])


def _nanmax(xs):
    ys = [x for x in xs if x == x]
    return max(ys) if ys else math.nan


# --- vectorised throughput --------------------------------------------------------------------
def bench_throughput(quick: bool = False) -> str:
    import numpy as np

    from moldgen.model import predict, predict_many
    from moldgen.model.vectorised import throughput
    from moldgen.spec.designspec import DesignSpec

    n = 200_000 if quick else 1_000_000
    rows = []
    rate_cal = throughput(n=n, repeat=3)
    rng = np.random.default_rng(1)
    kw = dict(R=rng.uniform(10, 100, n), rin=rng.uniform(0, 0.8, n), h_s=rng.uniform(5, 15, n),
              h_f=rng.uniform(0.5, 4, n), theta=rng.uniform(-5, 5, n),
              strain=rng.uniform(0.05, 0.3, n), nu=rng.uniform(0.3, 0.5, n))
    t_uni = min(_once(lambda: predict_many(**kw, profile="uniform", validate=False))
                for _ in range(3))
    t_val = min(_once(lambda: predict_many(**kw, validate=True)) for _ in range(3))
    spec = DesignSpec(theta=-1.5)
    t_one = best_time(lambda: predict(spec))
    base = 1.0 / t_one
    rows.append(["predict(spec), one design per call", f"{base:,.0f}", "1"])
    rows.append([f"predict_many calibrated, {n:,} designs (throughput())", f"{rate_cal:,.0f}",
                 f"{rate_cal / base:,.0f}"])
    rows.append(["predict_many calibrated, theta -5..5, validate=True", f"{n / t_val:,.0f}",
                 f"{n / t_val / base:,.0f}"])
    rows.append([f"predict_many uniform, {n:,} designs", f"{n / t_uni:,.0f}",
                 f"{n / t_uni / base:,.0f}"])
    # agreement of the vectorised closed form with predict() on a few random designs
    idx = rng.choice(n, 20, replace=False)
    many = predict_many(**{k: v[idx] for k, v in kw.items()})
    worst = 0.0
    for j, i in enumerate(idx):
        s = DesignSpec(**{k: float(v[i]) for k, v in kw.items()})
        p = predict(s)
        for q in QUANTITIES:
            for m in MODELS:
                worst = max(worst, abs(getattr(many, f"{q}_{m}")[j] / getattr(p, f"{q}_{m}") - 1))
    target = "meets" if rate_cal >= 1e6 else "MISSES"
    return "\n".join([
        "Vectorised throughput (both models, phi + height + volume per design), designs/s:",
        "",
        table(["route", "designs/s", "x predict"], rows, "lrr"),
        "",
        f"closed-form target >= 1e6 designs/s: {target} ({rate_cal:.3g}/s); predict_many vs "
        f"predict() on 20 random designs: max rel diff {fmt_err(worst)}",
    ])


def _once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 2e5 designs")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    print("## Model routes: time per evaluation against error (benchmarks/model.py)")
    print()
    print(f"machine: {machine()}")
    print(f"versions: {versions(['numpy', 'scipy', 'mpmath'])}")
    print()
    print(bench_routes(args.quick))
    print()
    print(bench_throughput(args.quick))
    print()
    print(f"(benchmark wall time {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
