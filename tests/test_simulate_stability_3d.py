"""The independent 3-D benchmark of issue 24 (benchmarks/stability_3d.py): a quarter of the
swimmer's section revolved into Q2 hexahedra (mirror conditions of an n = 2 field), the same
material, sheet law and follower pressure in Cartesian 3-D, with a small cos(2 theta) body
force as the imperfection. Its Southwell estimate of the n = 2 critical pressure against the
section FE's harmonic prediction on the same section grid: within 20 % (slow: ~2 min)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


def _model(tau=1e-5, petals=0):
    import stability_3d as b

    from moldgen.simulate.material import load_material
    from moldgen.simulate.section import section_from_spec
    from moldgen.spec.designspec import load_template

    sec = section_from_spec(load_template("swimmer", sheet_petals=petals))
    return sec, b.Model3D(sec, load_material("marechal-ogden2"), h=5.0, sectors=2, tau=tau,
                          petals=petals, per_petal=1)


@pytest.mark.parametrize("petals", [0, 8])
def test_3d_model_tangent_and_volume(petals):
    """The 3-D residual's derivative (central differences, with the pressure and the sheet)
    equals its tangent, and the quarter's channel volume is the rings' (to the Q2 geometry);
    for the petal sheet too (gores without membrane beyond the root)."""
    sec, m = _model(petals=petals)
    assert 4 * m.channel_volume(np.zeros(m.nu)) == pytest.approx(sec.ring_volume_ml() * 1000,
                                                                rel=2e-3)
    rng = np.random.default_rng(0)
    x = np.zeros(m.nu + m.np_)
    x[: m.nu] = 1e-3 * rng.standard_normal(m.nu)
    x[m.D] = 0.0
    _, K = m.assemble(x, 1.0)
    v = np.zeros_like(x)
    v[m.free] = rng.standard_normal(len(m.free))
    e = 1e-6
    fd = (m.assemble(x + e * v, 1.0)[0] - m.assemble(x - e * v, 1.0)[0])[m.free] / (2 * e)
    an = K @ v[m.free]
    assert np.linalg.norm(fd - an) <= 1e-5 * np.linalg.norm(an)
    assert np.allclose(m.assemble(x, 1.0, tangent=False), m.assemble(x, 1.0)[0])


def test_3d_petal_sheet_layout():
    """The 8 petals' gores lie on the quarter's mirror planes (0 and 90 deg) and at 45 deg, as
    moldgen.fabrication.outline cuts them; the membrane is missing only there, beyond the root radius."""
    import math

    import stability_3d as b

    sec, m = _model(petals=8)
    theta, S, cols = b.gore_layout(sec, 8, per_petal=1)
    assert (S, cols) == (5, [0, 2, 4])
    d = math.radians(b.GORE_MIN_DEG)
    assert [float(theta(j, 20.0)) for j in range(S + 1)] == pytest.approx(
        [0, d, math.pi / 4 - d, math.pi / 4 + d, math.pi / 2 - d, math.pi / 2])
    # at the rim the column is the cut gore (3.6 mm wide on the swimmer)
    from moldgen.geometry.volumes import petal_gore_width

    w = petal_gore_width(sec.R, sec.sheet_petal_radius, sec.R, 8)
    assert float(theta(1, sec.R)) == pytest.approx(0.5 * w / sec.R)
    X, W = m._fs["X"], m._fs["W"]
    r = np.hypot(X[0], X[1])
    th = np.arctan2(X[1], X[0])
    gore = np.min(np.abs(th[..., None] - np.array([0, math.pi / 4, math.pi / 2])), axis=-1)
    assert np.all(W[r <= sec.sheet_petal_radius] > 0)
    assert np.all(W[(r > sec.sheet_petal_radius) & (gore < 0.9 * d)] == 0)
    assert np.all(W[gore > 1.1 * math.radians(2.8)] > 0)           # the petals: all there


@pytest.mark.slow
def test_3d_departs_at_the_predicted_critical_pressure(monkeypatch):
    import stability_3d as b

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    Pc, Pc3, rows = b.main(["--h", "5", "--sectors", "2", "--steps", "6", "--petals", "0"])
    amp = [a for _, a, _ in rows]
    assert amp[-1] > 5 * amp[0]            # it departs: the n = 2 amplitude grows sharply
    assert Pc3 == pytest.approx(Pc, rel=0.2)


@pytest.mark.slow
def test_3d_unreinforced_does_not_depart(monkeypatch):
    """No critical point predicted for the unreinforced swimmer: the 3-D amplitude does not
    grow up to 6 kPa (0.83 of its envelope's end)."""
    import stability_3d as b

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    Pc, Pc3, rows = b.main(["--h", "5", "--sectors", "2", "--steps", "8", "--strain-limiter",
                            "none", "--pmax", "6"])
    amp = [a for _, a, _ in rows]
    assert Pc is None and max(amp) <= 1.5 * amp[0]
