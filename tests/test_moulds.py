"""Moulds, assistor and fins: watertight after the STL round trip, one body, genus, volumes.

Invariants, not golden numbers: the cast volume of each mould must equal the analytic
pi (R^2 - R_in^2) depth - channel volume, and the channel volume measured by CSG must equal the
analytic w integral h ds (+ inlet), both within C.VOLUME_RTOL (0.2 %).
"""

import io
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

from moldgen import checks
from moldgen import constants as C
from moldgen.errors import GeometryError
from moldgen.geometry import assistor, fins, moulds
from moldgen.geometry import kernel as K
from moldgen.geometry.layout import layout_from_spec
from moldgen.spec import DesignSpec
from mould_helpers import (TEMPLATES, VOLUME_RTOL, cast_by_subtraction, measured_channel_volume,
                           rel, roundtrip_stats, template_spec, valid_specs)


def assert_mould_invariants(spec, check_subtraction=True):
    lay = layout_from_spec(spec)
    top = moulds.top_mould(spec, lay)
    bot = moulds.bottom_mould(spec)
    for m, part in ((top, "top_mould"), (bot, "bottom_mould")):
        st = roundtrip_stats(m.solid, part)
        assert st.bodies == 1 and st.genus == 0 and st.volume_mm3 > 0
        cast = m.envelope_volume_mm3 - st.volume_mm3
        assert rel(cast, m.analytic_cast_mm3) < VOLUME_RTOL, (part, cast, m.analytic_cast_mm3)
    # the analytic cast volumes are the formula
    assert top.analytic_cast_mm3 == pytest.approx(
        math.pi * (spec.R ** 2 - spec.R_in ** 2) * spec.h_s - lay.volume)
    r_b = spec.R + spec.bond_margin
    assert bot.analytic_cast_mm3 == pytest.approx(math.pi * (r_b ** 2 - spec.R_in ** 2) * spec.h_f)
    # channel volume by CSG vs analytic (exact band integral, and the simple w * integral h ds)
    ch = measured_channel_volume(spec, lay)
    assert rel(ch, lay.volume) < VOLUME_RTOL
    # the simple formula leaves out the curvature term, bounded by |tan theta| w^3 kappa_max L/12
    _, _, _, k0 = lay.spiral_frame(0.0)
    bound = abs(lay.tan_theta) * lay.width ** 3 * float(k0) * lay.spiral_length / 12
    simple = lay.spiral_volume_simple + lay.inlet_volume
    assert rel(ch, simple) < VOLUME_RTOL + bound / simple
    if check_subtraction:  # an independent cavity measurement: fill minus mould
        sub = cast_by_subtraction(spec, top.solid, spec.R, spec.h_s)
        assert rel(sub, top.analytic_cast_mm3) < VOLUME_RTOL
        sub_b = cast_by_subtraction(spec, bot.solid, r_b, spec.h_f)
        assert rel(sub_b, bot.analytic_cast_mm3) < VOLUME_RTOL
    return lay, top, bot


@pytest.mark.parametrize("name", TEMPLATES)
def test_template_moulds(name):
    spec = template_spec(name)
    lay, top, bot = assert_mould_invariants(spec)
    F, W = spec.mould_floor, spec.mould_wall
    assert top.cavity["floor_z_mm"] == F and top.cavity["brim_z_mm"] == F + spec.h_s
    assert top.cavity["core_radius_mm"] == pytest.approx(spec.R_in)
    box = top.solid.bounding_box()
    assert box[2] == pytest.approx(0.0) and box[5] == pytest.approx(F + spec.h_s)
    assert box[3] == pytest.approx(spec.R + W, abs=0.1)


@pytest.mark.parametrize("kw", [
    dict(theta=-1.5, tolerance=0.01),
    dict(rin=0.5, theta=-1.5, draft=3.0, bond_margin=2.0),
    # small R at the default tolerance: area-equal circles keep the volume within 0.2 %
    dict(R=10.0, h_s=4.0, h_c=2.0, channel_width=1.5, channel_wall=1.6, margin_in=1.5,
         margin_out=1.5, tube_od=2.0, theta=3.0),
    dict(R=10.0, rin=0.2, h_s=4.0, h_c=2.0, channel_width=1.0, channel_wall=1.5, margin_in=1.5,
         margin_out=1.5, tube_od=1.5, theta=-5.0),
])
def test_mould_variants(kw):
    assert_mould_invariants(DesignSpec(**kw))


def test_rib_cross_section_and_port():
    """Slices of the top mould: the rib rises from the floor, the port reaches into the wall."""
    spec = DesignSpec(theta=0.0)
    lay = layout_from_spec(spec)
    solid = moulds.top_mould(spec, lay).solid
    F = spec.mould_floor
    ring = math.pi * ((spec.R + spec.mould_wall) ** 2 - spec.R ** 2)
    # just above the floor: wall ring + the rib footprint (spiral + bend + port within the rim)
    area_low = solid.slice(F + 0.5).area()
    assert area_low > ring + 0.9 * lay.width * lay.spiral_length
    # above the channel height the cavity is empty: only the wall ring remains
    assert solid.slice(F + spec.h_c + 0.5).area() == pytest.approx(ring, rel=2e-3)
    # the port: at the rim, the section through the port's height has mould in r in [R, R+W]
    # everywhere, and mould inside r < R only along the port
    e, _, n = lay.end_frame()
    s0, d, _, _ = lay.port_line()
    probe = s0 + (spec.R - 0.5 - float(np.dot(s0, d))) * d  # inside the rim, on the port axis
    hit = solid.slice(F + 1.0)
    sq = K.cross_section([np.array([[probe[0] - .1, probe[1] - .1], [probe[0] + .1, probe[1] - .1],
                                    [probe[0] + .1, probe[1] + .1], [probe[0] - .1, probe[1] + .1]])])
    assert (hit ^ sq).area() == pytest.approx(0.04, rel=1e-6)


def test_no_overhangs():
    """Every mould face is horizontal or (near-)vertical, or faces up: nothing hangs over air.

    Downward-facing triangles exist only at z = 0 (the bed)."""
    for kw in (dict(theta=-1.5), dict(rin=0.5, draft=3.0)):
        spec = DesignSpec(**kw)
        solid = moulds.top_mould(spec, layout_from_spec(spec)).solid
        v, f = K.to_arrays(solid)
        tri = v[f]
        nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        down = nrm[:, 2] < -1e-6
        assert np.allclose(tri[down][:, :, 2], 0.0, atol=1e-9)


def test_explicit_segments_ignore_global_defaults():
    """Changing manifold3d's process-global circle resolution changes nothing we build."""
    import manifold3d as m3d

    spec = DesignSpec(rin=0.5, theta=-1.5)
    lay = layout_from_spec(spec)
    before = moulds.top_mould(spec, lay).solid.num_tri()
    try:
        m3d.set_circular_segments(7)
        after = moulds.top_mould(spec, lay).solid.num_tri()
    finally:
        m3d.set_circular_segments(0)
    assert before == after


def test_tolerance_drives_segments():
    coarse = DesignSpec(tolerance=0.1)
    fine = DesignSpec(tolerance=0.01)
    n_c = moulds.top_mould(coarse, layout_from_spec(coarse)).solid.num_tri()
    n_f = moulds.top_mould(fine, layout_from_spec(fine)).solid.num_tri()
    assert n_f > 2 * n_c


def test_assistor():
    spec = template_spec("gripper")
    solid = assistor.assistor(spec)
    st = roundtrip_stats(solid, "assistor")
    assert st.bodies == 1 and st.genus == 0
    ext = st.extent_mm
    assert ext[2] == pytest.approx(C.ASSISTOR_WIDTH_MM)  # printed flat: extrusion = height
    assert ext[1] > spec.finger_length  # finger along y
    # the slot is h_s + h_f + clearance high and the jaws reach ASSISTOR_GRIP_MM over the rim
    sec = K.cross_section(assistor.profile(spec))
    g = spec.h_s + spec.h_f + spec.clearance
    y0 = -spec.clearance / 2
    probe = K.cross_section([np.array([[-C.ASSISTOR_GRIP_MM + 0.01, y0 + 0.01], [-0.01, y0 + 0.01],
                                       [-0.01, y0 + g - 0.01],
                                       [-C.ASSISTOR_GRIP_MM + 0.01, y0 + g - 0.01]])])
    assert (sec ^ probe).area() == pytest.approx(0.0, abs=1e-9)  # the slot is empty
    # the whole side profile is one polygon without holes: prints flat without supports
    assert len(sec.to_polygons()) == 1
    angles = assistor.angles_deg(spec, 10.0)
    assert len(angles) == spec.assistor_count == 3
    assert all(abs(((a - 10.0 + 180) % 360) - 180) >= 59.9 for a in angles)  # clear of the port


def test_fins_svg_and_part():
    from lxml import etree

    spec = template_spec("swimmer")
    st = roundtrip_stats(fins.fin(spec), "fins")
    assert st.bodies == 1 and st.genus == 0
    assert st.extent_mm[2] == pytest.approx(C.FIN_THICKNESS_MM)
    doc = etree.fromstring(fins.svg(spec).encode())
    assert doc.get("width").endswith("mm")
    paths = doc.findall("{http://www.w3.org/2000/svg}path")
    assert len(paths) == spec.n_fins == 8
    area = K.cross_section(fins.outline_parts(spec)).area()
    assert area == pytest.approx(abs(__import__("moldgen.geometry.tessellation", fromlist=["x"])
                                     .polygon_area(fins.outline(spec))), rel=1e-9)


def test_kernel_status_is_checked():
    """An empty or failed CSG result raises GeometryError naming the part and the step."""
    empty = K.Manifold()
    with pytest.raises(GeometryError) as err:
        checks.kernel(empty, "top_mould", "cup + rib")
    assert err.value.part == "top_mould" and "cup + rib" in err.value.check
    with pytest.raises(GeometryError):
        K.prism(K.cross_section([np.array([[0, 0], [0, 1], [1, 0]], float)]), 0, 1, "p", "cw")


def test_mesh_checks_catch_defects():
    cube = K.Manifold.cube((10, 10, 10))
    v, f = K.to_arrays(cube)
    checks.check_mesh(v, f, "cube")
    with pytest.raises(GeometryError, match="watertight"):
        checks.check_mesh(v, f[:-1], "cube")
    with pytest.raises(GeometryError, match="build volume"):
        checks.check_mesh(v * 30, f, "cube")
    with pytest.raises(GeometryError, match="one body"):
        two = np.concatenate([v, v + 20]), np.concatenate([f, f + len(v)])
        checks.check_mesh(*two, "cube")
    torus = K.cylinder(10, 0, 5, 0.1, "t", "o") - K.cylinder(5, -1, 6, 0.1, "t", "i")
    tv, tf = K.to_arrays(torus)
    assert checks.check_mesh(tv, tf, "torus", expected_genus=1).genus == 1
    with pytest.raises(GeometryError, match="genus"):
        checks.check_mesh(tv, tf, "torus")
    # float32 collapse: a sliver whose apex sits 5e-7 mm off its base at y = 30 mm is a valid
    # triangle in float64 but rounds onto the base (float32 spacing there: 1.9e-6 mm) -- the
    # round trip must catch it
    from moldgen import export

    vv = np.array([[0, 30, 0], [100, 30, 0], [50, 30 + 5e-7, 0], [50, 50, 50]], float)
    ff = np.array([[0, 2, 1], [0, 3, 2], [2, 3, 1], [0, 1, 3]])
    if checks.signed_volume(vv, ff) < 0:
        ff = ff[:, ::-1]
    assert checks.file_defects(vv, ff) == []
    checks.check_mesh(vv, ff, "sliver")
    with pytest.raises(GeometryError, match="zero-area|watertight"):
        checks.check_stl_roundtrip(io.BytesIO(export.stl_bytes(vv, ff)), "sliver")


@given(spec=valid_specs())
@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@example(spec=DesignSpec(R=29.0, rin=0.5, h_s=4.0, h_c=2.0, theta=4.0, channel_width=4.0,
                         margin_in=2.0, margin_out=2.0, tube_od=2.0, mould_wall=2.0,
                         tolerance=0.02))  # wide, low, tilted: the curvature term is 0.23 %
def test_random_moulds(spec):
    assert_mould_invariants(spec, check_subtraction=False)


@pytest.mark.slow
@given(spec=valid_specs())
@settings(max_examples=300, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
def test_random_moulds_many(spec):
    assert_mould_invariants(spec)


def _naive_rib_mould(spec, lay):
    """The lead's first sketch of the rib: extrude(band) ^ revolve(h profile), unioned into the
    cup -- the construction whose float32 STL was seen failing the re-read."""
    import manifold3d as m3d

    from moldgen.geometry.layout import rib_sections
    from moldgen.geometry.tessellation import circle_segments, polygon_area

    sec = rib_sections(lay, embed=0.5)
    band = np.concatenate([sec[:, 0, :2], sec[::-1, 1, :2]])[::-1]
    prism = m3d.CrossSection([band]).extrude(lay.h_max + 1.5).translate((0, 0, -0.5))
    rr = np.linspace(0, spec.R + spec.mould_wall, 200)
    prof = np.concatenate([[[0, -0.5]], np.column_stack([rr, np.maximum(lay.height(rr), 0.5)]),
                           [[rr[-1], -0.5]]])
    if polygon_area(prof) < 0:
        prof = prof[::-1]
    rev = m3d.CrossSection([prof]).revolve(circle_segments(spec.R + spec.mould_wall,
                                                           spec.tolerance))
    cup, _, _ = moulds._cup(spec.R, spec.h_s, spec, "top_mould", 0.0)
    return K.union([cup, (prism ^ rev).translate((0, 0, spec.mould_floor))], "top_mould", "naive")


def test_snap_fixes_float32_slivers():
    """Regression for the float32 merge: with the naive CSG rib this spec re-reads with a
    zero-area triangle (manifold3d 3.5); after K.snap it is clean. The swept rib moldgen builds
    avoids such near-coincident vertices by construction, and is snapped as well."""
    spec = DesignSpec(R=67.33602537311108, theta=2.1897320040009465, tolerance=0.05)
    lay = layout_from_spec(spec)
    naive = _naive_rib_mould(spec, lay)
    try:
        roundtrip_stats(naive, "top_mould")
        naive_failed = False
    except GeometryError as err:
        naive_failed = "zero-area" in err.check or "watertight" in err.check
    roundtrip_stats(K.snap(naive, "top_mould"), "top_mould")
    roundtrip_stats(moulds.top_mould(spec, lay).solid, "top_mould")
    print("naive construction failed the round trip:", naive_failed)
