"""Closed form against the independent route: the equilibrium BVP solved by scipy solve_bvp.

Tolerance: MODEL_VERIFY_RTOL (1e-8 relative) on phi, dome height and cavity volume.
solve_bvp is run at tol = 1e-10 (its relative collocation residual); in practice the two routes
agree to ~1e-11 or better (see docs/paper-reproduction.md, "Verification").
"""

from __future__ import annotations

import functools

from pathlib import Path

import numpy as np
import pytest

from moldgen.spec import profiles as P
from moldgen.model import bvp, predict, predict_profile
from moldgen.model import closed_form as cf
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: Relative tolerance the model is verified to against an independent BVP solution.
MODEL_VERIFY_RTOL = 1e-8

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")

DATA = Path(__file__).parent / "data"
BVP_TOL = 1e-10


def _profiles(rin):
    return {
        "uniform": P.uniform(0.2, rin),
        "s1-1.5": P.paper_fit("paper-s1", -1.5),
        "s1+0": P.paper_fit("paper-s1", 0.0),
        "s1+1.5": P.paper_fit("paper-s1", 1.5),
        "s3+3": P.paper_fit("paper-s3", 3.0),
        "cal-1.5": P.calibrated(-1.5, 0.2, rin),
        "cal+0.7": P.calibrated(0.7, 0.2, rin),
        "cal+2.4": P.calibrated(2.4, 0.2, rin),
        "cal+5(clamped)": P.calibrated(5.0, 0.2, rin),
        "csv": P.from_csv(str(DATA / "profile_table.csv"), rin),
    }


CASES = [(rin, name) for rin in (0.0, 0.5) for name in _profiles(0.0)]
CASES += [(rin, name) for rin in (0.05, 0.9) for name in ("uniform", "s1-1.5", "cal+0.7", "csv")]


@pytest.mark.parametrize("rin,name", CASES)
def test_closed_form_equals_bvp(rin, name):
    prof = _profiles(rin)[name]
    nu = 0.49
    h, e0, e1 = prof.segments(rin)
    ref = bvp.solve(rin, h, e0, e1, nu, tol=BVP_TOL)
    got = [float(v) for v in cf.functionals(rin, h, e0, e1, nu)]
    for g, r in zip(got, (ref.phi_hat, ref.height_hat, ref.vol_hat)):
        assert g == pytest.approx(r, rel=MODEL_VERIFY_RTOL, abs=0)
    # the whole slope and deflection profiles, too
    psi = cf.slope_profile(rin, h, e0, e1, nu, np.clip(ref.x, rin, 1))
    u = cf.u_profile(rin, h, e0, e1, nu, np.sort(np.clip(ref.x, rin, 1)))
    scale_psi, scale_u = np.max(np.abs(ref.psi_hat)), np.max(np.abs(ref.u_hat))
    assert np.max(np.abs(psi - ref.psi_hat)) < MODEL_VERIFY_RTOL * scale_psi
    order = np.argsort(ref.x, kind="stable")
    assert np.max(np.abs(u - ref.u_hat[order])) < MODEL_VERIFY_RTOL * scale_u


@pytest.mark.parametrize("nu", [0.0, 0.25, 0.5])
@pytest.mark.parametrize("rin", [0.0, 0.3])
def test_bvp_over_poisson_ratio(nu, rin):
    prof = P.calibrated(-0.5, 0.2, rin)
    h, e0, e1 = prof.segments(rin)
    ref = bvp.solve(rin, h, e0, e1, nu, tol=BVP_TOL)
    got = [float(v) for v in cf.functionals(rin, h, e0, e1, nu)]
    assert got == pytest.approx([ref.phi_hat, ref.height_hat, ref.vol_hat],
                                rel=MODEL_VERIFY_RTOL)


@pytest.mark.parametrize("spec", [
    DesignSpec(theta=-1.5, profile="paper-s1"),
    DesignSpec(theta=3.0, profile="paper-s3", R=28, h_f=3),
    DesignSpec(theta=0.0, rin=0.5, profile="uniform", E_f=300.0),
    DesignSpec(theta=1.0, rin=0.3, h_s=6, h_f=4, h_c=3, nu=0.3, R=120),
], ids=["s1", "adhesion", "gripper-stiff-film", "thick-film"])
def test_predict_equals_bvp_both_models(spec):
    p = predict(spec)
    ref = bvp.predict_bvp(spec, tol=BVP_TOL)
    for model in ("thin", "composite"):
        for key in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
            assert getattr(p, f"{key}_{model}") == pytest.approx(
                ref[f"{key}_{model}"], rel=MODEL_VERIFY_RTOL)


def test_bvp_converges_with_tolerance():
    """The BVP error shrinks with its tolerance toward the closed form (not toward itself)."""
    prof = P.paper_fit("paper-s3", 3.0)
    h, e0, e1 = prof.segments(0.2)
    exact = float(cf.functionals(0.2, h, e0, e1, 0.49)[2])
    errs = [abs(bvp.solve(0.2, h, e0, e1, 0.49, tol=t, n_init=5).vol_hat / exact - 1)
            for t in (1e-4, 1e-6, 1e-8)]
    assert errs[0] > errs[2] and errs[2] < 1e-8


def test_profile_shape_equals_bvp_for_spec():
    spec = DesignSpec(theta=0.7, rin=0.4)
    p = predict_profile(spec, P.calibrated(0.7, 0.2, 0.4))
    h, e0, e1 = P.calibrated(0.7, 0.2, 0.4).segments(0.4)
    ref = bvp.solve(0.4, h, e0, e1, spec.nu, tol=BVP_TOL)
    c = float(cf.curvature_factor_composite(9, 1, 1, 1, spec.nu))
    u_ref = np.interp(p.r_mm / spec.R, ref.x, ref.u_hat) * c * spec.R ** 2
    # linear interpolation of the BVP mesh: its own error dominates, so compare loosely
    assert np.max(np.abs(p.u_z_mm_composite - u_ref)) < 1e-5 * p.dome_height_mm_composite
