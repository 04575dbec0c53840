"""Axisymmetric FE of the bilayer (moldgen.model.fe): exact oracles, mesh convergence, the
approach to the composite plate as R/H grows, the incompressible limit, the result contract.

Oracles and tolerances
----------------------
* Exact elasticity solutions: an eigenstrain that is itself a compatible strain field leaves a
  free body stress-free with that strain, whatever the moduli. eps* = e I gives u = e (r, z);
  eps*_rr = eps*_tt = k (z - z0) gives the spherical bending u_r = k r (z - z0), u_z = -k r^2/2.
  Both are quadratic, so Q2 must reproduce them to round-off (1e-9 relative).
* Plate theory is the R/H -> infinity limit of 3-D elasticity: the relative difference between
  FE and the composite closed form must fall at a consistent rate as R/H doubles.
* Mesh convergence: successive differences must shrink at the observed orders recorded in
  docs/model-fe.md (benchmarks/model_fe.py), with margin.
"""

from __future__ import annotations

import functools

import json
import math
import pickle
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("skfem")

from moldgen.model import fe, fe_axisym, fe_mesh  # noqa: E402
from moldgen.model.fe_band import (FE_BAND_MAX_H_OVER_R,  # noqa: E402
                                   FE_BAND_MAX_H_OVER_R_THICK_FILM, fe_band)
from moldgen.model.api import predict_profile  # noqa: E402
from moldgen.spec.profiles import profile_for_spec  # noqa: E402
from moldgen.spec.designspec import DesignSpec as _DesignSpec  # noqa: E402

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: FE tier against the two-ply plate; tests/test_construction.py checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")


def _mesh(r0, R=38.0, h=1.0, H=10.0, zs=(0.0, 1.0, 5.0, 10.0), brk=(20.3,)):
    edges = [R] if r0 == 0 else [r0, R]
    return fe_mesh.r_lines(r0, R, h, H, edges=edges, breakpoints=brk), fe_mesh.z_lines(zs, h)


def _two_moduli(r, z):
    return np.where(z < 1.0, 50.0, 80.0)


def _rel(a, b):
    return a / b - 1.0


# --- exact oracles --------------------------------------------------------------------------
@pytest.mark.parametrize("r0", [0.0, 12.0])
@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49, 0.5])
def test_linear_in_z_eigenstrain_gives_exact_spherical_bending(r0, nu):
    rn, zn = _mesh(r0)
    k, z0, R = 3e-3, 4.0, 38.0
    sol = fe_axisym.solve_axisymmetric(rn, zn, _two_moduli, nu,
                                       lambda r, z: (k * (z - z0), k * (z - z0), np.zeros_like(r)))
    r, z = sol.loc
    uz_exact = -0.5 * k * (r ** 2 - R ** 2)          # u_z = 0 at the fixed node (R, 0)
    scale = 0.5 * k * R ** 2
    assert np.max(np.abs(sol.u_r - k * r * (z - z0))) < 1e-9 * scale
    assert np.max(np.abs(sol.u_z - uz_exact)) < 1e-9 * scale
    assert np.max(np.abs(sol.p)) < 1e-9 * 80.0 * k * R  # stress-free: pressure ~ 0
    for zline in (0.0, 1.0, 10.0):
        rr, _, uz = sol.trace(zline)
        slope, height, vol = fe.line_functionals(rr, uz)
        assert slope == pytest.approx(k * R, rel=1e-9)
        assert height == pytest.approx(0.5 * k * (R ** 2 - r0 ** 2), rel=1e-9)
        assert vol == pytest.approx(math.pi * k * (R ** 2 - r0 ** 2) ** 2 / 4.0, rel=1e-9)


def test_uniform_isotropic_eigenstrain_is_stress_free_expansion():
    rn, zn = _mesh(0.0)
    e = 0.02
    sol = fe_axisym.solve_axisymmetric(rn, zn, _two_moduli, 0.49,
                                       lambda r, z: (np.full_like(r, e),) * 3)
    r, z = sol.loc
    assert np.max(np.abs(sol.u_r - e * r)) < 1e-10 * e * 38.0
    assert np.max(np.abs(sol.u_z - e * z)) < 1e-10 * e * 38.0
    assert np.max(np.abs(sol.p)) < 1e-9 * 80.0 * e


def test_line_functionals_on_a_quadratic():
    # u = 1 - (r/R)^2 traced on an uneven Q2 line: slope 2/R, height 1, volume pi R^2 / 2
    R = 5.0
    v = np.array([0.0, 0.7, 1.9, 3.1, 5.0])
    r = np.sort(np.concatenate((v, 0.5 * (v[1:] + v[:-1]))))
    s, h, vol = fe.line_functionals(r, 1.0 - (r / R) ** 2)
    assert (s, h, vol) == pytest.approx((2.0 / R, 1.0, math.pi * R ** 2 / 2.0), rel=1e-13)


def test_mesh_lines():
    r = fe_mesh.r_lines(0.0, 38.0, 1.0, 10.0, edges=[38.0], breakpoints=[0.85 * 38.0])
    assert r[0] == 0.0 and r[-1] == 38.0 and np.all(np.diff(r) > 0)
    assert 0.85 * 38.0 in r
    dr = np.diff(r)
    assert dr[-1] == pytest.approx(1.0, rel=0.1)       # h at the free edge
    assert dr[0] <= 4.0 + 1e-9                          # at most FE_ASPECT h in the interior
    z = fe_mesh.z_lines([0.0, 1.0, 5.0, 10.0], 0.5)   # >= FE_MIN_ROWS = 4 rows in the 1 mm film
    assert np.allclose(z, np.concatenate((np.linspace(0, 1, 5), np.linspace(1, 5, 9)[1:],
                                          np.linspace(5, 10, 11)[1:])))


# --- the design-level solver ------------------------------------------------------------------
SWIMMER = DesignSpec(theta=-1.5)


def test_result_contract_and_json():
    res = fe.solve_fe(SWIMMER, profile_for_spec(SWIMMER))
    d = json.loads(json.dumps(res.to_dict()))
    assert pickle.loads(pickle.dumps(res)).faces == res.faces   # crosses a process pool
    assert set(d["faces"]) == {"strain_limiting", "channelled"}
    for face in d["faces"].values():
        assert set(face) == {"phi_deg", "dome_height_mm", "cavity_volume_ml"}
    sl = res.faces["strain_limiting"]
    assert res.dome_height_mm == sl.dome_height_mm and res.cavity_volume_ml == sl.cavity_volume_ml
    assert res.phi_deg == res.neutral_plane.phi_deg
    assert res.z_neutral_mm == pytest.approx(5.0)      # E_f = E_s, h_f = 1, h_s = 9
    assert res.mesh_size_mm == pytest.approx(fe.default_mesh_size(SWIMMER))
    assert d["dofs"] == res.dofs > 0 and d["elements"] == res.elements > 0
    assert res.u_z_mm[-1] == 0.0 and res.r_mm[0] == 0.0 and res.r_mm[-1] == SWIMMER.R
    assert res.u_z_mm[0] == pytest.approx(res.dome_height_mm, rel=1e-12)
    assert np.all(np.diff(res.r_mm) > 0)
    # the dome rises (expanding top layer bends the plate convex up), all three signs agree
    # with the composite plate's
    comp = predict_profile(SWIMMER, profile_for_spec(SWIMMER))
    for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
        assert getattr(res, q) > 0 and getattr(comp, f"{q}_composite") > 0


def test_linear_in_the_strain():
    # linear elasticity: doubling the misfit doubles every output (so the 5 % map against the
    # composite plate depends on H/R and the profile shape, not on the peak strain)
    a = fe.solve_fe(SWIMMER, profile_for_spec(SWIMMER), mesh_size=2.0)
    s2 = replace(SWIMMER, strain=2 * SWIMMER.strain)
    b = fe.solve_fe(s2, profile_for_spec(s2), mesh_size=2.0)
    for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
        assert getattr(b, q) == pytest.approx(2 * getattr(a, q), rel=1e-9)


def _sweep(spec, sizes):
    prof = profile_for_spec(spec)
    out = []
    for h in sizes:
        r = fe.solve_fe(spec, prof, mesh_size=h)
        out.append([r.phi_deg, r.dome_height_mm, r.cavity_volume_ml,
                    r.neutral_plane.dome_height_mm])
    return np.array(out)


def test_mesh_convergence_default_run():
    # h = 2, 1, 0.5 mm on the swimmer: the neutral-plane slope and height converge at order
    # >= 1.5 (observed 2.2 and 2.35, docs/model-fe.md); face height and volume settle to
    # < 2e-3 relative between the last two meshes
    q = _sweep(SWIMMER, (2.0, 1.0, 0.5))
    d = np.abs(np.diff(q, axis=0))
    for j in (0, 3):
        assert d[0, j] / d[1, j] > 2 ** 1.5
    assert np.all(d[1, 1:3] / np.abs(q[2, 1:3]) < 2e-3)


@pytest.mark.slow
def test_mesh_convergence_fine():
    # h = 1 ... 0.125 mm: neutral-plane slope order >= 1.4 at each step (observed 1.8-2.0),
    # neutral-plane height order >= 3 (observed 3.6-3.7); finest face height/volume steps
    # below 1e-4 relative
    q = _sweep(SWIMMER, (1.0, 0.5, 0.25, 0.125))
    d = np.abs(np.diff(q, axis=0))
    assert np.all(d[:-1, 0] / d[1:, 0] > 2 ** 1.4)
    assert np.all(d[:-1, 3] / d[1:, 3] > 2 ** 3)
    assert np.all(d[-1, 1:3] / np.abs(q[-1, 1:3]) < 1e-4)


def _approach(profile_name, ratios, h=1.0):
    rows = []
    for rh in ratios:
        s = DesignSpec(R=10.0 * rh, theta=0.0, profile=profile_name)
        prof = profile_for_spec(s)
        comp = predict_profile(s, prof)
        r = fe.solve_fe(s, prof, mesh_size=h)
        rows.append([_rel(r.phi_deg, comp.phi_deg_composite),
                     _rel(r.dome_height_mm, comp.dome_height_mm_composite),
                     _rel(r.cavity_volume_ml, comp.cavity_volume_ml_composite)])
    return np.abs(np.array(rows))


def test_approaches_composite_plate_as_R_over_H_grows():
    # calibrated triangle (theta = 0) on a disk, H = 10 mm, R/H = 4, 8, 16: slope and volume
    # differences fall like (H/R)^~2, the face height's like (H/R)^~3 (docs/model-fe.md);
    # at R/H = 16 all within 0.5 %
    e = _approach("calibrated", (4, 8, 16))
    assert np.all(e[:-1, 0] / e[1:, 0] > 2 ** 1.7)
    assert np.all(e[:-1, 2] / e[1:, 2] > 2 ** 1.5)
    assert e[0, 1] / e[1, 1] > 2 ** 2.5
    assert np.all(e[-1] < 5e-3)


def test_uniform_misfit_edge_layer_decays_like_H_over_R():
    # a uniform misfit ends at full strength at the free rim: the rim slope's difference is an
    # edge layer ~H wide, so it falls only like H/R (order 1), height/volume like (H/R)^2
    e = _approach("uniform", (4, 8, 16))
    assert np.all(np.abs(np.log2(e[:-1, 0] / e[1:, 0]) - 1.0) < 0.15)
    assert np.all(e[:-1, 1:] / e[1:, 1:] > 2 ** 1.8)


@pytest.mark.slow
def test_approach_to_R_over_H_32():
    e = _approach("calibrated", (4, 8, 16, 32), h=0.5)
    assert np.all(e[:-1, 0] / e[1:, 0] > 2 ** 1.8)
    assert np.all(e[:-1, 2] / e[1:, 2] > 2 ** 1.5)
    assert np.all(e[-1] < 2e-3)


def test_near_incompressible_does_not_lock():
    # nu = 0.49 (Ecoflex default), 0.4999 and exactly 0.5: the mixed u/p form stays finite and
    # continuous. A locking element would shrink the 0.4999 deflection by orders of magnitude.
    prof = profile_for_spec(SWIMMER)
    res = {nu: fe.solve_fe(replace(SWIMMER, nu=nu), prof) for nu in (0.49, 0.4999, 0.5)}
    for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
        a, b, c = (getattr(res[nu], q) for nu in (0.49, 0.4999, 0.5))
        assert abs(b / a - 1) < 0.02          # the plate's own nu-dependence is ~1 %
        assert abs(c / b - 1) < 1e-4          # continuous at the limit
        # the composite plate changes the same way between 0.49 and 0.4999, to 1 %
        comp = [getattr(predict_profile(replace(SWIMMER, nu=nu), prof), f"{q}_composite")
                for nu in (0.49, 0.4999)]
        assert abs((b / a) / (comp[1] / comp[0]) - 1) < 1e-2


def test_annulus_runs_and_is_close_to_composite():
    s = DesignSpec(rin=0.5, theta=0.0)
    prof = profile_for_spec(s)
    r = fe.solve_fe(s, prof)
    comp = predict_profile(s, prof)
    assert r.r_mm[0] == pytest.approx(s.R_in)
    # plate-theory difference at (R - R_in)/H = 1.9, measured (docs/model-fe.md): < 15 %
    for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
        assert abs(_rel(getattr(r, q), getattr(comp, f"{q}_composite"))) < 0.15


# --- import hygiene and the missing-dependency error -----------------------------------------
def test_missing_scikit_fem_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "skfem", None)     # import skfem -> ImportError
    with pytest.raises(fe_axisym.FEUnavailableError) as exc:
        fe.solve_fe(SWIMMER, profile_for_spec(SWIMMER))
    msg = str(exc.value)
    assert "scikit-fem" in msg and "pip install" in msg and "\n" not in msg


def test_predict_path_does_not_import_skfem():
    code = ("import sys\n"
            "from moldgen.model import predict\n"
            "from moldgen.spec.designspec import DesignSpec\n"
            "predict(DesignSpec())\n"
            "import moldgen.model.fe\n"
            "assert 'skfem' not in sys.modules\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr



# --- the 5 % band of the composite plate ------------------------------------------------------
def _worst(spec):
    prof = profile_for_spec(spec)
    r, comp = fe.solve_fe(spec, prof), predict_profile(spec, prof)
    return max(abs(getattr(comp, f"{q}_composite") / getattr(r, q) - 1.0)
               for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"))


def test_fe_band_classifies_designs():
    assert fe_band(SWIMMER) == FE_BAND_MAX_H_OVER_R["edge_free_disk"]
    assert fe_band(DesignSpec(profile="uniform")) == FE_BAND_MAX_H_OVER_R["edge_loaded_disk"]
    assert (fe_band(DesignSpec(rin=0.5))
            == FE_BAND_MAX_H_OVER_R["edge_free_annulus"])
    assert (fe_band(DesignSpec(R=28.0, h_f=3.0, theta=3.0))
            == FE_BAND_MAX_H_OVER_R_THICK_FILM["edge_free_disk"])
    assert fe_band(DesignSpec(profile="paper-s1", theta=-1.5)) == fe_band(SWIMMER)


@pytest.mark.parametrize("kw, inside", [
    (dict(theta=-1.5), True),                     # calibrated, the worst edge-free profile
    (dict(profile="uniform"), True),
    (dict(rin=0.5, theta=0.0), True),
    (dict(theta=-1.5, scale=1.25), False),        # just past the limit: outside
    (dict(profile="uniform", scale=1.6), False),
])
def test_fe_band_thresholds_against_the_fe(kw, inside):
    # the thresholds are the measured map's: composite within 5 % of the FE at the threshold,
    # outside a little beyond it
    scale = kw.pop("scale", 1.0)
    s = DesignSpec(**kw)
    x = fe_band(s) * scale
    s = replace(s, R=(s.h_s + s.h_f) / x)
    assert (_worst(s) <= 0.05) is inside


def _displacement_q1_height(spec, prof, h):
    """Control for the locking test: the plain displacement formulation with bilinear elements
    (sigma = 2 mu eps + lambda tr eps), which locks as nu -> 0.5. Strain-limiting face height."""
    from skfem import (Basis, BilinearForm, ElementQuad1, ElementVector, LinearForm, MeshQuad,
                       asm, condense, solve)

    R, H = spec.R, spec.h_s + spec.h_f
    rn = fe_mesh.r_lines(0.0, R, h, H, edges=[R], breakpoints=[prof.peak_r_over_R * R])
    zn = fe_mesh.z_lines([0.0, spec.h_f, H], h)
    ub = Basis(MeshQuad.init_tensor(rn, zn), ElementVector(ElementQuad1()), intorder=4)
    nu = spec.nu
    mu, lam = 1.0 / (2 * (1 + nu)), nu / ((1 + nu) * (1 - 2 * nu))

    def st(u, r):
        g = u.grad
        return g[0][0], u[0] / r, g[1][1], 0.5 * (g[0][1] + g[1][0])

    def energy(a, b):
        return (2 * mu * (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + 2 * a[3] * b[3])
                + lam * (a[0] + a[1] + a[2]) * (b[0] + b[1] + b[2]))

    @BilinearForm
    def a(u, v, w):
        return energy(st(u, w.x[0]), st(v, w.x[0])) * w.x[0]

    @LinearForm
    def f(v, w):
        e = np.where(w.x[1] > spec.h_f, prof(w.x[0] / R), 0.0)
        return energy((e, e, 0 * e, 0 * e), st(v, w.x[0])) * w.x[0]

    ir, iz = ub.split_indices()
    loc = ub.doflocs[:, ir]
    D = np.concatenate(([iz[np.argmin((loc[0] - R) ** 2 + loc[1] ** 2)]], ir[loc[0] == 0]))
    x = solve(*condense(asm(a, ub), asm(f, ub), D=D))
    on = loc[1] == 0.0
    return x[iz][on][np.argmin(loc[0, on])] - x[iz][on][np.argmax(loc[0, on])]


def test_locking_criterion_catches_a_locking_element():
    # the continuity criterion of test_near_incompressible_does_not_lock (|b/a - 1| < 2 %) fails
    # for the plain displacement Q1 element (measured: its height falls ~6x at nu = 0.4999)
    prof = profile_for_spec(SWIMMER)
    a, b = (_displacement_q1_height(replace(SWIMMER, nu=nu), prof, 0.5) for nu in (0.49, 0.4999))
    assert a > 0 and abs(b / a - 1) > 0.5


def test_oversized_mesh_is_refused_before_solving():
    s = DesignSpec(R=1000.0, h_s=0.9, h_f=0.1, h_c=0.5)
    with pytest.raises(fe.FEMeshTooLargeError, match="coarser mesh_size"):
        fe.solve_fe(s, profile_for_spec(s))


def test_dof_estimate_matches_the_solver():
    r = fe.solve_fe(SWIMMER, profile_for_spec(SWIMMER), mesh_size=2.0)
    rn = fe_mesh.r_lines(0.0, 38.0, 2.0, 10.0, edges=[38.0], breakpoints=[0.85 * 38.0])
    zs = fe_mesh.z_lines([0.0, 1.0, 5.0, 10.0], 2.0)
    assert r.dofs == 2 * (2 * len(rn) - 1) * (2 * len(zs) - 1) + len(rn) * len(zs)


def test_isotropic_eigenstrain_of_a_uniform_misfit_only_thickens_the_layer():
    # exact: for eps independent of r, adding eps*_zz = eps in the top layer adds the compatible,
    # stress-free field u_z = eps * max(0, z - h_f); every face's heights, slopes and volumes
    # (differences along the face) are unchanged
    s = DesignSpec(profile="uniform", rin=0.25)
    prof = profile_for_spec(s)
    a = fe.solve_fe(s, prof, mesh_size=1.0)
    b = fe.solve_fe(s, prof, mesh_size=1.0, eigenstrain="isotropic")
    for face in fe.FACES:
        for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml"):
            assert getattr(b.faces[face], q) == pytest.approx(getattr(a.faces[face], q),
                                                              rel=1e-9)


def test_bad_arguments_are_spec_errors():
    from moldgen.errors import SpecError

    prof = profile_for_spec(SWIMMER)
    with pytest.raises(SpecError, match="eigenstrain"):
        fe.solve_fe(SWIMMER, prof, eigenstrain="volumetric")
    with pytest.raises(SpecError, match="mesh_size"):
        fe.solve_fe(SWIMMER, prof, mesh_size=-1.0)
