"""Segment counts from a chord tolerance; area-equal polygons."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from moldgen.geometry import tessellation as T


@given(r=st.floats(0.5, 200.0), tol=st.floats(0.001, 1.0))
@settings(max_examples=200, deadline=None)
def test_segments_meet_tolerance(r, tol):
    n = T.circle_segments(r, tol)
    assert n >= T.MIN_SEGMENTS
    # the plain sagitta is within tol, the area-equal polygon deviates even less
    if n > T.MIN_SEGMENTS:
        assert r * (1 - math.cos(math.pi / n)) <= tol * (1 + 1e-9)
        # and n is the smallest such count
        assert r * (1 - math.cos(math.pi / (n - 1))) > tol * (1 - 1e-9)
    assert T.max_deviation(r, n) <= T.max_deviation(r, n, area_equal=False) + 1e-12


@pytest.mark.parametrize("r", [1.0, 10.0, 38.0, 110.0])
@pytest.mark.parametrize("tol", [0.01, 0.05, 0.5])
def test_area_equal_polygon(r, tol):
    poly = T.circle_polygon(r, tol)
    assert T.polygon_area(poly) == pytest.approx(math.pi * r * r, rel=1e-12)
    n = len(poly)
    assert T.max_deviation(r, n) <= tol
    if n >= 32:  # fine polygons: vertices r a^2/12 outside, i.e. ~2/3 of the plain sagitta
        assert T.max_deviation(r, n) <= 0.7 * tol


def test_ellipse_area():
    poly = T.ellipse_polygon(10.0, 4.0, 0.05)
    assert T.polygon_area(poly) == pytest.approx(math.pi * 40.0, rel=1e-4)


def test_rejects_nonpositive():
    with pytest.raises(ValueError):
        T.circle_segments(0.0, 0.05)
