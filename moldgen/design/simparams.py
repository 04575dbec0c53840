"""The free parameters of design by simulation (:mod:`.simdesign`): their names and aliases
(``--free``), spec fields, units and reporting steps, the range each is searched over and its
value in a design."""

from __future__ import annotations

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.spec.designspec import DesignSpec

#: The theta window of the simulation search, deg: the paper's tilts (-1.5, +1.5 deg) three
#: times over. The plate model's window (inverse: the calibrated profile's -1.5..3 deg) does not
#: apply: the FE takes the tilt from the geometry, not from a calibrated profile. A design
#: whose channel no longer fits the layer at some theta is infeasible there (layout check).
SIM_THETA_RANGE_DEG = (-4.5, 4.5)

#: name -> (spec field, unit, rounding of the reported value)
PARAMETERS = {
    "theta": ("theta", "deg", 1e-3),
    "hf": ("h_f", "mm", 1e-3),
    "hc": ("h_c", "mm", 1e-3),
    "channel_width": ("channel_width", "mm", 1e-3),
    "channel_wall": ("channel_wall", "mm", 1e-3),
    "sheet": ("sheet_stiffness", "N/mm", 1e-2),
}
_ALIASES = {"hf": "hf", "h_f": "hf", "hc": "hc", "h_c": "hc", "channelwidth": "channel_width",
            "width": "channel_width", "channel_width": "channel_width",
            "channelwall": "channel_wall", "wall": "channel_wall",
            "channel_wall": "channel_wall", "sheet": "sheet", "sheetstiffness": "sheet",
            "sheet_stiffness": "sheet", "theta": "theta"}
#: Sheet stiffness window, N/mm: from a soft fabric (silk ~70, moldgen.spec.construction.SHEETS)
#: down a decade, up to 2.5x paper's 400.
SHEET_RANGE_N_PER_MM = (5.0, 1000.0)
#: Channel width and wall: the layout's minimum up to this, mm.
CHANNEL_MAX_MM = 10.0


def parse_free(text: str | None) -> tuple[str, ...]:
    """``"hf,sheet"`` -> ("theta", "hf", "sheet"); theta is always free (first)."""
    names = ["theta"]
    for part in (text or "").split(","):
        key = part.strip().lower().replace("-", "_")
        if not key:
            continue
        name = _ALIASES.get(key) or _ALIASES.get(key.replace("_", ""))
        if name is None:
            raise SpecError("--free", text, "a comma list of hf, hc, channel_width, "
                            "channel_wall, sheet (theta is always free)")
        if name not in names:
            names.append(name)
    return tuple(names)


def parameter_range(base: DesignSpec, name: str) -> tuple[float, float]:
    if name == "theta":
        return SIM_THETA_RANGE_DEG
    if name == "hf":
        return (C.BOND_FILM_MM + 0.2, base.h_s)
    if name == "hc":
        return (C.MIN_CHANNEL_MM, base.h_s - C.MIN_SILICONE_ROOF_MM)
    if name == "channel_width":
        return (C.MIN_CHANNEL_MM, CHANNEL_MAX_MM)
    if name == "channel_wall":
        return (C.MIN_SILICONE_WALL_MM, CHANNEL_MAX_MM)
    if name == "sheet":
        if base.strain_limiter == "none":
            raise SpecError("--free", "sheet", "a design with a sheet (--strain-limiter is none)")
        return SHEET_RANGE_N_PER_MM
    raise SpecError("--free", name, ", ".join(PARAMETERS))


def current_value(spec: DesignSpec, name: str) -> float:
    if name == "sheet":
        from moldgen.spec.construction import construction

        sheet = construction(spec).sheet
        return sheet.stiffness_kpa_mm / 1e3 if sheet is not None else 0.0
    return float(getattr(spec, PARAMETERS[name][0]))
