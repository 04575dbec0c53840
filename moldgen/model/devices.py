"""Per-device outputs of :func:`moldgen.model.predict` and the tier advice.

Which design gets what (the rule, also in README):

* **adhesion** (holding force, cavity under-pressure): a plain disk -- R_in = 0, no fins, no
  assistors (the adhesion template is one; the swimmer has fins, the gripper is an annulus with
  assistors).
* **gripper** (finger-tip positions, aperture): a design with assistors (assistor_count > 0).
* **bifurcation** check: every disk.

Each uses the most complete plate tier computed for the request: ``large`` when it was asked for,
else ``composite`` (closed form, numpy only). The fe tier is not used here (it has no pressure
load).
"""

from __future__ import annotations

import math
from typing import Any

from moldgen.model import loads
from moldgen.model.large import laminate

#: Relative band of the composite (linear) rim angle against the large-rotation model within which
#: composite is "good enough" (the issue's 5 %).
TIER_BAND_REL = 0.05
#: peak |misfit| x (R/H)^2 above which composite leaves that band for some profile, measured by
#: benchmarks/model_tiers.py (map over peak strain and H/R for the paper's three templates'
#: profiles and the uniform profile; smallest crossing 0.459 at H/R = 0.33, strain 0.05, the
#: adhesion profile; rounded down). Conservative: the swimmer (2.9 % off) is flagged too.
TIER_BAND_INDICATOR = 0.45


def wants_adhesion(spec) -> bool:
    return spec.rin == 0.0 and spec.n_fins == 0 and spec.assistor_count == 0


def wants_gripper(spec) -> bool:
    return spec.assistor_count > 0


def band_indicator(spec, profile) -> float:
    """peak |misfit| x (R/H)^2, the variable of the benchmark's 5 % map (H = h_s + h_f)."""
    h, e0, e1 = profile.segments(spec.rin)
    peak = max(max(abs(float(v)) for v in e0), max(abs(float(v)) for v in e1)) if len(h) else 0.0
    return peak * (spec.R / (spec.h_s + spec.h_f)) ** 2


def device_outputs(spec, profile, out: dict[str, Any], warnings: list[str],
                   large=None) -> dict[str, Any]:
    lam = laminate(spec)
    res: dict[str, Any] = {}
    tier = "large" if large is not None else "composite"
    phi_rad = large.phi_rad if large is not None else math.radians(out["phi_deg_composite"])
    if wants_adhesion(spec):
        lin = loads.adhesion_linear(spec, out["cavity_volume_ml_composite"], lam.D)
        ad = loads.adhesion_large(spec, profile, lin) if large is not None else lin
        res["adhesion"] = ad.to_dict()
    if wants_gripper(spec):
        u_r = (large.rim_u_r_mm if large is not None
               else loads.linear_rim_u_r(spec, profile, lam.membrane))
        res["gripper"] = loads.gripper(spec, tier, phi_rad, u_r, lam.z_n).to_dict()
    ratio, warn = loads.bifurcation(spec, lam.A, lam.D, phi_rad)
    if math.isfinite(ratio):
        res["bifurcation_ratio"] = ratio
    if warn and not ratio >= 1.0:   # past it: the tiers are invalid (moldgen.model.api)
        warnings.append(warn)
    return res


def tier_advice(spec, profile, out: dict[str, Any]) -> list[str]:
    """Why the composite tier leaves its 5 % band against the large-rotation plate (empty: it
    stays in it, or a more complete tier is reported)."""
    if spec.model not in ("composite", "thin"):   # a more complete tier is already reported
        return []
    if out.get("phi_deg_large"):
        dev = out["phi_deg_composite"] / out["phi_deg_large"] - 1.0
        if abs(dev) > TIER_BAND_REL:
            return [f"composite rim angle differs from the large-rotation model by {dev:+.1%} "
                    f"(> {TIER_BAND_REL:.0%}): report --model large"]
        return []
    q = band_indicator(spec, profile)
    if q > TIER_BAND_INDICATOR:
        return [f"peak strain x (R/H)^2 = {q:.3g} exceeds {TIER_BAND_INDICATOR:g}, where the "
                f"composite model can leave its {TIER_BAND_REL:.0%} band against the "
                "large-rotation model (benchmarks/model_tiers.py map): check with --model large"]
    return []
