"""After a build: slicer estimates per part (``--slice``) and one plate of all parts (``--plate``).

Library functions the build command calls after :func:`moldgen.build.build_design`:

* :func:`slice_parts` slices every part with CuraEngine (moldgen.slicer, parts in parallel) and
  adds print time, filament length and mass to the report, per part and in total (a part printed
  n times -- assistors, fins -- counts n times in the total);
* :func:`write_plate` arranges every printed copy of every part on one 223 x 223 mm bed
  (moldgen.plate) and writes it as one 3MF (one object per copy) and one STL;
* :func:`save_report` rewrites the report with what these added.

Every file is written by moldgen.export (staged, then moved into place atomically). CuraEngine's
input STLs and G-code are scratch files in a temporary directory, never in the output.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

from moldgen import constants as C
from moldgen.errors import MoldgenError, SlicerError


def _copies(entry: Mapping[str, Any]) -> int:
    try:
        return max(1, int(entry.get("count", 1)))
    except (TypeError, ValueError):
        return 1


def part_meshes(report: Mapping[str, Any], out_dir: str | os.PathLike
                ) -> dict[str, tuple[Any, Any]]:
    """(vertices, faces) of every part of a built design, read back from its files.

    From the part's STL when the build wrote one, else from its object in the design's 3MF.
    """
    import numpy as np
    import trimesh

    out = Path(out_dir)
    meshes: dict[str, tuple[Any, Any]] = {}
    scene = None
    for key, entry in (report.get("parts") or {}).items():
        name = entry.get("file") or ""
        path = out / name
        if name.lower().endswith(".stl") and path.is_file():
            m = trimesh.load_mesh(str(path), file_type="stl", process=True)
        else:
            tmf = (report.get("3mf") or {}).get("file")
            if not tmf or not (out / tmf).is_file():
                raise MoldgenError(f"part '{key}': no STL or 3MF file in {out} to read it from")
            if scene is None:
                scene = trimesh.load_scene(str(out / tmf), file_type="3mf")
            geom = scene.geometry.get(key) or scene.geometry.get(f"{key}_1")
            if geom is None:
                raise MoldgenError(f"part '{key}': no object '{key}' in {out / tmf}")
            m = geom
        meshes[key] = (np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces))
    if not meshes:
        raise MoldgenError(f"the report in {out} lists no parts")
    return meshes


# --- slicing ------------------------------------------------------------------------------

def slice_parts(report: dict, out_dir: str | os.PathLike, *, jobs: int | None = None,
                settings: Mapping[str, object] | None = None) -> dict:
    """Slice every part; add ``parts[key]["slice"]`` and ``report["slice"]``; return the latter.

    A part whose STL is unchanged since it was last sliced (same sha256, same settings) keeps
    its estimates without re-slicing. Raises SlicerError naming each part that did not slice
    or left the build volume.
    """
    from moldgen import export, slicer

    s = slicer.find_slicer()
    settings = dict(settings or {})
    parts = report.get("parts") or {}
    todo: dict[str, Any] = {}
    for key, entry in parts.items():
        prev = entry.get("slice")
        if (isinstance(prev, dict) and prev.get("sha256") == entry.get("sha256")
                and entry.get("sha256") and prev.get("settings") == settings):
            continue
        todo[key] = entry
    if todo:
        meshes = part_meshes({**report, "parts": todo}, out_dir)
        with tempfile.TemporaryDirectory(prefix="moldgen-slice-") as tmp:
            stls = {}
            for key, (v, f) in meshes.items():
                p = Path(tmp) / f"{key}.stl"
                p.write_bytes(export.stl_bytes(v, f))  # scratch input for CuraEngine only
                stls[key] = p
            results = slicer.slice_many(stls, jobs=jobs, settings=settings)
        for key, res in results.items():
            est = res.estimates()
            est["sha256"] = parts[key].get("sha256")
            est["settings"] = settings
            parts[key]["slice"] = est
    total_t = total_mm3 = 0.0
    per_part = {}
    for key, entry in parts.items():
        est = entry["slice"]
        n = _copies(entry)
        total_t += est["print_time_s"] * n
        total_mm3 += est["filament_mm3"] * n
        per_part[key] = {k: est[k] for k in ("print_time_s", "print_time_h", "filament_m",
                                             "filament_g", "layers")}
        per_part[key]["copies"] = n
    summary = {
        "engine": "CuraEngine",
        "definition": str(s.printer_def),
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
    report["slice"] = summary
    return summary


# --- one plate ----------------------------------------------------------------------------

def plate_names(name: str) -> dict[str, str]:
    return {"3mf": f"{name}-plate.3mf", "stl": f"{name}-plate.stl"}


def write_plate(report: dict, out_dir: str | os.PathLike, *,
                formats: tuple[str, ...] = ("3mf", "stl")) -> dict:
    """Arrange every copy of every part on one bed; write ``<name>-plate.3mf`` / ``.stl``.

    Adds ``report["plate"]`` (layout, files) and the files' sha256 to ``report["files"]``;
    returns ``report["plate"]``. Raises :class:`moldgen.plate.PlateError` (naming the parts and
    the overflow) when they do not fit; nothing is written then.
    """
    import numpy as np

    from moldgen import checks, export, plate

    out = Path(out_dir)
    meshes = part_meshes(report, out)
    bounds: dict[str, Any] = {}
    source: dict[str, str] = {}
    for key, entry in report["parts"].items():
        v, _ = meshes[key]
        b = (tuple(v.min(axis=0)), tuple(v.max(axis=0)))
        n = _copies(entry)
        for k in range(n):
            obj = key if n == 1 else f"{key}_{k + 1}"
            bounds[obj] = b
            source[obj] = key
    layout, transforms = plate.arrange_bounds(bounds)
    placed = []
    for obj, m in transforms.items():
        v, f = meshes[source[obj]]
        mat = np.asarray(m, dtype=np.float64)
        pv = v @ mat[:3, :3].T + mat[:3, 3]
        placed.append((obj, pv, f))
    all_v = np.concatenate([pv for _, pv, _ in placed])
    lo, hi = all_v.min(axis=0), all_v.max(axis=0)
    bed = C.ULTIMAKER2P_BUILD_MM
    if np.any(lo < -1e-6) or np.any(hi[:2] > np.asarray(bed[:2]) + 1e-6) or hi[2] > bed[2]:
        raise MoldgenError(f"plate: layout leaves the bed ({lo.round(2)}..{hi.round(2)} mm)")
    names = plate_names(report["name"])
    payload: dict[str, bytes] = {}
    if "3mf" in formats:
        data = export.threemf_bytes([(obj, pv, f, (0.0, 0.0)) for obj, pv, f in placed],
                                    title=f"{report['name']} plate")
        got = export.read_3mf_names(data)
        for obj, _, f in placed:
            if got.get(obj) != len(f):
                raise MoldgenError(f"plate: object '{obj}' not read back intact from the 3MF")
        payload[names["3mf"]] = data
    if "stl" in formats:
        offs = np.cumsum([0] + [len(pv) for _, pv, _ in placed[:-1]])
        faces = np.concatenate([f + o for (_, _, f), o in zip(placed, offs)])
        v32 = all_v.astype(np.float32)
        # the STL holds several bodies: check it as one file would be, bodies counted
        checks.check_mesh(v32, faces, names["stl"], expected_genus=None,
                          expected_bodies=checks.body_count(faces, len(v32)))
        payload[names["stl"]] = export.stl_bytes(v32, faces)
    files = {n: export.sha256_bytes(d) for n, d in payload.items()}
    with export.Staging(out) as st:
        for n, d in payload.items():
            st.add(n, d)
        st.commit()
    report.setdefault("files", {}).update(files)
    info = {"files": sorted(files), "objects": [obj for obj, _, _ in placed],
            "layout": layout.to_dict(),
            "extent_mm": [[round(float(x), 3) for x in lo], [round(float(x), 3) for x in hi]]}
    report["plate"] = info
    return info


def save_report(report: dict, out_dir: str | os.PathLike) -> Path:
    """Rewrite ``report.json`` (atomically, through moldgen.export)."""
    from moldgen import export
    from moldgen.build import REPORT_NAME

    with export.Staging(Path(out_dir)) as st:
        path = st.add(REPORT_NAME, export.json_bytes(report))
        st.commit()
    return path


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


__all__ = ["part_meshes", "slice_parts", "write_plate", "save_report", "summary_lines",
           "SlicerError"]
