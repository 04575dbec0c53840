"""Pressure on the plate, adhesion, gripper kinematics and the bifurcation check."""

from __future__ import annotations

import functools

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from moldgen import constants as C
from moldgen.model import loads, predict
from moldgen.model.large import laminate, solve_large
from moldgen.spec.profiles import profile_for_spec
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")


def _flat(**kw):
    # a plate with (practically) no misfit
    return DesignSpec(profile="uniform", strain=1e-12, **kw)


@pytest.mark.parametrize("rh", [dict(R=28.0, h_f=3.0), dict(R=38.0)])
def test_pressure_linear_bvp_matches_timoshenko_simply_supported(rh):
    # Timoshenko & Woinowsky-Krieger, Theory of Plates and Shells, section 16:
    # w(0) = (5+nu) p a^4 / (64 (1+nu) D), volume pi p a^6 (7+nu)/(192 (1+nu) D)
    s = _flat(**rh)
    lam = laminate(s)
    p = 0.3
    r = solve_large(s, formulation="fvk", linear=True, pressure_kpa=p)
    nu, a = s.nu, s.R
    assert r.dome_height_mm == pytest.approx((5 + nu) * p * a ** 4 / (64 * (1 + nu) * lam.D),
                                             rel=1e-5)
    assert r.cavity_volume_ml == pytest.approx(
        math.pi * p * a ** 6 * (7 + nu) / (192 * (1 + nu) * lam.D) / 1000, rel=1e-5)
    assert loads.ss_plate_centre_deflection(p, a, lam.D, nu) == pytest.approx(r.dome_height_mm,
                                                                              rel=1e-5)


def test_pressure_large_tier_tends_to_linear_and_stiffens():
    s = _flat(R=28.0, h_f=3.0)
    lam = laminate(s)
    w_lin = lambda p: loads.ss_plate_centre_deflection(p, s.R, lam.D, s.nu)  # noqa: E731
    small = solve_large(s, pressure_kpa=0.01)
    assert small.dome_height_mm == pytest.approx(w_lin(0.01), rel=1e-4)
    big = solve_large(s, pressure_kpa=2.0)                      # w ~ 0.4 H: membrane action
    assert big.dome_height_mm < 0.98 * w_lin(2.0)
    fvk = solve_large(s, formulation="fvk", pressure_kpa=2.0)
    assert fvk.dome_height_mm < 0.98 * w_lin(2.0)


def test_adhesion_linear_satisfies_isothermal_balance():
    s = DesignSpec(R=28.0, h_f=3.0, theta=3.0)
    p = predict(s)
    lam = laminate(s)
    ad = loads.adhesion_linear(s, p.cavity_volume_ml_composite, lam.D)
    Cp = loads.ss_plate_volume_compliance(s.R, lam.D, s.nu)
    V = p.cavity_volume_ml_composite - Cp * ad.cavity_pressure_kpa
    assert ad.cavity_volume_ml == pytest.approx(V, rel=1e-12)
    # (p_atm - dp)(V0 + V) = p_atm V0
    assert (C.ATMOSPHERE_KPA - ad.cavity_pressure_kpa) * (ad.trapped_volume_ml + V) == \
        pytest.approx(C.ATMOSPHERE_KPA * ad.trapped_volume_ml, rel=1e-9)
    assert ad.adhesion_force_n == pytest.approx(
        ad.cavity_pressure_kpa * math.pi * s.R ** 2 * 1e-3, rel=1e-12)
    # the suction presses the dome nearly flat, so V0 hardly matters while V0 << p_atm C
    ten = loads.adhesion_linear(s, p.cavity_volume_ml_composite, lam.D, v0_ml=1.0)
    assert ten.adhesion_force_n == pytest.approx(ad.adhesion_force_n, rel=0.02)
    assert ten.adhesion_force_n < ad.adhesion_force_n


def test_adhesion_large_tier_balance():
    s = DesignSpec(R=28.0, h_f=3.0, theta=0.0)
    prof = profile_for_spec(s)
    lam = laminate(s)
    lin = loads.adhesion_linear(s, predict(s).cavity_volume_ml_composite, lam.D)
    ad = loads.adhesion_large(s, prof, lin)
    V = solve_large(s, prof, pressure_kpa=-ad.cavity_pressure_kpa).cavity_volume_ml
    assert ad.cavity_pressure_kpa * (ad.trapped_volume_ml + V) == pytest.approx(
        C.ATMOSPHERE_KPA * V, abs=1e-4)
    assert 0 < ad.cavity_pressure_kpa < C.ATMOSPHERE_KPA


def test_gripper_assistor_moves_as_a_rigid_body():
    s = DesignSpec(R=38.0, rin=0.5, n_assistors=3)
    z_n = laminate(s).z_n
    g0 = loads.gripper(s, "composite", 0.0, 0.0, z_n)
    assert g0.aperture_closed_mm == pytest.approx(g0.aperture_open_mm)
    phi, u_r = math.radians(20.0), 1.5
    g = loads.gripper(s, "composite", phi, u_r, z_n)
    # distance tip <-> rim point of the reference surface is preserved
    from moldgen.geometry.assistor_profile import profile as ap
    tip = ap(s)[-1]
    xi, eta = tip[:, 0].min(), tip[:, 1].mean() - z_n
    d0 = math.hypot(xi, eta)
    rim = s.R + u_r
    z_tip = eta + g.tip_dz_closed_mm
    assert math.hypot(g.tip_radius_closed_mm - rim, z_tip) == pytest.approx(d0, rel=1e-12)
    assert g.aperture_closed_mm < g.aperture_open_mm          # fingers swing inward


def test_bifurcation_curvature_matches_numerical_ritz_stability():
    # Independent check of b kappa_c^2 = 1 - nu: follow the symmetric equilibrium of the Ritz
    # energy f = (k1-k)^2 + (k2-k)^2 + 2 nu (k1-k)(k2-k) + b k1^2 k2^2 and find where its
    # numerical Hessian loses positive definiteness.
    s = DesignSpec(R=28.0, h_f=3.0)
    lam = laminate(s)
    nu = s.nu
    b = lam.A * (1 - nu ** 2) * s.R ** 4 / (192 * lam.D)

    def f(k1, k2, k):
        return (k1 - k) ** 2 + (k2 - k) ** 2 + 2 * nu * (k1 - k) * (k2 - k) + b * k1 ** 2 * k2 ** 2

    def min_eig(kap):
        k = kap + b * kap ** 3 / (1 + nu)          # the natural curvature of that equilibrium
        h = 1e-4 * kap
        H = np.empty((2, 2))
        for i, (di, dj) in enumerate([(1, 0), (0, 1)]):
            for j, (ei, ej) in enumerate([(1, 0), (0, 1)]):
                H[i, j] = (f(kap + h * (di + ei), kap + h * (dj + ej), k)
                           - f(kap + h * (di - ei), kap + h * (dj - ej), k)
                           - f(kap - h * (di - ei), kap - h * (dj - ej), k)
                           + f(kap - h * (di + ei), kap - h * (dj + ej), k)) / (4 * h * h)
        return np.linalg.eigvalsh(H)[0]

    lo, hi = 1e-4, 1.0
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if min_eig(mid) > 0 else (lo, mid)
    assert loads.bifurcation_curvature(s, lam.A, lam.D) == pytest.approx(lo, rel=1e-5)


def test_bifurcation_warning_near_threshold():
    # a thin, wide disk with a large uniform misfit is past the threshold
    s = DesignSpec(R=60.0, h_s=3.0, h_c=1.0, h_f=1.0, profile="uniform", strain=0.3)
    p = predict(s)
    assert p.bifurcation_ratio > 1.0
    # past the threshold the axisymmetric tiers are invalid (their numbers are not shown), and
    # the reason names the bifurcation; below 0.8 x it there is neither reason nor warning
    assert not p.valid("composite")
    assert any("bifurcation" in w for w in p.invalid["composite"])
    q = predict(DesignSpec(strain_limiter="none"))
    assert q.bifurcation_ratio < 0.8
    assert not any("bifurcation" in w for w in (*q.warnings, *q.invalid.get("composite", ())))


def _cli(*args):
    from moldgen.cli import main

    return CliRunner().invoke(main, list(args))


def test_cli_adhesion_and_gripper_outputs():
    r = _cli("predict", "--template", "adhesion", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)["plate"]
    assert d["adhesion_force_n"] > 0 and d["cavity_pressure_kpa"] > 0
    assert "gripper_aperture_mm" not in d and "phi_deg_large" not in d
    r = _cli("predict", "--template", "gripper", "--json")
    d = json.loads(r.stdout)["plate"]
    assert 0 < d["gripper_aperture_mm"] < d["gripper_aperture_open_mm"]
    assert "adhesion_force_n" not in d


def test_cli_model_large_keeps_keys_and_adds_large():
    base = json.loads(_cli("predict", "--template", "swimmer", "--json").stdout)["plate"]
    r = _cli("predict", "--template", "swimmer", "--model", "large", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)["plate"]
    assert set(base) - {"warnings", "tiers"} <= set(d)
    assert d["phi_deg"] == d["phi_deg_large"] < d["phi_deg_composite"]
    assert "protractor" in d["validity"]


def test_fe_tier_contract_wiring(monkeypatch):
    # The fe tier is another module (moldgen.model.fe): check the wiring against its contract
    # with a stand-in that returns known numbers.
    import sys
    import types

    class _Res:
        phi_deg, dome_height_mm, cavity_volume_ml = 11.0, 3.5, 9.0

        def to_dict(self):
            return {"faces": {"strain_limiting": {"phi_deg": 10.0}, "channelled": {}},
                    "mesh_size_mm": 1.0, "dofs": 123}

    calls = []

    def solve_fe(spec, profile, mesh_size=None):
        calls.append((spec.name, mesh_size))
        return _Res()

    monkeypatch.setitem(sys.modules, "moldgen.model.fe", types.SimpleNamespace(solve_fe=solve_fe))
    r = _cli("predict", "--template", "swimmer", "--model", "fe", "--json")
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)["plate"]
    assert d["phi_deg"] == d["phi_deg_fe"] == 11.0
    assert d["cavity_volume_ml_fe"] == 9.0 and d["fe"]["dofs"] == 123
    assert "phi_deg_large" not in d and len(calls) == 1
    assert predict(DesignSpec()).phi_deg_fe is None       # not computed unless asked for


def test_build_report_prediction_carries_the_requested_tier():
    from moldgen.build import _prediction

    pred = _prediction(DesignSpec(rin=0.5, n_assistors=3, model="large"), None).to_dict()["plate"]
    assert pred["phi_deg"] == pred["phi_deg_large"]
    assert pred["gripper_tier"] == "large" and pred["gripper_aperture_mm"] > 0
    assert "phi_deg_large" not in _prediction(DesignSpec(), None).to_dict()["plate"]


def test_tier_advice():
    # composite reported on a paper design: the map's indicator is exceeded -> the composite
    # tier is outside its 5 % band (invalid, with the advice as its reason)
    def why(p):
        return p.invalid.get("composite", ())

    assert any("--model large" in w for w in why(predict(DesignSpec())))
    # with the large tier computed, the reason is the measured difference
    p = predict(DesignSpec(R=28.0, h_f=3.0, theta=3.0), tiers=("large",))
    assert any("differs from the large-rotation model" in w for w in why(p))
    # small strain: no advice; large reported: no advice
    assert not any("--model large" in w for w in why(predict(DesignSpec(strain=0.01))))
    assert not any("--model large" in w for w in why(predict(DesignSpec(model="large"))))


@pytest.mark.parametrize("nu", [0.3, 0.49])
def test_bifurcation_curvature_homogeneous_closed_form(nu):
    """Homogeneous plate (E_f = E_s), thickness H: with the uniform-curvature energy (bending
    D/2 [(k1+k2)^2 - 2(1-nu) k1 k2] plus the free disk's membrane energy per area
    E H (k1 k2)^2 R^4 / 384, from sigma_rr = E K (R^2 - r^2)/16, sigma_tt = E K (R^2 - 3 r^2)/16),
    the symmetric branch loses stability at kappa_c R^2 / H = 4 / sqrt(1 + nu). Derived by hand
    for this test from the textbook A = E H/(1-nu^2), D = E H^3/(12 (1-nu^2)), independently of
    moldgen.model.large.laminate."""
    s = DesignSpec(R=38.0, h_s=9.0, h_f=1.0, nu=nu)
    E, H = s.E_s, s.h_s + s.h_f
    A, D = E * H / (1 - nu ** 2), E * H ** 3 / (12 * (1 - nu ** 2))
    lam = laminate(s)
    assert lam.A == pytest.approx(A, rel=1e-12) and lam.D == pytest.approx(D, rel=1e-12)
    kc = loads.bifurcation_curvature(s, A, D)
    assert kc * s.R ** 2 / H == pytest.approx(4 / math.sqrt(1 + nu), rel=1e-12)


def test_membrane_energy_coefficient_of_a_curved_free_disk():
    """The 1/384 above: sigma_rr = c (R^2 - r^2), sigma_tt = c (R^2 - 3 r^2), c = E K/16, is in
    equilibrium (d(r sigma_rr)/dr = sigma_tt), free at the rim, and satisfies compatibility
    for Gaussian curvature K (eps_tt + r d eps_tt/dr - eps_rr = -K r^2 / 2); its energy per area,
    int (s_rr^2 + s_tt^2 - 2 nu s_rr s_tt) / (2E) 2 pi r dr / (pi R^2), is E K^2 R^4 / 384."""
    E, K, R, nu = 82.7, 1e-3, 38.0, 0.49
    c = E * K / 16
    r = np.linspace(0.0, R, 200001)
    srr, stt = c * (R ** 2 - r ** 2), c * (R ** 2 - 3 * r ** 2)
    assert np.allclose(np.gradient(r * srr, r), stt, atol=1e-6 * c * R ** 2)
    ert, err_ = (stt - nu * srr) / E, (srr - nu * stt) / E
    compat = ert + r * np.gradient(ert, r) - err_
    assert np.allclose(compat[1:-1], -K * r[1:-1] ** 2 / 2, atol=1e-6 * K * R ** 2)
    w = (srr ** 2 + stt ** 2 - 2 * nu * srr * stt) / (2 * E) * 2 * np.pi * r
    energy = np.sum(0.5 * (w[1:] + w[:-1]) * np.diff(r)) / (np.pi * R ** 2)
    assert energy == pytest.approx(E * K ** 2 * R ** 4 / 384, rel=1e-8)
