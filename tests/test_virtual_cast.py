"""Virtual cast, from the written files alone (see tests/virtual_cast.py): both layers cast in
their printed moulds with the printed port pin seated, the top layer turned over into the
bottom mould's nest on the bond film. Invariants:

* one sealed channel whose only opening is the port: the space outside the assembled actuator
  is one connected region (the channel opens to it), and with the port's mouth plugged it
  falls apart into exactly two, the outside and the channel (whose volume is the report's);
* the port: a cylinder of the port's diameter and length, from its mouth along its direction,
  lies in the void, and the ring PORT_WALL_MIN_MM round it is silicone (off the bond seam);
* the nest seats the top layer without interference and holds it concentric within its
  clearance: moved by 0.1 mm less than the clearance it still fits, moved 0.15 mm more it
  runs into the nest's wall (every direction of eight);
* the silicone volumes equal the casting sheet's within 1 %;
* the sheet (default construction), cut from the written SVG: it lies inside the
  strain-limiting layer + bond film (z from the pour level to at most h_f - 0.1 mm, in the
  film's region, touching neither mould nor the seated top layer) with silicone over it, and
  the nest wall (and the core) hold it concentric within its stated clearance: moved by 0.1 mm
  less it still fits, moved 0.15 mm more it runs into the wall (every direction of eight).

For the three templates, ``moldgen build --theta -1.5 --rin 0.5`` and hypothesis-drawn specs
(a few by default, more under ``-m slow``).
"""

from __future__ import annotations

import math

import manifold3d as m3d
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from moldgen.build import build_design
from moldgen.errors import SpecError
from moldgen.geometry.port import PORT_RUN_MIN_MM, PORT_WALL_MIN_MM, TUBE_PORT_INTERFERENCE_MM
from moldgen.spec.designspec import DesignSpec
from mould_helpers import TEMPLATES
from virtual_cast import cast_design, cylinder_along


def air_regions(space: m3d.Manifold) -> list[float]:
    """Volumes of the separate regions of ``space`` (a box less the actuator), smallest first.

    ``decompose`` splits a solid into its boundary shells: each separate region of air has a
    shell of positive volume (the box's, and one per sealed void), while the actuator's own
    outer surface is a shell of negative volume inside the box's; zero-volume slivers where
    two cast faces touch are dropped.
    """
    return sorted(v for v in (b.volume() for b in space.decompose()) if v > 1e-3)


def check_cast(out_dir) -> dict:
    cast = cast_design(out_dir)
    rep = cast.report
    port = rep["port"]
    d, L = port["diameter_mm"], port["length_mm"]
    axis, origin = port["direction"], port["origin_mm"]
    assert L >= PORT_RUN_MIN_MM and port["tube_od_mm"] - d == pytest.approx(
        TUBE_PORT_INTERFERENCE_MM)
    # --- the port: void inside, a ring of silicone round it --------------------------------
    # (probes kept inside by the chord tolerance: the files' circles deviate by up to it)
    tol = rep["tolerance_mm"] + 0.01
    cyl = cylinder_along(0.0, d / 2 - tol, origin, axis, 0.0, L)
    assert (cyl ^ cast.top).volume() < 1e-3 * cyl.volume()
    lean = 0.1 + (d / 2 + PORT_WALL_MIN_MM) * math.tan(math.radians(rep["spec"]["draft"]))
    ring = cylinder_along(d / 2 + tol, d / 2 + PORT_WALL_MIN_MM - 0.01, origin, axis, lean,
                          L - lean)
    assert (ring - cast.top).volume() < 1e-3 * ring.volume()
    # --- the nest: fits, and locates within its clearance -----------------------------------
    bot = rep["parts"]["bottom_mould"]["cavity"]
    c = bot["nest_radius_mm"] - rep["spec"]["R"]
    assert 0.1 <= c <= 0.5 and bot["nest_depth_mm"] >= 3.0
    assert (cast.seated ^ cast.bottom_mould).volume() < 1e-3
    for k in range(8):
        a = 2 * math.pi * k / 8
        u = np.array([math.cos(a), math.sin(a), 0.0])
        assert (cast.seated.translate(tuple((c - 0.1) * u)) ^ cast.bottom_mould).volume() < 1e-3
        assert (cast.seated.translate(tuple((c + 0.15) * u)) ^ cast.bottom_mould).volume() > 1e-3
    # --- one sealed channel whose only opening is the port ----------------------------------
    body = cast.assembly()
    assert len([b for b in body.decompose() if b.volume() > 1e-3]) == 1  # bonded into one
    lo, hi = np.array(body.bounding_box()[:3]), np.array(body.bounding_box()[3:])
    box = m3d.Manifold.cube(tuple(hi - lo + 20.0)).translate(tuple(lo - 10.0))
    assert len(air_regions(box - body)) == 1  # the channel is open to the outside
    o = cast.to_seat(origin)
    ax = cast.seat_matrix[:, :3] @ np.asarray(axis)
    inside = 0.2  # the plug reaches this far into the port (its end is flat, the mouth drafted)
    plug = cylinder_along(0.0, d / 2 + 0.4, o, ax, -5.0, inside)
    spaces = air_regions(box - (body + plug))
    assert len(spaces) == 2, spaces  # plugged at its mouth: the outside, and a sealed channel
    channel_ml = spaces[0] / 1000.0
    expected = rep["channel"]["volume_ml"] - math.pi * d * d / 4 * inside / 1000.0
    assert channel_ml == pytest.approx(expected, rel=0.01)
    # --- silicone volumes = the casting sheet's ---------------------------------------------
    sheet = {L_["layer"]: L_["volume_mm3"] for L_ in rep["casting"]["layers"]}
    assert cast.top.volume() == pytest.approx(sheet["top"], rel=0.01)
    assert cast.bottom.volume() == pytest.approx(sheet["bottom"], rel=0.01)
    # the layers' as-built thickness is h_f: bottom layer + film
    assert bot["seat_z_mm"] - bot["floor_z_mm"] == pytest.approx(rep["spec"]["h_f"])
    if rep["spec"].get("strain_limiter", "none") != "none":
        check_sheet(cast)
    else:
        assert cast.sheet is None
    return {"channel_ml": channel_ml, "top_mm3": cast.top.volume()}


def check_sheet(cast) -> None:
    rep = cast.report
    bot = rep["parts"]["bottom_mould"]["cavity"]
    sheet = cast.sheet
    assert sheet is not None, "a design with a sheet writes its outline"
    z0, z1 = sheet.bounding_box()[2], sheet.bounding_box()[5]
    F, h_f = bot["floor_z_mm"], rep["spec"]["h_f"]
    pour = bot["fill_z_mm"] - F
    assert pour - 1e-6 <= z0 - F and z1 - F <= h_f - 0.1 + 1e-6, (z0 - F, z1 - F, pour, h_f)
    vol = sheet.volume()
    assert vol > 0
    # inside the strain-limiting layer + film: in the film's region, clear of mould and top layer
    assert (sheet - cast.film).volume() < 1e-3 * vol
    assert (sheet ^ cast.bottom_mould).volume() < 1e-3
    assert (sheet ^ cast.seated).volume() < 1e-3
    assert (sheet ^ cast.bottom).volume() < 1e-3 * vol  # laid on the cured layer, not in it
    # silicone over it: the film between the sheet and the seat covers its whole plan
    above = cast.sheet_plan.extrude(bot["seat_z_mm"] - z1).translate((0.0, 0.0, z1))
    assert bot["seat_z_mm"] - z1 >= 0.1 - 1e-6
    assert (above - cast.film).volume() < 1e-3 * above.volume()
    # its plan covers the channel's footprint: the sheet reaches beyond the spiral's outer turn
    sh = bot["sheet"]
    assert sh["radius_mm"] >= rep["spec"]["R"] - rep["spec"]["margin_out"]
    # concentric within the stated clearance: the nest wall (and the core) locate it
    c = sh["clearance_mm"]
    assert 0.1 < c <= 1.0
    for k in range(8):
        a = 2 * math.pi * k / 8
        u = np.array([math.cos(a), math.sin(a), 0.0])
        assert (sheet.translate(tuple((c - 0.1) * u)) ^ cast.bottom_mould).volume() < 1e-3
        assert (sheet.translate(tuple((c + 0.15) * u)) ^ cast.bottom_mould).volume() > 1e-4


@pytest.fixture(scope="module")
def template_dirs(tmp_path_factory):
    from template_builds import build_templates

    return build_templates(str(tmp_path_factory.getbasetemp() / "templates"))


@pytest.mark.parametrize("name", TEMPLATES)
def test_virtual_cast_templates(name, template_dirs):
    out_dir, _ = template_dirs[name]
    check_cast(out_dir)


def test_virtual_cast_gripper_theta(tmp_path):
    """``moldgen build --theta -1.5 --rin 0.5``: the barely-printable gradient's design."""
    spec = DesignSpec(theta=-1.5, rin=0.5)
    build_design(spec, out=tmp_path, verify=False)
    check_cast(tmp_path)


@st.composite
def castable_specs(draw):
    """Specs over a box the port, nest and fill levels accept (the rest are SpecErrors)."""
    from moldgen.geometry.layout import layout_from_spec

    R = draw(st.floats(15.0, 60.0))
    h_s = draw(st.floats(6.0, 12.0))
    kw = dict(R=R, rin=draw(st.one_of(st.just(0.0), st.floats(0.1, 0.5))), h_s=h_s,
              h_c=draw(st.floats(2.0, h_s - 3.5)), h_f=draw(st.floats(0.8, 3.0)),
              theta=draw(st.floats(-3.0, 3.0)), channel_width=draw(st.floats(2.0, 4.0)),
              channel_wall=draw(st.floats(1.5, 3.0)), margin_out=draw(st.floats(3.0, 5.0)),
              tube_od=draw(st.floats(2.0, 4.5)), draft=draw(st.floats(0.5, 3.0)),
              mould_wall=draw(st.floats(1.6, 3.0)), tolerance=0.1)
    try:
        spec = DesignSpec(**kw)
        layout_from_spec(spec)
    except SpecError:
        from hypothesis import assume

        assume(False)
    return spec


def _cast_random(spec, tmp_path_factory):
    out = tmp_path_factory.mktemp("vc")
    build_design(spec, out=out, parts="top,bottom", formats="stl", verify=False)
    check_cast(out)


@given(spec=castable_specs())
@settings(max_examples=3, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow,
                                 HealthCheck.function_scoped_fixture])
def test_virtual_cast_random(spec, tmp_path_factory):
    _cast_random(spec, tmp_path_factory)


@pytest.mark.slow
@given(spec=castable_specs())
@settings(max_examples=40, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow,
                                 HealthCheck.function_scoped_fixture])
def test_virtual_cast_random_many(spec, tmp_path_factory):
    _cast_random(spec, tmp_path_factory)


def test_port_that_cannot_be_enclosed_names_tube_od():
    with pytest.raises(SpecError) as err:
        from moldgen.geometry.layout import layout_from_spec

        layout_from_spec(DesignSpec(tube_od=8.0))
    assert err.value.param == "--tube-od" and "\n" not in str(err.value)
