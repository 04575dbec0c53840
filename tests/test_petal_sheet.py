"""The petal sheet (issue 24): its spec options, its cutting outline's gores, the casting
steps, and the spec validation."""

from __future__ import annotations

import math
import re

import pytest

from moldgen.fabrication import outline
from moldgen.geometry.volumes import PETAL_GORE_PHI_DEG, sheet_plan
from moldgen.spec.designspec import load_template


def test_gore_width_is_the_hoop_length_a_bent_petal_gives_up():
    """At the rim, N gores together give up 2 pi (L - sin(phi) L / phi): a petal of length L
    from the flat core, bent to a uniform curvature phi / L, spans sin(phi) L / phi radially."""
    spec = load_template("swimmer", sheet_petals=8, petal_root=0.3)
    p = sheet_plan(spec)
    L = p.radius_mm - p.petal_root_mm
    phi = math.radians(PETAL_GORE_PHI_DEG)
    assert p.petals * p.gore_rim_mm == pytest.approx(2 * math.pi * (L - L * math.sin(phi) / phi),
                                                     rel=1e-12)
    assert p.petal_root_mm == pytest.approx(0.3 * 38.0)
    assert p.gore_width_mm(p.petal_root_mm) == 0.0


def test_outline_draws_the_gores():
    p = sheet_plan(load_template("gripper", sheet_petals=6))
    assert p.hole_radius_mm > 0 and p.petal_root_mm > p.hole_radius_mm
    files = outline.outline_files(p, "g")
    svg = files["g-sheet_outline.svg"].decode()
    assert svg.count('class="cut gore"') == 6
    # every gore vertex lies between the root and the rim, within half a gore of its boundary
    for poly in re.findall(r'points="([^"]+)"', svg):
        pts = [tuple(map(float, q.split(","))) for q in poly.split()]
        rs = [math.hypot(x, y) for x, y in pts]
        assert min(rs) == pytest.approx(p.petal_root_mm, abs=1e-3)   # 4 decimals
        assert max(rs) == pytest.approx(p.radius_mm, abs=1e-3)
    dxf = files["g-sheet_outline.dxf"].decode()
    n_cut_lines = dxf.count("LINE\n8\nCUT")
    assert n_cut_lines == 6 * (2 * outline.GORE_POINTS - 1)    # closed: one edge per vertex
    assert "6 petals" in svg
    whole = outline.outline_files(sheet_plan(load_template("gripper", sheet_petals=0)), "g")
    assert b"gore" not in whole["g-sheet_outline.svg"]


def test_petal_sheet_in_the_construction_and_report():
    from moldgen.spec.construction import construction

    c = construction(load_template("swimmer", sheet_petals=12, petal_root=0.5))
    assert c.sheet.petals == 12 and c.sheet.petal_root_mm == pytest.approx(19.0)
    assert c.to_dict()["sheet"]["petals"] == {"count": 12, "root_radius_mm": 19.0}
    from moldgen.spec.designspec import DEFAULT_SHEET_PETALS

    assert construction(load_template("swimmer")).sheet.petals == DEFAULT_SHEET_PETALS == 8
    assert construction(load_template("swimmer", sheet_petals=0)).sheet.petals == 0


@pytest.mark.parametrize("kw", [dict(sheet_petals=49), dict(sheet_petals=-1),
                                dict(petal_root=0.99), dict(petal_root=0.0)])
def test_petal_options_are_validated(kw):
    from moldgen.errors import SpecError

    with pytest.raises(SpecError):
        load_template("swimmer", **kw)


def test_casting_steps_say_how_to_cut_and_lay_the_petals():
    from moldgen.build import build_design
    from moldgen.spec.designspec import DesignSpec

    b = build_design(DesignSpec(theta=-1.5, sheet_petals=8, name="petals"), formats="stl",
                     verify=False)
    steps = "\n".join(b.casting["steps"])
    pt = b.casting["bench"]["sheet"]["petals"]
    assert pt["count"] == 8
    assert "cut out the 8 gores" in steps and f"{pt['gore_rim_mm']:.2f} mm wide" in steps
    assert "lay the petals flat with their gores open" in steps
    svg = next(v for k, v in b.files.items() if k.endswith("sheet_outline.svg")).decode()
    assert svg.count('class="cut gore"') == 8
