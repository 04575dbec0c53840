"""The catalogue over the real pipeline (moldgen.build.build_design): small grids by default,
the acceptance's 24-design kill -9 scenario as a slow test."""

from __future__ import annotations

import json
import math

import pytest

from moldgen import catalogue as cat
from moldgen.fabrication import preview as pv

from test_catalogue import _env, _kill9_scenario

FAST = {"tolerance": "0.5"}  # coarse tessellation: these tests are about orchestration


def test_real_build_rows_previews_and_skip(tmp_path, monkeypatch):
    root = tmp_path / "cat"
    grid = cat.parse_grid({"theta": "-1.5,3", "rin": "0.5", "R": "28,38", **FAST})
    r = cat.run_catalogue(cat.expand(grid), root, grid=grid, parts=["top"], formats=["stl"],
                          jobs=2)
    by_r = {row["spec"]["R"]: row for row in r.rows if row["spec"]["theta"] == -1.5}
    # R = 28 with rin = 0.5 leaves under one spiral turn: recorded, the others built
    assert r.failed == 2 and r.built == 2
    assert "turn" in by_r[28.0]["error"]
    row = by_r[38.0]
    spec = cat.expand(cat.parse_grid({"theta": "-1.5", "rin": "0.5", "R": "38", **FAST}))[0].spec
    report = json.loads((root / row["id"] / "report.json").read_text())
    # the first result columns are the moulds as built (the report's prediction); the plate
    # tiers are empty where invalid (the thin-film tier with the default sheet)
    assert list(cat.RESULT_COLUMNS[:2]) == ["as_built_phi_4ml_deg", "as_built_phi_working_deg"]
    assert row["as_built_phi_4ml_deg"] == pytest.approx(report["prediction"]["phi_deg"])
    assert row["cavity_volume_ml"] == pytest.approx(report["prediction"]["cavity_volume_ml"])
    plate = report["prediction"]["plate"]
    assert plate["tiers"]["thin"]["valid"] is False and row["phi_thin_deg"] is None
    assert row["phi_composite_deg"] == (pytest.approx(plate["phi_deg_composite"])
                                        if plate["tiers"]["composite"]["valid"] else None)
    # against the plate model computed on its own from the as-built run's 4 mL step
    from moldgen.prediction import plate_prediction
    from moldgen.simulate.verdict import as_built

    p = plate_prediction(spec, as_built=as_built(spec))
    assert plate["phi_deg_composite"] == pytest.approx(p.phi_deg_composite, rel=1e-9)
    assert row["channel_volume_ml"] == pytest.approx(report["channel"]["volume_ml"])
    assert row["silicone_mass_g"] == pytest.approx(report["silicone"]["total"]["mass_g"])
    assert row["triangles"] == sum(p["triangles"] for p in report["parts"].values()) > 0
    # the as-built verdict (section FE) of the build is in the row, as the report has it
    ab = report["as_built"]
    pts = {q["label"]: q for q in ab["points"]}
    assert row["as_built_convex_face"] == ab["convex_face"] == "top"
    assert row["as_built_phi_4ml_deg"] == pytest.approx(pts["4 mL"]["phi_deg"])
    assert row["as_built_phi_working_deg"] == pytest.approx(pts["working"]["phi_deg"])
    assert row["as_built_max_pressure_kpa"] == pytest.approx(ab["envelope"]["max_pressure_kpa"])
    assert sorted(row["parts"]) == ["port_pin", "top_mould"]  # the top mould comes with its insert
    for f in row["files"]:
        assert (root / row["id"] / f).is_file()
    assert {pv.LAYOUT_SVG, pv.PROFILE_SVG, "report.json"} <= set(row["files"])
    # one manifest: the build's (report.json) is the catalogue's up-to-date test
    assert "manifest" not in row and set(report["files"]) | {"report.json"} == set(row["files"])
    assert cat.check_design(root, row["id"], parts=["top"], formats=["stl"]) is not None
    stl = next(f for f in report["files"] if f.endswith(".stl"))
    (root / row["id"] / stl).write_bytes(b"changed")
    assert cat.check_design(root, row["id"], parts=["top"], formats=["stl"]) is None

    # re-run: checked and skipped; building anything now would fail the design
    def no_csg(*a, **k):
        raise AssertionError("rebuilt an up-to-date design")

    monkeypatch.setattr("moldgen.build.build_design", no_csg)
    r2 = cat.run_catalogue(cat.expand(grid), root, grid=grid, parts=["top_mould"],
                           formats=["stl"], jobs=1)
    assert r2.skipped == 1 and r2.built == 0  # the one whose STL was changed is tried again
    for x in r2.rows:  # failures are not cached: they were tried again, the rest was not
        assert (x["status"] == "failed") == ("rebuilt" in (x.get("error") or ""))


@pytest.mark.slow
def test_kill9_24_real_designs(tmp_path):
    """The acceptance: 24 designs, kill -9 part-way, re-run: 24 complete and checked."""
    grid = ["--theta", "-1.5:3:1.5", "--rin", "0,0.25,0.5", "--R", "30,38"]
    _kill9_scenario(tmp_path / "cat", grid, 24, [], _env(), min_done=4, timeout=600)
    doc = json.loads((tmp_path / "cat" / "index.json").read_text())
    assert all(math.isfinite(d["phi_composite_deg"]) for d in doc["designs"])
