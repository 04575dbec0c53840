"""The casting sheet's bench procedure: the steps, with the built moulds' own numbers.

:func:`bench_for` gathers, from the layout, the prediction and the built parts, what the steps
quote -- fill levels and headroom, the grams to pour to each fill level, the nest, the port and
its pin, the layer height the top mould needs -- and how sensitive the predicted rim angle is to
h_f (the model evaluated again at nearby h_f), so that the sheet can say in numbers why the
mould must be level and why the bottom layer is poured thinner than h_f. :class:`Bench` is
frozen; :meth:`Bench.steps` is the text, :meth:`Bench.to_dict` the report's ``casting.bench``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from moldgen import constants as C

#: The tilt the sheet quotes (a bench that is "about level"), degrees, and the h_f step of the
#: sensitivity it quotes, mm.
TILT_DEG = 0.2
HF_STEP_MM = 0.1


@dataclass(frozen=True)
class Bench:
    name: str
    R: float
    h_f: float
    top_fill_g: float
    bottom_fill_g: float
    top_headroom_mm: float
    bottom_nest_depth_mm: float
    nest_clearance_mm: float
    fill_step_mm: float
    bottom_pour_mm: float
    film_mm: float
    port_diameter_mm: float
    port_length_mm: float
    tube_od_mm: float
    pin_file: str | None
    pin_length_mm: float
    layer_height_mm: float
    rib_top_rise_mm: float
    rib_top_layers: float
    #: the as-built phi at 4 mL (None: a --no-verify build, the FE was not run)
    phi_deg: float | None
    phi_per_step_deg: float | None   # change of phi for +HF_STEP_MM of h_f
    phi_full_pour_deg: float | None  # phi if the bottom were poured to h_f and the film added
    n_assistors: int
    assistor_squeeze_mm: float
    n_fins: int
    adhesion: bool
    #: the reinforcing sheet (moldgen.geometry.volumes.SheetPlan.to_dict() with the outline
    #: files under "files"), None for --strain-limiter none
    sheet: dict | None = None
    film_g: float = 0.0              #: bond film poured over the sheet, g
    gauge_step_mm: float = 0.0       #: depth of each step of the fill gauge
    film_total_min: float = 0.0      #: the bond batch's timeline (moldgen.fabrication.casting.film_timeline)
    #: the test coupon (moldgen.geometry.coupon), None if not built
    coupon: dict | None = None

    @property
    def tilt_delta_mm(self) -> float:
        """How much thicker the bottom layer is on one side of the mould at TILT_DEG."""
        return 2.0 * self.R * math.tan(math.radians(TILT_DEG))

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["tilt_deg"] = TILT_DEG
        d["tilt_delta_mm"] = self.tilt_delta_mm
        d["hf_step_mm"] = HF_STEP_MM
        return d

    def steps(self) -> list[str]:
        """The bench procedure, in order: print and set up the moulds, mix, pour and cure,
        demould, bond and fit the tube, then the finishing steps of the design's extras."""
        return (self._setup_steps() + self._casting_steps() + self._bonding_steps()
                + self._finishing_steps())

    def _tilt_effect(self, tilt: float) -> str:
        b = self
        if b.phi_deg is None:
            return (" (a --no-verify build: run it with the as-built verdict for what that "
                    "does to the rim angle).")
        tilt_phi = b.phi_per_step_deg * (tilt / 2.0) / HF_STEP_MM
        return (f", and the predicted rim angle of the moulds as built (at 4 mL) changes by "
                f"{b.phi_per_step_deg:+.2f} deg per {HF_STEP_MM:g} mm of h_f (phi = "
                f"{b.phi_deg:.2f} deg at h_f = {b.h_f:g} mm), so one side would dome about "
                f"{abs(tilt_phi):.2f} deg more than the other.")

    def _setup_steps(self) -> list[str]:
        """Print the moulds and the pin, level them (with the h_f sensitivity), seat the pin."""
        b = self
        tilt = b.tilt_delta_mm
        pin = f"`{b.pin_file}`" if b.pin_file else "the port pin"
        out = [
            f"Print the top mould, the bottom mould and {pin} (standing on its head, 100 % "
            f"infill). Print the top mould at {b.layer_height_mm:g} mm layers: its rib tops rise "
            f"{b.rib_top_rise_mm:.2f} mm over the spiral (the theta gradient), "
            f"{b.rib_top_layers:.1f} layers at that height. Check that the pin slides through "
            "the bore in the tab's end wall and presses into the socket in the rib. Wipe a "
            "release agent (e.g. Ease Release 200) on the cavities and the pin.",
            f"Level the moulds on a bench checked with a spirit level (to 0.1 deg or better). "
            f"The bottom layer is poured only {b.bottom_pour_mm:.2f} mm thick: a {TILT_DEG:g} deg "
            f"tilt across the {2 * b.R:g} mm mould makes it {tilt:.2f} mm thicker on one side "
            f"than the other ({100 * tilt / b.bottom_pour_mm:.0f} % of the pour)"
            + self._tilt_effect(tilt),
            f"Seat the port pin: push it through the bore until its head sits on the wall; its "
            f"tip then presses {C.PIN_ENGAGE_MM:g} mm into the socket. Tape over the head so no "
            "silicone creeps along the bore.",
        ]
        if b.sheet:
            out.insert(1, self._sheet_cut_step())
        return out

    def _sheet_cut_step(self) -> str:
        sh = self.sheet
        files = sh.get("files") or {}
        svg, dxf = files.get("svg", "the sheet outline (SVG)"), files.get("dxf", "its DXF")
        hole = (f" with the {sh['hole_diameter_mm']:.2f} mm hole cut out (the centre cross "
                "helps)" if sh["hole_radius_mm"] else "")
        return (f"Cut the sheet: print `{svg}` at 100 % (actual size, no \"fit to page\"), or "
                f"cut `{dxf}` (mm) on a laser or vinyl cutter, and measure its scale bar with "
                "a ruler: it must be 50 mm (49.5-50.5 mm); if not, the printer scaled it, print "
                f"again. Cut the {sh['material']} on the line: a {sh['diameter_mm']:.2f} mm "
                f"disk{hole}. That is {sh['clearance_mm']:g} mm radially inside the nest wall "
                "at the bottom layer's fill level"
                + (" and outside the core" if sh["hole_radius_mm"] else "")
                + f", so the sheet drops in flat and the nest keeps it concentric within "
                f"{sh['clearance_mm']:g} mm."
                + (self._petal_cut_text(sh["petals"]) if sh.get("petals") else ""))

    @staticmethod
    def _petal_cut_text(pt: dict) -> str:
        return (f" Petal sheet: then cut out the {pt['count']} gores drawn on the outline (narrow "
                f"V notches, {pt['gore_rim_mm']:.2f} mm wide at the rim, closing to a point at "
                f"r = {pt['root_radius_mm']:.2f} mm): the petals between them carry the sheet's "
                "radial stiffness but no hoop force, so the floor can shorten round its "
                f"circumference as a dome needs (issue 24; the gores are opened for phi = "
                f"{pt['gore_design_phi_deg']:g} deg before neighbouring petals touch). Keep the "
                "centre whole.")

    def _casting_steps(self) -> list[str]:
        """Mix, pour by weight to the fill levels, degas in the mould, cure."""
        out = self._layer_casting_steps()
        if self.coupon:
            out.insert(2, self._coupon_pour_step())
        return out

    def _coupon_pour_step(self) -> str:
        c = self.coupon
        return (f"Test coupon, from the same cup: pour {c['fill_g']:.1f} g into the coupon "
                f"mould (`{c['file']}`) up to its {C.FILL_STEP_MM:g} mm ledge "
                f"({c['thickness_mm']:g} mm thick), in one end so it runs along the narrow "
                "section ahead of the air; degas and cure it beside the layers: it is the "
                "same silicone, mixed and cured the same way.")

    def _coupon_test_step(self) -> str:
        c = self.coupon
        return (
            f"Coupon test (for `moldgen calibrate coupon`): peel the coupon out. Measure the "
            f"narrow section's width and thickness with calipers at three points (nominal "
            f"{c['width_mm']:g} x {c['thickness_mm']:g} mm; pass the medians as --width-mm and "
            f"--thickness-mm). Hang it by one hole from a hook, a ruler beside it, and read "
            f"the distance between the two gauge grooves unloaded (nominal {c['gauge_mm']:g} "
            f"mm: --gauge-mm). Hang known masses from the other hole (a cup on a paper clip; "
            f"weigh cup and clip, they count), adding about {c['mass_step_g']:g} g at a time "
            f"up to about {c['mass_max_g']:g} g -- about where the grooves are "
            f"{2 * c['gauge_mm']:g} mm apart (100 % strain, a neo-Hookean estimate from E_s = "
            f"{c['E_s_kpa']:g} kPa) -- or pull with a force gauge. At each load wait 30 s, then "
            "read the groove distance with calipers, or photograph it square-on with the ruler "
            "in the same plane and read it on screen. Write one row per load in a CSV, "
            "`extension_mm,mass_g` (extension = distance - unloaded distance) or "
            "`extension_mm,force_n`, and run `moldgen calibrate coupon FILE.csv --gauge-mm "
            f"{c['gauge_mm']:g} --width-mm {c['width_mm']:g} --thickness-mm "
            f"{c['thickness_mm']:g}` (with your measured values).")

    def _layer_casting_steps(self) -> list[str]:
        b = self
        return [
            f"Weigh Part A and Part B 1:1 BY WEIGHT into a clean cup (amounts below); stir "
            f"{C.ECOFLEX_MIX_MIN:g} min, scraping the sides and bottom; degas in the cup "
            f"(~29 inHg, ~{C.ECOFLEX_DEGAS_MIN:g} min, until it rises, breaks and falls).",
            f"Pour BY WEIGHT with the mould on the tared scale, in a thin stream into one low "
            f"point (~{C.POUR_RATE_CM3_MIN:g} cm^3/min) so the silicone runs into the ribs ahead "
            f"of the air: {b.top_fill_g:.1f} g into the top mould (up to the {C.FILL_STEP_MM:g} "
            f"mm ledge where the cavity widens: the fill level), {b.bottom_fill_g:.1f} g into "
            f"the bottom mould (up to the {b.fill_step_mm:.1f} mm step where the cup widens "
            f"into the nest{self._gauge_inner()}). The bottom layer is poured {b.film_mm:g} mm "
            f"thinner than h_f on "
            f"purpose: the bond film makes up the rest (poured to h_f and bonded, it would be "
            f"{b.h_f + b.film_mm:g} mm"
            + ("" if b.phi_deg is None else f" and phi {b.phi_full_pour_deg:.2f} deg instead of "
                                            f"{b.phi_deg:.2f} deg at 4 mL")
            + ").",
            f"Degas in the mould: both moulds rise above the fill level ({b.top_headroom_mm:g} "
            f"mm top, {b.bottom_nest_depth_mm:g} mm bottom). Put them in the vacuum chamber, "
            "pump down slowly and let air in whenever the foam nears the brim; repeat until no "
            "more bubbles rise from between the ribs, then prick the last ones at the surface. "
            "Check the weights again and top up.",
            f"Cure: the paper cures at {C.PAPER_CURE_C:g} C for {C.PAPER_CURE_H:g} h; in PLA "
            f"moulds cure at room temperature ({C.ECOFLEX_RT_CURE_ADVISED_H:g} h; see the "
            "warning). Do not move the bottom mould until it has gelled.",
        ]

    def _gauge_inner(self) -> str:
        if not self.sheet:
            return ""
        return (", which is also the floor of the fill gauge's inner step in the nest wall "
                "opposite the port")

    def _sheet_bond_steps(self) -> list[str]:
        """Lay the sheet on the cured layer, pour the film over it, degas, seat the top layer."""
        b, sh = self, self.sheet
        core = " and round the core" if sh["hole_radius_mm"] else ""
        over = b.film_mm - sh["thickness_mm"]
        return [
            "Lay the sheet once the bottom layer has cured (tack-free): leave it in its mould, "
            f"lower the cut sheet flat into the nest onto it, inside the nest wall{core}, and "
            "smooth it down from the centre out. It lies on the cured layer at the fill level "
            f"(z = {sh['z0_mm']:.2f} mm in the mould)."
            + (" A petal sheet: lay the petals flat with their gores open (no petal over "
               "another); the bond film fills the gores." if sh.get("petals") else ""),
            f"Bond film over the sheet, one batch within the pot life (timing table below: "
            f"~{b.film_total_min:g} of {C.ECOFLEX_0050_POT_LIFE_MIN:g} min): mix a fresh batch, "
            f"degas it in the cup, and with the mould on the tared scale pour {b.film_g:.1f} g "
            "over the sheet; brush it out until the sheet is wet through (paper turns "
            "translucent) and the film just reaches the floor of the fill gauge's outer step "
            f"(the seat, {b.film_mm:g} mm above the cured layer: {over:.2f} mm of silicone over "
            "the sheet). Degas in the mould (vacuum, ~"
            f"{self._film_degas_min():g} min) so no air stays under the sheet; then lower the "
            "top layer into the nest as it lay in its own mould (channel side down, its port "
            "tab in the nest's tab recess) onto the wet film. The nest "
            f"({b.nest_clearance_mm:g} mm clearance, {b.bottom_nest_depth_mm:g} mm deep) "
            f"centres it on the bottom layer within {b.nest_clearance_mm:g} mm. Press lightly "
            "from the centre out so no air stays; keep the channel and the port free of "
            f"silicone. Cure (paper: {C.PAPER_BOND_C:g} C for {C.PAPER_BOND_H:g} h; room "
            f"temperature {C.ECOFLEX_RT_CURE_ADVISED_H:g} h), then lift the actuator out by the "
            "pry notches.",
        ]

    @staticmethod
    def _film_degas_min() -> float:
        from moldgen.fabrication.casting import FILM_DEGAS_MIN

        return FILM_DEGAS_MIN

    def _bonding_steps(self) -> list[str]:
        """Demould the top layer, bond it in the nest, fit the tube."""
        b = self
        demould = [
            "Demould the top layer: pull the port pin out along its axis by its head FIRST, "
            "then slide a flat spatula into a pry notch, down the drafted wall, and lift the "
            "layer out. Leave the cured bottom layer in its mould: the nest above it is the "
            "bonding jig."]
        if b.sheet:
            return demould + self._sheet_bond_steps() + [self._tube_step()]
        return demould + [
            f"Bond inside the nest: mix a fresh small batch, brush an even ~{b.film_mm:g} mm film "
            "on the bottom layer in its mould and lower the top layer into the nest as it lay in "
            "its own mould (channel side down, its port tab in the nest's tab recess). The nest "
            f"({b.nest_clearance_mm:g} mm clearance, "
            f"{b.bottom_nest_depth_mm:g} mm deep) centres it on the bottom layer within "
            f"{b.nest_clearance_mm:g} mm. Press lightly from the centre out so no air stays; "
            f"keep the channel and the port free of silicone. Cure (paper: {C.PAPER_BOND_C:g} C "
            f"for {C.PAPER_BOND_H:g} h; room temperature {C.ECOFLEX_RT_CURE_ADVISED_H:g} h), then "
            "lift the actuator out by the pry notches.",
            self._tube_step(),
        ]

    def _tube_step(self) -> str:
        from moldgen.geometry.port import PORT_RUN_MIN_MM

        b = self
        return (
            f"Tube: the port is a round, sealed hole of {b.port_diameter_mm:g} mm, "
            f"{b.tube_od_mm - b.port_diameter_mm:g} mm under the {b.tube_od_mm:g} mm tube, "
            f"straight for {b.port_length_mm:.1f} mm. Cut the tube square, wet its end with "
            f"fresh Ecoflex (or Sil-Poxy) and push it in along the port's axis "
            f"{PORT_RUN_MIN_MM:g} mm or more, but less than {b.port_length_mm:.0f} mm (it must "
            "stay in the straight run, short of the channel). Let it cure, then test at low "
            "pressure under water for leaks.")

    def _finishing_steps(self) -> list[str]:
        """The suction face (any design may be used for adhesion), assistors, fins."""
        b = self
        who = "adhesion actuator" if b.adhesion else "if the actuator is used for adhesion"
        out = [
            f"Suction face ({who}): the underside of the bottom layer seals "
            "against the surface it holds, and the printed floor's layer lines would leave "
            "leak paths in it. Before pouring the bottom layer, lay a disc of smooth film "
            "(PET or acetate, <= 0.1 mm, cut to the cup) flat on its floor, or print the "
            "bottom mould with ironing on its floor; pour by weight as above (the film only "
            "lifts the surface, not the thickness)."]
        if b.n_assistors:
            out.append(
                f"Assistors: push the {b.n_assistors} clips over the rim at the angles in the "
                f"report (clear of the port); each slot is {b.assistor_squeeze_mm:g} mm thinner "
                "than the actuator, so it clamps; a drop of Sil-Poxy in the slot makes it "
                "permanent.")
        if b.n_fins:
            out.append(
                f"Fins: glue the {b.n_fins} fin tabs under the rim at the angles in the report "
                "with fresh Ecoflex, working it through the tabs' keying holes so it cures into "
                "rivets (Ecoflex does not stick to PLA or PET).")
        if b.coupon:
            out.append(self._coupon_test_step())
        return out


#: The h_f step of the as-built sensitivity, mm: the section FE is remeshed for the changed
#: layer, and at the verdict's 1.5 mm mesh a 0.1 mm step would be within the mesh's own noise
#: on phi (~0.02 deg, docs/benchmarks.md ladder) of the change it measures (~0.03 deg per
#: 0.1 mm: docs/simulate-validation.md, section 3, h_f 1 -> 3 mm); one 0.5 mm forward step,
#: read per HF_STEP_MM (linear over 0.5 mm: ~13 % of the change is mesh noise).
FE_HF_STEP_MM = 0.5


def _phi(spec, material=None, **change) -> float:
    """phi of the moulds as built at 4 mL (the headline's point)."""
    from moldgen.simulate.verdict import reference_phi

    return reference_phi(dataclasses.replace(spec, **change) if change else spec,
                         material=material)


def _hf_step(spec) -> float:
    """The signed h_f step of the sensitivity: forward, or backward at the top of h_f's range."""
    hi = next(f for f in dataclasses.fields(spec) if f.name == "h_f").metadata["range"].hi
    return FE_HF_STEP_MM if spec.h_f + FE_HF_STEP_MM <= hi else -FE_HF_STEP_MM


def stepped_phi(spec, material=None) -> float:
    """The as-built phi at 4 mL with h_f moved by :func:`_hf_step` (the build runs it in its
    verdict thread, beside the CSG)."""
    return _phi(spec, material, h_f=spec.h_f + _hf_step(spec))


def _hf_sensitivity(spec, phi: float, material=None, stepped: float | None = None
                    ) -> tuple[float, float]:
    """(change of the as-built phi at 4 mL per HF_STEP_MM more h_f, phi if poured to the full
    h_f + film), from one FE step of FE_HF_STEP_MM (backward where h_f + step would leave h_f's
    allowed range: the sheet must not reject a valid design for a value the user never gave);
    the full pour is extrapolated linearly."""
    step = _hf_step(spec)
    if stepped is None:
        stepped = stepped_phi(spec, material)
    per_step = (stepped - phi) * HF_STEP_MM / step
    return per_step, phi + per_step * C.BOND_FILM_MM / HF_STEP_MM


def bench_for(spec, lay, prediction, parts, material=None, stepped_phi: float | None = None
              ) -> Bench:
    """The numbers of the bench procedure for a build (``parts``: moldgen.result.PartResult;
    ``prediction``: moldgen.prediction.DesignPrediction -- without its as-built headline, a
    --no-verify build, the sheet names no rim angle)."""
    from moldgen.geometry import volumes
    from moldgen.geometry.assistor_profile import ASSISTOR_SQUEEZE_MM

    by = {p.name: p for p in parts}
    rho = C.ECOFLEX_0050_DENSITY_G_CM3
    vol = volumes.cast_volumes(spec, lay)
    for key in ("top", "bottom"):
        if key in by and by[key].cast_mm3 is not None:
            vol[key] = by[key].cast_mm3
    pin = by.get("pin")
    phi = prediction.phi_deg
    lh, layers = lay.layer_height()
    per_step, full_pour = ((None, None) if phi is None
                           else _hf_sensitivity(spec, phi, material, stepped_phi))
    plan = volumes.sheet_plan(spec)
    sheet, film_g, gauge, film_min = None, 0.0, 0.0, 0.0
    if plan is not None:
        from moldgen.fabrication import outline
        from moldgen.fabrication.casting import film_timeline
        from moldgen.geometry.nest import fill_gauge_step

        sheet = {**plan.to_dict(), "files": outline.file_names(spec.name)}
        film_g = volumes.bond_film_cast(spec) / 1000.0 * rho
        gauge = fill_gauge_step(spec)
        film_min = film_timeline({"mix_g": 0.0})["total_min"]
    coupon = by.get("coupon")
    coupon_info = None
    if coupon is not None:
        coupon_info = _coupon_bench(spec, coupon, rho)
    return Bench(
        name=spec.name, R=spec.R, h_f=spec.h_f,
        top_fill_g=vol["top"] / 1000.0 * rho, bottom_fill_g=vol["bottom"] / 1000.0 * rho,
        top_headroom_mm=C.HEADROOM_MM, bottom_nest_depth_mm=C.NEST_DEPTH_MM,
        nest_clearance_mm=C.NEST_CLEARANCE_MM,
        fill_step_mm=C.NEST_CLEARANCE_MM - spec.bond_margin,
        bottom_pour_mm=spec.h_f - C.BOND_FILM_MM, film_mm=C.BOND_FILM_MM,
        port_diameter_mm=lay.port.diameter, port_length_mm=lay.port.length,
        tube_od_mm=spec.tube_od, pin_file=pin.file if pin is not None else None,
        pin_length_mm=(pin.insert or {}).get("length_mm", 0.0) if pin is not None else 0.0,
        layer_height_mm=lh, rib_top_rise_mm=lay.rib_top_rise, rib_top_layers=layers,
        phi_deg=phi, phi_per_step_deg=per_step, phi_full_pour_deg=full_pour,
        n_assistors=spec.assistor_count, assistor_squeeze_mm=ASSISTOR_SQUEEZE_MM - spec.clearance,
        n_fins=spec.n_fins, adhesion="adhesion" in spec.name.lower(),
        sheet=sheet, film_g=film_g, gauge_step_mm=gauge, film_total_min=film_min,
        coupon=coupon_info)


def _coupon_bench(spec, part, rho: float) -> dict[str, Any]:
    """The coupon's numbers for the bench procedure: its grams, dimensions (moldgen.spec.coupon)
    and the loads to hang: up to the force at which an incompressible neo-Hookean coupon of
    the spec's E_s (mu = E_s / 3) reaches 100 % strain, F = mu A0 (lambda - lambda^-2) at
    lambda = 2, in about eight steps (both rounded to 5 g)."""
    from moldgen.spec import coupon as D

    mu_kpa = spec.E_s / 3.0
    area_mm2 = D.WIDTH_MM * D.THICKNESS_MM
    force_n = mu_kpa * area_mm2 * 1e-3 * (2.0 - 0.25)
    max_g = force_n / 9.81 * 1000.0
    step_g = max(5.0, 5.0 * round(max_g / 8.0 / 5.0))
    return {"file": part.file, "fill_g": part.cast_mm3 / 1000.0 * rho,
            "gauge_mm": D.GAUGE_MM, "width_mm": D.WIDTH_MM, "thickness_mm": D.THICKNESS_MM,
            "E_s_kpa": spec.E_s, "force_100pct_n": force_n,
            "mass_max_g": max(step_g, 5.0 * round(max_g / 5.0)), "mass_step_g": step_g}
