"""Casting sheet (moldgen.fabrication.casting): amounts, pot-life plan, cure/bond and the PLA heat warning."""

from __future__ import annotations

import json
import math

import pytest

from moldgen import constants as C
from moldgen.fabrication.casting import (CASTING_MIN_BATCH_G, CASTING_WASTE_FACTOR, HDT_C, bond_area_mm2,
                             casting_sheet)
from moldgen.errors import MoldgenError
from moldgen.spec.designspec import DesignSpec


@pytest.fixture
def gripper():
    return DesignSpec(R=38.0, rin=0.5, name="gripper")


def test_amounts_per_layer(gripper):
    md, d = casting_sheet(gripper, {"top": 25_000.0, "bottom": 3_400.0})
    layers = {L["layer"]: L for L in d["layers"]}
    assert set(layers) == {"top", "bottom", "bond"}
    top = layers["top"]
    assert top["silicone_g"] == pytest.approx(25.0 * C.ECOFLEX_0050_DENSITY_G_CM3, abs=0.01)
    assert top["mix_g"] >= top["silicone_g"] * CASTING_WASTE_FACTOR
    assert top["mix_g"] - top["silicone_g"] * CASTING_WASTE_FACTOR < 0.5
    for L in d["layers"]:  # 1A:1B by weight
        assert L["part_a_g"] == L["part_b_g"] == pytest.approx(L["mix_g"] / 2)
        assert L["mix_g"] >= CASTING_MIN_BATCH_G
    bond = layers["bond"]
    # the default construction pours the film over a paper sheet cut 0.5 mm inside the nest
    # wall (R + 0.3 mm less the draft over the film) and outside the core (R_in - 0.3 mm, ditto)
    td = math.tan(math.radians(gripper.draft))
    r_out = gripper.R + 0.3 - 0.3 * td - 0.5
    r_hole = gripper.R_in - 0.3 + 0.3 * td + 0.5
    sheet_mm3 = math.pi * (r_out ** 2 - r_hole ** 2) * 0.1
    assert bond["volume_mm3"] == pytest.approx(
        bond_area_mm2(gripper) * C.BOND_FILM_MM - sheet_mm3, abs=0.1)
    assert bond["label"].startswith("Bond film over the sheet")
    assert bond["min_batch_applied"]
    assert d["mix_ratio"] == "1A:1B by weight"
    assert d["total_part_a_g"] + d["total_part_b_g"] == pytest.approx(d["total_mix_g"])
    json.dumps(d)  # JSON-ready
    assert "| Top (channelled) layer | 25.00 |" in md
    assert "1A:1B by weight" in md


def test_bond_area_of_disk_and_annulus():
    assert bond_area_mm2(DesignSpec(R=10.0)) == pytest.approx(math.pi * 100)
    s = DesignSpec(R=10.0, rin=0.5, bond_margin=2.0)
    assert bond_area_mm2(s) == pytest.approx(math.pi * (144 - 25))


def test_paper_cure_bond_and_heat_warning(gripper):
    md, d = casting_sheet(gripper, {"top": 25_000.0, "bottom": 3_400.0})
    assert (d["cure"]["paper_c"], d["cure"]["paper_h"]) == (70.0, 2.0)
    assert (d["bond"]["paper_c"], d["bond"]["paper_h"]) == (70.0, 1.0)
    heat = d["warnings"][0]
    assert "70 C" in heat and "PLA" in heat and "heat-deflection" in heat
    assert "room temperature" in heat and "approximate" in heat
    for mat in ("ABS", "ASA", "PETG"):
        assert mat in heat
    assert HDT_C["PLA"][1] < 70.0 < HDT_C["ABS"][0]
    assert "**Warning:**" in md and "70 C for 2 h" in md and "70 C for 1 h" in md
    assert "Degas" in md and "tube" in md and "seal" in md
    assert f"{gripper.tube_od:g} mm OD tube" in md


def test_small_pour_fits_one_batch(gripper):
    _, d = casting_sheet(gripper, {"top": 25_000.0, "bottom": 3_400.0})
    first = d["batches"][0]
    assert first["layers"] == ["top", "bottom"] and first["fits_pot_life"]
    assert first["working_min"] <= C.ECOFLEX_0050_POT_LIFE_MIN
    assert d["batches"][-1]["layers"] == ["bond"]
    assert len(d["warnings"]) == 1  # only the heat warning


def test_large_pour_is_split_and_warned():
    big = DesignSpec(R=150.0, h_s=20.0, h_c=10.0, name="big")
    md, d = casting_sheet(big, {"top": 800_000.0, "bottom": 70_000.0})
    assert [b["layers"] for b in d["batches"]] == [["top"], ["bottom"], ["bond"]]
    assert not d["batches"][0]["fits_pot_life"]
    text = " ".join(d["warnings"])
    assert "pot life" in text and "one batch per layer" in text
    assert "**NO**" in md and "Other warnings" in md


@pytest.mark.parametrize("vols", [{"top": 1.0}, {"bottom": 1.0}, {"top": -1, "bottom": 1},
                                  {"top": float("nan"), "bottom": 1.0}])
def test_bad_volumes_raise(gripper, vols):
    with pytest.raises(MoldgenError):
        casting_sheet(gripper, vols)


def test_bond_film_without_a_sheet_is_the_whole_film():
    """``--strain-limiter none``: the paper as written, the film the bottom layer's area x
    BOND_FILM_MM, one batch after both layers have cured, no timing table."""
    spec = DesignSpec(R=38.0, rin=0.5, name="g", strain_limiter="none")
    md, d = casting_sheet(spec, {"top": 25_000.0, "bottom": 3_400.0})
    bond = {L["layer"]: L for L in d["layers"]}["bond"]
    assert bond["volume_mm3"] == pytest.approx(bond_area_mm2(spec) * C.BOND_FILM_MM, abs=0.1)
    assert bond["label"] == "Bond film (glues the layers)"
    assert d["batches"][-1]["after"] == "the layers have cured"
    assert "film_timeline" not in d and "timing" not in md


def test_film_over_the_sheet_fits_the_pot_life(gripper):
    _, d = casting_sheet(gripper, {"top": 25_000.0, "bottom": 3_400.0})
    ft = d["film_timeline"]
    ends = [s["end_min"] for s in ft["steps"]]
    assert ends == sorted(ends) and ft["total_min"] == ends[-1]
    assert all(a["end_min"] == b["start_min"] for a, b in zip(ft["steps"], ft["steps"][1:]))
    assert ft["fits_pot_life"] and ft["total_min"] <= C.ECOFLEX_0050_POT_LIFE_MIN
    assert d["batches"][-1]["working_min"] == pytest.approx(ft["total_min"])
    assert "sheet" in d["batches"][-1]["after"]


def test_coupon_pours_with_the_layers(gripper):
    _, d = casting_sheet(gripper, {"top": 25_000.0, "bottom": 3_400.0, "coupon": 4_700.0})
    assert d["batches"][0]["layers"] == ["top", "bottom", "coupon"]
    coupon = {L["layer"]: L for L in d["layers"]}["coupon"]
    assert coupon["silicone_g"] == pytest.approx(4.7 * C.ECOFLEX_0050_DENSITY_G_CM3, abs=0.01)
    big = DesignSpec(R=150.0, h_s=20.0, h_c=10.0, name="big")
    _, d = casting_sheet(big, {"top": 800_000.0, "bottom": 70_000.0, "coupon": 4_700.0})
    assert [b["layers"] for b in d["batches"]] == [["top", "coupon"], ["bottom"], ["bond"]]
