"""Designs the full stress run (tests/test_stress.py, -m slow) found failing, kept as fast tests:
each must now be rejected up front with a SpecError naming the parameter, or build cleanly."""

from __future__ import annotations

import math

import pytest

from moldgen.build import build_design
from moldgen.errors import SpecError
from moldgen.spec.designspec import DesignSpec


def test_tiny_cut_out_is_a_spec_error_not_a_kernel_failure(tmp_path):
    with pytest.raises(SpecError) as err:
        build_design(DesignSpec(R=42.7, rin=3e-12), tmp_path / "x", verify=False)
    assert err.value.param == "--rin"
    assert not (tmp_path / "x").exists()


def test_assistor_longer_than_the_bed_is_rejected_before_csg(tmp_path):
    spec = DesignSpec(R=40, rin=0.5, finger_length=150, h_s=40, h_c=20, h_f=60, margin_out=6.0)
    with pytest.raises(SpecError) as err:
        build_design(spec, tmp_path / "x", parts="assistor", verify=False)
    assert err.value.param == "--finger-length"


def test_mould_just_under_the_bed_accounts_for_tessellation(tmp_path):
    # nominal diameter 2 (R + wall) = 222.98 mm; the tessellated rim reaches past it
    R = 222.98 / 2 - 2.4
    with pytest.raises(SpecError) as err:
        build_design(DesignSpec(R=R, tolerance=0.2), tmp_path / "x",
                     parts="bottom", verify=False)
    assert err.value.param == "--R"


@pytest.mark.parametrize("field", ["n_assistors", "n_fins"])
@pytest.mark.parametrize("value", [math.nan, math.inf])
def test_non_finite_int_fields_are_spec_errors(field, value):
    with pytest.raises(SpecError) as err:
        DesignSpec(**{field: value})
    assert err.value.param in ("--assistors", "--fins")


def test_wide_port_channel_volume():
    """A port much wider than the channel (the stress run's oblique-port case, with a margin
    wide enough for the round port's riser): channel volume by CSG vs the analytic one."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from mould_helpers import measured_channel_volume, rel

    from moldgen.build import VOLUME_RTOL
    from moldgen.geometry.layout import layout_from_spec

    spec = DesignSpec(R=45.0, theta=-3.7062, h_s=22.9113, h_c=4.66765, channel_width=8.0,
                      channel_wall=4.0, margin_in=1.63585, margin_out=22.7682,
                      tube_od=19.1933, mould_wall=1.2, mould_floor=19.98, tolerance=0.05)
    lay = layout_from_spec(spec)
    assert rel(measured_channel_volume(spec, lay), lay.volume) < VOLUME_RTOL


def test_riser_top_not_a_hair_off_a_nearly_level_rib(tmp_path):
    """theta = 0.002 deg with the socket below the rib's end: the riser's top used to sit on the
    rib's maximum height there, a face 1e-7 mm off the rib's tilted top; the union left vertex
    pairs that round to one float32 point (2 zero-area triangles in the top mould's STL). The
    riser now stands RISER_ABOVE_RIB_MM clear of the rib (the stress run's spec, full build)."""
    from moldgen import constants as C
    from moldgen.geometry.layout import layout_from_spec
    from moldgen.geometry.port import PORT_SOCKET_WALL_MM, RISER_ABOVE_RIB_MM

    kw = {"R": 34.31026024927688, "rin": 0.02914580049042548, "theta": 0.002,
          "h_s": 12.182493960703473, "h_c": 10.072531368327368, "h_f": 83.4471617038552,
          "channel_width": 5.51213308221445, "channel_wall": 1.9,
          "margin_in": 7.630711831104411, "margin_out": 4.43783253677784,
          "tube_od": 4.123374015952921, "draft": 0.004743312720306903,
          "bond_margin": 0.004743312720306903, "mould_wall": 1.2000000000000002,
          "mould_floor": 1.2000000000000002, "clearance": 1.5723656685297591e-12,
          "finger_length": 99.31149004706378, "n_assistors": 0, "n_fins": 24,
          "tolerance": 0.1965751212005725, "nu": 0.13774601165101677, "strain": 0.01,
          "E_f": 45.75833751821198, "E_s": 5.274019556235389, "profile": "uniform",
          "model": "composite", "name": "stress"}
    spec = DesignSpec(**kw)
    p = layout_from_spec(spec).port
    socket_top = p.z + p.diameter / 2.0 + PORT_SOCKET_WALL_MM
    assert socket_top < spec.h_c  # the case: the rib's end sets the riser's height
    assert p.riser_height - spec.h_c > 0.5 * RISER_ABOVE_RIB_MM
    assert spec.h_s - p.riser_height >= C.MIN_SILICONE_ROOF_MM - 1e-12
    rep = build_design(spec, tmp_path / "x", force=True, parts="top", verify=False).to_dict()  # every part check
    assert rep["parts"]["top_mould"]["triangles"] > 0
