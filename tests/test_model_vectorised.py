"""predict_many: the vectorised closed form over designs (inverse design uses it)."""

from __future__ import annotations

import functools

import time

import numpy as np
import pytest

from moldgen.errors import SpecError
from moldgen.model import ManyPrediction, predict, predict_many
from moldgen.model.vectorised import sheet_args
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")

KEYS = [f"{q}_{m}" for q in ("phi_deg", "dome_height_mm", "cavity_volume_ml")
        for m in ("thin", "composite")]


@pytest.mark.parametrize("limiter", ["none", "paper"])
@pytest.mark.parametrize("profile", ["calibrated", "uniform"])
def test_matches_scalar_predict(profile, limiter):
    rng = np.random.default_rng(3)
    n = 40
    kw = dict(R=rng.uniform(5, 200, n), rin=np.concatenate(([0.0, 1e-9, 1 - 1e-6],
                                                             rng.uniform(0, 0.95, n - 3))),
              h_s=rng.uniform(3, 20, n), h_f=rng.uniform(0.2 if limiter == "none" else 0.5, 5, n),
              theta=rng.uniform(-6, 8, n), strain=rng.uniform(0.01, 0.4, n),
              nu=rng.uniform(0, 0.5, n), E_f=rng.uniform(10, 500, n), E_s=rng.uniform(10, 500, n))
    sheet = sheet_args(DesignSpec(strain_limiter=limiter))
    many = predict_many(**kw, **sheet, profile=profile)
    for i in range(n):
        spec = DesignSpec(R=kw["R"][i], rin=kw["rin"][i], h_s=kw["h_s"][i], h_f=kw["h_f"][i],
                          h_c=kw["h_s"][i] / 2, theta=kw["theta"][i], strain=kw["strain"][i],
                          nu=kw["nu"][i], E_f=kw["E_f"][i], E_s=kw["E_s"][i], profile=profile,
                          strain_limiter=limiter)
        p = predict(spec)
        for key in KEYS:
            # 1e-9 covers the R_in/R = 1 - 1e-6 design, whose calibrated peak position is
            # rounded differently by the two paths (x_p vs rho * (1 - x0)); elsewhere ~1e-15
            rel = 1e-9 if kw["rin"][i] > 0.999 else 1e-13
            assert getattr(many, key)[i] == pytest.approx(getattr(p, key), rel=rel), (i, key)
        if profile == "calibrated":
            assert many.peak_r_over_R[i] == pytest.approx(p.peak_r_over_R, rel=1e-12)
            lo, hi = -1.5, 3.0
            assert many.outside_calibration[i] == (not lo <= kw["theta"][i] <= hi)


def test_broadcasting_grid():
    theta = np.linspace(-1.5, 3, 10)[:, None, None]
    hf = np.array([0.5, 1.0, 2.0])[None, :, None]
    rin = np.linspace(0, 0.8, 5)[None, None, :]
    m = predict_many(theta=theta, h_f=hf, rin=rin)
    assert isinstance(m, ManyPrediction)
    for key in KEYS:
        assert getattr(m, key).shape == (10, 3, 5)
    assert m.get("phi_deg", "thin").shape == (10, 3, 5)
    # a scalar call returns 0-d arrays
    s = predict_many()
    assert s.phi_deg_composite.shape == ()
    assert float(s.phi_deg_composite) == pytest.approx(
        predict(_DesignSpec()).phi_deg_composite)   # the default construction


def test_validation_names_parameter():
    with pytest.raises(SpecError, match="--rin"):
        predict_many(rin=[0.2, 1.2])
    with pytest.raises(SpecError, match="--hf"):
        predict_many(h_f=np.array([1.0, -1.0]))
    with pytest.raises(SpecError, match="--R"):
        predict_many(R=np.nan)
    with pytest.raises(SpecError, match="profile"):
        predict_many(profile="paper-s1")
    predict_many(rin=[0.2, 1.2], validate=False)  # the caller's responsibility


def test_throughput_floor():
    """A loose floor that only catches a Python loop sneaking in (the measured throughput is
    in docs/paper-reproduction.md and the issue's closing note)."""
    n = 200_000
    rng = np.random.default_rng(0)
    kw = dict(R=rng.uniform(10, 100, n), rin=rng.uniform(0, 0.9, n),
              theta=rng.uniform(-1.5, 3, n), h_f=rng.uniform(0.5, 4, n))
    predict_many(**kw, validate=False)
    t0 = time.perf_counter()
    predict_many(**kw, validate=False)
    rate = n / (time.perf_counter() - t0)
    assert rate > 1e5, f"{rate:.3g} designs/s"
