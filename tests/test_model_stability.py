"""Stability sweeps of the closed form: R_in/R from 1e-9 to 1 - 1e-6, r -> 0, nu in [0, 0.5],
R from 1 to 1000 mm. Finite, continuous and smooth, and no floating-point warnings: every sweep
runs under ``np.errstate(divide/over/invalid="raise")`` (a numpy warning would be a
FloatingPointError; gradual underflow to 0, silent in numpy by default, is allowed) with Python
warnings turned into errors."""

from __future__ import annotations

import functools

import math
import warnings

import numpy as np
import pytest

from moldgen.spec import profiles as P
from moldgen.model import closed_form as cf
from moldgen.model import predict, predict_many
from moldgen.model.quadrature import functionals_quad
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")


@pytest.fixture(autouse=True)
def _strict():
    with np.errstate(divide="raise", over="raise", invalid="raise", under="ignore"), \
            warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


RIN_SWEEP = np.concatenate((np.logspace(-9, -1, 33), np.linspace(0.1, 0.9, 17)[1:-1],
                            1 - np.logspace(-1, -6, 26)))


def _sweep(make_profile, nu=0.49):
    out = []
    for rin in RIN_SWEEP:
        h, e0, e1 = make_profile(rin).segments(rin)
        out.append([float(v) for v in cf.functionals(rin, h, e0, e1, nu)])
    return np.array(out)


def test_uniform_sweep_matches_exact_formulas():
    """Uniform strain has exact expressions in d = (1 - x0)(1 + x0): phi_hat = 1/(1+nu),
    height_hat = d/(2(1+nu)), vol_hat = pi d^2/(4(1+nu)); the closed form keeps them to ~1e-14
    over the whole sweep, including R_in/R = 1 - 1e-6 (where V ~ 1e-12)."""
    nu = 0.49
    res = _sweep(lambda rin: P.uniform(1.0, rin), nu)
    d = (1 - RIN_SWEEP) * (1 + RIN_SWEEP)
    np.testing.assert_allclose(res[:, 0], 1 / (1 + nu), rtol=1e-13)
    np.testing.assert_allclose(res[:, 1], d / (2 * (1 + nu)), rtol=1e-13)
    np.testing.assert_allclose(res[:, 2], math.pi * d * d / (4 * (1 + nu)), rtol=1e-12)


MAKERS = {
    "calibrated": lambda rin: P.calibrated(0.7, 0.2, rin),
    "paper-s1": lambda rin: P.paper_fit("paper-s1", -1.5),
    "table": lambda rin: P.from_table([0, 0.3, 0.8, 1], [0.05, 0.2, 0.1, 0.02]),
}


@pytest.mark.parametrize("kind", sorted(MAKERS))
def test_rin_sweep_against_quadrature(kind):
    """Over the whole sweep the closed form equals the (independent) adaptive-quadrature route:
    no jumps and no round-off noise anywhere in 1e-9 <= R_in/R <= 1 - 1e-6."""
    from scipy.integrate import IntegrationWarning

    # the reference (quad) may report its own round-off near the rim; that is not moldgen's
    warnings.filterwarnings("ignore", category=IntegrationWarning)
    res = _sweep(MAKERS[kind])
    assert np.all(np.isfinite(res))
    for rin, row in list(zip(RIN_SWEEP, res))[::2]:
        prof = MAKERS[kind](rin)
        q = functionals_quad(_scalar(prof), float(rin), 0.49, prof.breakpoints(), epsrel=1e-12)
        # near the rim the reference itself is the weaker one: it evaluates eps at absolute
        # positions s ~ 1 inside a layer of width 1e-6 (round-off 1e-16/1e-6) and its volume
        # kernel cancels; the exact-formula and 40-digit tests cover that range tightly
        tol = (1e-11, 1e-10, 1e-9) if rin < 0.999 else (1e-8, 1e-8, 1e-6)
        assert row[0] == pytest.approx(q.phi_hat, rel=tol[0])
        assert row[1] == pytest.approx(q.height_hat, rel=tol[1])
        assert row[2] == pytest.approx(q.vol_hat, rel=tol[2])


@pytest.mark.parametrize("kind", ["calibrated", "table"])
def test_rin_sweep_monotone(kind):
    """For a positive strain, dome height and volume shrink as the layer narrows, from
    R_in/R = 0.05 on. (For a tiny hole the height first *grows*, by ~x0^2 ln(1/x0): the hole
    term B ln(1/x) outweighs the removed centre. That is physics, not noise: it is smooth and
    matches the quadrature route above.)"""
    res = _sweep(MAKERS[kind])
    assert np.all(res > 0)
    start = int(np.searchsorted(RIN_SWEEP, 0.05))
    for col in (1, 2):
        assert np.all(np.diff(res[start:, col]) <= 1e-14 * res[start:-1, col])
        assert res[-1, col] < 1e-5 * res[0, col]


def test_series_and_closed_branches_agree():
    """The local moments switch from closed form to Taylor series at tau = MODEL_SERIES_TAU;
    moving the switch (0.02 or 0.25) changes nothing beyond round-off, so there is no seam."""
    cases = [(x0, P.calibrated(th, 0.2, x0)) for x0 in (0.0, 0.3, 0.8, 0.87, 0.9, 0.99)
             for th in (-1.5, 1.0)]
    cases += [(x0, P.from_table(np.linspace(0, 1, 41), 0.1 + 0.1 * np.sin(np.linspace(0, 5, 41))))
              for x0 in (0.0, 0.5)]
    base = []
    for x0, prof in cases:
        base.append(_dimless(prof, x0))
    old = cf.MODEL_SERIES_TAU
    try:
        for switch in (0.02, 0.25):
            cf.MODEL_SERIES_TAU = switch
            for (x0, prof), ref in zip(cases, base):
                np.testing.assert_allclose(_dimless(prof, x0), ref, rtol=5e-13)
    finally:
        cf.MODEL_SERIES_TAU = old


def _scalar(prof):
    """A fast pure-Python eps(x) of a Profile (same convention: left segment at a breakpoint)."""
    import bisect

    xs = [float(v) for v in prof.x]
    segs = list(zip(xs[:-1], xs[1:], map(float, prof.e0), map(float, prof.e1)))

    def eps(x):
        i = min(max(bisect.bisect_left(xs, x) - 1, 0), len(segs) - 1)
        a, b, e0, e1 = segs[i]
        return e0 + (e1 - e0) * ((x - a) / (b - a)) if b > a else e0
    return eps


def _dimless(prof, x0, nu=0.49):
    h, e0, e1 = prof.segments(x0)
    return [float(v) for v in cf.functionals(x0, h, e0, e1, nu)]


def test_rim_limit_scales_like_a_thin_ring():
    """As x0 -> 1 with the calibrated triangle on the layer: phi_hat -> strain/(2(1+nu)) (mean
    of the triangle over a ring), height ~ (1 - x0), V ~ (1 - x0)^2."""
    nu = 0.3
    vals = {}
    for w in (1e-4, 1e-5, 1e-6):
        rin = 1 - w
        h, e0, e1 = P.calibrated(0.0, 1.0, rin).segments(rin)
        vals[w] = [float(v) for v in cf.functionals(rin, h, e0, e1, nu)]
    assert vals[1e-6][0] == pytest.approx(1 / (2 * (1 + nu)), rel=1e-5)
    assert vals[1e-5][1] / vals[1e-6][1] == pytest.approx(10, rel=1e-4)
    assert vals[1e-5][2] / vals[1e-6][2] == pytest.approx(100, rel=1e-4)


def test_slope_near_centre():
    """r -> 0 on a disk: no 0/0, psi = (eps(0)/2 + alpha) x + O(x^2), psi(0) = 0."""
    prof = P.from_table([0, 0.5, 1], [0.1, 0.2, 0.0])
    h, e0, e1 = prof.segments(0.0)
    xs = np.array([0.0, 1e-300, 1e-200, 1e-12, 1e-6, 1e-3])
    psi = cf.slope_profile(0.0, h, e0, e1, 0.49, xs)
    assert psi[0] == 0.0 and np.all(np.isfinite(psi))
    slope = psi[1:] / xs[1:]
    np.testing.assert_allclose(slope[:-1], slope[0], rtol=1e-5)
    u = cf.u_profile(0.0, h, e0, e1, 0.49, xs)
    assert np.all(np.isfinite(u)) and np.all(np.diff(u) <= 0)


@pytest.mark.parametrize("rin", [0.0, 0.5])
def test_nu_sweep(rin):
    nus = np.linspace(0, 0.5, 51)
    res = []
    for nu in nus:
        p = predict(DesignSpec(rin=rin, nu=float(nu), theta=-1.5))
        res.append([p.phi_deg_thin, p.phi_deg_composite, p.dome_height_mm, p.cavity_volume_ml])
    res = np.array(res)
    assert np.all(np.isfinite(res))
    d2 = np.diff(res, 2, axis=0)
    assert np.max(np.abs(d2)) < 0.01 * np.max(np.abs(res))   # smooth in nu


def test_R_sweep_scaling():
    """phi ~ R, height ~ R^2, V ~ R^4 at fixed thicknesses, exactly, for R from 1 to 1000 mm."""
    Rs = np.logspace(0, 3, 31)
    many = predict_many(R=Rs, rin=0.3, theta=1.0, h_s=9, h_f=1)
    for key, power in (("phi_deg", 1), ("dome_height_mm", 2), ("cavity_volume_ml", 4)):
        for model in ("thin", "composite"):
            v = many.get(key, model) / Rs ** power
            np.testing.assert_allclose(v, v[0], rtol=1e-13)
    p1 = predict(DesignSpec(R=1.0, rin=0.3, theta=1.0))
    p2 = predict(DesignSpec(R=1000.0, rin=0.3, theta=1.0))
    assert np.all(np.isfinite(p1.u_z_mm)) and np.all(np.isfinite(p2.u_z_mm))


def test_vectorised_extreme_grid_no_warnings():
    rin = np.concatenate(([0.0], np.logspace(-9, -0.01, 40), 1 - np.logspace(-2, -6, 20)))
    theta = np.array([-40.0, -1.5, 0.0, 1.5, 3.0, 40.0])[:, None]
    for profile in ("calibrated", "uniform"):
        m = predict_many(R=38, rin=rin[None, :], theta=theta, nu=0.0, profile=profile)
        for arr in m.as_dict().values():
            if arr.dtype.kind == "f" and profile == "calibrated":
                assert np.all(np.isfinite(arr))
        assert np.all(m.cavity_volume_ml_composite > 0)
