"""The closed form (moldgen.model.closed_form / predict): analytic limits, the paper's Eq. 1,
the composite model, the equilibrium the printed "A r + B" misses, and an exact reference."""

from __future__ import annotations

import functools

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import quad

from moldgen.spec import profiles as P
from moldgen.model import closed_form as cf
from moldgen.model import predict, predict_profile
from moldgen.model.quadrature import functionals_quad, predict_callable
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")

NU = 0.49


def _dimless(prof, x0, nu=NU):
    h, e0, e1 = prof.segments(x0)
    return [float(v) for v in cf.functionals(x0, h, e0, e1, nu)]


# --- uniform strain: stress-free spherical cap ------------------------------------------------
@pytest.mark.parametrize("rin", [0.0, 1e-6, 0.2, 0.5, 0.9, 0.999])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49, 0.5])
def test_uniform_is_spherical_cap(rin, nu):
    """psi = m r/(1+nu), independent of R_in; u_z = m (R^2 - r^2)/(2(1+nu));
    V = pi m (R^2 - R_in^2)^2/(4(1+nu)). Exact to round-off."""
    spec = DesignSpec(R=38, rin=rin, nu=nu, profile="uniform", strain=0.2)
    p = predict(spec)
    for model in ("thin", "composite"):
        m = 0.2 * float(cf.curvature_factor(model, 9, 1, spec.E_f, spec.E_s, nu))
        R, Ri = 38.0, spec.R_in
        assert getattr(p, f"phi_deg_{model}") == pytest.approx(
            math.degrees(m * R / (1 + nu)), rel=1e-14)
        assert getattr(p, f"dome_height_mm_{model}") == pytest.approx(
            m * (R - Ri) * (R + Ri) / (2 * (1 + nu)), rel=1e-13)
        assert getattr(p, f"cavity_volume_ml_{model}") == pytest.approx(
            math.pi * m * ((R - Ri) * (R + Ri)) ** 2 / (4 * (1 + nu)) / 1000, rel=1e-12)
        u = getattr(p, f"u_z_mm_{model}")
        np.testing.assert_allclose(u, m * (R ** 2 - p.r_mm ** 2) / (2 * (1 + nu)),
                                   rtol=1e-12, atol=1e-14 * m * R * R)


def test_uniform_thin_rim_slope_formula():
    """Thin film, E_f = E_s: rim slope 6 h_f eps R / h_s^2 (the issue's analytic limit)."""
    for R, hs, hf, eps in [(38, 9, 1, 0.2), (10, 4, 0.5, 0.05), (500, 30, 2, 0.01)]:
        p = predict(DesignSpec(R=R, h_s=hs, h_f=hf, h_c=hs / 2, strain=eps, profile="uniform"))
        assert math.radians(p.phi_deg_thin) == pytest.approx(6 * hf * eps * R / hs ** 2,
                                                             rel=1e-14)


def test_uniform_phi_independent_of_rin():
    """A uniform misfit gives a stress-free cap: cutting a hole changes nothing (unlike the
    paper's Fig 6a)."""
    phis = [predict(DesignSpec(rin=r, profile="uniform")).phi_deg for r in
            (0, 0.1, 0.3, 0.5, 0.7, 0.9)]
    assert max(phis) - min(phis) < 1e-13 * phis[0]


# --- the paper's Eq. 1 (disk), evaluated independently ------------------------------------------
@pytest.mark.parametrize("theta", [-1.5, 0.0, 1.5])
def test_thin_disk_reproduces_paper_eq1(theta):
    """du/dr of Eq. 1 as printed (nu_f = nu_s), integrated by quad, equals our thin slope."""
    prof = P.paper_fit("paper-s1", theta)
    R, hs, hf, nu = 38.0, 9.0, 1.0, NU
    eps = lambda r: float(prof(r / R))  # noqa: E731
    brk = [float(prof.x[1]) * R]
    J = quad(lambda e: e * eps(e), 0, R, points=brk, epsabs=0, epsrel=1e-13)[0]
    pref = 6 * hf / (1 - nu ** 2) * (1 - nu ** 2) / hs ** 2

    def eq1(r):
        inner = quad(lambda e: e * eps(e), 0, r, points=[b for b in brk if b < r] or None,
                     epsabs=0, epsrel=1e-13)[0]
        return pref * ((1 + nu) * inner / r + (1 + nu) * (1 - nu) / (1 + nu) * r / R ** 2 * J)

    r = np.array([1.0, 7.3, 19.0, 26.6, 30.0, 32.3, 35.0, 38.0])
    c = float(cf.curvature_factor_thin(hs, hf, 1.0, 1.0, nu))
    h, e0, e1 = prof.segments(0.0)
    ours = c * R * cf.slope_profile(0.0, h, e0, e1, nu, r / R)
    np.testing.assert_allclose(ours, [eq1(v) for v in r], rtol=1e-11)
    # Eq. 2 (rim) with the printed fits: these are the values the paper should have printed
    p = predict(DesignSpec(theta=theta, profile="paper-s1"))
    assert p.phi_deg_thin == pytest.approx(math.degrees(eq1(R)), rel=1e-11)


def test_paper_s1_values():
    """Regression values (thin = the paper's Eq. 2 evaluated exactly; the paper prints 5.02,
    4.46, 3.90 deg -- see docs/paper-reproduction.md)."""
    got = {th: predict(DesignSpec(theta=th, profile="paper-s1")) for th in (-1.5, 0.0, 1.5)}
    assert got[-1.5].phi_deg_thin == pytest.approx(19.8517, abs=1e-4)
    assert got[0.0].phi_deg_thin == pytest.approx(18.4249, abs=1e-4)
    assert got[1.5].phi_deg_thin == pytest.approx(16.2083, abs=1e-4)
    for p in got.values():
        assert p.phi_deg_composite / p.phi_deg_thin == pytest.approx(0.729, rel=1e-12)


def test_calibrated_close_to_printed_fits():
    """The calibrated triangle at a fit's theta reproduces that fit's phi within 1 %."""
    for name, theta in [("paper-s1", -1.5), ("paper-s1", 0.0), ("paper-s1", 1.5),
                        ("paper-s3", 3.0)]:
        a = predict(DesignSpec(theta=theta, profile=name)).phi_deg_thin
        b = predict(DesignSpec(theta=theta)).phi_deg_thin
        assert b == pytest.approx(a, rel=0.01)


# --- equilibrium: why the printed "A r + B" is wrong ---------------------------------------------
def _operator(psi, x, dx):
    """psi'' + psi'/x - psi/x^2 by central differences (4th order)."""
    d1 = (psi(x - 2 * dx) - 8 * psi(x - dx) + 8 * psi(x + dx) - psi(x + 2 * dx)) / (12 * dx)
    d2 = (-psi(x - 2 * dx) + 16 * psi(x - dx) - 30 * psi(x) + 16 * psi(x + dx)
          - psi(x + 2 * dx)) / (12 * dx * dx)
    return d2 + d1 / x - psi(x) / (x * x)


def test_homogeneous_solutions_are_Ar_plus_B_over_r():
    """A r and B/r satisfy the equilibrium operator; a constant slope B does not: L[B] = -B/x^2.
    So the printed general solution (Eq. 4/S1) "... + A r + B" is not an equilibrium solution."""
    x = np.linspace(0.2, 0.9, 8)
    dx = 1e-3
    np.testing.assert_allclose(_operator(lambda s: 0.7 * s, x, dx), 0, atol=1e-9)
    np.testing.assert_allclose(_operator(lambda s: 0.7 / s, x, dx), 0, atol=1e-6)
    np.testing.assert_allclose(_operator(lambda s: 0.7 + 0 * s, x, dx), -0.7 / x ** 2, rtol=1e-9)


def test_closed_form_satisfies_equilibrium_and_free_edges():
    """Our slope solves psi'' + psi'/x - psi/x^2 = eps' inside a segment and M_r = 0 at both
    edges (finite differences, so loose tolerances)."""
    x0, nu = 0.3, NU
    prof = P.paper_fit("paper-s1", 0.0)             # linear on [0, 0.7]: eps' = 0.00752*38
    h, e0, e1 = prof.segments(x0)
    psi = lambda s: cf.slope_profile(x0, h, e0, e1, nu, np.atleast_1d(s))  # noqa: E731
    xs = np.linspace(0.35, 0.65, 7)
    res = np.array([_operator(lambda s: psi(s)[0], v, 1e-3) for v in xs])
    np.testing.assert_allclose(res, 0.00752 * 38, rtol=1e-6)

    def m_r(s, ds):
        d1 = (psi(s + ds)[0] - psi(s - ds)[0]) / (2 * ds)
        return d1 + nu * psi(s)[0] / s - float(prof(s))

    # one-sided at the edges: second-order forward/backward differences
    ds = 1e-5
    p0 = psi(np.array([x0, x0 + ds, x0 + 2 * ds]))
    d_in = (-3 * p0[0] + 4 * p0[1] - p0[2]) / (2 * ds)
    assert d_in + nu * p0[0] / x0 - float(prof(x0)) == pytest.approx(0, abs=1e-8)
    p1 = psi(np.array([1 - 2 * ds, 1 - ds, 1.0]))
    d_out = (p1[0] - 4 * p1[1] + 3 * p1[2]) / (2 * ds)
    assert d_out + nu * p1[2] - float(prof(1.0)) == pytest.approx(0, abs=1e-8)
    assert abs(m_r(0.5, 1e-4)) > 1e-4               # interior M_r is not zero (sanity)


# --- composite model ---------------------------------------------------------------------------
def test_composite_equal_moduli_ratio():
    for hs, hf in [(9, 1), (9, 3), (5, 5), (20, 0.1)]:
        r = cf.curvature_factor_composite(hs, hf, 1, 1, NU) / cf.curvature_factor_thin(
            hs, hf, 1, 1, NU)
        assert float(r) == pytest.approx((hs / (hs + hf)) ** 3, rel=1e-14)
    assert float(cf.curvature_factor_composite(9, 1, 1, 1, 0.3)) == pytest.approx(
        6 * 1.3 * 9 * 1 / 10 ** 3, rel=1e-14)


@pytest.mark.parametrize("hs,hf,Ef,Es,nu", [(9, 1, 1, 1, 0.49), (9, 3, 2.5, 1, 0.3),
                                            (4, 6, 0.2, 1, 0.0), (9, 1, 1000, 82.7, 0.5)])
def test_composite_factor_by_integration_through_thickness(hs, hf, Ef, Es, nu):
    """Neutral axis, D and M* integrated over z (quad), independently of the closed formula."""
    E = lambda z: Ef if z < hf else Es  # noqa: E731
    top = hf + hs
    q = lambda f: quad(f, 0, hf)[0] + quad(f, hf, top)[0]  # noqa: E731
    zn = q(lambda z: E(z) * z) / q(E)
    D = q(lambda z: E(z) * (z - zn) ** 2) / (1 - nu ** 2)
    Mstar = quad(lambda z: Es * (1 + nu) * (z - zn), hf, top)[0] / (1 - nu ** 2)
    assert float(cf.curvature_factor_composite(hs, hf, Ef, Es, nu)) == pytest.approx(
        Mstar / D, rel=1e-12)


@pytest.mark.parametrize("ratio_E", [0.2, 1.0, 5.0])
def test_composite_tends_to_thin(ratio_E):
    prev = None
    for t in (1e-1, 1e-2, 1e-3, 1e-4, 1e-6):
        r = float(cf.curvature_factor_composite(1.0, t, ratio_E, 1.0, NU)
                  / cf.curvature_factor_thin(1.0, t, ratio_E, 1.0, NU))
        dev = abs(r - 1)
        assert dev < 5 * (1 + ratio_E) * t
        if prev is not None:
            assert dev < prev
        prev = dev


# --- annulus -> disk ---------------------------------------------------------------------------
@pytest.mark.parametrize("name,theta", [("paper-s1", -1.5), ("paper-s3", 3.0), ("uniform", 0.0)])
def test_annulus_tends_to_disk(name, theta):
    prof = P.paper_fit(name, theta) if name != "uniform" else P.uniform(0.2)
    disk = np.array(_dimless(prof, 0.0))
    prev = None
    for rin in (1e-2, 1e-3, 1e-4, 1e-6, 1e-9):
        ann = np.array(_dimless(prof, rin))
        dev = np.max(np.abs(ann / disk - 1))
        assert dev < 50 * rin ** 2 * (1 + abs(math.log(rin))) + 1e-15
        if prev is not None and prev > 1e-14:
            assert dev < prev
        prev = dev


# --- exactness: closed form against a 40-digit reference -----------------------------------------
def test_closed_form_matches_high_precision_reference():
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 40
    rng = np.random.default_rng(7)
    worst = 0.0
    for trial in range(14):
        x0 = [0.0, 1e-9, 0.3, 0.5, 0.9, 0.999, 1 - 1e-6][trial % 7]
        n = int(rng.integers(1, 5))
        fr = np.diff(np.concatenate(([0], np.sort(rng.random(n - 1)), [1])))
        h = fr * (1 - x0)
        e0, e1 = rng.random(n) * 0.3, rng.random(n) * 0.3
        nu = float(rng.random() * 0.5)
        X0 = mp.mpf(x0)
        a = [X0]
        for v in h:
            a.append(a[-1] + mp.mpf(v))
        segs = list(zip(a[:-1], a[1:], map(mp.mpf, e0), map(mp.mpf, e1)))

        def eps(s):
            for A, B, E0, E1 in segs:
                if A <= s <= B:
                    return E0 + (E1 - E0) * (s - A) / (B - A)
            return mp.mpf(0)

        y, d, NUm = X0 ** 2, 1 - X0 ** 2, mp.mpf(nu)
        cn = (1 - NUm) / (2 * (1 + NUm))
        J = mp.quad(lambda s: s * eps(s), a)
        L0 = y * mp.log(1 / X0) / d if x0 > 0 else 0
        H = mp.quad(lambda s: s * eps(s) * mp.log(1 / s), a) + (cn + L0) * J
        k = lambda s: (1 - s ** 2) / 2 - (y * mp.log(1 / s) if x0 > 0 else 0)  # noqa: E731
        k0 = k(X0) if x0 > 0 else mp.mpf(1) / 2
        V = 2 * mp.pi * (mp.quad(lambda s: s * eps(s) * k(s), a) / 2
                         + J * (cn * d / 4 + y * k0 / (2 * d)))
        ref = np.array([float(2 * J / ((1 + NUm) * d)), float(H), float(V)])
        got = np.array([float(v) for v in cf.functionals(x0, h, e0, e1, nu)])
        worst = max(worst, float(np.max(np.abs(got / ref - 1))))
    assert worst < 1e-14


# --- quadrature route for callables ----------------------------------------------------------
@pytest.mark.parametrize("x0", [0.0, 0.25, 0.9])
def test_quadrature_matches_closed_form(x0):
    for prof in (P.paper_fit("paper-s1", -1.5), P.calibrated(0.7, 0.2, x0), P.uniform(0.1)):
        q = functionals_quad(prof, x0, NU, prof.breakpoints())
        ref = _dimless(prof, x0)
        assert [q.phi_hat, q.height_hat, q.vol_hat] == pytest.approx(ref, rel=1e-12)
        assert q.phi_err < 1e-12 * abs(q.phi_hat) + 1e-300


def test_piecewise_linear_converges_to_smooth_profile():
    """A smooth eps (sin) by quadrature vs its N-segment interpolant by the closed form: the
    error falls as N^-2 (piecewise-linear interpolation)."""
    eps = lambda s: 0.2 * math.sin(math.pi * s) + 0.05 * s  # noqa: E731
    for x0 in (0.0, 0.4):
        q = functionals_quad(eps, x0, NU)
        errs = []
        for n in (8, 16, 32, 64):
            xs = np.linspace(x0, 1, n + 1)
            prof = P.from_table(xs, [eps(v) for v in xs])
            got = _dimless(prof, x0)
            errs.append(max(abs(got[0] / q.phi_hat - 1), abs(got[1] / q.height_hat - 1),
                            abs(got[2] / q.vol_hat - 1)))
        rates = [errs[i] / errs[i + 1] for i in range(3)]
        assert all(3.5 < r < 4.5 for r in rates), (errs, rates)


def test_predict_callable_units():
    spec = DesignSpec(theta=0.0, profile="paper-s1")
    prof = P.paper_fit("paper-s1", 0.0)
    out = predict_callable(spec, prof, prof.breakpoints())
    p = predict(spec)
    for key in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
        for model in ("thin", "composite"):
            assert out[f"{key}_{model}"] == pytest.approx(getattr(p, f"{key}_{model}"),
                                                          rel=1e-12)
            assert 0 <= out[f"{key}_{model}_err"] < 1e-10 * abs(out[f"{key}_{model}"])


# --- Prediction object ---------------------------------------------------------------------------
def test_prediction_api():
    spec = DesignSpec(theta=-1.5, rin=0.5, model="thin")
    p = predict(spec)
    assert p.phi_deg == p.phi_deg_thin and p.model == "thin"
    assert p.dome_height_mm == pytest.approx(p.u_z_mm[0]) and p.u_z_mm[-1] == 0.0
    assert p.r_mm[0] == pytest.approx(spec.R_in) and p.r_mm[-1] == spec.R
    assert np.all(np.diff(p.u_z_mm) < 0)                   # monotone dome
    assert p.hole_cylinder_volume_ml == pytest.approx(math.pi * 19 ** 2 * p.u_z_mm[0] / 1000)
    d = p.to_dict()
    for key in ("phi_deg", "phi_deg_thin", "phi_deg_composite", "dome_height_mm",
                "dome_height_mm_thin", "dome_height_mm_composite", "cavity_volume_ml",
                "cavity_volume_ml_thin", "cavity_volume_ml_composite", "model", "profile", "R",
                "R_in", "rin", "h_s", "h_f", "h_c", "theta", "nu", "strain", "E_f", "E_s",
                "warnings", "validity"):
        assert key in d
    assert d["R_in"] == 19.0 and d["rin"] == 0.5
    assert any("thin-film model" in w for w in p.warnings)  # h_f/h_s = 1/9 > 0.1
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.model = "composite"
    with pytest.raises(ValueError):
        p.u_z_mm[0] = 1.0


def test_volume_is_integral_of_profile():
    """V = int 2 pi r u_z dr of the reported profile (trapezoid on a fine grid)."""
    for rin in (0.0, 0.5):
        spec = DesignSpec(theta=0.7, rin=rin)
        p = predict_profile(spec, P.calibrated(0.7, 0.2, rin), n_points=4001)
        trap = np.trapezoid(2 * np.pi * p.r_mm * p.u_z_mm, p.r_mm) / 1000
        assert trap == pytest.approx(p.cavity_volume_ml, rel=1e-6)


def test_large_slope_warning():
    # the reported tier valid (no sheet, below the bifurcation) but past ~20 deg of slope
    p = predict(DesignSpec(profile="uniform", strain=0.4, strain_limiter="none", model="thin"))
    assert p.valid("thin") and p.phi_deg_thin > 20
    assert any("small-deflection" in w for w in p.warnings)
