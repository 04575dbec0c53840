"""Strain profiles (moldgen.spec.profiles): the paper's printed fits, calibrated, uniform, CSV."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from moldgen.spec import profiles as P
from moldgen.errors import MoldgenError, ProfileError

DATA = Path(__file__).parent / "data"

# The fits exactly as printed in the Supporting Information (r in mm, R = 38 mm).
PRINTED = {
    ("paper-s1", 1.5): (0.5, lambda r: 0.0105 * r, lambda r: -0.0105 * r + 0.4),
    ("paper-s1", 0.0): (0.7, lambda r: 0.00752 * r, lambda r: -0.0175 * r + 0.667),
    ("paper-s1", -1.5): (0.85, lambda r: 0.00619 * r, lambda r: -0.0351 * r + 1.333),
    ("paper-s3", 3.0): (0.2, lambda r: 0.0263 * r, lambda r: -0.00658 * r + 0.25),
    ("paper-s3", 1.5): (0.5, lambda r: 0.0105 * r, lambda r: -0.0105 * r + 0.4),
    ("paper-s3", 0.0): (0.7, lambda r: 0.00752 * r, lambda r: -0.0175 * r + 0.667),
}


@pytest.mark.parametrize("key", sorted(PRINTED))
def test_paper_fits_exactly_as_printed(key):
    name, theta = key
    brk, inner, outer = PRINTED[key]
    prof = P.paper_fit(name, theta)
    r = np.linspace(0.0, 38.0, 77)
    expected = np.where(r <= brk * 38.0, inner(r), outer(r))
    np.testing.assert_allclose(prof(r / 38.0), expected, rtol=1e-13, atol=1e-15)
    # the small jump at the breakpoint is kept as printed (left: inner fit, right: outer fit)
    rb = brk * 38.0
    assert prof.e1[0] == pytest.approx(inner(rb), abs=1e-15)
    assert prof.e0[1] == pytest.approx(outer(rb), abs=1e-15)


def test_paper_fit_scales_with_R():
    """Stored as a function of r/R (slopes x 38 mm): the theta = -1.5 fit is 0.23522 x."""
    (_, _, c0, c1), (_, _, d0, d1) = P.paper_fit("paper-s1", -1.5).linear_coefficients()
    assert (c0, c1) == pytest.approx((0.0, 0.00619 * 38))
    assert (d0, d1) == pytest.approx((1.333, -0.0351 * 38))


@pytest.mark.parametrize("name,theta", [("paper-s1", 3.0), ("paper-s3", -1.5), ("paper-s1", 0.1)])
def test_paper_fit_wrong_theta(name, theta):
    with pytest.raises(ProfileError) as exc:
        P.paper_fit(name, theta)
    msg = str(exc.value)
    assert "--theta" in msg and "allowed" in msg and "\n" not in msg
    allowed = "-1.5, 0, 1.5" if name == "paper-s1" else "0, 1.5, 3"
    assert allowed in msg


def test_paper_fit_theta_tolerance():
    assert P.paper_fit("paper-s1", -1.5 + 1e-10).name == "paper-s1"
    with pytest.raises(ProfileError):
        P.paper_fit("paper-s1", -1.5 + 1e-6)


@pytest.mark.parametrize("theta,rho", [(-1.5, 0.85), (0.0, 0.7), (1.5, 0.5), (3.0, 0.2),
                                       (0.75, 0.6), (-0.75, 0.775), (2.25, 0.35)])
def test_calibrated_peak_positions(theta, rho):
    prof = P.calibrated(theta, 0.2)
    assert prof.peak_r_over_R == pytest.approx(rho, abs=1e-15)
    assert prof(0.0) == 0.0 and prof(1.0) == 0.0
    assert float(prof(rho)) == pytest.approx(0.2)
    assert prof.warnings == ()


@pytest.mark.parametrize("theta,rho", [(-2.0, 0.9), (-3.0, 1.0), (-10.0, 1.0), (3.5, 0.1),
                                       (4.0, 0.0), (20.0, 0.0)])
def test_calibrated_extrapolation_warns_and_clamps(theta, rho):
    prof = P.calibrated(theta, 0.3)
    assert prof.peak_r_over_R == pytest.approx(rho, abs=1e-12)
    assert len(prof.warnings) == 1 and "outside the calibrated range" in prof.warnings[0]
    # the clamped triangle is still a valid profile: peak 0.3 at the edge
    assert float(np.max(np.concatenate((prof.e0, prof.e1)))) == pytest.approx(0.3)


def test_calibrated_vectorised_peak_position():
    rho, out = P.peak_position(np.array([-3.0, -1.5, 0.75, 3.0, 4.0]))
    np.testing.assert_allclose(rho, [1.0, 0.85, 0.6, 0.2, 0.0], atol=1e-15)
    assert out.tolist() == [True, False, False, False, True]


def test_calibrated_annulus_maps_triangle_onto_layer():
    rin = 0.5
    prof = P.calibrated(0.0, 0.2, rin)
    assert prof.peak_r_over_R == pytest.approx(rin + 0.7 * (1 - rin))
    assert float(prof(rin)) == 0.0 and float(prof(1.0)) == 0.0
    h, e0, e1 = prof.segments(rin)
    assert h.sum() == pytest.approx(1 - rin)
    assert e0.tolist() == [0.0, 0.2] and e1.tolist() == [0.2, 0.0]


def test_uniform():
    prof = P.uniform(0.2, 0.3)
    h, e0, e1 = prof.segments(0.3)
    assert h.tolist() == [pytest.approx(0.7)] and e0.tolist() == e1.tolist() == [0.2]


def test_paper_fit_clipped_for_annulus():
    prof = P.paper_fit("paper-s1", 0.0)
    h, e0, e1 = prof.segments(0.35)
    assert h.sum() == pytest.approx(0.65)
    assert e0[0] == pytest.approx(0.00752 * 0.35 * 38)     # value of the fit at r = 0.35 R
    h, e0, e1 = prof.segments(0.8)                          # inner edge beyond the break
    assert len(h) == 1 and e0[0] == pytest.approx(-0.0175 * 0.8 * 38 + 0.667)


def test_profile_for_names():
    assert P.profile_for("calibrated", theta=0, strain=0.2, rin=0).name == "calibrated"
    assert P.profile_for("uniform", theta=0, strain=0.2, rin=0).name == "uniform"
    assert P.profile_for("paper-s3", theta=3, strain=0.2, rin=0).name == "paper-s3"
    with pytest.raises(ProfileError):
        P.profile_for("bogus", theta=0, strain=0.2, rin=0)


# --- CSV ------------------------------------------------------------------------------------
def test_csv_good_table():
    prof = P.from_csv(str(DATA / "profile_table.csv"))
    assert float(prof(0.7)) == pytest.approx(0.21)
    assert float(prof(0.325)) == pytest.approx(0.105)       # linear between rows
    h, e0, e1 = prof.segments(0.0)
    assert len(h) == 5 and h.sum() == pytest.approx(1.0)
    # annulus: clipped to the layer
    h, e0, _ = prof.segments(0.1)
    assert h.sum() == pytest.approx(0.9) and e0[0] == pytest.approx(0.03)


def _write(tmp_path, text, name="p.csv"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


BAD = {
    "nan": ("r_over_R,strain\n0,0\n0.5,nan\n1,0\n", "NaN or infinite"),
    "inf": ("r_over_R,strain\n0,0\n0.5,inf\n1,0\n", "NaN or infinite"),
    "text": ("r_over_R,strain\n0,0\n0.5,abc\n1,0\n", "non-numeric"),
    "unsorted": ("r_over_R,strain\n0,0\n0.6,0.1\n0.5,0.2\n1,0\n", "not sorted"),
    "duplicate": ("r_over_R,strain\n0,0\n0.5,0.1\n0.5,0.2\n1,0\n", "duplicate"),
    "outside": ("r_over_R,strain\n0,0\n0.5,0.1\n1.2,0\n", "outside [0, 1]"),
    "negative_r": ("r_over_R,strain\n-0.1,0\n0.5,0.1\n1,0\n", "outside [0, 1]"),
    "one_row": ("r_over_R,strain\n0,0.1\n", "at least 2"),
    "no_rows": ("r_over_R,strain\n", "at least 2"),
    "empty": ("", "empty file"),
    "columns": ("r,eps\n0,0\n1,0\n", "missing column"),
    "no_header": ("0,0\n1,0\n", "missing column"),
    "short_row": ("r_over_R,strain\n0,0\n0.5\n1,0\n", "columns"),
    "not_covering_rim": ("r_over_R,strain\n0,0\n0.9,0.1\n", "cover"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_csv_errors(tmp_path, case):
    text, needle = BAD[case]
    path = _write(tmp_path, text)
    with pytest.raises(ProfileError) as exc:
        P.from_csv(path)
    msg = str(exc.value)
    assert needle in msg, msg
    assert path in msg and "\n" not in msg
    assert isinstance(exc.value, MoldgenError)


def test_csv_missing_file(tmp_path):
    path = str(tmp_path / "missing.csv")
    with pytest.raises(ProfileError, match="file not found") as exc:
        P.from_csv(path)
    assert path in str(exc.value)


def test_csv_must_cover_annulus_layer(tmp_path):
    path = _write(tmp_path, "r_over_R,strain\n0.5,0.1\n1,0\n")
    P.from_csv(path, rin=0.5)                      # exactly the layer: fine
    P.from_csv(path, rin=0.7)
    with pytest.raises(ProfileError, match="cover"):
        P.from_csv(path, rin=0.3)


def test_csv_header_with_extra_columns_and_bom(tmp_path):
    path = _write(tmp_path, "\ufeffnote,strain,r_over_R\na,0,0\nb,0.2,0.5\nc,0,1\n")
    prof = P.from_csv(path)
    assert float(prof(0.25)) == pytest.approx(0.1)


def test_profile_rejects_malformed():
    with pytest.raises(ProfileError):
        P.Profile("x", np.array([0.0, 0.5, 0.4]), np.zeros(2), np.zeros(2))
    with pytest.raises(ProfileError):
        P.Profile("x", np.array([0.0, 1.0]), np.array([np.nan]), np.zeros(1))
