"""``moldgen simulate`` and ``--profile simulated`` through click's CliRunner."""

from __future__ import annotations

import csv
import io
import json
import math
import xml.etree.ElementTree as ET

import pytest
from click.testing import CliRunner

from moldgen.cli import main
from moldgen.simulate.material import DEFAULT_MATERIAL

STEP_KEYS = {"pressure_kpa", "input_volume_ml", "phi_deg", "dome_height_mm", "cavity_volume_ml",
             "channel_volume_ml", "strain_top", "strain_bottom"}


def run(*args):
    return CliRunner().invoke(main, ["simulate", *args], catch_exceptions=False)


@pytest.fixture(scope="module")
def unreinforced_sweep(tmp_path_factory):
    """The unreinforced swimmer's 0:30:5 kPa sweep on the coarse mesh, with ``--out``: run once,
    read by the two tests below -- its JSON is the same with or without ``--out``."""
    out = tmp_path_factory.mktemp("unreinforced") / "sim"
    res = run("--template", "swimmer", "--strain-limiter", "none", "--pressure", "0:30:5",
              "--json", "--mesh-size", "1.5", "--out", str(out))
    return res, out


def test_swimmer_sweep_json_reports_where_it_stops(unreinforced_sweep):
    res, out = unreinforced_sweep
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.stdout.splitlines() if ln.strip()]
    data = json.loads(lines[-1])
    assert {"spec", "material", "mesh", "stopped", "steps"} <= set(data)
    assert data["material"]["name"] == DEFAULT_MATERIAL and "Marechal" in data["material"]["source"]
    assert data["mesh"]["dofs"] > 1000
    steps = data["steps"]
    assert steps[0]["pressure_kpa"] == 0.0 and steps[1]["pressure_kpa"] == 5.0
    for s in steps:
        assert STEP_KEYS <= set(s)
        assert len(s["strain_top"]["r_over_R"]) == len(s["strain_top"]["eps_rr"]) > 10
    # the moulds as built balloon through the floor before 30 kPa: the run says so and where
    # (with the whole-curve material, pressure control meets the limit point first)
    assert data["stopped"] and data["stopped"].startswith(("ballooning: the bottom face",
                                                           "limit point"))
    assert steps[-1]["pressure_kpa"] < 30.0
    assert "stopped:" in res.stderr and "reached P =" in res.stderr
    assert {p.name for p in out.iterdir()} == {"simulate.json", "simulate.csv", "simulate.svg"}
    rows = list(csv.DictReader(io.StringIO((out / "simulate.csv").read_text())))
    assert {r["surface"] for r in rows} == {"top", "bottom"}
    ET.fromstring((out / "simulate.svg").read_text())
    assert json.loads((out / "simulate.json").read_text())["steps"] == steps


def test_volume_control_table():
    res = run("--R", "20", "--volume", "0.5,1", "--mesh-size", "1.0")
    assert res.exit_code == 0, res.output
    assert "V_in mL" in res.stdout and DEFAULT_MATERIAL in res.stdout


@pytest.mark.parametrize("args, name", [
    (["--pressure", "5:1:1"], "--pressure"),
    (["--pressure", "abc"], "--pressure"),
    (["--pressure", "5", "--volume", "1"], "--pressure/--volume"),
    ([], "--pressure/--volume"),
    (["--pressure", "5", "--mesh-size", "0"], "--mesh-size"),
    (["--pressure", "5", "--bond-film", "-1"], "--bond-film"),
    (["--pressure", "5", "--R", "-3"], "--R"),
])
def test_bad_input_is_one_line(args, name, tmp_path):
    out = tmp_path / "never"
    res = CliRunner().invoke(main, ["simulate", *args, "--out", str(out)])
    assert res.exit_code != 0
    msg = [ln for ln in res.output.splitlines() if ln.startswith("Error")]
    assert len(msg) == 1 and name in msg[0], res.output
    assert "Traceback" not in res.output
    assert not out.exists()


def test_predict_with_simulated_profile():
    res = CliRunner().invoke(main, ["predict", "--R", "20", "--profile", "simulated", "--json"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout.strip().splitlines()[-1])
    assert data["plate"]["profile"] == "simulated"
    assert math.isfinite(data["plate"]["phi_deg"]) and math.isfinite(data["phi_deg"])


def _last_json(res):
    assert res.exit_code == 0, res.output
    return json.loads([ln for ln in res.stdout.splitlines() if ln.strip()][-1])


def test_sheet_domes_the_swimmer_top_convex_and_doubles_its_range(unreinforced_sweep):
    """Issue 16's acceptance on the coarse mesh: with the default paper sheet the swimmer
    domes top-convex and reaches >= 2x the pressure of the unreinforced moulds, every
    requested step reported."""
    paper = _last_json(run("--template", "swimmer", "--pressure", "0:30:5", "--json",
                           "--mesh-size", "1.5"))
    none = _last_json(unreinforced_sweep[0])
    assert paper["section"]["sheet"]["key"] == "paper" and none["section"]["sheet"] is None
    p_stop = paper["steps"][-1]["pressure_kpa"]
    assert p_stop >= 2.0 * none["steps"][-1]["pressure_kpa"]
    assert [s["pressure_kpa"] for s in paper["steps"][:-1]] == [
        v for v in (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0) if v < p_stop]
    assert all(s["phi_deg"] > 0 for s in paper["steps"][1:])
    assert all(s["phi_deg"] < 0 for s in none["steps"][1:])
