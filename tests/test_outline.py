"""The sheet's cutting outline (moldgen.fabrication.outline): 1:1 in SVG and DXF, read back by an XML parser
and by a DXF reader (ezdxf), radii within 0.01 mm of the size the nest locates, the check bar
50 mm long; an annulus has its cut-out; no sheet, no files."""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET

import pytest

from moldgen.build import build_design
from moldgen.spec.designspec import DesignSpec, load_template

SVG = "{http://www.w3.org/2000/svg}"


def expected_radii(spec) -> list[float]:
    """Independent of moldgen.geometry: the nest wall at the fill level (R + 0.3 mm at the seat,
    drafted, one 0.3 mm film lower) less the 0.5 mm sheet clearance; the core likewise."""
    td = math.tan(math.radians(spec.draft))
    out = [spec.R + 0.3 - 0.3 * td - 0.5]
    if spec.R_in > 0:
        out.append(spec.R_in - 0.3 + 0.3 * td + 0.5)
    return out


@pytest.fixture(scope="module", params=["gripper", "swimmer"])
def built(request):
    spec = load_template(request.param)
    return spec, build_design(spec, parts="bottom", formats="stl", verify=False)


def _files(res):
    names = res.part("bottom").info["sheet_outline"]
    return res.files[names["svg"]], res.files[names["dxf"]]


def test_svg_is_one_to_one(built):
    spec, res = built
    svg, _ = _files(res)
    root = ET.fromstring(svg)
    w, h = root.get("width"), root.get("height")
    assert w.endswith("mm") and h.endswith("mm")
    vb = [float(v) for v in root.get("viewBox").split()]
    assert vb[2] == pytest.approx(float(w[:-2]), abs=1e-3)  # 1 user unit = 1 mm
    assert vb[3] == pytest.approx(float(h[:-2]), abs=1e-3)
    radii = sorted((float(c.get("r")) for c in root.iter(SVG + "circle")), reverse=True)
    assert radii == pytest.approx(expected_radii(spec), abs=0.01)
    for c in root.iter(SVG + "circle"):
        assert float(c.get("cx")) == float(c.get("cy")) == 0.0
        # the whole cut line is on the page
        assert vb[0] <= -float(c.get("r")) and float(c.get("r")) <= vb[0] + vb[2]
    (bar,) = [ln for ln in root.iter(SVG + "line") if ln.get("class") == "scale-bar"]
    length = math.hypot(float(bar.get("x2")) - float(bar.get("x1")),
                        float(bar.get("y2")) - float(bar.get("y1")))
    assert length == pytest.approx(50.0, abs=1e-6)
    text = " ".join(t.text for t in root.iter(SVG + "text"))
    assert f"outer diameter {2 * expected_radii(spec)[0]:.2f} mm" in text and "50 mm" in text


def test_dxf_is_one_to_one(built):
    ezdxf = pytest.importorskip("ezdxf")
    spec, res = built
    _, dxf = _files(res)
    doc = ezdxf.read(io.StringIO(dxf.decode("ascii")))
    assert doc.units == 4  # $INSUNITS: millimetres
    msp = doc.modelspace()
    radii = sorted((e.dxf.radius for e in msp.query("CIRCLE")), reverse=True)
    assert radii == pytest.approx(expected_radii(spec), abs=0.01)
    for e in msp.query("CIRCLE"):
        assert tuple(e.dxf.center)[:2] == (0.0, 0.0) and e.dxf.layer == "CUT"
    lengths = [math.dist(e.dxf.start, e.dxf.end) for e in msp.query("LINE")]
    assert any(abs(L - 50.0) < 1e-6 for L in lengths)  # the check bar
    texts = " ".join(e.dxf.text for e in msp.query("TEXT"))
    assert "50 mm" in texts and f"{2 * expected_radii(spec)[0]:.2f} mm" in texts


def test_outline_is_in_the_manifest(built):
    _, res = built
    names = res.part("bottom").info["sheet_outline"]
    rep = res.to_dict()
    for name in names.values():
        assert name in rep["files"] and rep["files"][name] == res.manifest[name]
    assert rep["parts"]["bottom_mould"]["sheet_outline"] == names


def test_no_sheet_no_outline():
    res = build_design(DesignSpec(strain_limiter="none"), parts="bottom", formats="stl", verify=False)
    assert not [k for k in res.files if "sheet_outline" in k]
    assert "sheet_outline" not in res.part("bottom").info
    assert "sheet" not in res.part("bottom").cavity
