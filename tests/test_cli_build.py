"""``moldgen build`` through click's CliRunner, writing into tmp_path."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from moldgen.cli import main


def run(*args):
    return CliRunner().invoke(main, ["build", "--no-verify", *args], catch_exceptions=False)


def test_acceptance_annulus(tmp_path):
    out = tmp_path / "out"
    res = run("--theta", "-1.5", "--rin", "0.5", "--out", str(out))
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    for suffix in ("-top_mould.stl", "-bottom_mould.stl", "-assistor.stl", ".3mf"):
        assert any(n.endswith(suffix) for n in names), (suffix, names)
    assert "report.json" in names
    assert "plate model" in res.output and "channel" in res.output and "mL" in res.output
    assert "silicone" in res.output and " g" in res.output
    rep = json.loads((out / "report.json").read_text())
    # --no-verify: no as-built headline, and the plate tiers outside their validity show no
    # number (the thin-film tier with the sheet)
    assert res.output.startswith("predicted (as built): not run (--no-verify")
    plate = rep["prediction"]["plate"]
    assert "thin film not applicable" in res.output
    assert f"{plate['phi_deg_thin']:.2f}" not in res.output
    again = run("--theta", "-1.5", "--rin", "0.5", "--out", str(out))
    assert again.exit_code == 0 and "up to date" in again.output


@pytest.mark.parametrize("args, name", [(["--template", "swimmer"], "swimmer"),
                                        (["--template", "adhesion"], "adhesion"),
                                        (["--template", "gripper"], "gripper"),
                                        (["--theta", "-1.5", "--rin", "0.5"], None)])
def test_templates_dome_as_annotated(tmp_path, args, name, monkeypatch):
    # the paper's designs and the README's build, default construction: the section FE of
    # the moulds as built domes the paper's way (top face convex, phi > 0 at 4 mL and at the
    # working point) and no doming-direction warning is left
    monkeypatch.chdir(tmp_path)
    res = CliRunner().invoke(main, ["build", *args])
    assert res.exit_code == 0, res.output
    out = next((tmp_path / "out").iterdir())   # default out/<design-name>/
    rep = json.loads((out / "report.json").read_text())
    if name:
        assert rep["spec"]["name"] == name
    ab = rep["as_built"]
    assert ab["convex_face"] == "top"
    assert [p["label"] for p in ab["points"]] == ["4 mL", "working"]
    assert all(p["phi_deg"] > 0 for p in ab["points"])
    assert not any("OPPOSITE" in w or "dome the other way" in w for w in rep["warnings"])
    assert rep["construction"]["strain_limiter"] == "paper"
    # one prediction: the first line of the summary, report.json's prediction, every STL
    # header and the 3MF's metadata are the as-built phi at 4 mL
    phi = {p["label"]: p for p in ab["points"]}["4 mL"]["phi_deg"]
    assert rep["prediction"]["phi_deg"] == phi
    first = res.output.splitlines()[0]
    assert first.startswith(f"predicted phi (as built): {phi:.2f} deg at 4 mL")
    import re
    import zipfile

    for part in rep["parts"].values():
        head = (out / part["file"]).read_bytes()[:80].decode("ascii")
        assert abs(float(re.search(r"phi (-?[0-9.]+) deg", head).group(1)) - phi) <= 0.005
    with zipfile.ZipFile(out / rep["3mf"]["file"]) as z:
        xml = z.read("3D/3dmodel.model").decode()
    assert abs(float(re.search(r'name="moldgen:phi_deg">([^<]+)<', xml).group(1)) - phi) <= 1e-4
    # no angle above 360 deg and no number of an invalid plate tier anywhere in the summary
    # or the casting sheet
    sheet = (out / rep["casting"]["file"]).read_text()
    for text in (res.output, sheet):
        assert all(abs(float(x)) <= 360 for x in re.findall(r"phi (-?[0-9.]+) deg", text))
        for tier, v in rep["prediction"]["plate"]["tiers"].items():
            if not v["valid"]:
                assert f"{rep['prediction']['plate'][f'phi_deg_{tier}']:.2f}" not in text
    assert f"phi = {phi:.2f} deg at h_f" in sheet


@pytest.mark.parametrize("args, param", [
    (["--theta", "60"], "--theta"),
    (["--rin", "0.99"], "--rin"),
    (["--R", "-3"], "--R"),
    (["--hs", "2", "--hc", "5"], "--hc"),
    (["--theta", "20"], "--theta"),
    (["--parts", "top,lid"], "--parts"),
])
def test_invalid_fail_cleanly(tmp_path, args, param):
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["build", "--no-verify", *args, "--out", str(out)])
    assert res.exit_code != 0
    assert param in res.output
    assert "Traceback" not in res.output
    assert isinstance(res.exception, SystemExit)  # a ClickException, not a crash
    assert not out.exists() or list(out.iterdir()) == []


def test_parts_and_format(tmp_path):
    out = tmp_path / "o"
    res = run("--template", "adhesion", "--parts", "top", "--format", "stl", "--out", str(out))
    assert res.exit_code == 0, res.output
    suffixes = [p.suffix for p in out.iterdir()]
    # the top mould and its printed port pin
    assert suffixes.count(".stl") == 2 and ".3mf" not in suffixes and ".json" in suffixes


def test_help_imports_nothing_heavy():
    code = ("import sys; from click.testing import CliRunner; from moldgen.cli import main;"
            "r1 = CliRunner().invoke(main, ['--help']); r2 = CliRunner().invoke(main, ['build', '--help']);"
            "assert r1.exit_code == 0 and r2.exit_code == 0, (r1.output, r2.output);"
            "assert '--parts' in r2.output and '--tolerance' in r2.output;"
            "bad = [m for m in ('manifold3d', 'trimesh', 'moldgen.build', 'moldgen.geometry.kernel')"
            " if m in sys.modules]; assert not bad, bad")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_preview_writes_both_pictures(tmp_path):
    """--preview: the channel layout (one closed path per channel outline, in a square view of
    the 2R x 2R design) and the dome profile u_z(r), as well-formed SVG."""
    import xml.etree.ElementTree as ET

    out = tmp_path / "p"
    args = ["--template", "gripper", "--parts", "top", "--format", "stl", "--tolerance", "0.2",
            "--out", str(out), "--preview"]
    res = CliRunner().invoke(main, ["build", *args])   # verified: the profile as built
    assert res.exit_code == 0, res.output
    assert "preview_layout.svg" in res.output
    for name in ("preview_layout.svg", "preview_profile.svg"):
        root = ET.parse(out / name).getroot()
        assert root.tag.endswith("svg")
        drawn = [e for e in root.iter() if e.tag.split("}")[-1] in ("path", "polyline", "polygon")]
        assert drawn, f"{name} draws nothing"
    rep = json.loads((out / "report.json").read_text())
    assert f"φ = {rep['prediction']['phi_deg']:.1f}°, as built" in (out / "preview_profile.svg"
                                                                   ).read_text()
    # --no-verify: no headline, and the plate tiers are invalid with the petal sheet: the
    # picture draws no curve of an invalid tier
    res = run(*args[:-3], "--out", str(tmp_path / "q"), "--preview")
    assert res.exit_code == 0, res.output
    assert "no profile" in (tmp_path / "q" / "preview_profile.svg").read_text()


def test_paper_construction_domes_the_other_way_and_says_so(tmp_path):
    # --strain-limiter none: the paper as written (0.1.x moulds): bottom face convex, phi < 0,
    # the rule's warning and the verdict's own warning
    out = tmp_path / "none"
    res = CliRunner().invoke(main, ["build", "--template", "swimmer", "--strain-limiter", "none",
                                    "--parts", "top", "--format", "stl", "--out", str(out)])
    assert res.exit_code == 0, res.output
    rep = json.loads((out / "report.json").read_text())
    assert rep["construction"]["sheet"] is None
    ab = rep["as_built"]
    assert ab["convex_face"] == "bottom" and all(p["phi_deg"] < 0 for p in ab["points"])
    assert any("OPPOSITE" in w for w in rep["prediction"]["plate"]["warnings"])
    assert any("dome the other way" in w for w in rep["warnings"])
    assert rep["prediction"]["phi_deg"] < 0 and rep["prediction"]["convex_face"] == "bottom"
