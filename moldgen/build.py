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
:func:`build` (``moldgen.build.build_design`` and the names of its ``__all__`` stay importable
from it).

The pipeline is here; its pieces: the inputs and the stored build (up to date?) in
:mod:`moldgen.result`, the build-volume check in :mod:`moldgen.fabrication.printprep`, the part
builders in :mod:`moldgen._buildparts`, the parts' files (STL, 3MF) in
:mod:`moldgen.fabrication.partfiles`.
"""

from __future__ import annotations

import os
import sys
import time
import types
from pathlib import Path
from typing import Any, Mapping

from moldgen._buildparts import BUILDERS
from moldgen.fabrication.partfiles import file_names, part_files
from moldgen.fabrication.printprep import preflight
from moldgen.files.parts import (FORMATS, PART_KEYS, PARTS, default_parts, normalize_formats,
                                 normalize_parts)
from moldgen.result import (REPORT_NAME, BuildOptions, BuildResult, PartResult, as_options,
                            as_spec, read_report, up_to_date)
from moldgen.spec.construction import construction
from moldgen.spec.designspec import DesignSpec

#: Cast and channel volume must match the analytic value this closely (mould issue).
VOLUME_RTOL = 2e-3

__all__ = ["build", "build_design", "make_design", "write_result", "up_to_date", "read_report",
           "BuildOptions", "BuildResult", "PartResult", "normalize_parts", "normalize_formats",
           "default_parts", "file_names", "PART_KEYS", "PARTS", "FORMATS", "REPORT_NAME"]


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
        built = [BUILDERS[p](spec, lay) for p in options.parts]
        as_built, stepped_phi = verdict.result() if verdict is not None else (None, None)
    finally:
        if verdict is not None:
            verdict.cancel()
    prediction = _prediction(spec, as_built)
    parts, files, threemf = part_files(spec, options, built, prediction)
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


def _cast_volumes(spec: DesignSpec, lay, parts: tuple[PartResult, ...]) -> dict[str, float]:
    """Silicone per layer, mm^3: measured on the built mould, else the analytic value."""
    from moldgen.fabrication.casting import analytic_volumes_mm3

    vols = analytic_volumes_mm3(spec, lay)
    for p in parts:
        if p.cast_mm3 is not None:
            vols[p.name] = p.cast_mm3
    return vols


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
