"""The catalogue's worker function: one design, a task dict in, its index row out.

:func:`build_one` builds one design (``moldgen build``'s library function, and with
``simulate`` the section FE) into a temp dir under the root and renames it into place; it never
raises for a failing design. Workers take and return plain dicts (Manifold objects do not
pickle), so the same function runs in this process (:func:`run_inline`, ``jobs=1``), in the
local pool's workers (:mod:`moldgen.catalogue.pool`) and on a Dask cluster
(:mod:`moldgen.catalogue.cluster`).
"""

from __future__ import annotations

import importlib
import time
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import moldgen
from moldgen.catalogue import store
from moldgen.catalogue.grid import design_id
from moldgen.catalogue.rows import error_text, failed_row, summarise
from moldgen.catalogue.store import DESIGN_FILE, STATUS_BUILT, CatalogueError
from moldgen.spec.designspec import DesignSpec

#: The builder every design goes through (``moldgen build``'s library function), as an import
#: path so that it reaches forked, spawned and Dask workers by name.
DEFAULT_BUILDER = "moldgen.build:build_design"

#: What an executor hands each row to as it arrives.
OnRow = Callable[[dict], None]


def _import(path: str) -> Callable:
    mod, _, attr = path.partition(":")
    return getattr(importlib.import_module(mod), attr)


def _build_one(builder: str | None, spec: DesignSpec, out_dir: Path,
               parts: Sequence[str] | None, formats: Sequence[str], preview: bool,
               verify: bool = True) -> dict[str, Any]:
    """The catalogue's one call into the build: ``spec`` built and written into ``out_dir`` by
    ``build_design(spec, BuildOptions, out=...)`` (the same function as ``moldgen build``),
    its report (``BuildResult.to_dict()``, what ``report.json`` holds) as a dict."""
    from moldgen.result import BuildOptions

    build = _import(builder or DEFAULT_BUILDER)
    options = BuildOptions(parts=tuple(parts) if parts else None, formats=tuple(formats),
                           force=True, preview=preview, verify=verify)
    result = build(spec, options, out=out_dir)
    return result.to_dict() if hasattr(result, "to_dict") else dict(result)


def _simulate_one(spec: DesignSpec, work: Path, options: Mapping[str, Any] | None
                  ) -> dict[str, Any] | None:
    """With ``options`` (``pressure_kpa``: the loads, ``mesh_size_mm``): the section FE of
    ``spec`` (``moldgen simulate``'s library function), its files written into ``work`` beside
    the build's, and the row's simulate columns; None without."""
    if not options:
        return None
    from moldgen.catalogue.rows import simulate_columns
    from moldgen.simulate import output
    from moldgen.simulate.cache import simulate  # cached by spec digest + options

    sim = simulate(spec, pressures=list(options["pressure_kpa"]), h=options["mesh_size_mm"])
    for name, blob in output.files(sim).items():
        (work / name).write_bytes(blob)
    return {"simulate": dict(options), **simulate_columns(sim)}


def build_one(task: Mapping[str, Any]) -> dict[str, Any]:
    """Build one design into a temp dir under the root and rename it into place.

    ``task``: ``id``, ``spec`` (a dict of spec fields), ``root``, ``parts`` (short names, or
    None for the design's defaults), ``formats``, ``builder`` (``module:function``),
    ``preview``, ``verify`` (the as-built verdict), ``simulate`` (None, or the section
    simulation's options: see
    :func:`_simulate_one`). Returns the design's index row; never raises for a failing design (the row
    says ``failed`` with the error).
    """
    t0 = time.perf_counter()
    root, did = Path(task["root"]), task["id"]
    try:
        spec = DesignSpec(**task["spec"])
        if design_id(spec) != did:
            raise CatalogueError(f"design {did}: the spec resolves to {design_id(spec)} "
                                 "(tool version mismatch between client and worker?)")
        with store.workspace(root, did) as (work, old):
            report = _build_one(task.get("builder"), spec, work, task.get("parts"),
                                task["formats"], task.get("preview", True),
                                task.get("verify", True))
            if report.get("spec_digest") != did:
                raise CatalogueError(f"design {did}: the build reports spec_digest "
                                     f"{report.get('spec_digest')}")
            simulated = _simulate_one(spec, work, task.get("simulate"))
            row = _design_row(task, spec, work, report, t0)
            if simulated is not None:
                row.update(simulated)
            # a plain write: the work dir is private until the rename commits it whole, and
            # a design.json lost to a power cut only means a rebuild (the build's files are
            # synced by the build; the check re-hashes them)
            (work / DESIGN_FILE).write_text(store.dumps(row), encoding="utf-8")
            store.commit(work, root / did, old)
        return row
    except Exception as exc:  # noqa: BLE001 - a failing design must not stop the others
        return failed_row(task, error_text(exc), round(time.perf_counter() - t0, 3))


def _design_row(task: Mapping[str, Any], spec: DesignSpec, work: Path,
                report: Mapping[str, Any], t0: float) -> dict[str, Any]:
    """The row ``design.json`` stores (the index columns); the files' sha256s are the build's
    manifest in ``report.json``."""
    files = sorted(p.relative_to(work).as_posix() for p in work.rglob("*")
                   if p.is_file() and p.name != DESIGN_FILE)
    return {
        "id": task["id"], "name": spec.name, "status": STATUS_BUILT, "error": None,
        "tool_version": moldgen.__version__, "spec": spec.to_dict(),
        **summarise(report, spec),
        "parts_requested": task.get("parts"),
        "formats": sorted(task["formats"]),
        "preview": dict(report.get("preview") or {}),
        "files": files,
        "build_s": round(time.perf_counter() - t0, 3),
    }


def run_inline(tasks: Sequence[dict], on_row: OnRow) -> None:
    for task in tasks:
        on_row(build_one(task))
