"""Slice STL parts with CuraEngine and Ultimaker's own Ultimaker 2+ definition, and prove the result.

CuraEngine exits 0 on an open mesh (no extrusion), on a part larger than the printer (moves outside
the bed) and even without its definition search path (it then silently falls back to generic
defaults), so its exit code proves nothing. :func:`slice_stl` therefore

* refuses to run without the definitions (and treats any ``[ERROR]`` line on stderr as failure),
* reads ``Layer count``, ``Print time (s)`` and ``Filament (mm^3)`` from stderr, and
* scans the G-code itself (:mod:`moldgen.files.gcode`): layers with extrusion > 0, and every
  extrusion move inside the 223 x 223 x 205 mm build volume.

Where things are found (first hit wins):

* the engine: ``$MOLDGEN_CURAENGINE``, else ``CuraEngine`` on ``PATH``;
* the definitions: ``$MOLDGEN_CURA_DEFINITIONS`` (the folder holding ``ultimaker2_plus.def.json``;
  extruders in its ``extruders/`` subfolder or its sibling ``../extruders``), else
  ``/opt/moldgen-cura/definitions`` (installed by ``.ci/setup.d/cura.sh``), else a full Cura
  install's ``/usr/share/cura/resources/definitions``.

Only the standard library is imported here; the estimates use the constants' filament diameter
(2.85 mm) and PLA density.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from moldgen import constants as C
from moldgen.errors import SlicerError
from moldgen.files.gcode import GcodeStats, scan_gcode  # also importable from here, as before

#: Default installation of CuraEngine's printer definitions (.ci/setup.d/cura.sh writes it);
#: ``$MOLDGEN_CURA_DEFINITIONS`` (the folder of the *.def.json files) overrides it.
CURA_HOME = "/opt/moldgen-cura"
#: Wall-clock limit of one CuraEngine run, s. A mould-sized part slices in a few seconds on
#: 2 cores; ten minutes means the engine hung, not that the part is big.
SLICE_TIMEOUT_S = 600.0

ENGINE_ENV = "MOLDGEN_CURAENGINE"
DEFINITIONS_ENV = "MOLDGEN_CURA_DEFINITIONS"
PRINTER_DEF = "ultimaker2_plus.def.json"
#: The inheritance chain of the Ultimaker 2+ definition, and the extruder trains CuraEngine loads
#: for it (its parent's too: without ``ultimaker2_extruder_0`` it logs an [ERROR]).
DEFINITION_FILES = ("fdmprinter.def.json", "fdmextruder.def.json", "ultimaker.def.json",
                    "ultimaker2.def.json", PRINTER_DEF)
EXTRUDER_FILES = ("ultimaker2_extruder_0.def.json", "ultimaker2_plus_extruder_0.def.json")
FALLBACK_DEFINITIONS = (Path(CURA_HOME) / "definitions",
                        Path("/usr/share/cura/resources/definitions"))
INSTALL_HINT = "run .ci/setup.d/cura.sh as root (apt-get install cura-engine + the definitions)"


@dataclass(frozen=True)
class Slicer:
    """A located engine and its definition folders."""

    engine: str
    definitions: Path
    extruders: Path

    @property
    def printer_def(self) -> Path:
        return self.definitions / PRINTER_DEF

    @property
    def search_path(self) -> str:
        return f"{self.definitions}{os.pathsep}{self.extruders}"


@dataclass
class SliceResult:
    """Estimates and proof for one sliced part."""

    part: str
    stl: str
    layers: int
    layer_count_reported: int
    print_time_s: float
    filament_mm3: float
    filament_m: float
    filament_g: float
    extrusion_moves: int
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    wall_s: float
    gcode: str | None = None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["print_time_h"] = round(self.print_time_s / 3600.0, 3)
        return d

    def estimates(self) -> dict:
        """The part of :meth:`to_dict` a build report shows."""
        return {
            "print_time_s": self.print_time_s,
            "print_time_h": round(self.print_time_s / 3600.0, 3),
            "filament_mm3": self.filament_mm3,
            "filament_m": round(self.filament_m, 3),
            "filament_g": round(self.filament_g, 2),
            "layers": self.layers,
            "slice_wall_s": round(self.wall_s, 2),
        }


# --- locating the engine and the definitions ------------------------------------------------

def _extruders_for(defs: Path) -> Path | None:
    for cand in (defs / "extruders", defs.parent / "extruders"):
        if all((cand / f).is_file() for f in EXTRUDER_FILES):
            return cand
    return None


def _missing(defs: Path) -> list[str]:
    return [f for f in DEFINITION_FILES if not (defs / f).is_file()]


def find_slicer() -> Slicer:
    """Locate CuraEngine and the Ultimaker 2+ definitions, or raise :class:`SlicerError`."""
    engine = os.environ.get(ENGINE_ENV) or shutil.which("CuraEngine")
    if not engine or not (os.path.isfile(engine) and os.access(engine, os.X_OK)):
        where = f"${ENGINE_ENV} = {os.environ[ENGINE_ENV]!r}" if os.environ.get(ENGINE_ENV) \
            else "PATH"
        raise SlicerError(f"CuraEngine not found on {where}; {INSTALL_HINT}")
    override = os.environ.get(DEFINITIONS_ENV)
    candidates = [Path(override)] if override else list(FALLBACK_DEFINITIONS)
    problems = []
    for defs in candidates:
        missing = _missing(defs)
        ext = _extruders_for(defs)
        if not missing and ext is not None:
            return Slicer(engine=engine, definitions=defs, extruders=ext)
        if ext is None:
            missing.append("extruders/" + " or ".join(EXTRUDER_FILES))
        problems.append(f"{defs}: missing {', '.join(missing)}")
    raise SlicerError("Ultimaker 2+ definitions not found (" + "; ".join(problems) + ")"
                      + ("" if override else f"; set ${DEFINITIONS_ENV} or {INSTALL_HINT}"))


def slicer_available() -> tuple[bool, str]:
    """(True, description) when slicing can run here, else (False, the reason)."""
    try:
        s = find_slicer()
    except SlicerError as exc:
        return False, str(exc)
    return True, f"{s.engine} with {s.printer_def}"


# --- CuraEngine's log ---------------------------------------------------------------------

_STDERR_KEYS = {
    "layer_count": re.compile(r"^Layer count:\s*(\d+)", re.M),
    "print_time_s": re.compile(r"^Print time \(s\):\s*([0-9.]+)", re.M),
    "filament_mm3": re.compile(r"^Filament \(mm\^3\):\s*([0-9.]+)", re.M),
}


def parse_stderr(text: str) -> dict[str, float]:
    """CuraEngine's summary (last occurrence of each key); raises when one is missing."""
    out: dict[str, float] = {}
    for key, rx in _STDERR_KEYS.items():
        hits = rx.findall(text)
        if not hits:
            raise SlicerError(f"CuraEngine printed no '{rx.pattern[1:].split(':')[0]}' line")
        out[key] = float(hits[-1])
    return out


def stderr_errors(text: str) -> list[str]:
    """The ``[ERROR]`` lines of a CuraEngine log (any of them means the slice is not trusted)."""
    return [ln.strip() for ln in text.splitlines() if "[ERROR]" in ln]


# --- estimates ------------------------------------------------------------------------------

def filament_length_m(volume_mm3: float, diameter_mm: float = C.UM2P_FILAMENT_DIAMETER_MM) -> float:
    """Length of filament of ``diameter_mm`` holding ``volume_mm3``, metres."""
    return volume_mm3 / (math.pi * diameter_mm ** 2 / 4.0) / 1000.0


def filament_mass_g(volume_mm3: float, density_g_cm3: float = C.PLA_DENSITY_G_CM3) -> float:
    """Mass of ``volume_mm3`` of filament, grams (PLA by default)."""
    return volume_mm3 / 1000.0 * density_g_cm3


# --- slicing --------------------------------------------------------------------------------

def _fmt_box(a: Sequence[float], b: Sequence[float]) -> str:
    return "[" + ", ".join(f"{lo:.1f}..{hi:.1f}" for lo, hi in zip(a, b)) + "] mm"


def slice_stl(stl: str | os.PathLike, gcode: str | os.PathLike | None = None, *,
              part: str | None = None, settings: Mapping[str, object] | None = None,
              slicer: Slicer | None = None, timeout: float = SLICE_TIMEOUT_S,
              volume: Sequence[float] = C.ULTIMAKER2P_BUILD_MM) -> SliceResult:
    """Slice one STL for the Ultimaker 2+ and verify the G-code; raise SlicerError on any doubt.

    ``gcode``: where to keep the G-code (default: a temporary file, deleted). ``settings``:
    extra ``-s key=value`` overrides (``center_object=true`` is always passed).
    """
    stl = Path(stl)
    name = part or stl.stem
    if not stl.is_file():
        raise SlicerError(f"part '{name}': STL file {stl} does not exist")
    s = slicer or find_slicer()
    opts = {"center_object": "true"}
    for k, v in (settings or {}).items():
        opts[str(k)] = str(v).lower() if isinstance(v, bool) else str(v)
    tmpdir = None
    if gcode is None:
        tmpdir = tempfile.TemporaryDirectory(prefix="moldgen-slice-")
        out = Path(tmpdir.name) / f"{stl.stem}.gcode"
    else:
        out = Path(gcode)
        out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [s.engine, "slice", "-v", "-j", str(s.printer_def)]
    for k, v in opts.items():
        cmd += ["-s", f"{k}={v}"]
    cmd += ["-o", str(out), "-l", str(stl)]
    t0 = time.perf_counter()
    try:
        log = _run_engine(cmd, dict(os.environ, CURA_ENGINE_SEARCH_PATH=s.search_path), name,
                          timeout)
        if not out.is_file():
            raise SlicerError(f"part '{name}': CuraEngine wrote no G-code")
        summary = parse_stderr(log)
        stats = scan_gcode(out, volume)
        wall = time.perf_counter() - t0
        _verify(name, summary, stats, volume)
        return SliceResult(
            part=name, stl=str(stl), layers=stats.layers,
            layer_count_reported=int(summary["layer_count"]),
            print_time_s=summary["print_time_s"], filament_mm3=summary["filament_mm3"],
            filament_m=filament_length_m(summary["filament_mm3"]),
            filament_g=filament_mass_g(summary["filament_mm3"]),
            extrusion_moves=stats.extrusion_moves,
            bbox_min=stats.bbox_min, bbox_max=stats.bbox_max, wall_s=wall,
            gcode=None if tmpdir else str(out))
    finally:
        if tmpdir is not None:
            tmpdir.cleanup()


def _run_engine(cmd: list[str], env: Mapping[str, str], name: str, timeout: float) -> str:
    """Run CuraEngine; its stderr log, or SlicerError on a non-zero exit or an [ERROR] line."""
    try:
        proc = subprocess.run(cmd, env=env, stdin=subprocess.DEVNULL,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                              timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise SlicerError(f"part '{name}': CuraEngine did not finish in {timeout:g} s") from None
    except OSError as exc:
        raise SlicerError(f"part '{name}': cannot run CuraEngine ({exc})") from None
    log = proc.stderr.decode("utf-8", errors="replace")
    errors = stderr_errors(log)
    if proc.returncode != 0 or errors:
        tail = log.strip().splitlines()
        detail = "; ".join(errors[:3]) if errors else (tail[-1] if tail else "no message")
        raise SlicerError(f"part '{name}': CuraEngine failed (exit {proc.returncode}): {detail}")
    return log


def _verify(name: str, summary: Mapping[str, float], stats: GcodeStats,
            volume: Sequence[float]) -> None:
    """SlicerError unless the G-code extrudes, stays inside the volume and uses filament."""
    if stats.layers <= 0 or stats.extrusion_moves == 0:
        raise SlicerError(
            f"part '{name}': the G-code has no extruding layer (CuraEngine reported "
            f"{summary['layer_count']:g} layers, {summary['filament_mm3']:g} mm^3): the mesh "
            "is probably not closed (not watertight) or has no volume")
    if stats.outside:
        vol_txt = " x ".join(f"{v:g}" for v in volume)
        raise SlicerError(
            f"part '{name}': {stats.outside} extrusion moves leave the {vol_txt} mm build "
            f"volume (extrusion spans {_fmt_box(stats.bbox_min, stats.bbox_max)}; first: "
            + "; ".join(stats.first_outside) + ")")
    if summary["filament_mm3"] <= 0:
        raise SlicerError(f"part '{name}': CuraEngine reports no filament used")


def _slice_job(args: tuple) -> SliceResult | SlicerError:
    name, stl, settings = args
    try:
        return slice_stl(stl, part=name, settings=settings)
    except SlicerError as exc:
        return exc


def slice_many(parts: Mapping[str, str | os.PathLike] | Iterable[tuple[str, str]], *,
               jobs: int | None = None, settings: Mapping[str, object] | None = None,
               raise_on_error: bool = True) -> dict[str, SliceResult | SlicerError]:
    """Slice several STLs (name -> path) in parallel processes; results in input order.

    The G-code scan is pure Python, so parts are spread over processes (``jobs``, default: the
    number of cores, at most the number of parts). With ``raise_on_error`` the first failure is
    raised naming every part that failed; otherwise the failures are returned as exceptions.
    """
    items = list(parts.items()) if isinstance(parts, Mapping) else list(parts)
    find_slicer()  # fail once, early, with the install hint
    n = jobs or min(len(items), os.cpu_count() or 1) or 1
    args = [(name, str(path), dict(settings or {})) for name, path in items]
    if n <= 1 or len(items) <= 1:
        results = [_slice_job(a) for a in args]
    else:
        # biggest files first, so a large part does not start last and run alone
        def size(a: tuple) -> int:
            try:
                return os.path.getsize(a[1])
            except OSError:
                return 0
        order = sorted(range(len(args)), key=lambda i: -size(args[i]))
        with ProcessPoolExecutor(max_workers=n) as pool:
            futures = {i: pool.submit(_slice_job, args[i]) for i in order}
            results = [futures[i].result() for i in range(len(args))]
    out = {name: res for (name, _), res in zip(items, results)}
    if raise_on_error:
        failed = [r for r in out.values() if isinstance(r, SlicerError)]
        if failed:
            raise SlicerError("; ".join(str(f) for f in failed))
    return out
