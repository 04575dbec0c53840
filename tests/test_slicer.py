"""Real-slicer tests: CuraEngine with Ultimaker's own Ultimaker 2+ definition.

CuraEngine exits 0 on open and oversized meshes, so every test here checks the G-code itself
(moldgen.files.slicer.scan_gcode). The tests that run the engine skip only when it or the definitions
are not installed (.ci/setup.d/cura.sh installs both), with the reason printed (``-ra``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import pytest

from moldgen import constants as C
from moldgen.files import slicer as S
from moldgen.errors import SlicerError
from moldgen.files.gcode import GCODE_VOLUME_EPS_MM

VOLUME = C.ULTIMAKER2P_BUILD_MM


@pytest.fixture(scope="session")
def cura() -> S.Slicer:
    ok, why = S.slicer_available()
    if not ok:
        pytest.skip(f"CuraEngine / Ultimaker 2+ definitions not installed: {why}")
    return S.find_slicer()


def _box(path: Path, extents, translate=(0.0, 0.0, 0.0)) -> Path:
    import trimesh

    m = trimesh.creation.box(extents)
    m.apply_translation(translate)
    m.export(path)
    return path


def _assert_inside(res: S.SliceResult):
    assert res.layers > 0 and res.extrusion_moves > 0
    for lo, hi, v in zip(res.bbox_min, res.bbox_max, VOLUME):
        assert -GCODE_VOLUME_EPS_MM <= lo <= hi <= v + GCODE_VOLUME_EPS_MM


# --- the G-code scanner alone (no engine) ---------------------------------------------------

def test_scan_gcode_tracks_modes_and_volume(tmp_path):
    g = tmp_path / "t.gcode"
    g.write_text("\n".join([
        ";FLAVOR:UltiGCode", "M82", "G28", "G1 F200 E3",  # prime at an unknown position
        "G92 E0", ";LAYER:0", "G0 X10 Y10 Z0.3", "G1 X20 Y10 E1.0", "G1 X20 Y20 E0.5",  # retract
        "G1 X30 Y20 E2.0 ; comment", ";LAYER:1", "G0 X10 Y10 Z0.4",  # travel only layer
        ";LAYER:2", "M83", "G1 X15 Y10 Z0.5 E0.2", "G91", "G1 X300 E0.1",  # relative: to X315
        "G90", "G1 X-0.0005 Y10 E0.1",  # within round-off of the edge
    ]) + "\n")
    st = S.scan_gcode(g)
    assert st.layer_markers == 3
    assert st.layers == 2  # layer 1 has no extrusion
    assert st.extrusion_moves == 5
    assert st.outside == 2  # the move to X315 and the one back from it
    assert st.first_outside[0].startswith("line 17: X315")
    assert st.bbox_max[0] == pytest.approx(315.0)
    assert st.bbox_min[0] == pytest.approx(-0.0005)


def test_parse_stderr_and_errors():
    log = ("[WARNING] x\nLayer count: 98\nPrint time (s): 1505\nPrint time (hr|min|s): 0h\n"
           "Filament (mm^3): 2565\n")
    assert S.parse_stderr(log) == {"layer_count": 98, "print_time_s": 1505.0,
                                   "filament_mm3": 2565.0}
    assert S.stderr_errors(log) == []
    assert S.stderr_errors("[ERROR] Couldn't find definition file\n")
    with pytest.raises(SlicerError, match="Filament"):
        S.parse_stderr("Layer count: 1\nPrint time (s): 1\n")


def test_filament_conversions():
    area = math.pi * C.UM2P_FILAMENT_DIAMETER_MM ** 2 / 4
    assert S.filament_length_m(area * 1000.0) == pytest.approx(1.0)
    assert S.filament_mass_g(1000.0) == pytest.approx(C.PLA_DENSITY_G_CM3)


def test_missing_definitions_are_reported(tmp_path, monkeypatch):
    fake = tmp_path / "CuraEngine"
    fake.write_text("#!/bin/sh\nexit 0\n")
    fake.chmod(0o755)
    monkeypatch.setenv(S.ENGINE_ENV, str(fake))
    monkeypatch.setenv(S.DEFINITIONS_ENV, str(tmp_path))
    with pytest.raises(SlicerError, match="definitions not found.*ultimaker2_plus.def.json"):
        S.find_slicer()
    monkeypatch.setenv(S.ENGINE_ENV, str(tmp_path / "no-such-engine"))
    with pytest.raises(SlicerError, match="CuraEngine not found"):
        S.find_slicer()
    ok, why = S.slicer_available()
    assert not ok and "CuraEngine" in why


# --- the engine on simple meshes ------------------------------------------------------------

def test_box_slices_inside_the_volume(cura, tmp_path):
    res = S.slice_stl(_box(tmp_path / "box.stl", (20, 20, 10), (500, -40, 7)),
                      tmp_path / "box.gcode")
    _assert_inside(res)
    assert res.layers == res.layer_count_reported  # the G-code agrees with the log here
    assert res.layers == pytest.approx(10 / 0.1, abs=3)  # fdmprinter's 0.1 mm layers
    assert 0 < res.print_time_s < 3600
    # 20 % infill + shells of a 4 cm^3 box: between the shells alone and solid
    assert 1000 < res.filament_mm3 < 4000 * 1.1
    assert res.filament_m == pytest.approx(S.filament_length_m(res.filament_mm3))
    assert res.filament_g == pytest.approx(res.filament_mm3 / 1000 * C.PLA_DENSITY_G_CM3)
    # centre_object: the box lands in the middle of the bed whatever its STL position
    cx = (res.bbox_min[0] + res.bbox_max[0]) / 2
    assert cx == pytest.approx(VOLUME[0] / 2, abs=1.0)
    assert Path(res.gcode).is_file()


def test_oversized_box_is_detected(cura, tmp_path):
    with pytest.raises(SlicerError, match=r"leave the 223 x 223 x 205 mm build volume"):
        S.slice_stl(_box(tmp_path / "wide.stl", (300, 20, 2)))


def test_too_tall_box_is_detected(cura, tmp_path):
    with pytest.raises(SlicerError, match=r"extrusion moves leave.*Z20[5-9]"):
        S.slice_stl(_box(tmp_path / "tall.stl", (6, 6, 210)), settings={"layer_height": 0.3,
                                                                       "layer_height_0": 0.3})


def test_broken_mesh_is_detected(cura, tmp_path):
    import numpy as np
    import trimesh

    m = trimesh.creation.box((20, 20, 10))
    m.update_faces(np.arange(len(m.faces))[2:])  # one face of the cube removed
    m.export(tmp_path / "open.stl")
    with pytest.raises(SlicerError, match="no extruding layer.*not closed"):
        S.slice_stl(tmp_path / "open.stl")


def test_garbage_file_is_detected(cura, tmp_path):
    bad = tmp_path / "bad.stl"
    bad.write_text("this is not an STL\n")
    with pytest.raises(SlicerError):
        S.slice_stl(bad)
    with pytest.raises(SlicerError, match="does not exist"):
        S.slice_stl(tmp_path / "missing.stl")


def test_engine_without_its_search_path_is_refused(cura, tmp_path):
    # CuraEngine still exits 0 and writes G-code when it cannot load the extruder definitions;
    # its [ERROR] lines must make the slice fail.
    empty = tmp_path / "empty"
    empty.mkdir()
    broken = S.Slicer(engine=cura.engine, definitions=cura.definitions, extruders=empty)
    with pytest.raises(SlicerError, match=r"\[ERROR\]"):
        S.slice_stl(_box(tmp_path / "b.stl", (10, 10, 5)), slicer=broken)


def test_slice_many_in_parallel(cura, tmp_path):
    parts = {f"b{i}": _box(tmp_path / f"b{i}.stl", (10 + i, 10, 3)) for i in range(3)}
    res = S.slice_many(parts, jobs=2)
    assert list(res) == list(parts)
    for r in res.values():
        _assert_inside(r)
    parts["open"] = tmp_path / "missing.stl"
    with pytest.raises(SlicerError, match="part 'open'"):
        S.slice_many(parts, jobs=2)
    out = S.slice_many(parts, jobs=2, raise_on_error=False)
    assert isinstance(out["open"], SlicerError) and isinstance(out["b0"], S.SliceResult)


# --- every part of every template -------------------------------------------------------------

@pytest.fixture(scope="module")
def templates(tmp_path_factory):
    from template_builds import build_templates

    return build_templates(str(tmp_path_factory.getbasetemp() / "templates"))


#: The one-plate STLs of the default run are sliced with 0.3 mm layers (a third of the layers of the
#: definition's 0.1 mm, a third of the time): what their test checks -- the arranged parts'
#: extrusion stays inside the 223 x 223 x 205 mm volume -- is the plate's x/y extent and its
#: height, which the layer height does not change. ``test_plates_slice_with_the_definition``
#: (slow) slices them with the definition's own settings.
PLATE_FAST_SETTINGS = {"layer_height": 0.3, "layer_height_0": 0.3}


def _template_jobs(templates) -> tuple[dict[str, Path], dict[str, Path]]:
    """(parts, plates): job name -> STL of every part of every template, and of each plate."""
    from moldgen.fabrication import printprep

    parts: dict[str, Path] = {}
    plates: dict[str, Path] = {}
    for name, (out_dir, report) in templates.items():
        for key, entry in report["parts"].items():
            assert entry["file"].endswith(".stl")
            parts[f"{name}/{key}"] = out_dir / entry["file"]
        plates[f"{name}/plate"] = out_dir / printprep.plate_names(name)["stl"]
    return parts, plates


def _slice_distinct(files: dict[str, Path], **kw) -> dict[str, S.SliceResult]:
    """slice_many over the distinct meshes only: jobs whose binary STLs are byte for byte the
    same past the 80-byte header (which names the design's phi and volume; the slicer skips it)
    share one slice -- the coupon mould is one part for every design, so is the swimmer's and
    the gripper's port pin."""
    import hashlib

    first: dict[str, str] = {}
    alias = {job: first.setdefault(hashlib.sha256(p.read_bytes()[80:]).hexdigest(), job)
             for job, p in files.items()}
    results = S.slice_many({job: files[job] for job in first.values()}, **kw)
    return {job: results[alias[job]] for job in files}


def _print_results(title: str, results, capsys) -> None:
    with capsys.disabled():
        print(f"\n{title}:")
        for job, r in results.items():
            _assert_inside(r)
            print(f"  {job:<22} {r.layers:4d} layers  {r.print_time_s / 3600:5.2f} h  "
                  f"{r.filament_mm3 / 1000:6.2f} cm^3  {r.filament_m:5.2f} m  "
                  f"{r.filament_g:5.1f} g  (sliced in {r.wall_s:.1f} s)")


def test_every_template_part_slices_inside_the_volume(cura, templates, capsys):
    """The acceptance test of the slicer work: each part's STL, each part as stored in the design's
    3MF, and each one-plate STL, sliced by CuraEngine with the Ultimaker 2+ definition (the plates
    with 0.3 mm layers: PLATE_FAST_SETTINGS)."""
    from template_builds import part_meshes

    parts, plates = _template_jobs(templates)
    for name, (out_dir, report) in templates.items():
        # the 3MF copy of each part is the same mesh as its STL (so it slices the same)
        from_stl = part_meshes(report, out_dir)
        from_3mf = part_meshes(
            {**report, "parts": {k: {**e, "file": report["3mf"]["file"]}
                                 for k, e in report["parts"].items()}}, out_dir)
        for key in from_stl:
            assert from_stl[key][1].shape == from_3mf[key][1].shape, (name, key)
    jobs = {**parts, **plates}
    assert all(p.suffix == ".stl" and p.is_file() for p in jobs.values())
    # swimmer 3 parts, adhesion 2, gripper 3, each + its port pin and coupon mould, + 3 plates
    assert len(jobs) == 5 + 4 + 5 + 3
    n = os.cpu_count() or 1
    results = _slice_distinct(parts, jobs=n)  # raises naming any failed part
    results.update(S.slice_many(plates, jobs=n, settings=PLATE_FAST_SETTINGS))
    _print_results("CuraEngine, Ultimaker 2+ definition (plates: 0.3 mm layers)", results, capsys)


@pytest.mark.slow
def test_plates_slice_with_the_definition(cura, templates, capsys):
    """Each one-plate STL sliced with the Ultimaker 2+ definition's own settings (0.1 mm layers;
    about a minute on 2 cores)."""
    _, plates = _template_jobs(templates)
    results = S.slice_many(plates, jobs=os.cpu_count() or 1)
    _print_results("CuraEngine, Ultimaker 2+ definition", results, capsys)


def test_cli_build_slice_adds_estimates_to_report_and_summary(cura, tmp_path):
    import json

    from click.testing import CliRunner

    from moldgen.cli import main

    out = tmp_path / "adhesion"
    res = CliRunner().invoke(main, ["build", "--no-verify", "--template", "adhesion", "--out", str(out),
                                    "--slice"], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    report = json.loads((out / "report.json").read_text())
    for key, entry in report["parts"].items():
        est = entry["slice"]
        assert est["print_time_s"] > 0 and est["filament_m"] > 0 and est["filament_g"] > 0
        assert est["layers"] > 0 and est["sha256"] == entry["sha256"]
        assert key in res.output
    total = report["slice"]["total"]
    assert total["print_time_s"] == pytest.approx(
        sum(e["slice"]["print_time_s"] * e.get("count", 1) for e in report["parts"].values()))
    assert "slicer (CuraEngine" in res.output and " m / " in res.output and "g PLA" in res.output
    # up to date: the estimates are kept, nothing is sliced again
    walls = {k: e["slice"]["slice_wall_s"] for k, e in report["parts"].items()}
    again = CliRunner().invoke(main, ["build", "--no-verify", "--template", "adhesion", "--out", str(out),
                                      "--slice"], catch_exceptions=False)
    assert again.exit_code == 0 and "up to date" in again.output and "slicer" in again.output
    report = json.loads((out / "report.json").read_text())
    assert {k: e["slice"]["slice_wall_s"] for k, e in report["parts"].items()} == walls
