"""Moulds, assistor and fins: watertight after the STL round trip, one body, genus, volumes.

Invariants, not golden numbers: the cast volume of each mould (measured by CSG, and again from
the mould's own outline) must equal the analytic one (moldgen.geometry.volumes), and the
channel volume measured by CSG must equal the analytic w integral h ds (+ riser and port), all
within VOLUME_RTOL (0.2 %).
"""

import dataclasses
import io
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings

from moldgen.files import checks
from moldgen import constants as C
from moldgen.errors import GeometryError
from moldgen.geometry import assistor, fins, moulds, nest, volumes
from moldgen.geometry import kernel as K
from moldgen.geometry.assistor import ASSISTOR_WIDTH_MM
from moldgen.geometry.assistor_profile import ASSISTOR_GRIP_MM, ASSISTOR_SQUEEZE_MM
from moldgen.geometry.fins import FIN_THICKNESS_MM
from moldgen.geometry.layout import layout_from_spec
from moldgen.spec.designspec import DesignSpec
from mould_helpers import (TEMPLATES, VOLUME_RTOL, cast_by_subtraction, measured_channel_volume,
                           rel, roundtrip_stats, template_spec, valid_specs)


def assert_mould_invariants(spec, check_subtraction=True):
    lay = layout_from_spec(spec)
    top = moulds.top_mould(spec, lay)
    bot = nest.bottom_mould(spec, lay)
    for m, part, genus in ((top, "top_mould", 1), (bot, "bottom_mould", 0)):
        st = roundtrip_stats(m.solid, part, genus)
        assert st.bodies == 1 and st.genus == genus and st.volume_mm3 > 0
        assert rel(m.cast_mm3, m.analytic_cast_mm3) < VOLUME_RTOL, (part, m.cast_mm3,
                                                                    m.analytic_cast_mm3)
    assert top.analytic_cast_mm3 == pytest.approx(volumes.top_cast(spec, lay))
    assert bot.analytic_cast_mm3 == pytest.approx(volumes.bottom_cast(spec))
    # channel volume by CSG vs analytic (exact band integral, and the simple w * integral h ds)
    ch = measured_channel_volume(spec, lay)
    assert rel(ch, lay.volume) < VOLUME_RTOL
    # the simple formula leaves out the curvature term, bounded by |tan theta| w^3 kappa_max L/12
    _, _, _, k0 = lay.spiral_frame(0.0)
    bound = abs(lay.tan_theta) * lay.width ** 3 * float(k0) * lay.spiral_length / 12
    simple = lay.spiral_volume_simple + lay.inlet_volume
    if spec.draft == 0.0:   # the simple formula has no draft term (the exact integral has:
        # R = 15, theta = 0, draft 3 deg: CSG 1082.015 mm^3, exact 1082.021, simple 1084.413)
        assert rel(ch, simple) < VOLUME_RTOL + bound / simple
    if check_subtraction:  # an independent cavity measurement: fill minus mould
        tc, bc = top.cavity, bot.cavity
        sub = cast_by_subtraction(spec, top.solid, tc["floor_z_mm"], tc["fill_z_mm"],
                                  [top.inserts[0].placed()])
        assert rel(sub, top.analytic_cast_mm3) < VOLUME_RTOL
        sub_b = cast_by_subtraction(spec, bot.solid, bc["floor_z_mm"], bc["fill_z_mm"])
        assert rel(sub_b, bot.analytic_cast_mm3) < VOLUME_RTOL
    return lay, top, bot


@pytest.mark.parametrize("name", TEMPLATES)
def test_template_moulds(name):
    spec = template_spec(name)
    lay, top, bot = assert_mould_invariants(spec)
    F = spec.mould_floor
    tc, bc = top.cavity, bot.cavity
    assert tc["floor_z_mm"] == F and tc["fill_z_mm"] == F + spec.h_s
    assert tc["brim_z_mm"] - tc["fill_z_mm"] >= 2.0 and bc["brim_z_mm"] - bc["fill_z_mm"] >= 2.0
    assert bc["fill_z_mm"] == pytest.approx(F + spec.h_f - C.BOND_FILM_MM)
    assert bc["nest_depth_mm"] >= 3.0 and 0.1 <= bc["nest_clearance_mm"] <= 0.5
    assert tc["core_radius_mm"] == pytest.approx(spec.R_in)
    ext = moulds.mould_extent(spec, lay)
    for m, key in ((top, "top_mould"), (bot, "bottom_mould")):
        box = m.solid.bounding_box()
        assert box[2] == pytest.approx(0.0)
        assert box[5] == pytest.approx(m.cavity["brim_z_mm"])
        span = (box[3] - box[0], box[4] - box[1], box[5] - box[2])
        assert all(a <= b + 1e-6 for a, b in zip(span, ext[key]))  # the preflight's bound
        assert all(a >= b - 2 * spec.tolerance for a, b in zip(span, ext[key]))


@pytest.mark.parametrize("kw", [
    dict(theta=-1.5, tolerance=0.01),
    dict(rin=0.5, theta=-1.5, draft=3.0, bond_margin=0.1, margin_out=4.0),
    dict(theta=1.5, draft=0.0),
    # small R at the default tolerance: area-equal circles keep the volume within 0.2 %
    dict(R=10.0, h_s=5.0, h_c=2.0, channel_width=1.5, channel_wall=2.0, margin_in=1.5,
         margin_out=3.0, tube_od=2.0, theta=3.0),
    dict(R=12.0, rin=0.2, h_s=5.0, h_c=2.0, channel_width=1.2, channel_wall=2.0, margin_in=1.5,
         margin_out=2.5, tube_od=1.5, theta=-5.0),
])
def test_mould_variants(kw):
    assert_mould_invariants(DesignSpec(**kw))


def test_rib_cross_section_and_port():
    """Slices of the top mould: the rib rises from the floor; above rib and riser only the wall
    (round the drafted cavity) is left; the pin's bore runs through the tab's end wall."""
    spec = DesignSpec(theta=0.0)
    lay = layout_from_spec(spec)
    solid = moulds.top_mould(spec, lay).solid
    F = spec.mould_floor
    p = lay.port
    td = p.tan_draft
    outer = moulds.outline(spec, p, moulds.top_wall(spec)).area()
    z = 0.5
    ring = outer - moulds.outline(spec, p, z * td).area()
    assert solid.slice(F + z).area() > ring + 0.9 * lay.width * lay.spiral_length
    z = p.riser_height + 0.5  # above every rib: only the wall ring remains
    ring = outer - moulds.outline(spec, p, z * td).area()
    assert solid.slice(F + z).area() == pytest.approx(ring, rel=2e-3)
    # the bore: on the port's axis half way through the end wall there is no mould, while
    # beside the bore there is
    zc = F + p.z
    q = p.point(p.s_mouth + moulds.top_wall(spec) / 2.0)
    hit = solid.slice(zc)

    def probe(pt):
        sq = K.cross_section([np.array([[pt[0] - .05, pt[1] - .05], [pt[0] + .05, pt[1] - .05],
                                        [pt[0] + .05, pt[1] + .05], [pt[0] - .05, pt[1] + .05]])])
        return (hit ^ sq).area()

    assert probe(q) == pytest.approx(0.0, abs=1e-12)
    assert probe(q + (p.diameter / 2 + 0.5) * np.asarray(p.n)) == pytest.approx(0.01, rel=1e-6)
    # the socket: on the axis just inside the riser's face there is no mould either
    assert probe(p.point(p.riser_len - 0.5)) == pytest.approx(0.0, abs=1e-12)


def test_no_overhangs():
    """Every mould face faces up or sideways, except at z = 0 (the bed) and inside the round
    pin bore and socket (horizontal holes under 7 mm bridge): the drafted walls, ribs, riser
    and cores all lean back as they rise, so the cured layers pull straight up."""
    for kw in (dict(theta=-1.5), dict(rin=0.5, draft=3.0, margin_out=4.0)):
        spec = DesignSpec(**kw)
        lay = layout_from_spec(spec)
        for solid in (moulds.top_mould(spec, lay, with_cast=False).solid,
                      nest.bottom_mould(spec, lay, with_cast=False).solid):
            v, f = K.to_arrays(solid)
            tri = v[f]
            nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
            down = nrm[:, 2] < -1e-6
            c = tri[down].mean(axis=1)
            # distance of each downward face's centroid from the port's axis
            a0 = np.array([*lay.port.axis0, spec.mould_floor + lay.port.z])
            t = np.array([*lay.port.t, 0.0])
            rel_ = c - a0
            radial = np.linalg.norm(rel_ - np.outer(rel_ @ t, t), axis=1)
            bore = (lay.port.diameter + C.PIN_SLIP_FIT_MM) / 2 + spec.tolerance
            assert np.all(np.isclose(c[:, 2], 0.0, atol=1e-9) | (radial <= bore))


def test_draft_on_cast_faces():
    """The top layer as cast: apart from its flat faces and the round port (the pin is pulled
    out sideways), every face is drafted by the draft angle. Allowed: 10 % less, which the
    tessellation costs where the leaning start face of the rib twists its first segment (seen:
    0.94 deg on one 8 mm^2 triangle at 1 deg); an undrafted face would be 0 deg."""
    spec = DesignSpec(theta=-1.5, rin=0.5)
    lay = layout_from_spec(spec)
    top = moulds.top_mould(spec, lay)
    F = spec.mould_floor
    fill = moulds.drafted_cavity(spec, lay.port, 0.0, F, F + spec.h_s, "test")
    cast = K.difference(fill, [top.solid, top.inserts[0].placed()], "test", "cast")
    v, f = K.to_arrays(cast)
    tri = v[f]
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    area = np.linalg.norm(nrm, axis=1)
    keep = area > 1e-9
    nrm = nrm[keep] / area[keep, None]
    c = tri[keep].mean(axis=1)
    a0 = np.array([*lay.port.axis0, F + lay.port.z])
    t = np.array([*lay.port.t, 0.0])
    rel_ = c - a0
    radial = np.linalg.norm(rel_ - np.outer(rel_ @ t, t), axis=1)
    on_port = radial <= lay.port.diameter / 2 + spec.tolerance  # polygon vertices sit outside
    steep = np.abs(nrm[:, 2]) < math.sin(math.radians(spec.draft)) * 0.9
    assert not np.any(steep & ~on_port), c[steep & ~on_port][:5]


def test_explicit_segments_ignore_global_defaults():
    """Changing manifold3d's process-global circle resolution changes nothing we build
    (manifold3d < 4; 4.0 has no global resolution: a circle's quality is a per-call argument)."""
    import manifold3d as m3d

    if not hasattr(m3d, "set_circular_segments"):
        pytest.skip("manifold3d >= 4: no process-global circle resolution to change")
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
    assert ext[2] == pytest.approx(ASSISTOR_WIDTH_MM)  # printed flat: extrusion = height
    assert ext[1] > spec.finger_length  # finger along y
    # the slot squeezes the rim (h_s + h_f less ASSISTOR_SQUEEZE_MM) and the jaws reach
    # ASSISTOR_GRIP_MM over it
    sec = K.cross_section(assistor.profile(spec))
    g = assistor.slot(spec)
    assert g == pytest.approx(spec.h_s + spec.h_f - ASSISTOR_SQUEEZE_MM)
    y0 = (spec.h_s + spec.h_f - g) / 2
    probe = K.cross_section([np.array([[-ASSISTOR_GRIP_MM + 0.01, y0 + 0.01], [-0.01, y0 + 0.01],
                                       [-0.01, y0 + g - 0.01],
                                       [-ASSISTOR_GRIP_MM + 0.01, y0 + g - 0.01]])])
    assert (sec ^ probe).area() == pytest.approx(0.0, abs=1e-9)  # the slot is empty
    # the whole side profile is one polygon without holes: prints flat without supports
    assert len(sec.to_polygons()) == 1
    angles = assistor.angles_deg(spec, 10.0)
    assert len(angles) == spec.assistor_count == 3
    assert all(abs(((a - 10.0 + 180) % 360) - 180) >= 59.9 for a in angles)  # clear of the port


def test_fins_svg_and_part():
    from lxml import etree

    spec = template_spec("swimmer")
    holes = len(fins.key_holes(spec))
    st = roundtrip_stats(fins.fin(spec), "fins", holes)
    assert st.bodies == 1 and st.genus == holes == 2  # the tab's keying holes
    assert st.extent_mm[2] == pytest.approx(FIN_THICKNESS_MM)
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
    from moldgen.files import export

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
@example(spec=DesignSpec(R=29.0, rin=0.5, h_s=5.0, h_c=2.0, theta=4.0, channel_width=4.0,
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

    from moldgen.geometry.sweep import rib_sections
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
    F, W = spec.mould_floor, spec.mould_wall
    cup = K.difference(K.cylinder(spec.R + W, 0.0, F + spec.h_s, spec.tolerance, "t", "outer"),
                       [K.cylinder(spec.R, F, F + spec.h_s + 0.5, spec.tolerance, "t", "cavity")],
                       "top_mould", "cup")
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
    roundtrip_stats(moulds.top_mould(spec, lay).solid, "top_mould", genus=1)
    print("naive construction failed the round trip:", naive_failed)


@pytest.mark.parametrize("kw", [dict(), dict(rin=0.5, theta=-1.5), dict(mould_wall=1.2)])
def test_fill_gauge_marks_both_pours(kw):
    """The bottom mould of a design with a sheet: the fill gauge's inner step has its floor at
    the strain-limiting layer's fill level, its outer step at the seat (the bond film's level);
    probes just above each floor are air, just below it mould; the wall behind the gauge keeps
    at least one nozzle line; no sheet, no gauge (the paper's mould unchanged)."""
    spec = DesignSpec(**kw)
    lay = layout_from_spec(spec)
    bot = nest.bottom_mould(spec, lay)
    g, cav = bot.cavity["fill_gauge"], bot.cavity
    a = math.radians(g["angle_deg"])
    u = np.array([math.cos(a), math.sin(a)])
    td = math.tan(math.radians(spec.draft))
    r_wall = spec.R + C.NEST_CLEARANCE_MM - C.BOND_FILM_MM * td  # the nest wall at the fill level
    s = g["step_mm"]
    assert s >= 0.5 * C.NOZZLE_MM

    def solid_at(r, z):
        x, y = r * u
        probe = K.m3d.Manifold.cube((0.05, 0.05, 0.05), True).translate((x, y, z))
        return (probe ^ bot.solid).volume() > 0.5 * 0.05 ** 3

    for level, r in ((cav["fill_z_mm"], r_wall + 0.5 * s), (cav["seat_z_mm"], r_wall + 1.5 * s)):
        assert not solid_at(r, level + 0.1) and solid_at(r, level - 0.1), (level, r)
    assert g["levels_z_mm"] == {"strain-limiting layer": cav["fill_z_mm"],
                                "bond film": cav["seat_z_mm"]}
    # behind the gauge: mould wall up to the brim
    r_back = spec.R + nest.bottom_wall(spec) - 0.5 * C.NOZZLE_MM
    assert solid_at(r_back - 0.1, cav["brim_z_mm"] - 0.2)
    plain = nest.bottom_mould(dataclasses.replace(spec, strain_limiter="none"), lay, False)
    assert "fill_gauge" not in plain.cavity and "sheet" not in plain.cavity
