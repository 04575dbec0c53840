"""The hand-made SVG pictures and the catalogue page's markup."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import pytest

from moldgen.fabrication import preview as pv
from moldgen.catalogue.index import index_html
from moldgen.spec.designspec import DesignSpec

NS = "{http://www.w3.org/2000/svg}"


def _svg(text: str) -> ET.Element:
    root = ET.fromstring(text)
    assert root.tag == f"{NS}svg"
    assert float(root.get("width")) > 0 and float(root.get("height")) > 0
    return root


@pytest.mark.parametrize("rin", [0.0, 0.5])
def test_layout_svg_top_view(rin):
    spec = DesignSpec(rin=rin, theta=-1.5)
    root = _svg(pv.layout_svg(spec))
    circles = root.findall(f"{NS}circle")
    assert len(circles) == (2 if rin else 1)           # the disk, and the cut-out
    assert float(circles[0].get("r")) == pytest.approx(spec.R)
    lines = root.findall(f"{NS}polyline")
    assert len(lines) == 2                             # spiral, then the straight port
    assert float(lines[0].get("stroke-width")) == pytest.approx(spec.channel_width)
    pts = [tuple(map(float, p.split(","))) for p in lines[0].get("points").split()]
    radii = [(x * x + y * y) ** 0.5 for x, y in pts]
    half = spec.channel_width / 2
    assert min(radii) == pytest.approx(spec.R_in + spec.margin_in + half, abs=0.02)
    assert max(radii) == pytest.approx(spec.R - spec.margin_out - half, abs=0.02)
    inlet = [tuple(map(float, p.split(","))) for p in lines[1].get("points").split()]
    # the port runs on from the spiral's end to its mouth on the tab, outside the rim
    from moldgen.geometry.layout import layout_from_spec

    port = layout_from_spec(spec).port
    assert inlet[0] == pytest.approx(tuple(port.point(0.0) * [1, -1]), abs=0.01)
    assert inlet[-1] == pytest.approx(tuple(port.point(port.s_mouth_axis) * [1, -1]), abs=0.01)
    assert (inlet[-1][0] ** 2 + inlet[-1][1] ** 2) ** 0.5 > spec.R


def test_profile_and_line_plots_are_valid_svg():
    r = [0, 10, 20, 30, 38]
    u = [0, 0.5, 2, 4.5, 7]
    root = _svg(pv.profile_svg(r, u, 38.0, 0.0, "φ = 12.0°"))
    assert len(root.findall(f"{NS}polyline")) == 2  # mirrored branches
    _svg(pv.profile_svg([], [], 38.0))                  # no data: still a picture
    plot = pv.line_plot_svg({"a (composite)": [(0, 1), (1, 2)], "a (thin)": [(0, 1.1), (1, 2.2)],
                             "b": [(0, 3), (1, None)]}, "θ", "φ", "t", dashed=["a (thin)"])
    root = _svg(plot)
    assert len(root.findall(f"{NS}polyline")) == 2      # b has one finite point: a marker only
    legend = [t.text for t in root.findall(f"{NS}text") if t.text in ("a", "b")]
    assert legend == ["a", "b"]                        # one entry per colour
    _svg(pv.line_plot_svg({}, "x", "y"))


def test_ticks_are_round():
    assert pv._ticks(0, 10, 5) == [0, 2, 4, 6, 8, 10]
    assert pv._ticks(-1.6, 3.1, 6) == [-1, 0, 1, 2, 3]
    assert pv._ticks(0.1, 0.35, 5) == [0.1, 0.15, 0.2, 0.25, 0.3, 0.35]


def test_write_previews(tmp_path):
    spec = DesignSpec(theta=1.5, rin=0.25)
    pred = {"phi_deg_composite": 10.0, "r_mm": [9.5, 20, 38], "u_z_mm": [0, 1, 3]}
    files = pv.write_previews(spec, tmp_path, prediction=pred)
    assert sorted(files) == ["layout", "profile"]
    for path in files.values():
        _svg(path.read_text())
    assert sorted(p.name for p in tmp_path.iterdir()) == [pv.LAYOUT_SVG, pv.PROFILE_SVG]


@pytest.mark.parametrize("kw", [{"theta": -1.5, "rin": 0.5},                 # a dome at 4 mL
                                {"rin": 0.5, "sheet_petals": 0}])             # folds before it
def test_the_pictures_from_the_4ml_leg_are_the_predictions(kw, monkeypatch):
    """preview_files without a prediction draws from the verdict's 4 mL leg and its scan
    (reference_picture): the same bytes as from the whole prediction (none where it folds)."""
    from moldgen.prediction import predict

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    spec = DesignSpec(**kw)
    assert pv.preview_files(spec) == pv.preview_files(spec,
                                                      prediction=predict(spec).picture_input())


def test_index_html_escapes_and_marks_failed_rows():
    rows = [
        {"id": "abc", "name": "n1", "status": "built", "spec": {"theta": 0.0, "rin": 0.0},
         "phi_thin_deg": 1.0, "phi_composite_deg": 0.9, "files": ["a.stl"],
         "preview": {"layout": pv.LAYOUT_SVG, "profile": pv.PROFILE_SVG}},
        {"id": "invalid-x", "status": "failed", "spec": {"theta": 1.0, "rin": 0.0},
         "error": "h_c <b>bad</b> & worse", "files": []},
    ]
    page = index_html(rows, {"theta": [0.0, 1.0], "rin": [0.0]},
                         {"total": 2, "built": 1, "failed": 1})
    assert "<b>bad</b>" not in page and "&lt;b&gt;bad&lt;/b&gt; &amp; worse" in page
    assert page.count("<img ") == 2 and "abc/preview_layout.svg" in page
    assert 'class="failed"' in page and "<script>" in page
    assert "http://" not in page.replace("http://www.w3.org/2000/svg", "")  # nothing external
