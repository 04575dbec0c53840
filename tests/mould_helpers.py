"""Shared helpers of the mould-pipeline tests: specs, a hypothesis strategy, invariant checks."""

from __future__ import annotations

import io
import math

from hypothesis import assume
from hypothesis import strategies as st

from moldgen.build import VOLUME_RTOL
from moldgen.errors import SpecError
from moldgen.spec.designspec import DesignSpec, load_template

TEMPLATES = ("swimmer", "adhesion", "gripper")


def template_spec(name: str, **overrides) -> DesignSpec:
    return load_template(name, **overrides)


@st.composite
def valid_specs(draw) -> DesignSpec:
    """Specs the layout accepts: wide ranges of size, annulus, tilt, channel and port."""
    from moldgen.fabrication.printprep import preflight
    from moldgen.geometry.layout import layout_from_spec

    R = draw(st.floats(10.0, 100.0))
    rin = draw(st.one_of(st.just(0.0), st.floats(0.05, 0.8)))
    h_s = draw(st.floats(4.0, 15.0))
    h_c = draw(st.floats(1.5, h_s - 1.6))
    kw = dict(
        R=R, rin=rin, h_s=h_s, h_c=h_c, h_f=draw(st.floats(0.8, 4.0)),
        theta=draw(st.floats(-6.0, 6.0)),
        channel_width=draw(st.floats(1.0, 5.0)), channel_wall=draw(st.floats(1.5, 4.0)),
        margin_in=draw(st.floats(1.5, 5.0)), margin_out=draw(st.floats(1.5, 6.0)),
        tube_od=draw(st.floats(1.5, 6.0)),
        draft=draw(st.one_of(st.just(0.0), st.floats(0.0, 5.0))),
        bond_margin=draw(st.one_of(st.just(0.0), st.floats(0.0, 0.1))),
        mould_wall=draw(st.floats(1.2, 4.0)), mould_floor=draw(st.floats(1.2, 3.0)),
        tolerance=draw(st.sampled_from([0.02, 0.05, 0.1])),
    )
    try:
        spec = DesignSpec(**kw)
        preflight(spec, ["top", "bottom"], layout_from_spec(spec))  # the build's own bed check
    except SpecError:
        assume(False)
    return spec


def measured_channel_volume(spec, lay) -> float:
    """Channel volume by CSG: rib, riser and seated port pin, clipped to the cast (the drafted
    cavity from the floor to the fill level)."""
    from moldgen.geometry import kernel as K
    from moldgen.geometry import inserts, moulds

    F = spec.mould_floor
    cav = moulds.drafted_cavity(spec, lay.port, 0.0, F, F + spec.h_s, "test")
    pin = inserts.port_pin(spec, lay.port, lay.port.s_mouth + moulds.top_wall(spec), F)
    void = K.union([moulds.channel_void(spec, lay, "test"), pin.placed()], "test", "void")
    return K.intersection(void, cav, "test", "void ^ cavity").volume()


def cast_by_subtraction(spec, solid, z0: float, z1: float, inserts=()) -> float:
    """Silicone the cavity holds between z0 and z1, measured without the builder's cavity: the
    region inside the mould's own outer outline (its section just above the floor, shrunk by
    half a wall) less the mould and the seated inserts, its largest connected body."""
    import numpy as np

    from moldgen.geometry import kernel as K

    polys = solid.slice(z0 + 0.05).to_polygons()
    outer = max(polys, key=lambda p: abs(_area(p)))
    if _area(outer) < 0:
        outer = outer[::-1]
    fp = K.cross_section([np.asarray(outer)]).offset(-spec.mould_wall / 2, K.m3d.JoinType.Miter)
    fill = fp.extrude(z1 - z0).translate((0.0, 0.0, z0))
    cast = K.difference(fill, [solid, *inserts], "test", "fill - mould")
    return max(b.volume() for b in cast.decompose())


def _area(p) -> float:
    import numpy as np

    p = np.asarray(p)
    return 0.5 * float(np.dot(p[:, 0], np.roll(p[:, 1], -1)) - np.dot(np.roll(p[:, 0], -1), p[:, 1]))


def roundtrip_stats(solid, part: str, genus: int = 0):
    """Export the part as the build does and check it after re-reading the binary STL."""
    from moldgen.files import checks
    from moldgen.files import export
    from moldgen.geometry import kernel as K

    v, f = K.float32_arrays(solid)
    checks.check_mesh(v, f, part, expected_genus=genus)
    return checks.check_stl_roundtrip(io.BytesIO(export.stl_bytes(v, f)), part,
                                      expected_genus=genus)


def rel(a: float, b: float) -> float:
    return abs(a / b - 1.0)


__all__ = ["TEMPLATES", "template_spec", "valid_specs", "measured_channel_volume",
           "cast_by_subtraction", "roundtrip_stats", "rel", "VOLUME_RTOL", "math"]
