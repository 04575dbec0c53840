"""The typed inputs and outputs of one build: :class:`BuildOptions` in, :class:`BuildResult` out.

Frozen dataclasses from the spec to the files; the JSON report is made only at the edge,
:meth:`BuildResult.to_dict` (``report.json`` is exactly that dict). Nothing heavy is imported
here: a part's meshes are numpy arrays, but this module does not need numpy to describe them.

The inputs as the build takes them (:func:`as_spec`, :func:`as_options`), and a stored build read
back: :func:`read_report`, :func:`manifest_intact`, and :func:`up_to_date`, the test that lets
``moldgen.build`` return a stored build instead of building it again.
"""

from __future__ import annotations

import dataclasses
import functools
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import moldgen
from moldgen.files.parts import FORMATS, PART_KEYS, normalize_formats, normalize_parts
from moldgen.spec.designspec import FIELD_NAMES, DesignSpec

REPORT_NAME = "report.json"


@dataclass(frozen=True)
class BuildOptions:
    """What to build and which extras to make with it.

    ``parts``: short names or report keys (None: every part the design has); ``formats``: mesh
    formats of the parts; ``force``: rebuild even when the output is up to date; ``plate``: all
    printed copies on one bed (``<name>-plate.3mf`` / ``.stl``); ``slice``: CuraEngine print
    time and filament per part; ``preview``: the layout and dome-profile SVG pictures.
    ``slice_settings`` / ``slice_jobs``: CuraEngine setting overrides and parallel slices.
    ``verify``: run the section FE of the moulds as built for the report's ``as_built``
    verdict (moldgen.simulate.verdict); ``material``: its material (a name or a material
    TOML file; None: the default).
    """

    parts: tuple[str, ...] | None = None
    formats: tuple[str, ...] = FORMATS
    force: bool = False
    plate: bool = False
    slice: bool = False
    preview: bool = False
    slice_settings: Mapping[str, Any] = field(default_factory=dict)
    slice_jobs: int | None = None
    verify: bool = True
    material: str | None = None

    def resolved(self, spec: Any) -> "BuildOptions":
        """These options with canonical parts (the design's defaults for None), formats and
        material (None: the default material);
        SpecError for a part or format that is not one, before anything is built."""
        from moldgen import constants as C

        return dataclasses.replace(self, parts=tuple(normalize_parts(self.parts, spec,
                                                                     self.plate)),
                                   material=self.material or C.ECOFLEX_0050_DEFAULT_FIT,
                                   formats=tuple(normalize_formats(self.formats)))

    def to_dict(self) -> dict[str, Any]:
        """What decides the output (``force`` and ``slice_jobs`` do not): the report's
        ``options``, compared by the up-to-date test."""
        return {"parts": list(self.parts or ()), "formats": list(self.formats),
                "plate": self.plate, "slice": self.slice, "preview": self.preview,
                "slice_settings": dict(self.slice_settings), "verify": self.verify,
                "material": self.material}


@dataclass(frozen=True)
class PartResult:
    """One built part: its checked float32 mesh, the checks' statistics, and what the report
    says about it. ``copies``: how many are printed (one object each in the 3MF)."""

    name: str                       # short name: top, bottom, assistor, fins
    vertices: Any                   # (n, 3) float32, mm
    faces: Any                      # (m, 3) int
    stats: Any                      # moldgen.files.checks.MeshStats (after the STL round trip)
    build_s: float
    copies: int = 1
    cavity: Mapping[str, Any] | None = None  # moulds: where the silicone goes
    cast_mm3: float | None = None            # moulds: measured (fill level - mould - inserts)
    analytic_cast_mm3: float | None = None   # moulds: moldgen.fabrication.casting.analytic_volumes_mm3
    info: Mapping[str, Any] = field(default_factory=dict)  # count, angles, dimensions ...
    file: str | None = None                  # the file holding it (its STL, else the 3MF)
    svg: str | None = None                   # fins: the cut outline's file name
    slice: Mapping[str, Any] | None = None   # CuraEngine estimates (with --slice)
    insert: Mapping[str, Any] | None = None  # inserts: what the report's ``inserts`` lists

    @property
    def key(self) -> str:
        """Report key, file stem and 3MF object name: top_mould, bottom_mould, assistor, fins."""
        return PART_KEYS[self.name]

    def to_dict(self, manifest: Mapping[str, str]) -> dict[str, Any]:
        st = self.stats
        entry: dict[str, Any] = {
            "file": self.file,
            "object": self.key,
            "triangles": st.triangles,
            "volume_mm3": st.volume_mm3,
            "bbox_mm": st.bbox_mm,
            "sha256": manifest.get(self.file) if self.file else None,
            "genus": st.genus,
            "build_s": round(self.build_s, 4),
        }
        if self.cavity is not None:
            entry["cavity"] = dict(self.cavity)
            entry["cast_volume_ml"] = self.cast_mm3 / 1000.0
            entry["cast_volume_analytic_ml"] = self.analytic_cast_mm3 / 1000.0
            entry["cast_volume_rel_err"] = self.cast_mm3 / self.analytic_cast_mm3 - 1.0
        entry.update(self.info)
        if self.svg:
            entry["svg"] = self.svg
        if self.slice is not None:
            entry["slice"] = dict(self.slice)
        return entry


@dataclass(frozen=True)
class BuildResult:
    """Everything one build made, in memory: the spec and options it was made from, the channel
    layout and the model's prediction every output was made from, the parts with their meshes,
    every file as name -> bytes and its sha256 (``manifest``, the up-to-date test's), warnings.

    An up-to-date result (``up_to_date=True``) made nothing: it carries the report it was read
    from (``stored``) and its manifest; ``layout``, ``prediction`` and the meshes are None.
    """

    spec: Any                               # moldgen.spec.designspec.DesignSpec
    options: BuildOptions
    layout: Any = None                      # moldgen.geometry.layout.ChannelLayout
    prediction: Any = None                  # moldgen.prediction.DesignPrediction
    parts: tuple[PartResult, ...] = ()
    files: Mapping[str, bytes] = field(default_factory=dict)
    manifest: Mapping[str, str] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    silicone: Mapping[str, Any] | None = None   # analytic cast volumes (moldgen.fabrication.casting)
    casting: Mapping[str, Any] | None = None    # the casting sheet's data
    threemf: Mapping[str, Any] | None = None    # the design's 3MF: file, objects, unit
    plate: Mapping[str, Any] | None = None      # with --plate: files, objects, layout, extent
    slice: Mapping[str, Any] | None = None      # with --slice: per part and total
    preview: Mapping[str, str] | None = None    # with --preview: picture -> file name
    construction: Any = None                # moldgen.spec.construction.Construction
    as_built: Any = None                    # moldgen.simulate.verdict.AsBuilt (verify)
    build_s: float = 0.0
    up_to_date: bool = False
    stored: Mapping[str, Any] | None = None

    def part(self, name: str) -> PartResult:
        """A part by short name or report key."""
        for p in self.parts:
            if name in (p.name, p.key):
                return p
        raise KeyError(name)

    def to_dict(self) -> dict[str, Any]:
        """The JSON report (``report.json``)."""
        return dict(self._report)

    @functools.cached_property
    def _report(self) -> dict[str, Any]:
        if self.stored is not None:
            return {**self.stored, "up_to_date": self.up_to_date}
        spec = self.spec
        rep: dict[str, Any] = {
            "name": spec.name,
            "tool_version": moldgen.__version__,
            "spec_digest": spec.digest(moldgen.__version__),
            "tolerance_mm": spec.tolerance,
            "spec": spec.to_dict(),
            "prediction": (self.prediction.to_dict(with_as_built=False)
                           if self.prediction is not None else None),
            "channel": self.layout.to_dict(),
            "construction": self.construction.to_dict() if self.construction else None,
            "as_built": (self.as_built.to_dict() if self.as_built is not None else
                         {"skipped": "--no-verify: the section FE of the moulds as built was "
                                     "not run; nothing here says which way they dome"}),
            "parts": {p.key: p.to_dict(self.manifest) for p in self.parts},
            "silicone": dict(self.silicone or {}),
            "parts_requested": list(self.options.parts or ()),
            "formats": list(self.options.formats),
            "options": self.options.to_dict(),
            "files": dict(self.manifest),
            "warnings": list(self.warnings),
            "up_to_date": self.up_to_date,
        }
        if self.layout is not None:
            rep["port"] = self.layout.port.to_dict(spec.mould_floor)
        rep["inserts"] = [{**p.insert, "file": p.file} for p in self.parts if p.insert]
        for key in ("threemf", "casting", "plate", "slice", "preview"):
            value = getattr(self, key)
            if value is not None:
                rep["3mf" if key == "threemf" else key] = _plain(value)
        rep["build_s"] = round(self.build_s, 3)
        return rep


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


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
