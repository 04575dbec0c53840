"""The spec-only doming-direction rule against the section FE (an independent computation):
on each side of the rule's thresholds the sign of the simulated rim slope phi at a small
pressure agrees with what the rule says."""

from __future__ import annotations

import dataclasses

import pytest

from moldgen import constants as C
from moldgen.model import predict
from moldgen.model.direction import (DOMING_SKIN_RATIO_MARGINAL, DOMING_SKIN_RATIO_OPPOSITE,
                                        doming_warning, skin_ratio)
from moldgen.spec.designspec import load_template

#: The paper's construction (no sheet): the rule's thresholds were set on it; with the
#: default sheet the floor is ~1200 x the roof (test_default_sheet_makes_the_floor_the_stiff_skin)
SWIMMER = load_template("swimmer", strain_limiter="none")
E = SWIMMER.E_s


def _phi_fe(spec) -> float:
    """Simulated phi at 1 kPa (linear range), coarse 1.5 mm mesh: the sign is what is compared."""
    from moldgen.simulate.run import simulate

    sim = simulate(spec, pressures=[1.0], h=1.5)
    assert sim.stopped is None
    return sim.steps[-1].phi_deg


@pytest.mark.parametrize("changes, opposite", [
    ({}, True),                          # the moulds as built: rho = 0.25
    ({"h_c": 7.0}, True),                # taller channel, 2 mm roof: rho = 0.5
    ({"R": 20.0, "h_f": 2.0}, True),     # rho = 0.5
    ({"E_f": 12 * E}, False),            # 12x stiffer strain-limiting layer: rho = 2.18
    ({"R": 20.0, "E_f": 12 * E}, False),  # rho = 2.18 (the R = 20 crossing is the largest)
])
def test_rule_agrees_with_the_section_fe(changes, opposite):
    spec = dataclasses.replace(SWIMMER, **changes)
    rho = skin_ratio(spec)
    warn = doming_warning(spec)
    phi = _phi_fe(spec)
    if opposite:
        assert rho < DOMING_SKIN_RATIO_OPPOSITE and "OPPOSITE" in warn
        assert phi < 0, (changes, rho, phi)
    else:
        assert rho >= DOMING_SKIN_RATIO_MARGINAL and warn is None
        assert phi > 0, (changes, rho, phi)


def test_ratio_is_the_as_built_floor_over_the_roof():
    # floor poured h_f - film (E_f) + film (E_s); roof h_s - h_c (E_s)
    spec = dataclasses.replace(SWIMMER, E_f=3 * E, h_f=2.0)
    expected = (3 * (2.0 - C.BOND_FILM_MM) + C.BOND_FILM_MM) / (spec.h_s - spec.h_c)
    assert skin_ratio(spec) == pytest.approx(expected, rel=1e-12)


def test_marginal_band_says_run_simulate():
    spec = dataclasses.replace(SWIMMER, h_f=4.0)  # rho = 1.0, inside the band
    assert DOMING_SKIN_RATIO_OPPOSITE <= skin_ratio(spec) < DOMING_SKIN_RATIO_MARGINAL
    warn = doming_warning(spec)
    assert "OPPOSITE" not in warn and "moldgen simulate" in warn


def test_warning_reaches_predict():
    assert any("OPPOSITE" in w for w in predict(SWIMMER).warnings)
    stiff = dataclasses.replace(SWIMMER, E_f=12 * E)
    assert not any("section FE" in w for w in predict(stiff).warnings)


def test_build_summary_prints_the_warnings(tmp_path):
    from moldgen.cli.build import summary

    warn = doming_warning(SWIMMER)
    text = summary({"name": "swimmer", "build_s": 1.0, "parts": {}, "warnings": [warn]}, tmp_path)
    assert f"warning: {warn}" in text.splitlines()


def test_default_sheet_makes_the_floor_the_stiff_skin():
    for name in ("swimmer", "adhesion", "gripper"):
        spec = load_template(name)
        assert skin_ratio(spec) > 100 * DOMING_SKIN_RATIO_MARGINAL
        assert doming_warning(spec) is None
        assert not any("OPPOSITE" in w for w in predict(spec).warnings)
