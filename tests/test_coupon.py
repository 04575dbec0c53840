"""The test coupon's mould (moldgen.geometry.coupon, ASTM D412 die C): watertight after the STL
round trip, the cavity's dimensions measured on the mesh's own sections against the standard's
numbers, the closed-form area against the polygon, the virtual cast of the written STL against
the casting sheet, on the plate by default, and the bench procedure."""

from __future__ import annotations

import math

import manifold3d as m3d
import numpy as np
import pytest

from moldgen import constants as C
from moldgen.spec import coupon as D
from moldgen.build import VOLUME_RTOL, build_design
from moldgen.geometry import coupon
from moldgen.geometry.tessellation import polygon_area
from moldgen.files.parts import default_parts
from moldgen.spec.designspec import DesignSpec, load_template
from mould_helpers import roundtrip_stats


def test_dimensions_are_die_c():
    """D412 die C as moldgen.spec.coupon gives it, and the 25 mm gauge on the narrow section."""
    assert (D.OVERALL_LENGTH_MM, D.TAB_WIDTH_MM, D.WIDTH_MM, D.NARROW_LENGTH_MM) == (
        115.0, 25.0, 6.0, 33.0)
    assert (D.RADIUS_NARROW_MM, D.RADIUS_TAB_MM, D.GAUGE_MM, D.THICKNESS_MM) == (
        14.0, 25.0, 25.0, 3.0)
    assert D.GAUGE_MM < D.NARROW_LENGTH_MM  # the marks lie on the uniform section


def test_area_closed_form_against_polygon():
    """The closed-form area against the shoelace area of the outline the mould is cut from,
    and against a trapezoid integral of an independently written y(x) (two tangent arcs)."""
    poly = coupon.outline_polygon()
    assert polygon_area(poly) > 0  # counter-clockwise
    assert polygon_area(poly) == pytest.approx(coupon.area_mm2(), rel=1e-4)
    r1, r2, W, A, x1 = 14.0, 25.0, 6.0, 25.0, 16.5
    ca = 1 - (A - W) / 2 / (r1 + r2)
    sa = math.sqrt(1 - ca * ca)
    xm, xt = x1 + r1 * sa, x1 + (r1 + r2) * sa
    x = np.linspace(0, 57.5, 400_001)
    y = np.where(x <= x1, W / 2, np.where(
        x <= xm, W / 2 + r1 - np.sqrt(np.clip(r1 ** 2 - (x - x1) ** 2, 0, None)),
        np.where(x <= xt, A / 2 - r2 + np.sqrt(np.clip(r2 ** 2 - (xt - x) ** 2, 0, None)),
                 A / 2)))
    assert 4 * np.trapezoid(y, x) == pytest.approx(coupon.area_mm2(), rel=1e-6)


@pytest.mark.parametrize("kw", [dict(), dict(draft=0.0, tolerance=0.02),
                                dict(mould_wall=1.2, mould_floor=1.2, draft=3.0)])
def test_mould_is_watertight_and_cavity_measures(kw):
    spec = DesignSpec(**kw)
    m = coupon.coupon_mould(spec)
    st = roundtrip_stats(m.solid, "coupon_mould", 0)
    assert st.bodies == 1 and st.genus == 0 and st.volume_mm3 > 0
    assert abs(m.cast_mm3 / m.analytic_cast_mm3 - 1) < VOLUME_RTOL
    box = m.solid.bounding_box()
    assert (box[3] - box[0], box[4] - box[1], box[5]) == pytest.approx(coupon.extent(spec))
    assert max(coupon.extent(spec)[:2]) <= min(C.ULTIMAKER2P_BUILD_MM[:2])
    cav = m.cavity
    F = spec.mould_floor
    assert cav["fill_z_mm"] - F == pytest.approx(D.THICKNESS_MM)
    # the cavity measured on the mould's section half-way up the cast (above the ticks)
    sec = m.solid.slice(F + 2.0)
    holes = [np.asarray(p) for p in sec.to_polygons() if polygon_area(np.asarray(p)) < 0]
    cavity = max(holes, key=lambda p: -polygon_area(p))
    span = cavity.max(axis=0) - cavity.min(axis=0)
    assert span[0] == pytest.approx(D.OVERALL_LENGTH_MM, abs=0.01)
    assert span[1] == pytest.approx(D.TAB_WIDTH_MM, abs=0.01)
    narrow = cavity[np.abs(cavity[:, 0]) < D.NARROW_LENGTH_MM / 2 - 0.5]
    assert np.abs(narrow[:, 1]).max() == pytest.approx(D.WIDTH_MM / 2, abs=1e-3)
    ends = cavity[np.abs(cavity[:, 0]) < D.NARROW_LENGTH_MM / 2 + 1e-6]
    assert np.abs(ends[:, 0]).max() == pytest.approx(D.NARROW_LENGTH_MM / 2, abs=0.01)
    # the pins (hanging holes) stand in the tabs, the ticks at +-12.5 mm
    pins = [np.asarray(p) for p in sec.to_polygons() if polygon_area(np.asarray(p)) > 0
            and np.abs(np.asarray(p)).max() < D.OVERALL_LENGTH_MM / 2]
    assert len(pins) == 2
    td = math.tan(math.radians(spec.draft))
    for p in pins:
        r = math.sqrt(polygon_area(p) / math.pi)
        assert r == pytest.approx(D.HANG_HOLE_MM / 2 - 2.0 * td, abs=spec.tolerance)
        assert abs(p[:, 0].mean()) == pytest.approx(coupon.hole_x(), abs=0.01)
    probe = m3d.Manifold.cube((0.1, 0.1, 0.1), True)
    for x in cav["gauge_marks_x_mm"]:
        for y, solid in ((D.WIDTH_MM / 2 - 0.5, True), (0.0, False)):  # tick at the edge only
            v = (probe.translate((x, y, F + 0.2)) ^ m.solid).volume()
            assert (v > 0.5e-3) == solid, (x, y)


def test_coupon_on_the_plate_by_default_and_cast(tmp_path):
    """A build with the plate has the coupon on the bed (the plain default set does not: the
    start-up target measures the moulds); the virtual cast of
    its written STL -- the region inside its outline less the mould -- equals the casting
    sheet's coupon volume within 1 %, and it pours from the layers' batch."""
    from virtual_cast import footprint, load_stl, one_body, slab

    spec = load_template("swimmer")
    assert "coupon" in default_parts(spec, plate=True) and "coupon" not in default_parts(spec)
    res = build_design(spec, out=tmp_path, plate=True, formats="stl", verify=False)
    rep = res.to_dict()
    part = rep["parts"]["coupon_mould"]
    assert part["file"] in rep["files"]
    assert "coupon_mould" in rep["plate"]["objects"]
    mould = load_stl(tmp_path / part["file"])
    cav = part["cavity"]
    cast = one_body(slab(footprint(mould, cav["floor_z_mm"] + 0.05, spec.mould_wall / 2),
                         cav["floor_z_mm"], cav["fill_z_mm"]) - mould, "coupon")
    sheet = {L["layer"]: L for L in rep["casting"]["layers"]}
    assert cast.volume() == pytest.approx(sheet["coupon"]["volume_mm3"], rel=0.01)
    assert rep["casting"]["batches"][0]["layers"] == ["top", "bottom", "coupon"]
    # the grooves: the cast's bottom face has them at the gauge marks
    assert cast.genus() == 2  # the two hanging holes


def test_bench_procedure_for_the_coupon():
    res = build_design(load_template("gripper"), parts="top,bottom,coupon", formats="stl", verify=False)
    c = res.casting["bench"]["coupon"]
    steps = "\n".join(res.casting["steps"])
    assert f"pour {c['fill_g']:.1f} g into the coupon mould" in steps
    assert "extension_mm,mass_g" in steps and "extension_mm,force_n" in steps
    assert "moldgen calibrate coupon FILE.csv --gauge-mm 25 --width-mm 6 --thickness-mm 3" \
        in steps
    assert "calipers" in steps and "photograph" in steps
    # the largest load: neo-Hookean F = mu A0 (2 - 1/4) at 100 % strain, mu = E_s / 3
    f = res.spec.E_s / 3 * 1e3 * 18e-6 * 1.75
    assert c["force_100pct_n"] == pytest.approx(f, rel=1e-12)
    assert abs(c["mass_max_g"] - f / 9.81 * 1e3) <= 2.5
    assert steps.index("Test coupon, from the same cup") < steps.index("Degas in the mould")


def test_parts_coupon_alone():
    res = build_design(DesignSpec(), parts="coupon", formats="stl", verify=False)
    assert [p.name for p in res.parts] == ["coupon"]
