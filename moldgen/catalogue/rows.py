"""The catalogue's row of one design: the index columns summarised from a build report, or a
failed row with its error. Plain dicts: rows travel between processes and into JSON.
"""

from __future__ import annotations

import math
import traceback
from pathlib import Path
from typing import Any, Mapping

import moldgen
from moldgen.errors import MoldgenError
from moldgen.spec.designspec import DesignSpec

from moldgen.catalogue.store import STATUS_FAILED

#: Index columns after the spec (one row per design). ``files`` is ';'-joined in the CSV. First
#: the prediction (the moulds as built, report ``prediction``): phi at 4 mL and at the working
#: point (the working pressure, or the envelope's end: ``as_built_limited_by``), the dome height
#: and cavity at 4 mL; the plate model's tiers last, empty where a tier is outside its validity.
RESULT_COLUMNS = (
    "as_built_phi_4ml_deg", "as_built_phi_working_deg", "as_built_working_kpa",
    "as_built_limited_by", "as_built_convex_face", "dome_height_mm", "cavity_volume_ml",
    "channel_volume_ml", "silicone_mass_g", "triangles", "phi_composite_deg", "phi_thin_deg",
)
#: Prediction values some designs carry (large-deflection and FE routes, adhesion and gripper
#: designs): copied into the row under the same name when the build's prediction has them, and
#: shown in the index when any row does.
OPTIONAL_COLUMNS = (
    "phi_deg_large", "phi_deg_fe", "adhesion_force_n", "cavity_pressure_kpa",
    "gripper_aperture_mm",
)
#: Columns of a design simulated with ``--simulate`` (:func:`simulate_columns`), shown in the
#: index when any row has them.
SIMULATE_COLUMNS = ("phi_deg_simulated", "simulated_pressure_kpa", "simulate_stopped")
#: The rest of the build's as-built verdict (report ``as_built``). Shown when any row was
#: verified.
AS_BUILT_COLUMNS = ("as_built_max_pressure_kpa",)


def as_built_columns(report: Mapping[str, Any]) -> dict[str, Any]:
    """The as-built columns of a report (all None if it was not verified)."""
    ab = report.get("as_built") or {}
    if not ab.get("points"):
        return {k: None for k in ("as_built_convex_face", "as_built_phi_4ml_deg",
                                  "as_built_phi_working_deg", "as_built_working_kpa",
                                  "as_built_max_pressure_kpa", "as_built_limited_by")}
    pts = {p["label"]: p for p in ab["points"]}
    env = ab.get("envelope") or {}
    return {"as_built_convex_face": ab.get("convex_face"),
            "as_built_phi_4ml_deg": _num((pts.get("4 mL") or {}).get("phi_deg")),
            "as_built_phi_working_deg": _num((pts.get("working") or {}).get("phi_deg")),
            "as_built_working_kpa": _num((pts.get("working") or {}).get("pressure_kpa")),
            "as_built_max_pressure_kpa": _num(env.get("max_pressure_kpa")),
            "as_built_limited_by": env.get("limited_by")}


def _plate_value(plate: Mapping[str, Any], key: str, tier: str) -> float | None:
    """A plate tier's value, None where the tier is outside its validity."""
    v = (plate.get("tiers") or {}).get(tier)
    if v is not None and not v.get("valid", True):
        return None
    return _num(plate.get(key))


def simulate_columns(sim) -> dict[str, Any]:
    """The index columns of a section simulation: phi and pressure at the last converged load
    step, and why the continuation stopped (None: it reached the last pressure)."""
    last = sim.steps[-1] if sim.steps else None
    return {"phi_deg_simulated": _num(last.phi_deg) if last else None,
            "simulated_pressure_kpa": _num(last.pressure_kpa) if last else None,
            "simulate_stopped": sim.stopped}


def _num(x: Any) -> float | None:
    try:
        y = float(x)
    except (TypeError, ValueError):
        return None
    return y if math.isfinite(y) else None


def summarise(report: Mapping[str, Any], spec: DesignSpec) -> dict[str, Any]:
    """The index columns of one build report."""
    pred = report.get("prediction") or {}
    plate = pred.get("plate") or {}
    channel = report.get("channel") or {}
    parts = report.get("parts") or {}
    tri = [p.get("triangles") for p in parts.values() if isinstance(p, Mapping)]
    tier_of = {"phi_deg_large": "large", "phi_deg_fe": "fe"}
    optional = {k: _plate_value(plate, k, tier_of.get(k, "composite"))
                for k in OPTIONAL_COLUMNS if plate.get(k) is not None}
    return {
        **as_built_columns(report),
        "dome_height_mm": _num(pred.get("dome_height_mm")),
        "cavity_volume_ml": _num(pred.get("cavity_volume_ml")),
        "channel_volume_ml": _num(channel.get("volume_ml")),
        "silicone_mass_g": _silicone_mass(report.get("silicone")),
        "triangles": int(sum(t for t in tri if isinstance(t, (int, float)))) if tri else None,
        "phi_composite_deg": _plate_value(plate, "phi_deg_composite", "composite"),
        "phi_thin_deg": _plate_value(plate, "phi_deg_thin", "thin"),
        **optional,
        "parts": sorted(parts),
    }


def _silicone_mass(silicone: Any) -> float | None:
    """Total mass over the report's silicone layers (``mass_g`` per layer, or a total)."""
    if not silicone:
        return None
    if isinstance(silicone, Mapping):
        total = silicone.get("total")
        if isinstance(total, Mapping) and _num(total.get("mass_g")) is not None:
            return _num(total["mass_g"])
        for k in ("total_mass_g", "mass_g"):
            if _num(silicone.get(k)) is not None:
                return _num(silicone[k])
        layers = silicone.get("layers", silicone)
        items = (v for k, v in layers.items() if k != "total") if isinstance(layers, Mapping) \
            else layers
    else:
        items = silicone
    masses = [_num(x.get("mass_g")) for x in items if isinstance(x, Mapping)]
    masses = [m for m in masses if m is not None]
    return round(sum(masses), 6) if masses else None


def failed_row(task: Mapping[str, Any], error: str, build_s: float | None = None
               ) -> dict[str, Any]:
    """The row of a design that could not be built (an invalid point, a failing build or a
    worker that died): the spec as far as known, empty result columns, the error."""
    spec = dict(task.get("spec") or task.get("point") or {})
    if "R_in" not in spec and isinstance(spec.get("R"), (int, float)) \
            and isinstance(spec.get("rin"), (int, float)):
        spec["R_in"] = spec["R"] * spec["rin"]
    return {
        "id": task["id"], "name": spec.get("name", ""),
        "status": STATUS_FAILED, "error": error, "tool_version": moldgen.__version__,
        "spec": spec,
        **{k: None for k in RESULT_COLUMNS}, "files": [], "build_s": build_s,
    }


def error_text(exc: BaseException) -> str:
    """One line for the index: the exception, and where a non-moldgen error was raised."""
    if isinstance(exc, MoldgenError):
        return f"{type(exc).__name__}: {exc}"
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" (at {Path(tb[-1].filename).name}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"
