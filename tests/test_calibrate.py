"""moldgen calibrate coupon: synthetic coupons recover their law with honest intervals, the
shipped Ecoflex curve returns the shipped constants, material.toml round-trips through
simulate, and bad CSVs are one line each."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from moldgen.spec import coupon as coupon_dims
from moldgen.calibrate.coupon import CalibrationError, calibrate_coupon
from moldgen.cli import main
from moldgen.simulate.material import DEFAULT_MATERIAL, MATERIALS, load_material

DATA = Path(__file__).parent / "data" / "ecoflex_0050_uniaxial.csv"
A0 = coupon_dims.WIDTH_MM * coupon_dims.THICKNESS_MM       # mm^2


def _write(path, ext, force, col="force_n"):
    with open(path, "w") as fh:
        fh.write(f"extension_mm,{col}\n")
        for e, f in zip(ext, force):
            fh.write(f"{float(e)!r},{float(f)!r}\n")
    return str(path)


def _nh_coupon(path, seed, mu_kpa=30.0, noise=0.02, n=20, max_strain=1.0):
    """F = mu A0 (l - l^-2) (incompressible neo-Hookean), times (1 + noise N(0, 1))."""
    rng = np.random.default_rng(seed)
    lam = np.linspace(1.05, 1.0 + max_strain, n)
    F = mu_kpa * 1e-3 * A0 * (lam - lam ** -2) * (1 + noise * rng.standard_normal(n))
    return _write(path, (lam - 1) * coupon_dims.GAUGE_MM, F)


def test_synthetic_neo_hookean_coupon_recovers_mu(tmp_path):
    cal = calibrate_coupon(_nh_coupon(tmp_path / "c.csv", seed=1))
    nh = cal.fits["neo-hookean"]
    assert nh.mu0_kpa == pytest.approx(30.0, rel=0.03)
    assert abs(nh.mu0_kpa - 30.0) <= nh.mu0_ci95
    # the material written (the default's family, with fewer terms if unconstrained) too
    assert cal.mu0_kpa == pytest.approx(30.0, rel=0.03)
    assert abs(cal.mu0_kpa - 30.0) <= cal.fits[cal.family].mu0_ci95


def _coverage(seeds, tmp_path):
    hits = 0
    for seed in seeds:
        nh = calibrate_coupon(_nh_coupon(tmp_path / "c.csv", seed=seed),
                              families=("neo-hookean",), family="neo-hookean").fits["neo-hookean"]
        hits += abs(nh.mu0_kpa - 30.0) <= nh.mu0_ci95
    return hits / len(seeds)


def test_interval_coverage_quick(tmp_path):
    # 40 seeds: a 95 % interval covers 38 +- 1.4 of them; below 33 would mean a wrong width
    assert _coverage(range(100, 140), tmp_path) >= 33 / 40


@pytest.mark.slow
def test_interval_coverage_200_seeds(tmp_path):
    cov = _coverage(range(1000, 1200), tmp_path)
    print(f"coverage of the 95 % interval of mu0 over 200 seeds: {cov:.3f}")
    assert 0.91 <= cov <= 0.985      # binomial(200, 0.95): +-3 sigma = +-0.046


def test_the_shipped_curve_gives_the_shipped_default_constants(tmp_path):
    d = np.genfromtxt(DATA, delimiter=";", skip_header=18)
    gauge = 33.0                     # the Marechal specimen (SOURCE.md): 33 mm, 6 x 3 mm
    path = _write(tmp_path / "eco.csv", d[:, 3] * gauge, d[:, 4] * A0)   # MPa * mm^2 = N
    cal = calibrate_coupon(path, gauge_mm=gauge)
    m = MATERIALS[DEFAULT_MATERIAL]
    assert cal.material.model == m.model
    assert cal.material.c == pytest.approx(m.c, rel=0.01)
    assert cal.material.shape == pytest.approx(m.shape, rel=0.01)
    assert cal.mu0_kpa == pytest.approx(m.mu0, rel=0.01)
    assert cal.material.max_stretch == pytest.approx(m.max_stretch)
    assert any("force <= 0" in n for n in cal.data.notes)     # the load-cell offset row


def test_mass_column_is_grams_under_gravity(tmp_path):
    lam = np.linspace(1.1, 2.0, 10)
    F = 0.03 * A0 * (lam - lam ** -2)
    p1 = _write(tmp_path / "f.csv", (lam - 1) * 25, F)
    p2 = _write(tmp_path / "m.csv", (lam - 1) * 25, F / 9.80665e-3, col="mass_g")
    a = calibrate_coupon(p1).fits["neo-hookean"].mu0_kpa
    b = calibrate_coupon(p2).fits["neo-hookean"].mu0_kpa
    assert a == pytest.approx(30.0, rel=1e-9) and b == pytest.approx(a, rel=1e-12)


def test_short_range_says_c30_is_not_constrained(tmp_path):
    cal = calibrate_coupon(_nh_coupon(tmp_path / "c.csv", seed=3, max_strain=0.5))
    notes = " ".join(cal.fits["yeoh"].notes)
    assert "not constrained" in notes or "stability bound" in notes
    assert len(cal.fits["yeoh"].material.c) < 3
    assert any("reach 50 %" in n for n in cal.notes)


@pytest.mark.parametrize("text, what", [
    ("extension,force_n\n1,2\n", "missing column extension_mm"),
    ("extension_mm,load\n1,2\n", "missing column force_n"),
    ("extension_mm,force_n\n" + "".join(f"{i},{0.01 * i}\n" for i in range(1, 8))
     + "x,0.2\n", "line 9: extension_mm = 'x' is not a number"),
    ("extension_mm,force_n\n1,0.01\n2,0.02\n", "too few points: 2"),
    ("extension_mm,force_n\n" + "".join(f"{i},{0.01 * i}\n" for i in range(1, 8))
     + "-1,0.0\n", "extension_mm = -1 is negative"),
    ("extension_mm,force_n\n" + "".join(f"{i},{0.01 * i}\n" for i in range(1, 8))
     + "8,0.02\n9,0.09\n", "non-monotone"),
    ("extension_mm,force_n\n" + "".join(f"{i},{100.0 * i}\n" for i in range(1, 8)),
     "units look wrong"),
    ("extension_mm,force_n\n" + "".join(f"{i},{1e-6 * i}\n" for i in range(1, 8)),
     "units look wrong"),
    ("", "empty file"),
])
def test_bad_csv_is_one_line_and_nonzero_exit(tmp_path, text, what):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(CalibrationError) as exc:
        calibrate_coupon(str(path))
    assert what in str(exc.value) and "\n" not in str(exc.value)
    res = CliRunner().invoke(main, ["calibrate", "coupon", str(path)])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1 and what in res.output


def test_cli_json_and_material_toml_round_trip_through_simulate(tmp_path):
    csv_path = _nh_coupon(tmp_path / "c.csv", seed=5, max_strain=1.5)
    out = tmp_path / "material.toml"
    res = CliRunner().invoke(main, ["calibrate", "coupon", csv_path, "--json", "--out",
                                    str(out)])
    assert res.exit_code == 0, res.output
    data = json.loads(res.output)
    assert data["mu0_kpa"] == pytest.approx(30.0, rel=0.03) and data["out"] == str(out)
    assert data["points"] == 20 and data["strain_range_percent"][1] == pytest.approx(150.0)
    assert set(data["fits"]) >= {"neo-hookean", "ogden2"}
    mat = load_material(str(out))
    assert mat.mu0 == pytest.approx(data["mu0_kpa"], rel=1e-12)
    args = ["simulate", "--R", "20", "--volume", "0.5", "--mesh-size", "1.5", "--json"]
    res = CliRunner().invoke(main, args + ["--material", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    via_file = json.loads(res.stdout.strip().splitlines()[-1])
    from moldgen.simulate.run import simulate
    from moldgen.spec.designspec import DesignSpec

    direct = simulate(DesignSpec(R=20), volumes=[0.5], h=1.5, material=mat).to_dict()
    assert via_file["material"] == direct["material"]
    for a, b in zip(via_file["steps"], direct["steps"]):
        assert a["pressure_kpa"] == pytest.approx(b["pressure_kpa"], rel=1e-12)
        assert a["phi_deg"] == pytest.approx(b["phi_deg"], rel=1e-12)


def test_cli_table_and_help(tmp_path):
    res = CliRunner().invoke(main, ["calibrate", "coupon", _nh_coupon(tmp_path / "c.csv", 7)])
    assert res.exit_code == 0 and "mu0 = " in res.output and "95 %" in res.output
    h = CliRunner().invoke(main, ["calibrate", "coupon", "--help"])
    assert "--gauge-mm" in h.output and "25" in h.output


def test_bad_material_option_is_one_line(tmp_path):
    res = CliRunner().invoke(main, ["simulate", "--R", "20", "--volume", "0.5",
                                    "--material", "ecoflex-99"])
    assert res.exit_code != 0 and "--material" in res.output
    assert len(res.output.strip().splitlines()) == 1


@pytest.mark.parametrize("factor", [102.0, 1 / 102.0])
def test_grams_and_newtons_swapped_are_caught(tmp_path, factor):
    # an Ecoflex 00-50-like coupon (mu 19 kPa) with its forces x 102 (grams written as
    # newtons) or / 102 (newtons written as grams): the implied mu0 leaves the silicone range
    good = _nh_coupon(tmp_path / "good.csv", seed=3, mu_kpa=19.0)
    assert calibrate_coupon(good).fits  # the right units pass
    rows = Path(good).read_text().splitlines()
    scaled = [rows[0]] + [f"{e},{float(f) * factor!r}" for e, f in
                          (r.split(",") for r in rows[1:])]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(scaled) + "\n")
    with pytest.raises(CalibrationError, match="units look wrong"):
        calibrate_coupon(str(bad))
