"""Build one design: validate, run the CSG of the requested parts, check, make every file, write.

``build_design(spec, options, out=...)`` is the library entry point: ``moldgen build``,
``moldgen design --build``, the catalogue's workers and :func:`moldgen.build` (the Python API)
all call it. It imports the CAD kernel and the part builders only for the parts it builds, and
nothing heavy at all when the output directory is already up to date.

Order of work, so that a failure leaves nothing behind: (1) validate the spec, the options and
the channel layout (numpy only), (2) check the analytic extents against the build volume,
(3) evaluate the model, (4) build every part in memory and run every check on it -- including
writing the binary STL bytes and reading them back the way a slicer does, (5) make every other
file in memory from the same layout, prediction and meshes (3MF, casting sheet, plate, slicer
estimates, pictures), (6) stage all files in the output directory and move them into place
together (:class:`moldgen.files.export.Staging`), the report last.

The module is callable: ``from moldgen import build; build(spec, out="out/x")`` is
:func:`build` (``moldgen.build.build_design`` and the helpers stay importable from it).
"""

from __future__ import annotations

import dataclasses
import io
import os
import sys
import time
import types
from pathlib import Path
from typing import Any, Mapping

import moldgen
from moldgen import constants as C
from moldgen.spec.construction import construction
from moldgen.errors import SpecError
from moldgen.files.parts import (FORMATS, PART_KEYS, PARTS, checked_3mf, copies, default_parts,
                           normalize_formats, normalize_parts, object_names)
from moldgen.result import REPORT_NAME, BuildOptions, BuildResult, PartResult
from moldgen.spec.designspec import FIELD_NAMES, DesignSpec

#: Cast and channel volume must match the analytic value this closely (mould issue).
VOLUME_RTOL = 2e-3

__all__ = ["build", "build_design", "make_design", "write_result", "up_to_date", "read_report",
           "BuildOptions", "BuildResult", "PartResult", "normalize_parts", "normalize_formats",
           "default_parts", "file_names", "PART_KEYS", "PARTS", "FORMATS", "REPORT_NAME"]


# --- inputs -------------------------------------------------------------------------------
def as_spec(spec: DesignSpec | Mapping[str, Any]) -> DesignSpec:
    """A DesignSpec from a spec or a mapping (e.g. ``spec.to_dict()`` sent to a worker)."""
    if isinstance(spec, DesignSpec):
        return spec
    data = {k: v for k, v in dict(spec).items() if k in FIELD_NAMES}
    return DesignSpec(**data)


def as_options(options: BuildOptions | None = None, **fields: Any) -> BuildOptions:
    """BuildOptions from options and/or keyword fields (``parts="top,bottom"``, ``plate=True``);
    parts and formats may be lists or comma-separated strings."""
    options = options or BuildOptions()
    for key in ("parts", "formats"):
        value = fields.get(key)
        if value is not None and not isinstance(value, str):
            fields[key] = tuple(value)
        elif isinstance(value, str):
            fields[key] = tuple(value.split(","))
    unknown = set(fields) - {f.name for f in dataclasses.fields(BuildOptions)}
    if unknown:
        raise TypeError(f"unknown build option(s): {', '.join(sorted(unknown))}")
    return dataclasses.replace(options, **fields)


# --- up to date -----------------------------------------------------------------------------
def read_report(out_dir: str | os.PathLike) -> dict | None:
    """The report in ``out_dir`` as a dict, or None if there is none readable."""
    from moldgen.files import export

    path = Path(out_dir) / REPORT_NAME
    if not path.is_file():
        return None
    try:
        rep = export.read_json(path)
    except (OSError, ValueError):
        return None
    return rep if isinstance(rep, dict) else None


def manifest_intact(out_dir: str | os.PathLike, report: Mapping[str, Any] | None) -> bool:
    """Every file the report's manifest (``files``: name -> sha256) lists has that sha256."""
    from moldgen.files import export

    return bool(report) and export.files_intact(Path(out_dir), report.get("files"))


def up_to_date(out_dir: str | os.PathLike, spec: DesignSpec | Mapping[str, Any],
               options: BuildOptions | None = None) -> BuildResult | None:
    """The stored build in ``out_dir`` if it was made from this spec (digest and name: the name
    names the files) and these options (parts, formats, extras), and every file of its manifest
    still has its sha256; else None. Reads only ``report.json`` and hashes the files."""
    spec = as_spec(spec)
    opts = (options or BuildOptions()).resolved(spec)
    rep = read_report(out_dir)
    if rep is None or rep.get("spec_digest") != spec.digest(moldgen.__version__):
        return None
    if rep.get("name") != spec.name or rep.get("options") != opts.to_dict():
        return None
    if not manifest_intact(out_dir, rep):
        return None
    return BuildResult(spec=spec, options=opts, manifest=dict(rep["files"]),
                       warnings=tuple(rep.get("warnings") or ()), up_to_date=True, stored=rep)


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


# --- the build ---------------------------------------------------------------------------------
def build_design(spec: DesignSpec | Mapping[str, Any],
                 options: BuildOptions | str | os.PathLike | None = None, *,
                 out: str | os.PathLike | None = None, **fields: Any) -> BuildResult:
    """Build one design; with ``out``, write it there (unless it is up to date) and return it.

    ``options``: :class:`BuildOptions`, or its fields as keywords (``parts=["top"]``,
    ``formats="stl"``, ``force=True``, ``plate=True`` ...). A path in place of ``options`` is
    the output directory (``build_design(spec, "out/x", parts="top")``). Unless ``force``, an
    output directory whose report has the same spec digest, name and options, and whose files
    all match their sha256, is returned as is (``up_to_date=True``: no CSG, no model). Raises
    SpecError (bad input) or GeometryError (a part failed a check) before anything is written.
    """
    if isinstance(options, (str, os.PathLike)):
        if out is not None:
            raise TypeError("build_design: the output directory is given twice")
        options, out = None, options
    spec = as_spec(spec)
    opts = as_options(options, **fields).resolved(spec)
    previous = None
    if out is not None:
        if not opts.force:
            done = up_to_date(out, spec, opts)
            if done is not None:
                return done
        previous = read_report(out)
    result = make_design(spec, opts, previous=previous)
    if out is not None:
        write_result(result, out, stale=(previous or {}).get("files") or ())
    return result


def build(spec: DesignSpec | Mapping[str, Any], out: str | os.PathLike | None = None,
          **fields: Any) -> BuildResult:
    """The Python API: build ``spec`` (into ``out`` if given; ``out/<name>`` is not implied) and
    return the :class:`BuildResult`; its ``to_dict()`` is the ``report.json`` written."""
    return build_design(spec, out=out, **fields)


def make_design(spec: DesignSpec, options: BuildOptions,
                previous: Mapping[str, Any] | None = None) -> BuildResult:
    """Everything in memory, in one pass from one layout and one prediction; writes nothing.

    ``options`` must be resolved (:meth:`BuildOptions.resolved`). ``previous``: the report
    this build replaces, whose slicer estimates of unchanged parts are kept.
    """
    from moldgen.fabrication import casting
    from moldgen.files import export
    from moldgen.geometry.layout import layout_from_spec

    t_start = time.perf_counter()
    lay = layout_from_spec(spec)
    preflight(spec, options.parts, lay)
    if options.slice:
        from moldgen.files import slicer

        slicer.find_slicer()  # no CuraEngine: say so before the CSG
    verdict = _start_verdict(spec, options)

    import manifold3d  # noqa: F401  (import the kernel before timing the parts)

    try:
        built = [_BUILDERS[p](spec, lay) for p in options.parts]
        as_built, stepped_phi = verdict.result() if verdict is not None else (None, None)
    finally:
        if verdict is not None:
            verdict.cancel()
    prediction = _prediction(spec, as_built)
    parts, files, threemf = _part_files(spec, options, built, prediction)
    warnings = list(lay.warnings) + list(prediction.warnings)
    warnings += [f"{p.key}: cast volume differs from the analytic value by more than "
                 f"{VOLUME_RTOL:.1%} (coarse --tolerance?)" for p in parts
                 if p.cavity is not None
                 and abs(p.cast_mm3 / p.analytic_cast_mm3 - 1.0) > VOLUME_RTOL]
    from moldgen.fabrication.procedure import bench_for

    sheet, casting_data = casting.casting_files(spec, _cast_volumes(spec, lay, parts),
                                                bench_for(spec, lay, prediction, parts,
                                                          stepped_phi=stepped_phi),
                                                prediction=prediction.headline_line())
    files.update(sheet)
    extras: dict[str, Any] = {}
    if options.plate:
        from moldgen.fabrication import printprep

        plate_files, extras["plate"] = printprep.plate(spec.name, parts)
        files.update(plate_files)
    if options.preview:
        from moldgen.fabrication import preview

        pictures = preview.preview_files(spec, lay, prediction.picture_input())
        files.update(pictures)
        extras["preview"] = dict(zip(("layout", "profile"), pictures))
    manifest = {name: export.sha256_bytes(data) for name, data in files.items()}
    if options.slice:
        from moldgen.fabrication import printprep

        # the layer height that resolves the rib tops' theta gradient (report: channel)
        settings = {"layer_height": lay.layer_height()[0], **options.slice_settings}
        parts, extras["slice"] = printprep.slice_parts(
            parts, manifest, previous=(previous or {}).get("parts"),
            settings=settings, jobs=options.slice_jobs)
    return BuildResult(spec=spec, options=options, layout=lay, prediction=prediction,
                       parts=parts, files=files, manifest=manifest, warnings=tuple(warnings),
                       silicone=casting.silicone(spec, lay), casting=casting_data,
                       threemf=threemf, construction=construction(spec), as_built=as_built,
                       build_s=time.perf_counter() - t_start, **extras)


def _part_files(spec: DesignSpec, options: BuildOptions, built: list, prediction) -> tuple:
    """``(parts with their file names, {file name: bytes}, the report's "3mf")`` of the built
    ``(PartResult, {"stl": bytes, "svg": bytes})`` pairs: each part's STL, the fins' outline,
    the design's 3MF; the STL headers and the 3MF's metadata carry ``prediction``'s as-built
    headline."""
    from moldgen.files import stl

    names = file_names(spec, options.parts, options.formats)
    parts = tuple(dataclasses.replace(p, file=names.get(p.key, names.get("3mf")),
                                      svg=names.get("fins_svg") if p.name == "fins" else None)
                  for p, _ in built)
    files: dict[str, bytes] = {}
    for p, data in built:
        if "stl" in options.formats:
            files[names[p.key]] = stl.with_header(data["stl"], prediction.stl_header())
        if "svg" in data:
            files[names["fins_svg"]] = data["svg"]
        files.update(data.get("extra", {}))  # e.g. the sheet's cutting outline (SVG, DXF)
    threemf = None
    if "3mf" in options.formats:
        files[names["3mf"]], objects = _design_3mf(spec, parts, prediction.metadata())
        threemf = {"file": names["3mf"], "objects": objects, "unit": "millimeter"}
    return parts, files, threemf


def write_result(result: BuildResult, out_dir: str | os.PathLike, stale=()) -> Path:
    """Write every file of ``result`` and its report into ``out_dir``, atomically; remove the
    files of ``stale`` (a previous manifest) this build no longer makes. Returns the report."""
    from moldgen.files import export

    with export.Staging(Path(out_dir)) as st:
        for name, data in result.files.items():
            st.add(name, data)
        path = st.add(REPORT_NAME, export.json_bytes(result.to_dict()))
        st.commit(stale=list(stale))
    return path


def file_names(spec: DesignSpec, parts, formats) -> dict[str, str]:
    """Output file names of the parts and the design's 3MF (relative to the report)."""
    names = {}
    for p in parts:
        if "stl" in formats:
            names[PART_KEYS[p]] = f"{spec.name}-{PART_KEYS[p]}.stl"
        if p == "fins":
            names["fins_svg"] = f"{spec.name}-fins.svg"
    if "3mf" in formats:
        names["3mf"] = f"{spec.name}.3mf"
    return names


def _cast_volumes(spec: DesignSpec, lay, parts: tuple[PartResult, ...]) -> dict[str, float]:
    """Silicone per layer, mm^3: measured on the built mould, else the analytic value."""
    from moldgen.fabrication.casting import analytic_volumes_mm3

    vols = analytic_volumes_mm3(spec, lay)
    for p in parts:
        if p.cast_mm3 is not None:
            vols[p.name] = p.cast_mm3
    return vols


def _design_3mf(spec: DesignSpec, parts: tuple[PartResult, ...],
                metadata=None) -> tuple[bytes, list[str]]:
    """The design's 3MF: every printed copy of every part as a named object, laid out on the
    bed by the plate packer (:func:`moldgen.fabrication.plate.arrange`): unrotated where they fit so, else
    with quarter turns about z baked into the objects' vertices (as the plate does). Parts that
    do not fit one bed even so still get their 3MF, objects in a row for the slicer to arrange;
    ``--plate`` is the option that guarantees a printable single plate."""
    import numpy as np

    from moldgen.fabrication.plate import PLATE_SPACING_MM, PlateError, arrange, transform

    objects = [(name, p) for p in parts for name in object_names(p.key, p.copies)]
    boxes = [(p.stats.bbox_min, p.stats.bbox_max) for _, p in objects]
    sizes = {str(i): (x1 - x0, y1 - y0) for i, ((x0, y0, _), (x1, y1, _)) in enumerate(boxes)}
    placed = []
    for rotate in (False, True):
        try:
            layout = arrange(sizes, rotate=rotate)
        except PlateError:
            continue
        for i, ((name, p), box) in enumerate(zip(objects, boxes)):
            m = np.asarray(transform(layout[str(i)], box), dtype=np.float64)
            m[2, 3] = 0.0  # the parts' own heights, as the unrotated objects keep them
            if layout[str(i)].rotated:
                v = (np.asarray(p.vertices, np.float64) @ m[:3, :3].T + m[:3, 3]).astype(
                    np.float32)
                placed.append((name, v, p.faces, (0.0, 0.0)))
            else:
                placed.append((name, p.vertices, p.faces, (m[0, 3], m[1, 3])))
        break
    else:
        x = 0.0
        for (name, p), ((x0, y0, _), (x1, _, _)) in zip(objects, boxes):
            placed.append((name, p.vertices, p.faces, (x - x0, -y0)))
            x += x1 - x0 + PLATE_SPACING_MM
    return (checked_3mf(placed, title=spec.name, metadata=metadata),
            [name for name, _ in objects])


# --- parts -----------------------------------------------------------------------------------
def _finish(solid, part: str, t0: float, genus: int = 0, **fields: Any
            ) -> tuple[PartResult, dict[str, bytes]]:
    """Float32 arrays, STL bytes, and every check (in memory and after the STL round trip)."""
    from moldgen.files import checks
    from moldgen.files import export
    from moldgen.geometry import kernel as K

    key = PART_KEYS[part]
    v32, faces = K.float32_arrays(solid)
    checks.check_mesh(v32, faces, key, expected_genus=genus)
    data = export.stl_bytes(v32, faces)
    stats = checks.check_stl_roundtrip(io.BytesIO(data), key, expected_genus=genus)
    return (PartResult(name=part, vertices=v32, faces=faces, stats=stats,
                       build_s=time.perf_counter() - t0, **fields), {"stl": data})


def _mould(m, part: str, t0: float, genus: int = 0) -> tuple[PartResult, dict[str, bytes]]:
    """Checked mesh of a mould plus its cavity and cast volume (measured and analytic)."""
    return _finish(m.solid, part, t0, genus=genus, cavity=m.cavity, cast_mm3=m.cast_mm3,
                   analytic_cast_mm3=m.analytic_cast_mm3)


def _build_top(spec, lay):
    from moldgen.geometry import moulds

    t0 = time.perf_counter()
    # genus 1: the pin's bore runs through the wall into the cavity
    return _mould(moulds.top_mould(spec, lay), "top", t0, genus=1)


def _build_bottom(spec, lay):
    """The bottom mould and, for a design with a sheet, the sheet's 1:1 cutting outline."""
    from moldgen.fabrication import outline
    from moldgen.geometry import nest

    t0 = time.perf_counter()
    m = nest.bottom_mould(spec, lay)
    plan = nest.sheet_plan(spec)
    extra = outline.outline_files(plan, spec.name) if plan is not None else {}
    res, data = _finish(m.solid, "bottom", t0, cavity=m.cavity, cast_mm3=m.cast_mm3,
                        analytic_cast_mm3=m.analytic_cast_mm3,
                        info={"sheet_outline": outline.file_names(spec.name)} if extra else {})
    data["extra"] = extra
    return res, data


def _build_pin(spec, lay):
    from moldgen.geometry import inserts, moulds

    t0 = time.perf_counter()
    pin = inserts.port_pin(spec, lay.port, lay.port.s_mouth + moulds.top_wall(spec),
                           spec.mould_floor)
    return _finish(pin.solid, "pin", t0, insert=pin.to_dict())


def _build_assistor(spec, lay):
    from moldgen.geometry import assistor
    from moldgen.geometry.assistor_profile import ASSISTOR_GRIP_MM, ASSISTOR_SQUEEZE_MM

    t0 = time.perf_counter()
    info = {"count": spec.assistor_count,
            "angles_deg": assistor.angles_deg(spec, lay.inlet_angle_deg),
            "slot_mm": assistor.slot(spec), "squeeze_mm": ASSISTOR_SQUEEZE_MM - spec.clearance,
            "grip_mm": ASSISTOR_GRIP_MM, "finger_length_mm": spec.finger_length,
            "width_mm": assistor.ASSISTOR_WIDTH_MM, "material": "PLA",
            "print": "flat on its side profile, no supports; one per file"}
    return _finish(assistor.assistor(spec), "assistor", t0, info=info,
                   copies=copies(spec, "assistor"))


def _build_fins(spec, lay):
    from moldgen.geometry import fins

    t0 = time.perf_counter()
    info = {"count": spec.n_fins, "angles_deg": fins.angles_deg(spec, lay.inlet_angle_deg),
            **fins.dimensions(spec)}
    res, data = _finish(fins.fin(spec), "fins", t0, genus=len(fins.key_holes(spec)), info=info,
                        copies=copies(spec, "fins"))
    data["svg"] = fins.svg(spec, lay.inlet_angle_deg).encode()
    return res, data


def _build_coupon(spec, lay):
    from moldgen.geometry import coupon

    t0 = time.perf_counter()
    return _mould(coupon.coupon_mould(spec), "coupon", t0)


_BUILDERS = {"top": _build_top, "bottom": _build_bottom, "assistor": _build_assistor,
             "fins": _build_fins, "coupon": _build_coupon, "pin": _build_pin}


def _prediction(spec, as_built):
    """The design's one prediction: the verdict's as-built points and the plate block (whose
    simulated misfit is read from the verdict's own run)."""
    from moldgen.prediction import DesignPrediction, plate_prediction, predict

    if as_built is None:
        return predict(spec, verify=False)
    return DesignPrediction(spec=spec, plate=plate_prediction(spec, as_built=as_built),
                            as_built=as_built)


def _start_verdict(spec: DesignSpec, options: BuildOptions):
    """The as-built verdict (section FE) running in a thread beside the CSG (both release the
    GIL in their kernels), as a Future; None with ``verify`` off."""
    if not options.verify:
        return None
    from concurrent.futures import ThreadPoolExecutor

    from moldgen.simulate.material import load_material
    from moldgen.simulate.verdict import as_built

    if options.material:
        load_material(options.material)  # a bad name or file fails here, before the CSG
    from moldgen.fabrication.procedure import stepped_phi

    def run():
        # the verdict, then the casting sheet's h_f sensitivity (one more 4 mL run)
        return as_built(spec, material=options.material), stepped_phi(spec, options.material)

    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="moldgen-verdict")
    future = pool.submit(run)
    pool.shutdown(wait=False)
    return future


class _CallableModule(types.ModuleType):
    """``moldgen.build`` is both this module and the API function :func:`build`."""

    def __call__(self, spec, out=None, **fields):
        return build(spec, out, **fields)


sys.modules[__name__].__class__ = _CallableModule
