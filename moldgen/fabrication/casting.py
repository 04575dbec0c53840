"""The casting sheet of a design: how much Ecoflex 00-50 to mix, in which batches, and how to cure.

Pure: :func:`casting_sheet` takes the spec and the silicone volumes of the cast layers (mm^3; the
build measures them on its moulds) and returns the Markdown text and a JSON-ready dict. Nothing is
written here (moldgen.files.export writes files). :func:`analytic_volumes_mm3` is the one formula of the
cast volumes from the spec and the channel volume; the build's ``silicone`` section and its check
of the measured cavities use it.

The process is the paper's (Tang & Yin, Experimental Section): both layers are cast in printed
moulds and cured at 70 C for 2 h, then glued with a thin layer of Ecoflex 00-50 and cured at 70 C
for 1 h more. 70 C is above the heat-deflection temperature of PLA, which the Ultimaker 2+ moulds
are normally printed in, so the sheet says so and gives the alternatives.
"""

from __future__ import annotations

import math
from typing import Any, Mapping

from moldgen import constants as C
from moldgen.errors import MoldgenError

#: Extra silicone mixed per layer: 2-5 g of mix stays on the cup wall and the stir stick, which for
#: the 5-60 g batches of these actuators is 5-20 %; 20 % also covers filling to a slight meniscus.
CASTING_WASTE_FACTOR = 1.20
#: Smallest batch worth mixing, g (A + B): a 0.1 g kitchen/lab scale weighs 5 g of each part to
#: +-2 %, and below that the film left in the cup is most of the batch.
CASTING_MIN_BATCH_G = 10.0
#: Heat-deflection temperatures of FDM mould materials at 0.45 MPa, C, as (low, high) of typical
#: filament data sheets (Ultimaker, Prusament, generic). APPROXIMATE: they vary by brand, and a
#: printed part (layer lines, 20 % infill) softens earlier than a moulded test bar.
HDT_C = {
    "PLA": (55.0, 60.0),
    "PETG": (68.0, 75.0),
    "ABS": (85.0, 100.0),
    "ASA": (90.0, 100.0),
}

#: layer key -> label, in casting order. "top" and "bottom" come from the build; "bond" is the
#: film brushed on to glue them (computed here from the spec when not given).
LAYERS = {
    "top": "Top (channelled) layer",
    "bottom": "Bottom (strain-limiting) layer",
    "bond": "Bond film (glues the layers)",
    "coupon": "Test coupon (same batch as the layers)",
}
#: The bond film's label when it is poured over a reinforcing sheet.
BOND_OVER_SHEET = "Bond film over the sheet (glues the layers)"
#: Minutes of the bond batch's steps after mixing and degassing in the cup, with a sheet (our
#: estimates of the bench work, checked against the pot life): pour the film over the sheet and
#: brush it until the sheet is wet through; degas in the mould; lower the top layer into the
#: nest and press it down.
FILM_POUR_MIN = 2.0
FILM_DEGAS_MIN = 3.0
SEAT_MIN = 1.0


def bond_area_mm2(spec: Any) -> float:
    """Area of the face the bond film covers: the bottom layer's, mm^2."""
    r_out = spec.R + getattr(spec, "bond_margin", 0.0)
    return math.pi * (r_out ** 2 - spec.R_in ** 2)


def analytic_volumes_mm3(spec: Any, layout: Any) -> dict[str, float]:
    """Net silicone volume of each cast layer to its fill level, mm^3
    (:func:`moldgen.geometry.volumes.cast_volumes`: the drafted top layer with its port tab,
    less the channel; the bottom layer poured thinner by the bond film)."""
    from moldgen.geometry.volumes import cast_volumes

    return cast_volumes(spec, layout)


def silicone(spec: Any, layout: Any) -> dict[str, Any]:
    """The report's ``silicone`` section: analytic net volume and mass of each layer."""
    rho = C.ECOFLEX_0050_DENSITY_G_CM3
    ml = {k: v / 1000.0 for k, v in analytic_volumes_mm3(spec, layout).items()}
    total = ml["top"] + ml["bottom"]
    return {
        "material": "Ecoflex 00-50",
        "density_g_cm3": rho,
        **{k: {"volume_ml": v, "mass_g": v * rho} for k, v in ml.items()},
        "total": {"volume_ml": total, "mass_g": total * rho},
        "note": "net cast volumes (analytic); mix extra for losses and the bonding film",
    }


def _layer(key: str, volume_mm3: float) -> dict[str, Any]:
    net_g = volume_mm3 / 1000.0 * C.ECOFLEX_0050_DENSITY_G_CM3
    mix_g = max(net_g * CASTING_WASTE_FACTOR, CASTING_MIN_BATCH_G)
    mix_g = math.ceil(mix_g * 2.0) / 2.0  # to 0.5 g: A and B then weigh to 0.25 g
    return {
        "layer": key,
        "label": LAYERS.get(key, key),
        "volume_mm3": round(volume_mm3, 1),
        "volume_cm3": round(volume_mm3 / 1000.0, 2),
        "silicone_g": round(net_g, 2),
        "mix_g": mix_g,
        "part_a_g": mix_g / 2.0,
        "part_b_g": mix_g / 2.0,
        "min_batch_applied": net_g * CASTING_WASTE_FACTOR < CASTING_MIN_BATCH_G,
    }


def _working_min(volume_cm3: float) -> float:
    """Minutes to mix, degas and pour a batch of ``volume_cm3`` (waste included)."""
    return (C.ECOFLEX_MIX_MIN + C.ECOFLEX_DEGAS_MIN
            + volume_cm3 * CASTING_WASTE_FACTOR / C.POUR_RATE_CM3_MIN)


def _fmt_range(lo_hi: tuple[float, float]) -> str:
    lo, hi = lo_hi
    return f"~{lo:g}-{hi:g} C"


def casting_sheet(spec: Any, volumes: Mapping[str, float], *,
                  name: str | None = None, bench: Any = None,
                  prediction: str | None = None) -> tuple[str, dict[str, Any]]:
    """Markdown text and dict of the casting sheet (``prediction``: the design's as-built
    headline line, :meth:`moldgen.prediction.DesignPrediction.headline_line`).

    ``volumes``: silicone volume per cast layer, mm^3, with keys ``top`` and ``bottom`` (the
    cavities of the two moulds); ``bond`` optional (default: bottom-layer area x
    :data:`~moldgen.constants.BOND_FILM_MM`).
    """
    vols = _checked_volumes(volumes)
    sheet = _has_sheet(spec)
    if sheet:
        from moldgen.geometry.volumes import bond_film_cast

        vols.setdefault("bond", bond_film_cast(spec))
    else:
        vols.setdefault("bond", bond_area_mm2(spec) * C.BOND_FILM_MM)
    layers = [_layer(k, vols[k]) for k in LAYERS if k in vols]
    layers += [_layer(k, v) for k, v in vols.items() if k not in LAYERS]
    if sheet:
        for L in layers:
            if L["layer"] == "bond":
                L["label"] = BOND_OVER_SHEET
    batches, warnings = _pour_plan({L["layer"]: L for L in layers}, sheet=sheet)
    warnings.insert(0, _heat_warning())
    total_mix = sum(b["mix_g"] for b in batches)
    data: dict[str, Any] = {
        "design": name or getattr(spec, "name", "") or "design",
        "prediction": prediction,
        "material": "Ecoflex 00-50 (Smooth-On)",
        "mix_ratio": "1A:1B by weight",
        "density_g_cm3": C.ECOFLEX_0050_DENSITY_G_CM3,
        "waste_factor": CASTING_WASTE_FACTOR,
        "min_batch_g": CASTING_MIN_BATCH_G,
        "pot_life_min": C.ECOFLEX_0050_POT_LIFE_MIN,
        "layers": layers,
        "total_silicone_g": round(sum(L["silicone_g"] for L in layers), 2),
        "total_mix_g": total_mix,
        "total_part_a_g": total_mix / 2.0,
        "total_part_b_g": total_mix / 2.0,
        "batches": batches,
        "cure": {"paper_c": C.PAPER_CURE_C, "paper_h": C.PAPER_CURE_H,
                 "room_temperature_h": C.ECOFLEX_0050_RT_CURE_H,
                 "room_temperature_advised_h": C.ECOFLEX_RT_CURE_ADVISED_H},
        "bond": {"paper_c": C.PAPER_BOND_C, "paper_h": C.PAPER_BOND_H,
                 "film_mm": C.BOND_FILM_MM,
                 "room_temperature_advised_h": C.ECOFLEX_RT_CURE_ADVISED_H},
        "mould_hdt_c": {k: list(v) for k, v in HDT_C.items()},
        "warnings": warnings,
        "steps": _steps(getattr(spec, "tube_od", 4.0)) if bench is None else bench.steps(),
    }
    if sheet:
        data["film_timeline"] = film_timeline(next(L for L in layers if L["layer"] == "bond"))
    if bench is not None:  # the bench procedure's numbers (moldgen.fabrication.procedure)
        data["bench"] = bench.to_dict()
    return _markdown(data), data


def _checked_volumes(volumes: Mapping[str, float]) -> dict[str, float]:
    missing = [k for k in ("top", "bottom") if k not in volumes]
    if missing:
        raise MoldgenError(f"casting sheet: no silicone volume for layer(s) {', '.join(missing)} "
                           "(expected mm^3 for 'top' and 'bottom')")
    vols = {k: float(v) for k, v in volumes.items()}
    for k, v in vols.items():
        if not math.isfinite(v) or v <= 0:
            raise MoldgenError(f"casting sheet: silicone volume of layer '{k}' = {v!r} mm^3 "
                               "is invalid: allowed a positive number")
    return vols


def _has_sheet(spec: Any) -> bool:
    return getattr(spec, "strain_limiter", "none") != "none"


def film_timeline(bond: Mapping[str, Any]) -> dict[str, Any]:
    """The bond batch over a sheet, step by step (minutes from the start of mixing), and
    whether it ends within the pot life."""
    steps = [("mix", C.ECOFLEX_MIX_MIN), ("degas in the cup", C.ECOFLEX_DEGAS_MIN),
             ("pour the film over the sheet and brush it wet through", FILM_POUR_MIN),
             ("degas in the mould", FILM_DEGAS_MIN),
             ("lower the top layer into the nest and press it down", SEAT_MIN)]
    t, out = 0.0, []
    for what, minutes in steps:
        out.append({"step": what, "start_min": t, "end_min": t + minutes})
        t += minutes
    return {"steps": out, "total_min": t, "pot_life_min": C.ECOFLEX_0050_POT_LIFE_MIN,
            "fits_pot_life": t <= C.ECOFLEX_0050_POT_LIFE_MIN, "mix_g": bond["mix_g"]}


def _pour_plan(by_key: Mapping[str, dict[str, Any]], sheet: bool = False
               ) -> tuple[list[dict], list[str]]:
    """Batches (both layers -- and the test coupon, if built -- from one batch if it fits the
    pot life, else one batch each, the coupon with the top layer; then the bond film) and the
    warnings of batches that do not fit it."""
    pot = C.ECOFLEX_0050_POT_LIFE_MIN
    warnings: list[str] = []
    coupon = ["coupon"] if "coupon" in by_key else []
    cast = [by_key[k] for k in ["top", "bottom", *coupon]]
    cast_cm3 = sum(L["volume_cm3"] for L in cast)
    together = _working_min(cast_cm3)
    if together <= pot:
        batches = [{"batch": 1, "layers": ["top", "bottom", *coupon],
                    "mix_g": max(sum(L["silicone_g"] for L in cast) * CASTING_WASTE_FACTOR,
                                 CASTING_MIN_BATCH_G)}]
    else:
        groups = [["top", *coupon], ["bottom"]]
        batches = [{"batch": i + 1, "layers": g,
                    "mix_g": max(sum(by_key[k]["silicone_g"] for k in g)
                                 * CASTING_WASTE_FACTOR, CASTING_MIN_BATCH_G)}
                   for i, g in enumerate(groups)]
        warnings.append(
            f"The top and bottom layers together ({cast_cm3:.1f} cm^3) take ~{together:.0f} min "
            f"to mix, degas and pour, more than the {pot:g} min pot life: mix one batch per "
            "layer as planned below.")
    after = ("the strain-limiting layer has cured and the sheet is laid in the nest" if sheet
             else "the layers have cured")
    batches.append({"batch": len(batches) + 1, "layers": ["bond"],
                    "mix_g": by_key["bond"]["mix_g"], "after": after})
    for b in batches:
        b["mix_g"] = math.ceil(b["mix_g"] * 2.0) / 2.0
        b["part_a_g"] = b["part_b_g"] = b["mix_g"] / 2.0
        vol = sum(by_key[k]["volume_cm3"] for k in b["layers"])
        b["working_min"] = round(_working_min(vol), 1)
        if sheet and b["layers"] == ["bond"]:
            b["working_min"] = round(film_timeline(by_key["bond"])["total_min"], 1)
        b["fits_pot_life"] = b["working_min"] <= pot
        if not b["fits_pot_life"]:
            warnings.append(
                f"Batch {b['batch']} ({', '.join(b['layers'])}, {vol:.1f} cm^3) needs "
                f"~{b['working_min']:.0f} min to mix, degas and pour, more than the {pot:g} min "
                "pot life: pour faster into several points, work in a cooler room, or degas in "
                "the mould instead of the cup.")
    return batches, warnings


def _heat_warning() -> str:
    return (
        f"70 C (the paper's cure and bond) is ABOVE the heat-deflection temperature of PLA "
        f"({_fmt_range(HDT_C['PLA'])}): PLA moulds soften, warp and may bond to the silicone in "
        "the oven. Either cure at room temperature (Ecoflex 00-50: "
        f"{C.ECOFLEX_0050_RT_CURE_H:g} h at 23 C per Smooth-On; allow "
        f"{C.ECOFLEX_RT_CURE_ADVISED_H:g} h, longer in a cool room) in PLA moulds, or print the "
        "moulds in a material that stands the heat: ABS "
        f"({_fmt_range(HDT_C['ABS'])}) or ASA ({_fmt_range(HDT_C['ASA'])}); PETG "
        f"({_fmt_range(HDT_C['PETG'])}) is marginal at 70 C. These HDTs are approximate "
        "(0.45 MPa, vary by brand; printed parts soften earlier).")


def _steps(tube_od: float) -> list[str]:
    return [
        "Print both moulds (and any assistors/fins). Clean the cavities; a release agent "
        "(e.g. Ease Release 200) helps demoulding.",
        f"Weigh Part A and Part B 1:1 BY WEIGHT into a clean cup (amounts per batch below); "
        f"stir {C.ECOFLEX_MIX_MIN:g} min, scraping the sides and bottom.",
        f"Degas: vacuum ~29 inHg for ~{C.ECOFLEX_DEGAS_MIN:g} min until the mix rises, breaks "
        "and falls (without a vacuum chamber, pour from high in a thin stream and tap the "
        "mould).",
        f"Pour in a thin stream into one low point of each mould (~{C.POUR_RATE_CM3_MIN:g} "
        "cm^3/min) so the silicone fills the spiral ribs ahead of the air; fill to the rim "
        "and scrape level.",
        f"Cure: the paper cures at {C.PAPER_CURE_C:g} C for {C.PAPER_CURE_H:g} h. In PLA "
        f"moulds cure at room temperature instead ({C.ECOFLEX_RT_CURE_ADVISED_H:g} h; see "
        "warning). Demould when tack-free.",
        f"Bond: mix a fresh small batch, brush a thin (~{C.BOND_FILM_MM:g} mm) even film on "
        "the bottom layer, lay the top layer on it channel-side down, press lightly from the "
        "centre out so no bubbles stay, keep the channel free of silicone. Cure: the paper "
        f"uses {C.PAPER_BOND_C:g} C for {C.PAPER_BOND_H:g} h (room temperature: "
        f"{C.ECOFLEX_RT_CURE_ADVISED_H:g} h).",
        f"Inlet: push the {tube_od:g} mm OD tube through the inlet port into the end of the "
        "channel (~5 mm deep, not blocking it); seal around it with a bead of fresh Ecoflex "
        "(or a silicone adhesive such as Sil-Poxy) and let it cure before the first "
        "inflation. Test at low pressure under water for leaks.",
    ]


def _markdown(d: Mapping[str, Any]) -> str:
    lines = [f"# Casting sheet: {d['design']}", ""]
    if d.get("prediction"):
        lines += [f"What these moulds will do: {d['prediction']}.", ""]
    lines += [
             f"Material: **{d['material']}**, mixed **{d['mix_ratio']}**, density "
             f"{d['density_g_cm3']:g} g/cm^3. Pot life **{d['pot_life_min']:g} min** at 23 C. "
             f"Amounts include a waste factor of {d['waste_factor']:g} (cup and stick) and a "
             f"{d['min_batch_g']:g} g minimum batch.", ""]
    lines += ["> **Warning:** " + w for w in d["warnings"][:1]] + [""]
    lines += ["## Silicone per layer", "",
              "| Layer | Volume (cm^3) | Silicone (g) | Mix (g) | Part A (g) | Part B (g) |",
              "|---|---:|---:|---:|---:|---:|"]
    for L in d["layers"]:
        lines.append(f"| {L['label']} | {L['volume_cm3']:.2f} | {L['silicone_g']:.1f} | "
                     f"{L['mix_g']:.1f} | {L['part_a_g']:.2f} | {L['part_b_g']:.2f} |")
    lines += ["", "## Pour plan", "",
              "| Batch | Layers | Mix (g) | Part A (g) | Part B (g) | Mix+degas+pour (min) | "
              "Within pot life |", "|---:|---|---:|---:|---:|---:|---|"]
    for b in d["batches"]:
        when = f" (after {b['after']})" if b.get("after") else ""
        lines.append(f"| {b['batch']} | {', '.join(b['layers'])}{when} | {b['mix_g']:.1f} | "
                     f"{b['part_a_g']:.2f} | {b['part_b_g']:.2f} | {b['working_min']:.0f} | "
                     f"{'yes' if b['fits_pot_life'] else '**NO**'} |")
    lines += ["", f"Total: {d['total_mix_g']:.1f} g mixed ({d['total_part_a_g']:.2f} g A + "
              f"{d['total_part_b_g']:.2f} g B) for {d['total_silicone_g']:.1f} g of silicone.",
              "", "## Steps", ""]
    lines += [f"{i}. {s}" for i, s in enumerate(d["steps"], 1)]
    if d.get("film_timeline"):
        ft = d["film_timeline"]
        lines += ["", "## Bond film over the sheet: timing", "",
                  f"One batch of {ft['mix_g']:.1f} g, from the start of mixing (pot life "
                  f"{ft['pot_life_min']:g} min at 23 C):", "",
                  "| Step | From (min) | To (min) |", "|---|---:|---:|"]
        lines += [f"| {st['step']} | {st['start_min']:g} | {st['end_min']:g} |"
                  for st in ft["steps"]]
        lines += ["", f"Done at {ft['total_min']:g} min: "
                  + ("within the pot life." if ft["fits_pot_life"]
                     else "**beyond the pot life**: work faster or in a cooler room.")]
    lines += ["", measure_section_markdown().rstrip("\n")]
    if len(d["warnings"]) > 1:
        lines += ["", "## Other warnings", ""] + [f"- {w}" for w in d["warnings"][1:]]
    return "\n".join(lines) + "\n"


def sheet_name(design: str) -> str:
    """File name of a design's casting sheet (beside its STL/3MF files)."""
    return f"{design}-casting.md"


def casting_files(spec: Any, volumes: Mapping[str, float], bench: Any = None,
                  prediction: str | None = None) -> tuple[dict[str, bytes], dict]:
    """``({file name: Markdown bytes}, the report's "casting" dict)`` of a design; ``bench``: a
    :class:`moldgen.fabrication.procedure.Bench` (the built moulds' levels, nest and port) for the steps."""
    md, data = casting_sheet(spec, volumes, name=spec.name, bench=bench, prediction=prediction)
    data["file"] = sheet_name(data["design"])
    return {data["file"]: md.encode()}, data


def measure_section_markdown() -> str:
    """The casting sheet's "Measure" section (Markdown): how to photograph the actuator for
    ``moldgen measure`` (the kit: ``moldgen measure --kit DIR``)."""
    return "\n".join([
        "## Measure (moldgen measure)", "",
        "1. Print the kit's `photo-sheet.pdf` at 100 % (no \"fit to page\"); check the 50 mm "
        "bar with a ruler, and measure the marker's side: that number is `--marker-mm`.",
        "2. Cut out the card along the dashed line and stand it in the stand's card slot, "
        "printed face forward against the slot's front wall, upright (its text reads the "
        "right way up: the marker's top tells which face of the actuator is its top): the "
        "marker is then in the plane of the actuator's axis, beside it.",
        "3. Clamp the actuator's tab in one of the stand's forks, tube out behind; the "
        "actuator's faces horizontal, the tab pointing away from the camera.",
        "4. Contrast: pigmented silicone on a light card behind it, or a light actuator on a "
        "dark card; no shadows on the card; the background behind the actuator plain.",
        "5. Camera far and zoomed (at least 40 cm away, zoomed until actuator and marker fill "
        "about half the frame): a near-orthographic view. Lens at the actuator's height, "
        "looking straight at the marker: **edge-on** -- the rim's two sides seen as straight "
        "edges, neither face visible. A tripod or a stack of books; focus on the actuator.",
        "6. One photo per pressure or volume, nothing moved between photos; note each "
        "photo's condition in `photos.csv` (`photo,pressure_kpa` or `photo,input_volume_ml`).",
        "7. For `--views 2`: at one condition, a second photo with the tab in the other fork "
        "(a quarter turn).",
        "8. `moldgen measure *.jpg --marker-mm 30 --conditions photos.csv --out measured.csv "
        "--design report.json`, then `moldgen calibrate actuator measured.csv --design "
        "report.json`.", ""])
