"""The layer stack as built (moldgen.spec.construction) and the sheet in every plate tier.

Independent checks: the classical laminate (ABD) of the stack integrated numerically through the
thickness, the two-ply closed forms of 0.1.x (moldgen.model.closed_form.curvature_factor_*) in the
limit of a vanishing sheet, and the FE tier against the composite plate for a thin plate.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from moldgen.spec.construction import SHEETS, construction, floor_stiffness_kpa_mm
from moldgen.errors import SpecError
from moldgen.model import closed_form as cf
from moldgen.model import predict
from moldgen.spec.profiles import profile_for_spec
from moldgen.spec.designspec import DesignSpec, load_template

TEMPLATES = ("swimmer", "adhesion", "gripper")


def _abd_curvature(spec, n=200_001):
    """Free plate under a uniform misfit eps = 1 of the channelled layer, equibiaxial plane
    stress: N = M = 0 with sigma = E/(1-nu) (eps0 + z kappa - eps*), the sheet a membrane at its
    mid-height. Integrated by the midpoint rule on a fine grid per layer (not the closed form's
    algebra). Returns (kappa per unit misfit, neutral axis z_n = B/A). The plate models' curvature
    misfit is m = c eps = (1 + nu) kappa eps (a free disk under uniform m domes into the cap
    psi = m r / (1 + nu): tests/test_model_closed_form.py)."""
    c = construction(spec)
    a = b = d = nstar = mstar = 0.0
    for layer in c.layers:
        E = spec.E_s if layer.name == "sheet" else layer.modulus_kpa   # wetted silicone
        edges = np.linspace(layer.z0_mm, layer.z1_mm, n)
        z = 0.5 * (edges[1:] + edges[:-1])
        dz = np.diff(edges)
        a += np.sum(E * dz)
        b += np.sum(E * z * dz)
        d += np.sum(E * z * z * dz)
        if layer.name == "channelled layer":
            nstar += np.sum(E * dz)
            mstar += np.sum(E * z * dz)
    if c.sheet is not None:
        S, zp = c.sheet.stiffness_kpa_mm, c.sheet.z_mm
        a, b, d = a + S, b + S * zp, d + S * zp * zp
    kappa = (a * mstar - b * nstar) / (a * d - b * b)
    return kappa, b / a


@pytest.mark.parametrize("limiter", ["paper", "fibreglass", "silk", "none"])
@pytest.mark.parametrize("name", TEMPLATES)
def test_composite_factor_and_neutral_axis_equal_the_laminate(name, limiter):
    spec = load_template(name, strain_limiter=limiter)
    kappa, zn = _abd_curvature(spec)
    assert cf.spec_curvature_factor("composite", spec) == pytest.approx((1 + spec.nu) * kappa,
                                                                         rel=1e-8)
    _, z_n, _, _ = cf.stack_moments(spec.h_s, spec.h_f, spec.E_f, spec.E_s, *cf.stack_args(spec))
    assert float(z_n) == pytest.approx(zn, rel=1e-8)
    if limiter != "none":
        # a stiff sheet pulls the neutral axis to itself: the offset is the silicone's first
        # moment about the sheet over the whole stiffness (silk, the softest: ~0.05 mm)
        zp = construction(spec).sheet.z_mm
        S = construction(spec).sheet.stiffness_kpa_mm
        moment = sum(la.modulus_kpa * (la.z1_mm - la.z0_mm) * (0.5 * (la.z0_mm + la.z1_mm) - zp)
                     for la in construction(spec).layers if la.name != "sheet")
        assert zn - zp == pytest.approx(moment / (S + sum(
            la.modulus_kpa * (la.z1_mm - la.z0_mm) for la in construction(spec).layers
            if la.name != "sheet")), rel=0.05)


@pytest.mark.parametrize("limiter", ["paper", "none"])
def test_uniform_misfit_rim_slope_is_the_laminate_curvature(limiter):
    # a disk under a uniform misfit domes into a spherical cap of curvature kappa eps
    spec = DesignSpec(profile="uniform", strain=1e-3, strain_limiter=limiter)
    kappa, _ = _abd_curvature(spec)
    assert math.radians(predict(spec).phi_deg_composite) == pytest.approx(
        kappa * 1e-3 * spec.R, rel=1e-7)


def _tiny(spec):
    return dataclasses.replace(spec, sheet_stiffness=1e-16, name="")


@pytest.mark.parametrize("name", TEMPLATES)
def test_vanishing_sheet_gives_the_two_ply_models(name):
    # E_f = E_s in the templates: the bond film's modulus does not matter, and a sheet of
    # stiffness -> 0 must give the 0.1.x two-ply factors (the paper as written)
    spec = load_template(name)
    none = dataclasses.replace(spec, strain_limiter="none", name="")
    for model in ("thin", "composite"):
        two_ply = float(cf.curvature_factor(model, spec.h_s, spec.h_f, spec.E_f, spec.E_s,
                                            spec.nu))
        assert cf.spec_curvature_factor(model, _tiny(spec)) == pytest.approx(two_ply, rel=1e-12)
        assert cf.spec_curvature_factor(model, none) == pytest.approx(two_ply, rel=1e-12)
    a, b = predict(_tiny(spec), tiers=("large",)), predict(none, tiers=("large",))
    for key in ("phi_deg_composite", "phi_deg_thin", "cavity_volume_ml_composite",
                "phi_deg_large", "dome_height_mm_large"):
        assert getattr(a, key) == pytest.approx(getattr(b, key), rel=1e-12), key


def test_vanishing_sheet_fe_tier_on_one_mesh():
    # the FE tier meshes the sheet's faces; on the same mesh a vanishing sheet is no sheet
    from moldgen.model.fe import solve_fe

    spec = load_template("swimmer")
    tiny, none = _tiny(spec), dataclasses.replace(spec, strain_limiter="none", name="")
    c = construction(spec)
    lines = (c.sheet.z0_mm, c.sheet.z0_mm + c.sheet.material.thickness_mm)
    h = 0.5
    a = solve_fe(tiny, profile_for_spec(tiny), mesh_size=h)
    b = solve_fe(none, profile_for_spec(none), mesh_size=h, extra_z=lines)
    # 1.4e-12 measured: the direct solve's round-off (the sheet adds 1e-16 of the layer's E)
    assert a.phi_deg == pytest.approx(b.phi_deg, rel=5e-12)
    assert a.cavity_volume_ml == pytest.approx(b.cavity_volume_ml, rel=5e-12)


def test_fe_tier_with_a_sheet_approaches_the_composite_plate():
    # thin plate (H/R = 1/20): the FE tier and the laminate agree as for the two-ply plate
    from moldgen.model.fe import solve_fe

    spec = DesignSpec(R=120.0, strain=1e-3)
    res = solve_fe(spec, profile_for_spec(spec), mesh_size=0.5)
    p = predict(spec)
    assert res.phi_deg == pytest.approx(p.phi_deg_composite, rel=0.03)


def test_large_tier_with_a_sheet_tends_to_composite_at_small_strain():
    spec = load_template("swimmer", strain=1e-4)
    p = predict(spec, tiers=("large",))
    assert p.phi_deg_large == pytest.approx(p.phi_deg_composite, rel=2e-3)


@pytest.mark.parametrize("name", TEMPLATES)
def test_stack_is_contiguous_and_named(name):
    spec = load_template(name)
    c = construction(spec)
    layers = c.layers
    assert layers[0].z0_mm == 0.0 and layers[-1].z1_mm == pytest.approx(spec.h_f + spec.h_s)
    for lo, hi in zip(layers, layers[1:]):
        assert lo.z1_mm == pytest.approx(hi.z0_mm)
    assert [layer.name for layer in layers] == ["strain-limiting layer", "sheet", "bond film",
                                                "channelled layer"]
    d = c.to_dict()
    assert d["strain_limiter"] == "paper" and d["sheet"]["thickness_mm"] == 0.1
    assert set(d["sheet"]) >= {"material", "thickness_mm", "stiffness_n_per_mm", "z_mm", "source"}
    none = construction(dataclasses.replace(spec, strain_limiter="none", name=""))
    assert none.sheet is None and [la.name for la in none.layers] == [
        "strain-limiting layer", "bond film", "channelled layer"]


def test_every_sheet_has_a_source_and_is_stiffer_than_the_skins():
    for sheet in SHEETS.values():
        assert sheet.source and sheet.thickness_mm > 0
        # three orders of magnitude above a 4 mm Ecoflex roof (0.33 N/mm)
        assert sheet.stiffness_n_per_mm > 100 * 82.7e-3 * 4
        assert 0 < sheet.wrinkle_strain(82.7) < 1e-2


def test_floor_stiffness_counts_the_sheet():
    spec = load_template("swimmer")
    none = dataclasses.replace(spec, strain_limiter="none", name="")
    assert floor_stiffness_kpa_mm(none) == pytest.approx(spec.E_f * spec.h_f)
    assert floor_stiffness_kpa_mm(spec) == pytest.approx(spec.E_f * spec.h_f + 400e3)


@pytest.mark.parametrize("kw, param", [
    ({"strain_limiter": "unknown"}, "--strain-limiter"),
    ({"sheet_thickness": 0.25}, "--sheet-thickness"),
    ({"sheet_stiffness": -1.0}, "--sheet-stiffness"),
])
def test_bad_construction_is_one_line_naming_the_option(kw, param):
    with pytest.raises(SpecError) as exc:
        DesignSpec(**kw)
    msg = str(exc.value)
    assert msg.startswith(param) and "\n" not in msg


def test_cli_bad_strain_limiter_is_one_line_and_writes_nothing(tmp_path):
    from click.testing import CliRunner

    from moldgen.cli import main

    out = tmp_path / "x"
    r = CliRunner().invoke(main, ["build", "--strain-limiter", "unknown", "--out", str(out)])
    assert r.exit_code != 0 and not out.exists()
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert lines == ["Error: --strain-limiter = 'unknown' is invalid: allowed one of paper, "
                     "fibreglass, silk, none"]
    r = CliRunner().invoke(main, ["build", "--sheet-thickness", "0.3", "--out", str(out)])
    assert r.exit_code != 0 and not out.exists() and "--sheet-thickness" in r.output
