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


def _model(tau=1e-5):
    import stability_3d as b

    from moldgen.simulate.material import load_material
    from moldgen.simulate.section import section_from_spec
    from moldgen.spec.designspec import load_template

    sec = section_from_spec(load_template("swimmer"))
    return sec, b.Model3D(sec, load_material("marechal-ogden2"), h=5.0, sectors=2, tau=tau)


def test_3d_model_tangent_and_volume():
    """The 3-D residual's derivative (central differences, with the pressure and the sheet)
    equals its tangent, and the quarter's channel volume is the rings' (to the Q2 geometry)."""
    sec, m = _model()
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


@pytest.mark.slow
def test_3d_departs_at_the_predicted_critical_pressure(monkeypatch):
    import stability_3d as b

    monkeypatch.setenv("MOLDGEN_CACHE_DIR", "off")
    Pc, Pc3, rows = b.main(["--h", "5", "--sectors", "2", "--steps", "6"])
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
