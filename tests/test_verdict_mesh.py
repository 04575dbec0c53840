"""The verdict's mesh bound (moldgen.simulate.verdict.VERDICT_MAX_ELEMENTS): a section too large
for the FE's memory at 1.5 mm is meshed coarser, and the verdict says so; every template's
section is far inside the bound and keeps its 1.5 mm mesh."""

from __future__ import annotations

import pytest

from moldgen import constants as C
from moldgen.simulate import verdict as V
from moldgen.simulate.section import mesh_section, section_from_spec
from moldgen.spec.designspec import TEMPLATES, DesignSpec, load_template


@pytest.mark.parametrize("name", TEMPLATES)
def test_templates_keep_the_verdicts_mesh(name):
    spec = load_template(name)
    assert V.verdict_mesh(spec) == (V.VERDICT_MESH_MM, None)


@pytest.mark.parametrize("kw", [{"R": 1000.0, "h_s": 20.0}, {"R": 1000.0, "h_s": 100.0}])
def test_a_large_section_is_meshed_within_the_bound(kw):
    spec = DesignSpec(**kw)
    sec = section_from_spec(spec)
    fine = mesh_section(sec, V.VERDICT_MESH_MM).t.shape[1]
    h, n0 = V.verdict_mesh(spec)
    assert n0 == fine > V.VERDICT_MAX_ELEMENTS        # measured 28 448 and 113 768
    assert h > V.VERDICT_MESH_MM
    n = mesh_section(sec, h).t.shape[1]
    # within the bound, or the coarsest mesh allowed (>= 2 elements across every channel keep
    # a floor: h_s = 100 mm still has 30 392 at 5 mm)
    assert n <= V.VERDICT_MAX_ELEMENTS or h == C.SIM_MESH_SIZE_RANGE_MM[1]
    assert n < fine


def test_the_verdict_runs_on_the_coarser_mesh_and_says_so(monkeypatch):
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    spec = DesignSpec(R=20.0)
    sec = section_from_spec(spec)
    fine = mesh_section(sec, V.VERDICT_MESH_MM).t.shape[1]
    floor = mesh_section(sec, C.SIM_MESH_SIZE_RANGE_MM[1]).t.shape[1]
    cap = (fine + floor) // 2                      # measured 316 and 176: 246
    monkeypatch.setattr(V, "VERDICT_MAX_ELEMENTS", cap)
    h, n0 = V.verdict_mesh(spec)
    ab = V.as_built(spec, stability=False)
    assert ab.run.mesh["size_mm"] == h > V.VERDICT_MESH_MM
    assert ab.run.mesh["elements"] <= cap
    note = next(n for n in ab.notes if n.startswith("mesh coarsened"))
    assert f"{n0} elements" in note and f"bound of {cap}" in note
