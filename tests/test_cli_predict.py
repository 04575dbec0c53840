"""``moldgen predict``: JSON and table output, errors without tracebacks, no CAD kernel."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from moldgen.cli import main
from moldgen.model import predict as model_predict
from moldgen.spec.designspec import DesignSpec

DATA = Path(__file__).parent / "data"
#: The plate block keeps the 0.1.x keys of the plate tiers.
PLATE_KEYS = ("phi_deg", "phi_deg_thin", "phi_deg_composite", "dome_height_mm",
              "dome_height_mm_thin", "dome_height_mm_composite", "cavity_volume_ml",
              "cavity_volume_ml_thin", "cavity_volume_ml_composite", "model", "profile",
              "warnings", "validity", "tiers")
HEADLINE_KEYS = ("phi_deg", "dome_height_mm", "cavity_volume_ml", "condition", "working",
                 "envelope", "convex_face", "as_built", "plate", "warnings", "spec")


def _run(*args):
    return CliRunner().invoke(main, ["predict", *args])


def _json(*args):
    res = _run(*args, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_json_headline_is_the_moulds_as_built():
    d = _json("--theta", "-1.5")
    for key in HEADLINE_KEYS:
        assert key in d, key
    for key in PLATE_KEYS:
        assert key in d["plate"], key
    assert d["condition"]["label"] == "4 mL"
    assert d["condition"]["input_volume_ml"] == pytest.approx(4.0, abs=1e-9)
    pts = {p["label"]: p for p in d["as_built"]["points"]}
    assert d["phi_deg"] == pts["4 mL"]["phi_deg"]
    assert d["cavity_volume_ml"] == pts["4 mL"]["cavity_volume_ml"]
    assert d["working"]["phi_deg"] == pts["working"]["phi_deg"]
    # against an independent run: plain volume control to 4 mL on the verdict's mesh (the
    # verdict's run goes on under pressure control; the 4 mL state is the same equilibrium,
    # reached through other load steps: Newton's tolerance, not the path, sets the difference)
    from moldgen.simulate.run import simulate
    from moldgen.simulate.verdict import VERDICT_MESH_MM

    sim = simulate(DesignSpec(theta=-1.5), volumes=[4.0], h=VERDICT_MESH_MM)
    assert d["phi_deg"] == pytest.approx(sim.steps[-1].phi_deg, rel=1e-4)
    assert d["condition"]["pressure_kpa"] == pytest.approx(sim.steps[-1].pressure_kpa, rel=1e-4)
    # with the default sheet the plate model's misfit is the simulated one, and the thin-film
    # tier is outside its validity: its number stays in the JSON, flagged
    assert d["plate"]["profile"] == "simulated"
    assert d["plate"]["tiers"]["thin"]["valid"] is False
    assert any("thin-film limit" in r for r in d["plate"]["tiers"]["thin"]["reasons"])
    assert d["plate"]["phi_deg_thin"] > 360


def test_json_model_thin_and_annulus():
    d = _json("--theta", "0", "--rin", "0.5", "--model", "thin", "--strain-limiter", "none")
    assert d["plate"]["phi_deg"] == d["plate"]["phi_deg_thin"] and d["plate"]["model"] == "thin"
    assert d["spec"]["R_in"] == 19.0 and d["spec"]["rin"] == 0.5


@pytest.mark.parametrize("theta", [-1.5, 0.0, 1.5])
def test_paper_as_written_keeps_the_plate_values(theta):
    """--strain-limiter none: the plate block is the 0.1.x plate model, to 1e-12."""
    d = _json("--strain-limiter", "none", "--profile", "paper-s1", "--model", "thin",
              "--theta", str(theta))
    p = model_predict(DesignSpec(strain_limiter="none", profile="paper-s1", model="thin",
                                 theta=theta))
    for k in ("phi_deg_thin", "phi_deg_composite", "dome_height_mm_thin",
              "cavity_volume_ml_composite"):
        assert d["plate"][k] == pytest.approx(getattr(p, k), rel=1e-12, abs=1e-12)
    assert d["plate"]["tiers"]["thin"]["valid"] is True


@pytest.mark.parametrize("template", ["swimmer", "adhesion", "gripper"])
def test_templates_print_no_plate_warning_and_no_invalid_number(template):
    res = _run("--template", template)
    assert res.exit_code == 0, res.output
    d = _json("--template", template)
    out = res.stdout
    assert "warning (plate model)" not in out and "warning" not in res.stderr
    assert f"{d['phi_deg']:.3f}" in out.split("doming angle phi")[1].splitlines()[0]
    # no angle above 360 deg, and no number of an invalid tier
    import re

    assert all(float(x) <= 360 for x in re.findall(r"phi (-?[0-9.]+) deg", out))
    for tier, v in d["plate"]["tiers"].items():
        if not v["valid"]:
            assert f"{d['plate'][f'phi_deg_{tier}']:.2f}" not in out


def test_table_output():
    res = _run("--theta", "1.5", "--profile", "paper-s1", "--strain-limiter", "none")
    assert res.exit_code == 0
    out = res.stdout
    assert "as built" in out and "4 mL" in out and "plate model" in out
    assert "deg" in out and "mm" in out and "mL" in out
    assert "thin film phi" in out


def test_template_adhesion():
    d = _json("--template", "adhesion", "--profile", "paper-s3")
    assert d["spec"]["R"] == 28.0 and d["spec"]["h_f"] == 3.0 and d["spec"]["theta"] == 3.0
    assert d["spec"]["working_pressure"] == 40.0 and d["working"]["working_pressure_kpa"] == 40.0


def test_outside_calibration_warns_beside_the_plate_line():
    res = _run("--theta", "5", "--profile", "calibrated", "--strain-limiter", "none")
    assert res.exit_code == 0
    assert "outside the calibrated range" in res.stdout
    d = _json("--theta", "5", "--profile", "calibrated", "--strain-limiter", "none")
    assert any("outside the calibrated range" in w for w in d["plate"]["warnings"])


def test_csv_profile_and_profile_out(tmp_path):
    out = tmp_path / "u.csv"
    res = _run("--profile", str(DATA / "profile_table.csv"), "--profile-out", str(out),
               "--strain-limiter", "none", "--json")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)["plate"]
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 101
    assert float(rows[0]["r_mm"]) == 0.0 and float(rows[-1]["r_mm"]) == 38.0
    assert float(rows[0]["u_z_mm"]) == pytest.approx(d["dome_height_mm"], rel=1e-9)
    assert float(rows[-1]["u_z_mm_thin"]) == 0.0


@pytest.mark.parametrize("args,param", [
    (["--rin", "1.2"], "--rin"),
    (["--hf", "-1"], "--hf"),
    (["--R", "nan"], "--R"),
    (["--profile", "missing.csv"], "--profile"),
    (["--profile", "paper-s1", "--theta", "3"], "--theta"),
    (["--hc", "9"], "--hc"),
    (["--nu", "0.6"], "--nu"),
])
def test_errors_one_line_no_traceback(args, param):
    res = _run(*args)
    assert res.exit_code != 0
    msg = res.stderr.strip()
    assert param in msg, msg
    assert "Traceback" not in res.output and len(msg.splitlines()) == 1


def test_bad_csv_file_error(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("r_over_R,strain\n0,0\n0.5,oops\n1,0\n")
    res = _run("--profile", str(bad))
    assert res.exit_code != 0
    assert str(bad) in res.stderr and "non-numeric" in res.stderr


def test_subprocess_no_cad_kernel_and_clean_error():
    code = ("import sys\n"
            "from moldgen.cli import main\n"
            "try:\n"
            "    main(['predict', '--theta', '-1.5', '--json'])\n"
            "except SystemExit as e:\n"
            "    assert e.code in (0, None), e.code\n"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('manifold3d', 'trimesh')]\n"
            "assert not bad, bad\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["phi_deg"] > 0
    # an error through the real entry point: one line on stderr, non-zero, no traceback
    res = subprocess.run([sys.executable, "-c", "from moldgen.cli import main; main()",
                          "predict", "--rin", "1.2"], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode != 0
    assert "--rin" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
