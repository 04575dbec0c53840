import functools
"""Predictions outside linear small-deflection plate theory are flagged, not hidden."""

import math

from moldgen.model import predict
from moldgen.model.api import DOME_HEIGHT_WARN_FRACTION, SMALL_SLOPE_WARN_RAD
from moldgen.spec.designspec import DesignSpec as _DesignSpec

#: The paper's construction (no sheet in the strain-limiting layer): these tests check the
#: plate models' mathematics against the two-ply closed forms; tests/test_construction.py
#: checks the stack with a sheet.
DesignSpec = functools.partial(_DesignSpec, strain_limiter="none")


def _flags(spec):
    p = predict(spec)
    return p, [w for w in p.warnings if "dome height" in w], [w for w in p.warnings if "rim slope" in w]


def test_paper_swimmer_is_inside_the_linear_range():
    p, height, slope = _flags(DesignSpec(theta=-1.5))
    assert p.dome_height_mm < DOME_HEIGHT_WARN_FRACTION * (9 + 1)
    assert not height and not slope


def test_large_thin_plate_is_flagged_invalid_not_shown():
    p, height, slope = _flags(DesignSpec(R=80, h_s=6, h_c=3))
    assert p.dome_height_mm > DOME_HEIGHT_WARN_FRACTION * (6 + 1)
    assert math.radians(p.phi_deg) > SMALL_SLOPE_WARN_RAD
    # far outside the composite tier's 5 % band: flagged as invalid (no number shown), which
    # outranks the indicative-range warnings
    assert not p.valid("composite") and not height and not slope


def test_flag_threshold_follows_the_reported_model():
    # pick a strain at which only the thin-film model exceeds the height threshold
    base = DesignSpec(theta=0.0)
    p = predict(base)
    limit = DOME_HEIGHT_WARN_FRACTION * (base.h_s + base.h_f)
    s = base.strain * limit / (0.5 * (p.dome_height_mm_thin + p.dome_height_mm_composite))
    import dataclasses
    thin = predict(dataclasses.replace(base, strain=s, model="thin"))
    comp = predict(dataclasses.replace(base, strain=s, model="composite"))
    assert any("dome height" in w for w in thin.warnings)
    assert not any("dome height" in w for w in comp.warnings)
