"""simulate.svg: the section's boundary polylines, the matplotlib picture (ticks, the reference
and deformed sections) and the plain fallback without matplotlib."""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from moldgen.simulate import output
from moldgen.simulate.run import simulate
from moldgen.simulate.state import boundary_loops
from moldgen.simulate.section import mesh_section
from moldgen.spec.designspec import DesignSpec

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def sim():
    return simulate(DesignSpec(R=20.0), pressures=[0.0, 1.0, 2.0], h=1.5)


def _shoelace(r, z) -> float:
    r, z = np.asarray(r), np.asarray(z)
    return 0.5 * float(np.dot(r, np.roll(z, -1)) - np.dot(z, np.roll(r, -1)))


def test_outline_is_the_section_boundary(sim):
    """One outer contour and one loop per channel ring; the outer one spans [R_in, R] x
    [0, H]; the signed areas (outer counter-clockwise, channels clockwise) add up to the
    mesh's triangle area -- an independent sum over the triangles."""
    sec = sim.section
    loops = sim.outline
    assert len(loops) == 1 + len(sec.ring_r)
    r, z = loops[0]
    assert min(r) == pytest.approx(sec.R_in) and max(r) == pytest.approx(sec.R)
    assert min(z) == pytest.approx(0.0) and max(z) == pytest.approx(sec.H)
    msh = mesh_section(sec, sim.mesh["size_mm"])
    p, t = msh.p, msh.t
    tri = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                       - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
    areas = [_shoelace(*lp) for lp in loops]
    assert areas[0] > 0 and all(a < 0 for a in areas[1:])
    assert sum(areas) == pytest.approx(float(tri.sum()), rel=1e-12)


def test_boundary_loops_of_a_square_with_a_hole():
    """A 3x3 grid of unit squares without the middle one: an outer loop of 12 nodes and an
    inner one of 4."""
    idx = np.arange(16).reshape(4, 4)
    tris = []
    for i in range(3):
        for j in range(3):
            if (i, j) == (1, 1):
                continue
            a, b, c, d = idx[i, j], idx[i, j + 1], idx[i + 1, j + 1], idx[i + 1, j]
            tris += [(a, b, c), (a, c, d)]
    loops = boundary_loops(np.array(tris).T)
    assert [len(lp) for lp in loops] == [12, 4]
    assert set(loops[1]) == {5, 6, 9, 10}


def test_steps_carry_the_deformed_outline(sim):
    """At zero load the deformed outline is the reference; loaded, the nodes moved."""
    s0, s2 = sim.steps[0], sim.steps[-1]
    assert s0.pressure_kpa == 0.0
    for (r0, z0), (r, z) in zip(sim.outline, s0.outline):
        assert np.allclose(r, r0, atol=1e-9) and np.allclose(z, z0, atol=1e-9)
    moved = max(float(np.max(np.hypot(np.subtract(r, r0), np.subtract(z, z0))))
                for (r0, z0), (r, z) in zip(sim.outline, s2.outline))
    assert moved > 0.01
    assert "outline" not in s2.to_dict() and "outline" not in sim.to_dict()  # JSON unchanged


def test_matplotlib_picture_has_ticks_and_sections(sim):
    pytest.importorskip("matplotlib")
    blob = output.svg_bytes(sim)
    root = ET.fromstring(blob)
    groups = {g.get("id"): g for g in root.iter(SVG + "g") if g.get("id")}
    labels = [t.text for gid, g in groups.items() if gid.startswith(("xtick_", "ytick_"))
              for t in g.iter(SVG + "text") if t.text]
    numeric = [s for s in labels if s.replace("\u2212", "-").replace(".", "", 1)
               .lstrip("-").isdigit()]
    assert len(numeric) >= 20, labels  # three panels (and the twin axis) of numbered ticks
    for k in range(len(sim.outline)):
        paths = list(groups[f"section-reference-{k}"].iter(SVG + "path"))
        assert paths and len(paths[0].get("d").split()) > 8
    loaded = [st for st in sim.steps if st.pressure_kpa > 0]
    for j in range(len(loaded)):
        assert f"section-deformed-{j}-0" in groups
    assert output.svg_bytes(sim) == blob  # the same bytes for the same simulation


def test_without_matplotlib_the_plain_picture_says_so(sim, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    blob = output.svg_bytes(sim)
    ET.fromstring(blob)
    assert b"matplotlib is not installed" in blob and b"xtick" not in blob
