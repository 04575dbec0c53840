"""The casting sheet as a bench procedure, the bond-film choice, and the layer height wiring."""

from __future__ import annotations

import dataclasses
import math

import pytest

from moldgen import constants as C
from moldgen.build import VOLUME_RTOL, build_design
from moldgen.spec.designspec import DesignSpec


@pytest.fixture(scope="module")
def built():
    # with the as-built verdict: the sheet's rim angle and its h_f sensitivity are the FE's
    return build_design(DesignSpec(theta=-1.5, rin=0.5, name="bench"), formats="stl")


def test_sheet_is_a_bench_procedure(built):
    md = next(v for k, v in built.files.items() if k.endswith("-casting.md")).decode()
    bench = built.casting["bench"]
    steps = "\n".join(built.casting["steps"])
    assert "{" not in md and "}" not in md  # every placeholder filled (an f-prefix was missing)
    # level the mould, with the h_f sensitivity in numbers
    assert "spirit level" in steps and f"{bench['tilt_deg']:g} deg tilt" in steps
    assert bench["tilt_delta_mm"] == pytest.approx(2 * 38.0 * math.tan(math.radians(0.2)))
    assert f"{bench['phi_per_step_deg']:+.2f} deg per 0.1 mm" in steps
    # degas in the mould, pour by weight to the fill levels, bond in the nest, the tube
    assert "Degas in the mould" in steps and "BY WEIGHT" in steps
    assert f"{bench['top_fill_g']:.1f} g into the top mould" in steps
    assert "into the nest" in steps and "port pin" in steps and "Tube:" in steps
    assert "Suction face" in steps and "smooth film" in steps
    assert "Assistors" in steps  # the annulus design has three
    assert steps.split("\n")[0] in md
    # the sheet (default construction): cut from the outline file with its scale bar checked,
    # laid on the cured layer, the film poured over it by weight to the gauge, degassed, seated
    sheet = bench["sheet"]
    assert sheet["files"]["svg"] in steps and sheet["files"]["dxf"] in steps
    assert "50 mm" in steps and f"{sheet['diameter_mm']:.2f} mm disk" in steps
    assert f"{sheet['hole_diameter_mm']:.2f} mm hole" in steps  # the annulus's cut-out
    assert f"pour {bench['film_g']:.1f} g over the sheet" in steps
    assert steps.index("Lay the sheet") < steps.index("Bond film over the sheet")
    assert steps.index("Bond film over the sheet") < steps.index("Tube:")
    assert "Degas in the mould (vacuum" in steps and "fill gauge" in steps
    assert "## Bond film over the sheet: timing" in md
    assert bench["film_g"] == pytest.approx(
        {L["layer"]: L for L in built.casting["layers"]}["bond"]["silicone_g"], abs=0.01)


def test_no_sheet_keeps_the_bond_step():
    """``--strain-limiter none``: no sheet, no cutting or laying steps, the film brushed on."""
    res = build_design(DesignSpec(theta=-1.5, rin=0.5, strain_limiter="none"), formats="stl", verify=False)
    steps = "\n".join(res.casting["steps"])
    assert res.casting["bench"]["sheet"] is None
    assert "Bond inside the nest" in steps and "sheet" not in steps.lower().replace(
        "casting sheet", "")
    assert not [k for k in res.files if "sheet_outline" in k]


def test_bond_film_is_poured_off_the_bottom_layer(built):
    """Pour thinner: layer + film = h_f, so the prediction is that of the as-built stack. The
    sheet quotes what pouring the full h_f would have done, from the as-built FE at h_f +
    FE_HF_STEP_MM read linearly."""
    from moldgen.model import predict
    from moldgen.fabrication.procedure import FE_HF_STEP_MM, HF_STEP_MM
    from moldgen.simulate.run import simulate
    from moldgen.simulate.verdict import VERDICT_MESH_MM

    spec = built.spec
    bot = built.part("bottom").cavity
    assert bot["fill_z_mm"] - bot["floor_z_mm"] == pytest.approx(spec.h_f - C.BOND_FILM_MM)
    assert bot["seat_z_mm"] - bot["floor_z_mm"] == pytest.approx(spec.h_f)
    bench = built.casting["bench"]
    assert bench["phi_deg"] == pytest.approx(built.prediction.phi_deg)
    assert bench["phi_deg"] == built.as_built.point("4 mL").phi_deg
    # an independent run at h_f + step (plain volume control to 4 mL on the verdict's mesh)
    stepped = simulate(dataclasses.replace(spec, h_f=spec.h_f + FE_HF_STEP_MM), volumes=[4.0],
                       h=VERDICT_MESH_MM).steps[-1].phi_deg
    per_step = (stepped - bench["phi_deg"]) * HF_STEP_MM / FE_HF_STEP_MM
    assert bench["phi_per_step_deg"] == pytest.approx(per_step, rel=1e-3, abs=1e-4)
    assert bench["phi_full_pour_deg"] == pytest.approx(
        bench["phi_deg"] + per_step * C.BOND_FILM_MM / HF_STEP_MM, rel=1e-3, abs=1e-4)
    # without a sheet the film matters, it is not "thin enough" (with the default paper sheet
    # the sheet's stiffness dominates the floor and the 0.3 mm changes phi by ~0.04 deg)
    bare = dataclasses.replace(spec, strain_limiter="none")
    assert abs(predict(dataclasses.replace(bare, h_f=spec.h_f + C.BOND_FILM_MM)).phi_deg
               - predict(bare).phi_deg) > 0.1
    # the bottom layer's grams are those of its drafted cup to the fill level
    r1 = spec.R + spec.bond_margin
    h = spec.h_f - C.BOND_FILM_MM
    r0 = r1 - h * math.tan(math.radians(spec.draft))
    core1 = spec.R_in - C.NEST_CLEARANCE_MM + C.BOND_FILM_MM * math.tan(math.radians(spec.draft))
    core0 = core1 + h * math.tan(math.radians(spec.draft))
    vol = math.pi * h / 3 * (r0 * r0 + r0 * r1 + r1 * r1 - core0 ** 2 - core0 * core1 - core1 ** 2)
    assert bench["bottom_fill_g"] == pytest.approx(vol / 1000 * C.ECOFLEX_0050_DENSITY_G_CM3,
                                                   rel=VOLUME_RTOL)


def test_report_names_the_port_and_inserts(built):
    rep = built.to_dict()
    port, (pin,) = rep["port"], rep["inserts"]
    assert set(port) >= {"origin_mm", "direction", "length_mm", "diameter_mm", "tube_od_mm"}
    assert math.hypot(*port["direction"]) == pytest.approx(1.0)
    assert pin["mould"] == "top_mould" and pin["file"].endswith("-port_pin.stl")
    assert pin["diameter_mm"] == port["diameter_mm"]
    # the inlet angle is where the port is, not the spiral's end
    ox, oy, _ = port["origin_mm"]
    assert rep["channel"]["inlet_angle_deg"] == pytest.approx(
        math.degrees(math.atan2(oy, ox)) % 360.0)
    for key in ("top_mould", "bottom_mould"):
        assert "fill_z_mm" in rep["parts"][key]["cavity"]
    assert {"nest_radius_mm", "nest_depth_mm"} <= set(rep["parts"]["bottom_mould"]["cavity"])
    ch = rep["channel"]
    assert ch["rib_top_rise_mm"] / ch["layer_height_mm"] == pytest.approx(ch["rib_top_layers"])


def test_slice_uses_the_recommended_layer_height(monkeypatch):
    from moldgen.fabrication import printprep
    from moldgen.files import slicer

    seen = {}

    def fake_slice(parts, manifest, previous=None, settings=None, jobs=None):
        seen.update(settings)
        return parts, {}

    monkeypatch.setattr(slicer, "find_slicer", lambda: None)
    monkeypatch.setattr(printprep, "slice_parts", fake_slice)
    res = build_design(DesignSpec(theta=-1.5, rin=0.5), parts="top", formats="stl", slice=True, verify=False)
    assert seen["layer_height"] == res.layout.layer_height()[0] == 0.06


def test_hf_sensitivity_at_the_top_of_the_hf_range():
    """A valid h_f within the film of its upper limit: the sheet's sensitivity steps backward
    instead of rejecting the design for an h_f the user never gave (stress-run finding)."""
    from moldgen.fabrication import procedure
    from moldgen.geometry.layout import layout_from_spec
    from moldgen.fabrication.procedure import FE_HF_STEP_MM, HF_STEP_MM, _hf_sensitivity

    spec = DesignSpec(h_f=99.95, h_s=9.0, R=38.0)
    layout_from_spec(spec)  # a valid design
    seen = []

    def phi_of(s, material=None, **change):   # a known linear phi(h_f) in place of the FE
        h_f = change.get("h_f", s.h_f)
        seen.append(h_f)
        return 2.0 - 0.3 * h_f

    mp = pytest.MonkeyPatch()
    mp.setattr(procedure, "_phi", phi_of)
    try:
        phi = phi_of(spec)
        per_step, full = _hf_sensitivity(spec, phi)
    finally:
        mp.undo()
    assert seen[-1] == pytest.approx(spec.h_f - FE_HF_STEP_MM)   # stepped backward
    assert per_step == pytest.approx(-0.3 * HF_STEP_MM, rel=1e-12)
    assert full == pytest.approx(phi + per_step * C.BOND_FILM_MM / HF_STEP_MM, rel=1e-12)
