"""``moldgen catalogue --simulate``: the section FE of every design beside its build, in the
index, and in the up-to-date test. The build is the stand-in (no CSG); the simulation is real,
at a coarse mesh and a small pressure sweep."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from moldgen import catalogue as cat
from moldgen.cli import main
from moldgen.model.direction import doming_warning
from moldgen.spec.designspec import DesignSpec

HERE = Path(__file__).resolve().parent
STANDIN = "catalogue_standin:build_design"
SIM = ["--simulate-pressure", "0:2:1", "--simulate-mesh-size", "1.5"]


def _cli(root, *extra):
    return CliRunner().invoke(main, ["catalogue", "--theta", "0", "--R", "20,24", "--out",
                                     str(root), "--builder", STANDIN, "--no-preview",
                                     "--jobs", "1", *extra], catch_exceptions=False)


def test_simulate_writes_files_columns_and_redoes_unsimulated(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    root = tmp_path / "cat"
    res = _cli(root)
    assert res.exit_code == 0, res.output
    ids = [d["id"] for d in json.loads((root / "index.json").read_text())["designs"]]
    assert len(ids) == 2 and not any((root / i / "simulate.json").exists() for i in ids)
    assert "phi_deg_simulated" not in (root / "index.csv").read_text()

    res = _cli(root, "--simulate", *SIM)  # built without it: redone with it
    assert res.exit_code == 0, res.output
    assert "2 built, 0 skipped" in res.output
    doc = json.loads((root / "index.json").read_text())
    rows = list(csv.DictReader(io.StringIO((root / "index.csv").read_text())))
    assert "φ simulated" in (root / "index.html").read_text()
    for row, crow in zip(doc["designs"], rows):
        d = root / row["id"]
        assert {"simulate.json", "simulate.csv", "simulate.svg"} <= {p.name for p in d.iterdir()}
        assert "simulate.json" in row["files"]
        sim = json.loads((d / "simulate.json").read_text())
        last = sim["steps"][-1]
        assert [s["pressure_kpa"] for s in sim["steps"]] == [0.0, 1.0, 2.0]
        assert sim["mesh"]["size_mm"] == 1.5
        assert row["phi_deg_simulated"] == pytest.approx(last["phi_deg"], rel=1e-12)
        assert row["simulated_pressure_kpa"] == 2.0 and row["simulate_stopped"] is None
        assert float(crow["phi_deg_simulated"]) == pytest.approx(last["phi_deg"], rel=1e-9)
        assert row["simulate"] == {"pressure_kpa": [0.0, 1.0, 2.0], "mesh_size_mm": 1.5}
        # the spec-only rule and the simulation agree on the direction (moulds as built, the
        # default sheet: no warning, top face convex)
        spec = DesignSpec(R=row["spec"]["R"], theta=row["spec"]["theta"])
        assert doming_warning(spec) is None and last["phi_deg"] > 0

    assert "0 built, 2 skipped" in _cli(root, "--simulate", *SIM).output
    assert "0 built, 2 skipped" in _cli(root).output      # simulated is a superset
    res = _cli(root, "--simulate", "--simulate-pressure", "0:1:1", "--simulate-mesh-size",
               "1.5")                                      # other options: redone
    assert "2 built, 0 skipped" in res.output
    sim = json.loads((root / ids[0] / "simulate.json").read_text())
    assert [s["pressure_kpa"] for s in sim["steps"]] == [0.0, 1.0]
    (root / ids[1] / "simulate.json").unlink()             # a lost simulation: redone
    assert "1 built, 1 skipped" in _cli(root, "--simulate", "--simulate-pressure", "0:1:1",
                                        "--simulate-mesh-size", "1.5").output


def test_library_runs_the_same_worker(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(HERE))
    g = cat.parse_grid({"theta": "0", "R": "20"})
    r = cat.run_catalogue(cat.expand(g), tmp_path / "c", grid=g, builder=STANDIN, jobs=1,
                          preview=False,
                          simulate={"pressure_kpa": [0.0, 1.0], "mesh_size_mm": 1.5})
    # the default construction's sheet (in the section FE since issue 16) domes it top-convex
    assert r.built == 1 and r.rows[0]["phi_deg_simulated"] > 0


@pytest.mark.parametrize("extra, name", [
    (["--simulate-pressure", "0:2:1"], "--simulate-pressure"),
    (["--simulate", "--simulate-pressure", "3:1:1"], "--simulate-pressure"),
    (["--simulate", "--simulate-mesh-size", "0"], "--simulate-mesh-size"),
])
def test_bad_simulate_options_are_one_line(tmp_path, extra, name):
    root = tmp_path / "never"
    res = CliRunner().invoke(main, ["catalogue", "--R", "20", "--out", str(root), *extra])
    assert res.exit_code != 0
    msg = [ln for ln in res.output.splitlines() if ln.startswith("Error")]
    assert len(msg) == 1 and name in msg[0], res.output
    assert not root.exists()
