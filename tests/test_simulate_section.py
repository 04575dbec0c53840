"""Geometry invariants of the simulated section (moldgen.simulate.section)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.geometry.layout import layout_from_spec
from moldgen.geometry.volumes import bottom_pour_mm
from moldgen.simulate.section import mesh_section, section_from_spec
from moldgen.spec.designspec import DesignSpec

SPECS = [DesignSpec(R=38.0, theta=-1.5), DesignSpec(R=38.0, theta=1.5, rin=0.5),
         DesignSpec(R=28.0, h_f=3.0, theta=3.0), DesignSpec(R=20.0, channel_width=4.0)]


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_rings_follow_the_layout(spec):
    lay = layout_from_spec(spec, check_inlet_clearance=False)
    sec = section_from_spec(spec)
    r = np.array(sec.ring_r)
    assert r[0] == pytest.approx(lay.r_start) and r[-1] == pytest.approx(lay.r_end)
    assert len(r) == math.floor(lay.turns) + 1
    assert np.all(np.diff(r) >= lay.pitch - 1e-9)            # walls >= channel_wall
    assert r[0] - sec.width / 2 - spec.R_in == pytest.approx(spec.margin_in)
    assert spec.R - (r[-1] + sec.width / 2) == pytest.approx(spec.margin_out)
    # heights are the layout's; floor = the layer as the bottom mould pours it (to its fill
    # level, geometry.nest) + the bond film = h_f, as built
    lo, hi = sec.channel_z(r)
    assert np.allclose(hi - lo, lay.height(r))
    assert np.allclose(lo, bottom_pour_mm(spec) + C.BOND_FILM_MM)
    assert np.allclose(lo, spec.h_f)
    # ring volume vs the spiral's: the ring count differs from the turns by < 1
    ratio = sec.ring_volume_ml() / sec.layout_volume_ml
    assert abs(ratio - len(r) / lay.turns) < 0.05


@pytest.mark.parametrize("face", ["bonded", "top"])
@pytest.mark.parametrize("spec", SPECS[:2], ids=["disk", "annulus"])
def test_mesh_volume_is_the_solid_volume(spec, face):
    sec = section_from_spec(spec, channel_face=face)
    msh = mesh_section(sec, 1.0)
    p, t = msh.p, msh.t
    a = p[:, t[1]] - p[:, t[0]]
    b = p[:, t[2]] - p[:, t[0]]
    area = 0.5 * (a[0] * b[1] - a[1] * b[0])
    assert np.all(area > 0)                                   # counter-clockwise, none flat
    rc = p[0, t].mean(axis=0)
    vol = float(np.sum(2 * math.pi * rc * area))             # exact for linear r on triangles
    solid = math.pi * (spec.R ** 2 - spec.R_in ** 2) * sec.H - sec.ring_volume_ml() * 1000
    assert vol == pytest.approx(solid, rel=1e-9)
    if face == "top":
        lo, hi = sec.channel_z(np.array(sec.ring_r))
        assert np.allclose(sec.H - hi, spec.h_f)   # the mirror roof: as thick as the floor


def test_top_roof_out_of_range_is_a_spec_error():
    with pytest.raises(SpecError, match="--top-roof"):
        section_from_spec(DesignSpec(), channel_face="top", top_roof=5.0)
