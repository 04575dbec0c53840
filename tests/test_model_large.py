"""The large-rotation tier (moldgen.model.large) against independent results.

Oracles: the composite closed form (small strain), the second formulation (FvK vs Reissner),
the uniform-curvature Ritz energy of a misfit-strained disk (Masters & Salamon, Int. J. Eng. Sci.
31 (1993) 915; the "first approximation" of Freund, J. Mech. Phys. Solids 48 (2000) 1159):
(1+nu)(k* - kappa) = b kappa^3, b = Y a^4/(192 D), and its Stoney/Timoshenko spherical-cap limit
kappa = k* at small rotation.
"""

from __future__ import annotations

import functools

import math

import pytest

from moldgen.model import predict
from moldgen.model.large import laminate, solve_large
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")

TEMPLATES = {
    "swimmer": dict(R=38.0, theta=-1.5),
    "adhesion": dict(R=28.0, h_f=3.0, theta=3.0),
    "gripper": dict(R=38.0, rin=0.5, theta=0.0),
}


@pytest.mark.parametrize("name", TEMPLATES)
@pytest.mark.parametrize("formulation", ["reissner", "fvk"])
def test_large_tends_to_composite_at_small_strain(name, formulation):
    # The large tier's corrections are O(strain) relative (membrane stress x rotation, in-plane
    # stretch): at strain 1e-3 they are < 1e-3 in phi. Reissner's height and volume also count
    # the stretch of the reference surface (1 + e_s, and r^2 for the volume; e ~ 0.75-0.9 x the
    # strain): tolerances 2e-3 and 3e-3.
    s = DesignSpec(**TEMPLATES[name], strain=1e-3)
    p = predict(s)
    r = solve_large(s, formulation=formulation)
    assert r.phi_deg == pytest.approx(p.phi_deg_composite, rel=1e-3)
    assert r.dome_height_mm == pytest.approx(p.dome_height_mm_composite, rel=2e-3)
    assert r.cavity_volume_ml == pytest.approx(p.cavity_volume_ml_composite, rel=3e-3)


@pytest.mark.parametrize("name", TEMPLATES)
def test_difference_to_composite_is_second_order_in_strain(name):
    # phi is O(strain); the nonlinear terms are O(strain^2): doubling the strain quadruples
    # |phi_large - phi_composite| (to the next order, a few % at these strains).
    d = []
    for strain in (0.002, 0.004):
        s = DesignSpec(**TEMPLATES[name], strain=strain)
        d.append(solve_large(s).phi_deg - predict(s).phi_deg_composite)
    assert d[1] / d[0] == pytest.approx(4.0, rel=0.05)


def _ritz_kappa(k, nu, b):
    # (1+nu)(k - kappa) = b kappa^3, the one real root (monotone cubic), by bisection
    lo, hi = 0.0, k
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if (1 + nu) * (k - mid) - b * mid ** 3 > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("formulation", ["reissner", "fvk"])
def test_uniform_misfit_matches_ritz_curvature_misfit_relation(formulation):
    # Uniform misfit: rim rotation / R is the load-conjugate mean curvature, exact to the first
    # nonlinear order in the uniform-curvature energy. Its drop below k* (Stoney/Timoshenko)
    # must match the Ritz relation's drop to O(b k^2) (measured 0.8 % at strain 0.05).
    s = DesignSpec(R=38.0, profile="uniform", strain=0.05)
    lam = laminate(s)
    k = lam.c * s.strain / (1 + s.nu)
    b = lam.A * (1 - s.nu ** 2) * s.R ** 4 / (192 * lam.D)
    kap = _ritz_kappa(k, s.nu, b)
    r = solve_large(s, formulation=formulation)
    drop_bvp = 1 - r.phi_rad / s.R / k
    drop_ritz = 1 - kap / k
    assert drop_ritz > 1e-3                      # a real nonlinear effect is being compared
    assert drop_bvp == pytest.approx(drop_ritz, rel=0.02)


def test_spherical_cap_limit_small_rotation():
    # Stoney/Timoshenko: a uniform misfit curvature bends the disk into a spherical cap of
    # curvature k* = m/(1+nu); the rim rotation is k* R and the centre height k* R^2/2.
    s = DesignSpec(R=38.0, profile="uniform", strain=1e-4)
    lam = laminate(s)
    k = lam.c * s.strain / (1 + s.nu)
    r = solve_large(s)
    assert r.phi_rad == pytest.approx(k * s.R, rel=1e-4)
    assert r.dome_height_mm == pytest.approx(k * s.R ** 2 / 2, rel=1e-4)


def test_reissner_and_fvk_agree_at_small_rotation_and_diverge_at_large():
    small = DesignSpec(R=38.0, profile="uniform", strain=0.01)       # phi ~ 1.2 deg
    big = DesignSpec(R=38.0, profile="uniform", strain=0.4)          # phi ~ 40 deg
    a, b = solve_large(small), solve_large(small, formulation="fvk")
    assert a.phi_rad == pytest.approx(b.phi_rad, rel=1e-4)
    A, B = solve_large(big), solve_large(big, formulation="fvk")
    # FvK keeps sin beta ~ beta, cos beta ~ 1: its error grows like beta^2 (beta^2 ~ 0.5 at
    # 40 deg); halving the misfit (beta ~ 23 deg) divides the gap by ~4
    gap_big = abs(A.phi_rad / B.phi_rad - 1)
    mid = DesignSpec(R=38.0, profile="uniform", strain=0.2)
    gap_mid = abs(solve_large(mid).phi_rad / solve_large(mid, formulation="fvk").phi_rad - 1)
    assert gap_big > 0.03
    assert gap_big / gap_mid == pytest.approx(4.0, rel=0.25)


def test_linear_limit_of_fvk_is_the_closed_form():
    s = DesignSpec(R=38.0, rin=0.25, theta=1.5)
    p = predict(s)
    r = solve_large(s, formulation="fvk", linear=True)
    assert r.phi_deg == pytest.approx(p.phi_deg_composite, rel=1e-6)
    assert r.cavity_volume_ml == pytest.approx(p.cavity_volume_ml_composite, rel=1e-6)


def test_large_below_composite_for_swimmer_and_gripper_and_to_composite_at_small_strain():
    for name in ("swimmer", "gripper"):
        s = DesignSpec(**TEMPLATES[name])
        p = predict(s, tiers=("large",))
        assert p.phi_deg_large < p.phi_deg_composite
    s = DesignSpec(**TEMPLATES["swimmer"], strain=0.005)
    p = predict(s, tiers=("large",))
    assert p.phi_deg_large == pytest.approx(p.phi_deg_composite, rel=5e-3)


def test_adhesion_profile_large_exceeds_composite():
    # The theta = 3 profile peaks at r = 0.2 R: its eigen-membrane strain leaves the centre in
    # radial compression, which amplifies the bending (the opposite of the uniform case).
    s = DesignSpec(**TEMPLATES["adhesion"])
    p = predict(s, tiers=("large",))
    assert p.phi_deg_large > p.phi_deg_composite


def test_peak_clamped_onto_the_centre_and_the_rim():
    # theta outside the calibrated range clamps the triangle's peak onto x = 0 (theta = 4) or
    # x = 1 (theta = -4): a segment of length ~0 that the solver must drop, not trip over
    for theta in (4.0, -4.0):
        for rin in (0.0, 0.3):
            s = DesignSpec(theta=theta, rin=rin)
            lin = solve_large(s, formulation="fvk", linear=True)
            assert lin.phi_deg == pytest.approx(predict(s).phi_deg_composite, rel=1e-6)
            assert math.isfinite(solve_large(s).phi_deg)


def test_stress_case_thick_stiff_plate_converges():
    # found by the stress suite: peak clamped at the centre, R/H ~ 0.9, E_s/E_f ~ 12
    s = DesignSpec(R=58.9, theta=4.0, h_s=62.7, h_c=22.3, h_f=2.718, nu=0.0765, strain=0.62,
                   E_f=8581.5, E_s=1e5)
    r = solve_large(s)
    assert math.isfinite(r.phi_deg)


# --- stress: the large tier over the whole valid model box --------------------------------------
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def _model_specs(draw):
    h_s = draw(st.floats(1.0, 100.0))
    return DesignSpec(
        R=draw(st.floats(1.0, 1000.0)), rin=draw(st.sampled_from([0.0, 0.05, 0.25, 0.5, 0.9])),
        h_s=h_s, h_c=0.5 * h_s, h_f=draw(st.floats(0.01, 100.0)),
        theta=draw(st.floats(-44.0, 44.0)), nu=draw(st.floats(0.0, 0.5)),
        strain=draw(st.floats(0.001, 1.0)), E_f=draw(st.floats(1.0, 1e5)),
        E_s=draw(st.floats(1.0, 1e5)), profile=draw(st.sampled_from(["calibrated", "uniform"])))


def _converges_or_says_why(s):
    from moldgen.model.large import LargeModelError

    try:
        r = solve_large(s)
    except LargeModelError as exc:          # a clear, named failure is allowed, a crash is not
        assert s.name in str(exc)
        return None
    assert math.isfinite(r.phi_deg) and math.isfinite(r.cavity_volume_ml)
    return r


@given(s=_model_specs())
@settings(max_examples=8, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
def test_large_tier_stress_slice(s):
    _converges_or_says_why(s)


@pytest.mark.slow
@given(s=_model_specs())
@settings(max_examples=300, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
def test_large_tier_stress_full(s):
    _converges_or_says_why(s)
