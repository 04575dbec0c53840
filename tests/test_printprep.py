"""``moldgen build --plate`` (one plate on the bed) and the casting sheet of every build."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh
from click.testing import CliRunner

from moldgen import constants as C
from moldgen.cli import main
from moldgen.fabrication.plate import PLATE_SPACING_MM


def build(*args):
    return CliRunner().invoke(main, ["build", "--no-verify", *args])


def test_gripper_plate_fits_the_bed_and_passes_check(tmp_path):
    out = tmp_path / "gripper"
    res = build("--template", "gripper", "--out", str(out), "--plate")
    assert res.exit_code == 0, res.output
    plate_3mf, plate_stl = out / "gripper-plate.3mf", out / "gripper-plate.stl"
    assert plate_3mf.is_file() and plate_stl.is_file()
    assert "plate: gripper-plate.3mf, gripper-plate.stl  (7 objects" in res.output
    report = json.loads((out / "report.json").read_text())
    assert report["plate"]["objects"] == ["top_mould", "bottom_mould", "assistor_1",
                                          "assistor_2", "assistor_3", "coupon_mould",
                                          "port_pin"]
    for name in ("gripper-plate.3mf", "gripper-plate.stl"):
        assert name in report["files"]
    bx, by, bz = C.ULTIMAKER2P_BUILD_MM
    # every placed object on the bed, with the spacing between footprints
    scene = trimesh.load_scene(str(plate_3mf))
    boxes = {}
    for node in scene.graph.nodes_geometry:
        tf, geom = scene.graph[node]
        m = scene.geometry[geom].copy().apply_transform(tf)
        lo, hi = m.bounds
        assert lo[0] >= 0 and lo[1] >= 0 and lo[2] == pytest.approx(0, abs=1e-5)
        assert hi[0] <= bx and hi[1] <= by and hi[2] <= bz
        boxes[node] = (lo, hi)
    assert len(boxes) == 7
    names = sorted(boxes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            (alo, ahi), (blo, bhi) = boxes[a], boxes[b]
            gap = max(blo[0] - ahi[0], alo[0] - bhi[0], blo[1] - ahi[1], alo[1] - bhi[1])
            assert gap >= PLATE_SPACING_MM - 1e-3, (a, b, gap)
    stl = trimesh.load_mesh(str(plate_stl))
    assert stl.bounds[0][:2].min() >= 0 and stl.bounds[1][0] <= bx and stl.bounds[1][1] <= by
    assert len(stl.split(only_watertight=False)) == 7
    chk = CliRunner().invoke(main, ["check", str(plate_3mf), str(plate_stl)])
    assert chk.exit_code == 0, chk.output


def test_plate_that_does_not_fit_errors_clearly(tmp_path):
    out = tmp_path / "big"
    res = build("--R", "85", "--out", str(out), "--plate")
    assert res.exit_code != 0
    assert "plate:" in res.output and "do not fit" in res.output and "mm more" in res.output
    assert "Traceback" not in res.output
    assert not (out / f"{out.name}-plate.stl").exists()


def test_every_build_writes_the_casting_sheet(tmp_path):
    out = tmp_path / "swimmer"
    res = build("--template", "swimmer", "--out", str(out))
    assert res.exit_code == 0, res.output
    md = (out / "swimmer-casting.md").read_text()
    report = json.loads((out / "report.json").read_text())
    cs = report["casting"]
    assert cs["file"] == "swimmer-casting.md" and "swimmer-casting.md" in report["files"]
    assert "casting       swimmer-casting.md" in res.output
    # the measured cast volumes of the built moulds are what the sheet mixes for
    top = next(L for L in cs["layers"] if L["layer"] == "top")
    assert top["volume_cm3"] == pytest.approx(report["parts"]["top_mould"]["cast_volume_ml"],
                                              abs=0.01)
    assert "70 C" in md and "PLA" in md and "1A:1B by weight" in md
    assert np.isclose(cs["total_part_a_g"], cs["total_part_b_g"])
