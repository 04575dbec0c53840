"""``calibrate actuator``: synthetic actuator data simulated with one material and calibrated
from the default material recovers its mu0 (issue 18 acceptance, small disk on a coarse mesh);
the CSV checks and the honest-limit lines; material.toml and the picture."""

from __future__ import annotations

import json
import tomllib

import pytest
from click.testing import CliRunner

from moldgen.calibrate.actuator import calibrate_actuator
from moldgen.calibrate.actuator_data import data_warnings, read_csv
from moldgen.cli.calibrate_actuator import actuator
from moldgen.simulate.material import DEFAULT_MATERIAL, load_material
from moldgen.errors import SpecError
from moldgen.simulate import run
from moldgen.simulate.material import material
from moldgen.spec.designspec import DesignSpec

H = 2.5              # coarse: the test is about the fit, not the FE's convergence
VOLS = [0.2, 0.4, 0.6]


@pytest.fixture()
def fresh_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("MOLDGEN_CACHE_DIR", str(tmp_path / "cache"))


def _synthetic(tmp_path, spec, mat, cols=("input_volume_ml", "pressure_kpa", "phi_deg"),
               noise=0.0):
    """The FE's curve of ``mat`` at VOLS, the measured columns times (1 + noise * N(0, 1))
    (seeded)."""
    import numpy as np

    rng = np.random.default_rng(18)
    sim = run.simulate(spec, volumes=VOLS, material=mat, h=H)
    assert sim.stopped is None
    path = tmp_path / "bench.csv"

    def val(s, c):
        v = getattr(s, c)
        return v if c == "input_volume_ml" else v * (1 + noise * rng.standard_normal())
    lines = [",".join(cols)] + [",".join(repr(val(s, c)) for c in cols) for s in sim.steps]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_recovers_mu0_of_another_material(tmp_path, fresh_cache):
    spec = DesignSpec(R=20.0)
    truth = material("smooth-on-tds")           # neo-Hookean, mu0 2.3x the default's
    path = _synthetic(tmp_path, spec, truth)
    fit = calibrate_actuator(spec, read_csv(path), h=H)   # default start: the default x 1
    assert fit.base_material.name == DEFAULT_MATERIAL
    assert fit.material.mu0 == pytest.approx(truth.mu0, rel=0.05)
    mu = fit.constant("mu0_kpa")
    assert mu.low < mu.value < mu.high
    # the section FE carries the sheet: phi constrains its stiffness, which is fitted with an
    # interval (a neo-Hookean truth against an Ogden base leaves a model-form error that the
    # sheet's estimate partly absorbs: it is not required to recover 400 N/mm here)
    sheet = fit.constant("sheet")
    assert sheet.fitted and 0 < sheet.low < sheet.value < sheet.high
    # the fitted material reproduces the data it was fitted to (independent run, no cache)
    sim = run.simulate(spec, volumes=VOLS, material=fit.material, h=H)
    meas = [float(x) for x in path.read_text().splitlines()[1].split(",")]
    assert sim.steps[0].pressure_kpa == pytest.approx(meas[1], rel=0.02)


@pytest.mark.slow
def test_same_model_family_with_noise_interval_holds_the_truth(tmp_path, fresh_cache):
    """Same model family (only the scale differs), 2 % noise on every measured value: the
    scale within 5 % and its 95 % interval contains it (for this seed; a 95 % interval misses
    1 seed in 20)."""
    spec = DesignSpec(R=20.0, strain_limiter="none")
    base = material("marechal-neohookean")
    truth = base.scaled(1.7)
    path = _synthetic(tmp_path, spec, truth, noise=0.02)
    fit = calibrate_actuator(spec, read_csv(path), material=base, h=H)
    sc = fit.constant("scale")
    assert sc.value == pytest.approx(1.7, rel=0.05) and sc.low <= 1.7 <= sc.high
    assert [c.name for c in fit.constants] == ["scale", "mu0_kpa"]


def test_cli_writes_material_toml_and_picture(tmp_path, fresh_cache):
    spec = DesignSpec(R=20.0, strain_limiter="none")
    base = material("marechal-neohookean")
    path = _synthetic(tmp_path, spec, base.scaled(1.3))
    report = tmp_path / "report.json"
    report.write_text(json.dumps({"spec": spec.to_dict()}))
    out = tmp_path / "cal"
    res = CliRunner().invoke(actuator, [str(path), "--design", str(report), "--material",
                                        "marechal-neohookean", "--mesh-size", str(H),
                                        "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    doc = tomllib.loads((out / "material.toml").read_text())
    toml = doc["material"]
    assert doc["fit"]["mu0_kpa"] == pytest.approx(d["mu0_kpa"], rel=1e-12)
    assert toml["constants"]["C10"] == pytest.approx(1.3 * base.c[0], rel=1e-3)
    assert toml["model"] == "yeoh" and toml["source"]
    # the file is a --material FILE: it loads back to the fitted material
    back = load_material(str(out / "material.toml"))
    assert back.mu0 == pytest.approx(d["mu0_kpa"], rel=1e-12)
    pic = (out / "calibrate.svg").read_text()
    assert pic.startswith("<svg") and "<polyline" in pic and pic.count("<circle") == 2 * len(VOLS)


@pytest.mark.parametrize("text, needle", [
    ("pressure_kpa\n1\n2\n3\n", "phi_deg or dome_height_mm"),
    ("input_volume_ml,phi_deg\n1,2\n2,x\n3,4\n", "a number"),
    ("input_volume_ml,phi_deg\n1,2\n2,3\n", "at least 3"),
    ("input_volume_ml,pressure_kpa\n-1,2\n2,3\n3,4\n", ">= 0"),
    ("input_volume_ml,force_n\n1,2\n2,3\n3,4\n", "force_n"),
    ("input_volume_ml,pressure_kpa\n1,2\n1,3\n3,4\n", "distinct"),
])
def test_bad_csv_one_line(tmp_path, text, needle):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(SpecError, match=needle) as ei:
        read_csv(p)
    assert "\n" not in str(ei.value)


@pytest.mark.parametrize("text, needle", [
    ("input_volume_ml,pressure_kpa\n1,2000\n2,3000\n3,4000\n", "units look wrong"),
    ("input_volume_ml,pressure_kpa\n1,0.01\n2,0.02\n3,0.03\n", "units look wrong"),
    ("input_volume_ml,phi_deg\n1,0.1\n2,0.2\n3,0.3\n", "radians"),
    ("input_volume_ml,pressure_kpa\n1,2\n2,1\n3,3\n4,2\n", "not monotone"),
])
def test_honest_limits_one_line_each(tmp_path, text, needle):
    p = tmp_path / "d.csv"
    p.write_text(text)
    w = data_warnings(read_csv(p))
    assert len(w) == 1 and needle in w[0] and "\n" not in w[0]
