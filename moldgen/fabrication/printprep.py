"""Print preparation inside a build: the parts checked against the printer's build volume before
any CSG (:func:`preflight`), slicer estimates per part (``--slice``) and one plate of all parts
(``--plate``), both from the meshes the build holds in memory.

* :func:`slice_parts` slices every part with CuraEngine (moldgen.files.slicer, parts in parallel) and
  returns the parts with their print time, filament length and mass, and the totals (a part
  printed n times -- assistors, fins -- counts n times in the total);
* :func:`plate` arranges every printed copy of every part on one 223 x 223 mm bed
  (moldgen.fabrication.plate) as one 3MF (one object per copy) and one STL, as bytes.

Nothing here writes the design's files (moldgen.build writes them, once). CuraEngine's input
STLs and G-code are scratch files in a temporary directory, never in the output.
"""

from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path
from typing import Any, Mapping

from moldgen import constants as C
from moldgen.errors import MoldgenError, SlicerError, SpecError
from moldgen.files.parts import PART_KEYS, checked_3mf, object_names
from moldgen.spec.designspec import DesignSpec

_SUMMARY_KEYS = ("print_time_s", "print_time_h", "filament_m", "filament_g", "layers")


# --- preflight ---------------------------------------------------------------------------------
def preflight(spec: DesignSpec, parts: tuple[str, ...] | list[str], lay=None) -> None:
    """Reject, before any CSG, parts that cannot fit the Ultimaker 2+ build volume."""
    bx, by, bz = C.ULTIMAKER2P_BUILD_MM
    if "assistor" in parts:
        from moldgen.geometry.assistor import extent

        ax, ay, az = extent(spec)
        longest = max(ax, ay)
        if longest > max(bx, by) or min(ax, ay) > min(bx, by) or az > bz:
            raise SpecError("--finger-length", spec.finger_length,
                            f"an assistor that fits the Ultimaker 2+ ({bx:g} x {by:g} x {bz:g} "
                            f"mm); it would be {longest:.1f} mm long",
                            "shorten --finger-length (the clip also grows with --hs, --hf)")
    if "top" not in parts and "bottom" not in parts:
        return
    from moldgen.geometry.moulds import mould_extent

    ext = mould_extent(spec, lay)
    for p in ("top", "bottom"):
        if p not in parts:
            continue
        dx, dy, dz = ext[PART_KEYS[p]]
        dx = max(dx, dy)  # the port's tab makes the footprint longer one way
        if dx > min(bx, by) or dz > bz:
            hint = "lower --R" + (" or --bond-margin" if p == "bottom" and spec.bond_margin else "")
            raise SpecError("--R", spec.R,
                            f"a {PART_KEYS[p].replace('_', ' ')} that fits the Ultimaker 2+ "
                            f"({bx:g} x {by:g} x {bz:g} mm); it would be {dx:.1f} mm across",
                            hint + " or thin --mould-wall")


# --- slicing ------------------------------------------------------------------------------

def slice_parts(parts: tuple, manifest: Mapping[str, str], *,
                previous: Mapping[str, Any] | None = None, jobs: int | None = None,
                settings: Mapping[str, object] | None = None) -> tuple[tuple, dict]:
    """``(parts with .slice set, the report's "slice" summary)``.

    ``previous``: the replaced report's ``parts``; a part whose file has the same sha256 and
    was sliced with the same settings keeps its estimates without re-slicing. Raises
    SlicerError naming each part that did not slice or left the build volume.
    """
    from moldgen.files import export
    from moldgen.files import slicer

    s = slicer.find_slicer()
    settings = dict(settings or {})
    estimates: dict[str, dict] = {}
    for p in parts:
        prev = ((previous or {}).get(p.key) or {}).get("slice")
        sha = manifest.get(p.file)
        if isinstance(prev, dict) and sha and prev.get("sha256") == sha \
                and prev.get("settings") == settings:
            estimates[p.key] = prev
    todo = [p for p in parts if p.key not in estimates]
    if todo:
        with tempfile.TemporaryDirectory(prefix="moldgen-slice-") as tmp:
            stls = {}
            for p in todo:
                path = Path(tmp) / f"{p.key}.stl"
                path.write_bytes(export.stl_bytes(p.vertices, p.faces))  # CuraEngine's input
                stls[p.key] = path
            results = slicer.slice_many(stls, jobs=jobs, settings=settings)
        for p in todo:
            est = results[p.key].estimates()
            est["sha256"] = manifest.get(p.file)
            est["settings"] = settings
            estimates[p.key] = est
    parts = tuple(dataclasses.replace(p, slice=estimates[p.key]) for p in parts)
    return parts, _slice_summary(parts, str(s.printer_def), settings)


def _slice_summary(parts: tuple, definition: str, settings: Mapping[str, object]) -> dict:
    from moldgen.files import slicer

    total_t = total_mm3 = 0.0
    per_part = {}
    for p in parts:
        total_t += p.slice["print_time_s"] * p.copies
        total_mm3 += p.slice["filament_mm3"] * p.copies
        per_part[p.key] = {k: p.slice[k] for k in _SUMMARY_KEYS}
        per_part[p.key]["copies"] = p.copies
    return {
        "engine": "CuraEngine",
        "definition": definition,
        "settings": {"center_object": True, **settings},
        "filament": {"diameter_mm": C.UM2P_FILAMENT_DIAMETER_MM, "material": "PLA",
                     "density_g_cm3": C.PLA_DENSITY_G_CM3},
        "parts": per_part,
        "total": {
            "print_time_s": total_t,
            "print_time_h": round(total_t / 3600.0, 3),
            "filament_mm3": total_mm3,
            "filament_m": round(slicer.filament_length_m(total_mm3), 3),
            "filament_g": round(slicer.filament_mass_g(total_mm3), 2),
        },
        "note": "Ultimaker 2+ definition defaults (0.1 mm layers, 20 % infill, brim); every "
                "part printed separately; totals count each copy",
    }


# --- one plate ----------------------------------------------------------------------------

def plate_names(name: str) -> dict[str, str]:
    return {"3mf": f"{name}-plate.3mf", "stl": f"{name}-plate.stl"}


def plate(name: str, parts: tuple, *, formats: tuple[str, ...] = ("3mf", "stl")
          ) -> tuple[dict[str, bytes], dict]:
    """Every copy of every part arranged on one bed: ``({file name: bytes}, the report's
    "plate" section)``. Raises :class:`moldgen.fabrication.plate.PlateError` (naming the parts and the
    overflow) when they do not fit."""
    import numpy as np

    from moldgen.files import checks
    from moldgen.files import export
    from moldgen.fabrication import plate as P

    bounds: dict[str, Any] = {}
    source: dict[str, Any] = {}
    for p in parts:
        v = np.asarray(p.vertices, dtype=np.float64)
        b = (tuple(v.min(axis=0)), tuple(v.max(axis=0)))
        for obj in object_names(p.key, p.copies):
            bounds[obj], source[obj] = b, p
    layout, transforms = P.arrange_bounds(bounds)
    placed = []
    for obj, m in transforms.items():
        mat = np.asarray(m, dtype=np.float64)
        v = np.asarray(source[obj].vertices, dtype=np.float64)
        placed.append((obj, v @ mat[:3, :3].T + mat[:3, 3], source[obj].faces))
    all_v = np.concatenate([pv for _, pv, _ in placed])
    lo, hi = all_v.min(axis=0), all_v.max(axis=0)
    bed = C.ULTIMAKER2P_BUILD_MM
    if np.any(lo < -1e-6) or np.any(hi[:2] > np.asarray(bed[:2]) + 1e-6) or hi[2] > bed[2]:
        raise MoldgenError(f"plate: layout leaves the bed ({lo.round(2)}..{hi.round(2)} mm)")
    names = plate_names(name)
    files: dict[str, bytes] = {}
    if "3mf" in formats:
        files[names["3mf"]] = checked_3mf([(obj, pv, f, (0.0, 0.0)) for obj, pv, f in placed],
                                          title=f"{name} plate", who="plate 3MF")
    if "stl" in formats:
        offs = np.cumsum([0] + [len(pv) for _, pv, _ in placed[:-1]])
        faces = np.concatenate([f + o for (_, _, f), o in zip(placed, offs)])
        v32 = all_v.astype(np.float32)
        # the STL holds several bodies: check it as one file would be, bodies counted
        checks.check_mesh(v32, faces, names["stl"], expected_genus=None,
                          expected_bodies=checks.body_count(faces, len(v32)))
        files[names["stl"]] = export.stl_bytes(v32, faces)
    info = {"files": sorted(files), "objects": [obj for obj, _, _ in placed],
            "layout": layout.to_dict(),
            "extent_mm": [[round(float(x), 3) for x in lo], [round(float(x), 3) for x in hi]]}
    return files, info


def summary_lines(report: Mapping[str, Any]) -> list[str]:
    """Summary lines for what --slice / --plate added (empty when neither ran)."""
    lines = []
    sl = report.get("slice")
    if sl:
        for key, est in sl["parts"].items():
            n = f" x{est['copies']}" if est["copies"] > 1 else ""
            lines.append(f"  {key:<13} print {_hm(est['print_time_s'])}, "
                         f"{est['filament_m']:.2f} m / {est['filament_g']:.1f} g PLA{n}")
        t = sl["total"]
        lines.insert(0, "slicer (CuraEngine, Ultimaker 2+ defaults):")
        lines.append(f"  {'total':<13} print {_hm(t['print_time_s'])}, "
                     f"{t['filament_m']:.2f} m / {t['filament_g']:.1f} g PLA")
    pl = report.get("plate")
    if pl:
        (x0, y0, _), (x1, y1, z1) = pl["extent_mm"]
        lines.append(f"plate: {', '.join(pl['files'])}  ({len(pl['objects'])} objects, "
                     f"{x1 - x0:.1f} x {y1 - y0:.1f} x {z1:.1f} mm on the "
                     f"{C.ULTIMAKER2P_BUILD_MM[0]:g} x {C.ULTIMAKER2P_BUILD_MM[1]:g} mm bed)")
    return lines


def _hm(seconds: float) -> str:
    m = int(round(seconds / 60.0))
    return f"{m // 60} h {m % 60:02d} min"


__all__ = ["slice_parts", "plate", "plate_names", "summary_lines", "SlicerError"]
