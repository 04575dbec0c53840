"""One prediction per design: the moulds as built.

:func:`predict` is the answer every command shows (``moldgen predict``, the build summary,
report.json ``prediction``, the casting sheet, the catalogue, ``moldgen design``, serve's
headline, the part files' annotations): the section FE of the section the moulds and the
construction make (:func:`moldgen.simulate.verdict.as_built`), at named conditions --

- ``"4 mL"``: the paper's reference input volume (its DIC and Fig 2-3 are at 4 mL);
- ``"working"``: the design's working pressure (``spec.working_pressure``), or the end of the
  envelope where the section balloons or reaches its limit point first (``limited_by`` says
  which).

The headline (``phi_deg``, ``dome_height_mm``, ``cavity_volume_ml``) is the 4 mL point, the
condition named beside it (``condition``). The paper's analytic plate model (Eq. 2-5) stays, as
what it is: the ``plate`` block (:class:`moldgen.model.Prediction`), with its misfit profile
named -- by default the simulated top-surface strain of the same FE run where the layer carries
a sheet, the paper's DIC calibration where it does not -- and each tier's validity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

#: The point whose numbers are the headline: the paper's reference input volume.
HEADLINE_POINT = "4 mL"


@dataclass(frozen=True)
class DesignPrediction:
    """The as-built prediction of one design (see the module docstring).

    ``as_built`` is None only where the FE was not run (a build with ``--no-verify``); then
    there is no headline (``phi_deg`` is None), and ``skipped`` says why.
    """

    spec: Any
    plate: Any                       # moldgen.model.Prediction
    as_built: Any = None             # moldgen.simulate.verdict.AsBuilt
    skipped: str | None = None

    # --- the headline ---------------------------------------------------------------------
    @property
    def is_dome(self) -> bool:
        """The headline's state is a stable dome (False: the run leaves the axisymmetric dome
        for a non-axisymmetric mode before 4 mL, moldgen.simulate.stability)."""
        return self.as_built is not None and self.as_built.reference_is_dome

    @property
    def fold(self) -> dict | None:
        """The first critical point where the dome is left before 4 mL (None: no such)."""
        if self.as_built is None or self.as_built.reference_is_dome:
            return None
        return self.as_built.bifurcation

    @property
    def headline(self):
        """The 4 mL point (None: no FE run, or the state there is no longer a dome)."""
        return self.as_built.point(HEADLINE_POINT) if self.is_dome else None

    @property
    def phi_deg(self) -> float | None:
        return self.headline.phi_deg if self.headline is not None else None

    @property
    def dome_height_mm(self) -> float | None:
        return self.headline.dome_height_mm if self.headline is not None else None

    @property
    def cavity_volume_ml(self) -> float | None:
        return self.headline.cavity_volume_ml if self.headline is not None else None

    def profile(self) -> dict[str, Any] | None:
        """The headline's dome profile as built: ``{"r_mm", "u_z_mm", "phi_deg"}`` of the
        deformed bottom face at 4 mL (None without a headline)."""
        if self.headline is None or self.as_built.run is None:
            return None
        step = self.as_built.run.step_at(input_volume_ml=self.headline.input_volume_ml)
        if step is None or not step.bottom_profile:
            return None
        r, u = step.bottom_profile
        return {"r_mm": list(r), "u_z_mm": list(u), "phi_deg": self.phi_deg,
                "label": "as built"}

    def picture_input(self) -> dict[str, Any] | None:
        """What the dome-profile picture draws: the as-built profile, else the plate model's
        where its reported tier is valid, else nothing (moldgen.fabrication.preview)."""
        prof = self.profile()
        if prof is not None:
            return prof
        p = self.plate
        if p.valid(p.model):
            return {"r_mm": list(p.r_mm), "u_z_mm": list(p.u_z_mm), "phi_deg": p.phi_deg,
                    "label": f"plate model ({p.model})"}
        return {"r_mm": [], "u_z_mm": [], "phi_deg": None, "label": ""}

    @property
    def working(self):
        return self.as_built.working if self.as_built is not None else None

    @property
    def condition(self) -> dict[str, Any] | None:
        if self.as_built is None:
            return None
        return self.as_built.point(HEADLINE_POINT).condition()

    @property
    def working_limited_by(self) -> str | None:
        """None where the working pressure was reached, else what ended the envelope first."""
        if self.as_built is None or self.as_built.working_reached:
            return None
        return self.as_built.envelope.limited_by

    @property
    def warnings(self) -> tuple[str, ...]:
        """What qualifies the headline (the plate block's own warnings stay with it)."""
        if self.as_built is None:
            return ()
        out = []
        ab = self.as_built
        if not ab.domes_as_annotated:
            out.append(f"as built the {ab.convex_face} face domes convex "
                       + ("(the paper's doming is top convex, phi > 0): these moulds dome the "
                          "other way; use a reinforced strain limiter (--strain-limiter paper|"
                          "fibreglass|silk)" if ab.construction.startswith("no sheet") else
                          "(the paper's doming is top convex, phi > 0): a stiffer sheet "
                          "(--sheet-stiffness) or a thinner roof (--hs, --hc) would help; run "
                          "`moldgen simulate` to see the section"))
        return tuple(out)

    # --- lines ---------------------------------------------------------------------------
    def headline_line(self) -> str:
        """The first line a user reads (:func:`headline_text`)."""
        return headline_text(self.to_dict(with_as_built=False))

    def plate_line(self) -> str:
        """The plate model's one labelled line (:func:`plate_text`)."""
        return plate_text(plate_block(self.plate))

    # --- the part files' annotation -----------------------------------------------------
    def stl_header(self) -> str:
        """The text of every STL's 80-byte header: units and the as-built headline."""
        if self.as_built is None:
            return "moldgen binary STL, units: mm; no prediction (--no-verify)"
        if self.headline is None:
            f = self.fold
            return (f"moldgen STL mm; as built: no dome at 4 mL (folds, n = {f['n']}, at "
                    f"{f['pressure_kpa']:.3g} kPa)")
        h = self.headline
        return (f"moldgen STL mm; as built: phi {h.phi_deg:.2f} deg, cavity "
                f"{h.cavity_volume_ml:.2f} mL at {h.label} {h.pressure_kpa:.3g} kPa")

    def metadata(self) -> dict[str, str]:
        """The 3MF's namespaced ``<metadata>`` (moldgen:name -> value)."""
        if self.as_built is None:
            return {"prediction": "none (--no-verify)"}
        if self.headline is None:
            f = self.fold
            return {"model": "as built (section FE)", "condition": HEADLINE_POINT,
                    "dome": "no", "bifurcation_n": str(f["n"]),
                    "bifurcation_pressure_kpa": f"{f['pressure_kpa']:.4f}",
                    "bifurcation_input_volume_ml": f"{f['input_volume_ml']:.4f}",
                    "bifurcation_phi_deg": f"{f['phi_deg']:.4f}"}
        h, w = self.headline, self.working
        return {"model": "as built (section FE)", "condition": h.label,
                "phi_deg": f"{h.phi_deg:.4f}", "dome_height_mm": f"{h.dome_height_mm:.4f}",
                "cavity_volume_ml": f"{h.cavity_volume_ml:.4f}",
                "pressure_kpa": f"{h.pressure_kpa:.4f}",
                "input_volume_ml": f"{h.input_volume_ml:.4f}",
                "working_phi_deg": f"{w.phi_deg:.4f}",
                "working_pressure_kpa": f"{w.pressure_kpa:.4f}",
                "working_limited_by": self.working_limited_by or "reached"}

    # --- JSON ------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """``moldgen predict --json`` and serve's ``/api/predict``: :meth:`to_dict` with the
        spec."""
        return {**self.to_dict(), "spec": self.spec.to_dict()}

    def to_dict(self, with_as_built: bool = True) -> dict[str, Any]:
        """report.json ``prediction`` / ``moldgen predict --json``: the headline with its
        condition, both points, the envelope, and the ``plate`` block (``with_as_built``: the
        whole verdict too, which report.json keeps beside it as ``as_built``)."""
        d: dict[str, Any] = {
            "phi_deg": self.phi_deg, "dome_height_mm": self.dome_height_mm,
            "cavity_volume_ml": self.cavity_volume_ml, "condition": self.condition,
            "model": "as built (section FE)" if self.as_built is not None else None,
        }
        if self.as_built is not None:
            ab = self.as_built.to_dict()
            w = ab["points"][1]
            d["working"] = {**w, "working_pressure_kpa": self.as_built.working_pressure_kpa,
                            "reached": self.as_built.working_reached,
                            "limited_by": self.working_limited_by}
            d["convex_face"] = ab["convex_face"]
            d["envelope"] = ab["envelope"]
            d["dome"] = self.is_dome
            d["fold"] = self.fold
            d["stability"] = ab.get("stability")
            if with_as_built:
                d["as_built"] = ab
        else:
            d["skipped"] = self.skipped
        d["warnings"] = list(self.warnings)
        d["plate"] = plate_block(self.plate)
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in d.items()}


def working_text(w: dict) -> str:
    """``working (30 kPa, 20 mL): phi ...`` or where the envelope ends first (a prediction's
    ``working`` object)."""
    if w.get("reached"):
        return (f"working ({w['pressure_kpa']:.3g} kPa, {w['input_volume_ml']:.3g} mL): phi "
                f"{w['phi_deg']:.2f} deg")
    return (f"working pressure {w['working_pressure_kpa']:g} kPa beyond the envelope: it ends "
            f"at {w['pressure_kpa']:.3g} kPa, {w['input_volume_ml']:.3g} mL ({w['limited_by']}), "
            f"phi {w['phi_deg']:.2f} deg there")


def headline_text(d: dict) -> str:
    """The headline of a prediction's JSON (:meth:`DesignPrediction.to_dict`, report.json's
    ``prediction``): phi, height and cavity at 4 mL, the working point, the convex face."""
    if d.get("fold"):
        f = d["fold"]
        return (f"predicted (as built): no dome at {d['condition']['label']} -- the actuator "
                f"leaves the axisymmetric dome for the n = {f['n']} mode (a "
                f"{'saddle or cylindrical fold' if f['n'] == 2 else 'non-axisymmetric shape'}) at "
                f"{f['pressure_kpa']:.3g} kPa, {f['input_volume_ml']:.3g} mL (phi "
                f"{f['phi_deg']:.2f} deg there); no axisymmetric number describes it beyond; "
                "a petal sheet (--sheet-petals 8) lets the disk dome")
    if d.get("phi_deg") is None:
        return f"predicted (as built): not run ({d.get('skipped') or 'no verdict'})"
    c = d["condition"]
    return (f"predicted phi (as built): {d['phi_deg']:.2f} deg at {c['label']} "
            f"({c['pressure_kpa']:.3g} kPa); dome height {d['dome_height_mm']:.2f} mm, cavity "
            f"{d['cavity_volume_ml']:.2f} mL; {working_text(d['working'])}; "
            f"{d['convex_face']} face convex")


PLATE_LABEL = "plate model (the paper's Eq. 2-5)"


def plate_block(plate) -> dict[str, Any]:
    """The plate model's labelled JSON block: its tiers' keys as 0.1.x had them
    (``phi_deg_thin``, ``phi_deg_composite``, ...), the misfit profile named, and per tier
    ``valid`` and the reasons (``tiers``)."""
    d = plate.to_dict()
    for k in ("R", "R_in", "rin", "h_s", "h_f", "h_c", "theta", "nu", "strain", "E_f", "E_s"):
        d.pop(k, None)
    return {"label": PLATE_LABEL, **d}


def plate_text(plate: dict) -> str:
    """``plate model (...), misfit simulated: composite phi 5.46 deg ...; thin film not
    applicable (...)`` of a plate block (:func:`plate_block`): every tier computed, a number
    only where the tier is valid."""
    parts = []
    for tier, v in (plate.get("tiers") or {}).items():
        name = "thin film" if tier == "thin" else tier
        if v["valid"]:
            parts.append(f"{name} phi {plate[f'phi_deg_{tier}']:.2f} deg, dome height "
                         f"{plate[f'dome_height_mm_{tier}']:.2f} mm, cavity "
                         f"{plate[f'cavity_volume_ml_{tier}']:.2f} mL")
        else:
            parts.append(f"{name} not applicable ({v['reasons'][0]})")
    return f"{plate.get('label', PLATE_LABEL)}, misfit {plate.get('profile')}: " + "; ".join(parts)


def plate_profile(spec, *, as_built=None):
    """The plate model's misfit profile of ``spec``. A simulated misfit is read from
    ``as_built``'s own run (its 4 mL step) where there is one, so one FE run serves both; an
    explicit ``--profile simulated`` without one runs the FE (through the simulation cache);
    ``auto`` without one is the paper's DIC calibration (moldgen.spec.profiles)."""
    from moldgen.spec.profiles import profile_for_spec, resolved_profile_name

    if resolved_profile_name(spec) == "simulated" and as_built is not None \
            and as_built.run is not None:
        step = as_built.run.step_at(input_volume_ml=as_built.reference.input_volume_ml)
        return profile_for_spec(spec, sim=as_built.run, step=step)
    if spec.profile == "simulated":
        from moldgen.simulate.profile import simulated_profile

        return simulated_profile(spec)
    return profile_for_spec(spec)


def plate_prediction(spec, *, as_built=None, tiers: tuple[str, ...] = ()):
    """The plate model of ``spec`` on :func:`plate_profile`'s misfit."""
    from moldgen.model import predict_profile

    return predict_profile(spec, plate_profile(spec, as_built=as_built), tiers=tiers)


def predict(spec, *, material=None, tiers: tuple[str, ...] = (), progress=None,
            verify: bool = True, skipped: str | None = None) -> DesignPrediction:
    """The as-built prediction of ``spec`` (the module docstring), with the plate block.

    ``material``: the silicone (a name or a material.toml; default the best stable fit);
    ``tiers``: extra plate tiers ("large", "fe"); ``verify=False`` skips the FE (no headline;
    ``skipped`` says why; ``profile = "auto"`` is then the paper's DIC calibration).
    """
    if not verify:
        return DesignPrediction(spec=spec, plate=plate_prediction(spec, tiers=tiers),
                                skipped=skipped or "--no-verify: the section FE of the moulds "
                                                   "as built was not run")
    from moldgen.simulate.verdict import as_built as verdict

    ab = verdict(spec, material=material, progress=progress)
    return DesignPrediction(spec=spec, plate=plate_prediction(spec, as_built=ab, tiers=tiers),
                            as_built=ab)
