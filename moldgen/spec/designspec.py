"""The one frozen, validated design spec.

A catalogue is a list of specs; variants are made with :func:`dataclasses.replace` (which re-runs
validation). Lengths are mm, angles degrees, moduli kPa. ``rin`` is the *ratio* R_in/R, as in the
paper's "R_in/R = 0.5"; :attr:`DesignSpec.R_in` is the radius in mm.

Interpretation of the paper's layers (documented in README): ``h_s`` is the channelled *top*
pneumatic layer (9 mm in the paper, holding the h_c = 5 mm channel); ``h_f`` is the solid *bottom*
strain-limiting layer (1 mm; 3 mm for the adhesion actuator), the thin "film" of the model.

This module imports nothing heavy: ``moldgen predict`` and ``--help`` load it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import re
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

from moldgen import constants as C
from moldgen.spec.construction import DEFAULT_STRAIN_LIMITER, STRAIN_LIMITERS, check_fits
from moldgen.errors import SpecError

#: Default chord tolerance (max deviation of a facet from the true surface). It is the knee of
#: the run-time/error curve of benchmarks/tessellation.py (docs/benchmarks.md: measured max
#: deviation 0.033 mm, 1.5x the time of 0.2 mm, where 0.002 mm costs 6x) and the coarsest
#: tolerance whose deviation stays under the Ultimaker 2+'s 0.06 mm finest layer.
DEFAULT_CHORD_TOL_MM = 0.05
CHORD_TOL_RANGE_MM = (0.001, 1.0)
#: Default draft of ribs, cup walls and cores, degrees: 1 deg is the usual minimum for pulling
#: silicone off a printed (layer-lined) wall; it removes the exactly vertical walls on which a
#: cured layer grips the mould over its whole height, and still changes the 9 mm wall's radius
#: by only 0.16 mm.
DRAFT_DEG = 1.0

PROFILE_NAMES = ("auto", "calibrated", "uniform", "paper-s1", "paper-s3", "simulated")
#: The paper's actuation pressure (Tang & Yin, section 2.3: the actuators are driven at 30-40 kPa;
#: Fig 3f and 6d at 30 kPa, Fig 4f at 40 kPa), kPa: the default working pressure.
DEFAULT_WORKING_PRESSURE_KPA = 30.0
#: The default sheet is cut into petals (issue 24, docs/simulate-validation.md section 6): a
#: whole paper sheet resists the Gaussian curvature a dome needs, and the section FE's
#: harmonic stability check finds the templates leaving the dome for the n = 2 saddle at
#: 1.8-6.2 kPa (phi 0.8-2.5 deg); cut into 6, 8 or 12 petals (root 0.3) the swimmer and the
#: gripper stay domes to ~18 kPa, the adhesion disk to its limit point. The count barely
#: matters (18.2 / 18.1 / 18.0 kPa for the swimmer); 8 keeps the gores narrow.
DEFAULT_SHEET_PETALS = 8
#: The linear plate models, closed form, always computed; the on-request tiers after them.
LINEAR_MODEL_NAMES = ("composite", "thin")
EXTRA_MODEL_NAMES = ("large", "fe")
MODEL_NAMES = LINEAR_MODEL_NAMES + EXTRA_MODEL_NAMES
#: Smallest layer thickness and modulus: the model is tested down to 1 um layers (0.5 um
#: channels, tests/test_stress.py); far below, the plate's h^2 and h^3 underflow (a 1e-300 mm
#: layer gave NaN, a 5e-324 kPa modulus a ZeroDivisionError: issue 27's fuzzing). 0.1 um and
#: 1 Pa are far below any silicone layer.
MIN_LAYER_MM = 1e-4
MIN_MODULUS_KPA = 1e-3
#: The one name rule (CLI, Python API, moldgen serve): a design name becomes file names and a
#: folder, so it is a plain file stem -- nothing that leaves the output folder (no '/', no
#: leading '.'), nothing past the file system's 255-byte limit once a part suffix is added.
NAME_RE = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]{0,63}")
NAME_RULE = "letters, digits, '.', '_' or '-' (1-64, not starting with '.' or '-'), or empty"


@dataclass(frozen=True)
class Range:
    """Allowed closed/open interval of one numeric parameter."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    def contains(self, x: float) -> bool:
        if not math.isfinite(x):
            return False
        lo_ok = x > self.lo if self.lo_open else x >= self.lo
        hi_ok = x < self.hi if self.hi_open else x <= self.hi
        return lo_ok and hi_ok

    def __str__(self) -> str:
        left = "(" if self.lo_open else "["
        right = ")" if self.hi_open else "]"
        unit = f" {self.unit}" if self.unit else ""
        return f"{left}{self.lo:g}, {self.hi:g}{right}{unit}"


#: Field metadata, the one source of every option: ``cli`` (the flag), ``doc`` (its help),
#: ``range`` (numbers), ``choices`` (closed sets of words), ``group`` ("model": every design
#: command; "fabrication": the commands that build), ``default_doc`` (how the default reads).
def _num(default: float, rng: Range, doc: str, cli: str, group: str = "fabrication",
         default_doc: str | None = None) -> Any:
    return field(default=default, metadata={"range": rng, "doc": doc, "cli": cli, "group": group,
                                            "default_doc": default_doc})


def _text(default: str, doc: str, cli: str, group: str, choices: tuple[str, ...] | None = None,
          default_doc: str | None = None, **rule: Any) -> Any:
    """A text field; ``rule``: ``pattern`` (a compiled regex the whole value must match when it
    is not empty) and ``rule`` (how the pattern reads in an error)."""
    return field(default=default, metadata={"doc": doc, "cli": cli, "group": group,
                                            "choices": choices, "default_doc": default_doc,
                                            **rule})


@dataclass(frozen=True)
class DesignSpec:
    """A doming actuator design plus the fabrication details a maker needs.

    Model parameters
    ----------------
    R: outer radius, mm.  rin: cut-out ratio R_in/R (0 = disk).  h_s: top channelled layer, mm.
    h_f: bottom strain-limiting layer, mm.  h_c: channel height at mid-span, mm.  theta: channel
    tilt, degrees (<0 taller toward the rim, >0 taller toward the centre).  E_f, E_s: moduli of
    the strain-limiting and the channelled layer, kPa.  nu: Poisson's ratio (both layers).
    strain: peak actuation misfit strain of the calibrated profile (0.2 ~ the paper's 4 mL).
    profile: the plate model's misfit: auto (simulated with a sheet, calibrated without) |
    calibrated | uniform | paper-s1 | paper-s3 | simulated | path to a CSV (r_over_R,strain).
    working_pressure: the design's working pressure, kPa (the as-built working point).
    model: which model ``phi_deg`` reports: composite (default), thin (the paper's), large
    (large rotation, computed only when asked for) or fe (axisymmetric FE, likewise).
    """

    # --- model ---
    R: float = _num(38.0, Range(1.0, 1000.0, unit="mm"), "outer radius, mm", "--R", "model")
    rin: float = _num(0.0, Range(0.0, 1.0, hi_open=True), "cut-out ratio R_in/R (0 = disk)",
                      "--rin", "model")
    h_s: float = _num(9.0, Range(MIN_LAYER_MM, 100.0, unit="mm"),
                      "top (channelled) layer thickness, mm", "--hs", "model")
    h_f: float = _num(1.0, Range(MIN_LAYER_MM, 100.0, unit="mm"),
                      "bottom (strain-limiting) layer thickness, mm", "--hf", "model")
    h_c: float = _num(5.0, Range(MIN_LAYER_MM, 100.0, unit="mm"),
                      "channel height at mid-span, mm", "--hc", "model")
    theta: float = _num(0.0, Range(-45.0, 45.0, lo_open=True, hi_open=True, unit="deg"),
                        "channel tilt angle, degrees (<0 taller at the rim)", "--theta", "model")
    E_f: float = _num(C.ECOFLEX_0050_E_KPA, Range(MIN_MODULUS_KPA, 1e9, unit="kPa"),
                      "modulus of the strain-limiting layer, kPa", "--Ef", "model")
    E_s: float = _num(C.ECOFLEX_0050_E_KPA, Range(MIN_MODULUS_KPA, 1e9, unit="kPa"),
                      "modulus of the channelled layer, kPa", "--Es", "model")
    nu: float = _num(C.ECOFLEX_0050_NU, Range(0.0, 0.5, unit=""), "Poisson's ratio of both layers",
                     "--nu", "model")
    strain: float = _num(0.2, Range(0.0, 1.0, lo_open=True),
                         "peak actuation strain of the calibrated profile", "--strain", "model")
    profile: str = _text("auto", "misfit profile of the plate model: " + ", ".join(PROFILE_NAMES)
                         + " or FILE.csv (r_over_R,strain); auto = simulated (the section FE's "
                         "top-surface strain at 4 mL) with a sheet, calibrated (the paper's DIC) "
                         "without", "--profile", "model")
    model: str = _text("composite", "model reported as phi_deg (large, fe: computed only when "
                       "named)", "--model", "model",
                       choices=MODEL_NAMES)
    strain_limiter: str = _text(DEFAULT_STRAIN_LIMITER, "sheet laid in the bond film on the "
                                "strain-limiting layer (none: silicone only, the paper as "
                                "written; moldgen.spec.construction.SHEETS has their data)",
                                "--strain-limiter", "model", choices=STRAIN_LIMITERS)
    sheet_stiffness: float = _num(0.0, Range(0.0, 1e6, unit="N/mm"),
                                  "in-plane stiffness E*t of the sheet, N/mm (0 = the "
                                  "strain limiter's table value)", "--sheet-stiffness",
                                  "model", default_doc="the table's value")
    sheet_thickness: float = _num(0.0, Range(0.0, 10.0, unit="mm"),
                                  "thickness of the sheet, mm (0 = the table's value)",
                                  "--sheet-thickness", "model", default_doc="the table's value")
    sheet_petals: int = _num(DEFAULT_SHEET_PETALS, Range(0, 48),
                             "petal sheet: the sheet cut into this many radial "
                             "petals by slits, each opened into a narrow gore, from the rim in "
                             "to --petal-root (0 = a whole sheet, which folds into a saddle at "
                             "a few kPa; issue 24: stiff radially, free in hoop, so the floor "
                             "can take a dome's Gaussian curvature)", "--sheet-petals", "model")
    petal_root: float = _num(0.3, Range(0.05, 0.95), "where the petal slits end, as a "
                             "fraction of the sheet's radial span from R_in to R (the whole "
                             "sheet's core or inner ring inside it)", "--petal-root", "model")

    working_pressure: float = _num(DEFAULT_WORKING_PRESSURE_KPA,
                                   Range(0.0, 500.0, lo_open=True, unit="kPa"),
                                   "working pressure, kPa: the as-built prediction's working "
                                   "point and design's default condition", "--working-pressure",
                                   "model")

    # --- fabrication (mm unless noted) ---
    channel_width: float = _num(3.0, Range(C.MIN_CHANNEL_MM, 30.0, unit="mm"),
                                "spiral channel width, mm", "--channel-width")
    channel_wall: float = _num(2.0, Range(C.MIN_SILICONE_WALL_MM, 30.0, unit="mm"),
                               "silicone wall between spiral turns, mm", "--channel-wall")
    margin_in: float = _num(3.0, Range(C.MIN_SILICONE_MARGIN_MM, 100.0, unit="mm"),
                            "silicone margin inside the spiral (to centre or cut-out), mm",
                            "--margin-in")
    margin_out: float = _num(3.0, Range(C.MIN_SILICONE_MARGIN_MM, 100.0, unit="mm"),
                             "silicone margin outside the spiral (to the rim), mm",
                             "--margin-out")
    tube_od: float = _num(4.0, Range(1.0, 20.0, unit="mm"), "inlet tube outer diameter, mm",
                          "--tube-od")
    mould_wall: float = _num(2.4, Range(C.MIN_MOULD_WALL_MM, 20.0, unit="mm"),
                             "mould side wall, mm", "--mould-wall")
    mould_floor: float = _num(2.0, Range(C.MIN_MOULD_WALL_MM, 20.0, unit="mm"),
                              "mould floor, mm", "--mould-floor")
    draft: float = _num(DRAFT_DEG, Range(0.0, 10.0, unit="deg"),
                        "draft of ribs, cup walls and cores, degrees", "--draft")
    bond_margin: float = _num(0.0, Range(0.0, 20.0, unit="mm"),
                              "extra radius of the bottom layer for bonding (at most the nest "
                              "clearance less the fill step), mm", "--bond-margin")
    clearance: float = _num(0.0, Range(0.0, 2.0, unit="mm"),
                            "assistor clip opening over its squeeze fit, mm", "--clearance")
    n_assistors: int = _num(-1, Range(-1, 12), "gripper assistors (-1 = 3 for annulus, else 0)",
                            "--assistors", default_doc="3 for an annulus, else 0")
    finger_length: float = _num(40.0, Range(5.0, 150.0, unit="mm"),
                                "assistor finger length L, mm", "--finger-length")
    n_fins: int = _num(0, Range(0, 24), "swimmer fins (0 = none)", "--fins")
    tolerance: float = _num(DEFAULT_CHORD_TOL_MM,
                            Range(*CHORD_TOL_RANGE_MM, unit="mm"),
                            "chord tolerance of the tessellation, mm", "--tolerance")
    name: str = _text("", "design name (output folder)", "--name", "fabrication",
                      default_doc="derived from the parameters", pattern=NAME_RE,
                      rule=NAME_RULE)

    def __post_init__(self) -> None:
        for f in fields(self):
            rng = f.metadata.get("range")
            if rng is None:
                continue
            value = getattr(self, f.name)
            label = f.metadata.get("cli") or f.name
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise SpecError(label, value, f"a number in {rng}")
            if isinstance(value, int) and not -1e300 < value < 1e300:  # float() would overflow
                raise SpecError(label, value, str(rng))
            if f.type in ("int", int):
                if not math.isfinite(value) or float(value) != int(value):
                    raise SpecError(label, value, f"a whole number in {rng}")
                object.__setattr__(self, f.name, int(value))
            else:
                object.__setattr__(self, f.name, float(value))
            if not rng.contains(float(value)):
                raise SpecError(label, value, str(rng))
        _check_text(self)
        if self.h_c >= self.h_s:
            raise SpecError("--hc", self.h_c, f"< h_s = {self.h_s:g} mm (the channel sits inside "
                            "the top layer)", "lower --hc or raise --hs")
        for f in fields(self):
            choices = f.metadata.get("choices")
            if choices and getattr(self, f.name) not in choices:
                raise SpecError(f.metadata["cli"], getattr(self, f.name), "one of "
                                + ", ".join(choices))
        if self.profile not in PROFILE_NAMES and not self.profile.lower().endswith(".csv"):
            raise SpecError("--profile", self.profile,
                            ", ".join(PROFILE_NAMES) + " or a path to a .csv file")
        check_fits(self)
        if not self.name:
            object.__setattr__(self, "name", default_name(self))

    # --- derived values ---
    @property
    def R_in(self) -> float:
        """Cut-out radius, mm."""
        return self.rin * self.R

    @property
    def is_annulus(self) -> bool:
        return self.rin > 0.0

    @property
    def assistor_count(self) -> int:
        """Gripper assistors to build: ``n_assistors``, or for -1 (auto) 3 on an annulus (the
        paper's gripper) and 0 on a disk. Kept as a property so that ``replace(rin=...)``
        re-resolves it."""
        if self.n_assistors >= 0:
            return self.n_assistors
        return 3 if self.is_annulus else 0

    def to_dict(self) -> dict[str, Any]:
        """Resolved inputs, JSON-ready; includes the derived ``R_in`` in mm."""
        d = dataclasses.asdict(self)
        d["R_in"] = self.R_in
        d["assistor_count"] = self.assistor_count
        return d

    def digest(self, version: str) -> str:
        """Stable id of the resolved spec and the tool version (catalogue, up-to-date checks)."""
        d = dataclasses.asdict(self)
        d.pop("name")
        d["n_assistors"] = self.assistor_count  # resolved: auto and its value are one design
        blob = json.dumps({"spec": d, "version": version}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _check_text(spec: DesignSpec) -> None:
    """Text fields are text, and match their ``pattern`` (the name rule) -- before any use."""
    for f in fields(spec):
        if f.type not in ("str", str):
            continue
        value = getattr(spec, f.name)
        label = f.metadata.get("cli") or f.name
        if not isinstance(value, str):
            raise SpecError(label, value, "text" + (": " + f.metadata["rule"]
                                                    if f.metadata.get("rule") else ""))
        pattern = f.metadata.get("pattern")
        if pattern is not None and value and not pattern.fullmatch(value):
            raise SpecError(label, value, f.metadata["rule"])


def default_name(spec: DesignSpec) -> str:
    """A readable, filesystem-safe name from the main parameters."""
    def g(x: float) -> str:
        return f"{x:g}".replace("-", "m").replace(".", "p")
    name = f"R{g(spec.R)}_rin{g(spec.rin)}_th{g(spec.theta)}_hs{g(spec.h_s)}_hf{g(spec.h_f)}"
    if spec.strain_limiter != DEFAULT_STRAIN_LIMITER:
        name += f"_sl{spec.strain_limiter}"
    return name


FIELD_NAMES = tuple(f.name for f in fields(DesignSpec))


def spec_from_mapping(data: Mapping[str, Any], base: DesignSpec | None = None) -> DesignSpec:
    """Build a spec from a mapping (TOML table, CLI options); unknown keys are an error."""
    unknown = sorted(set(data) - set(FIELD_NAMES))
    if unknown:
        raise SpecError(unknown[0], data[unknown[0]], "one of " + ", ".join(FIELD_NAMES))
    base = base or DesignSpec()
    values = {k: v for k, v in data.items() if v is not None}
    if "name" not in values:
        values["name"] = ""  # re-derive from the new values
    return dataclasses.replace(base, **values)


def load_toml(path: str) -> dict[str, Any]:
    """Read a design TOML file ([design] table or top-level keys)."""
    from moldgen.spec.tomlfile import LongValue, read_toml

    try:
        data = read_toml(path, "--config")
    except LongValue as exc:  # name the field's option and its range, as for any bad number
        f = {f.name: f for f in fields(DesignSpec)}.get(exc.key)
        if f is None or f.metadata.get("range") is None:
            raise
        raise SpecError(f.metadata["cli"], exc.value, str(f.metadata["range"]),
                        f"in {exc.where}") from None
    design = data.get("design", data)
    if not isinstance(design, dict):
        raise SpecError("--config", path, "a TOML file whose [design] is a table")
    return dict(design)


#: The paper's designs, shipped as package data (``moldgen.templates``: the repository's
#: ``templates/`` folder, mapped into the package by pyproject.toml).
TEMPLATES = ("swimmer", "adhesion", "gripper")


def template_path(name: str) -> Any:
    """The template's TOML file (a path on disk for an installed wheel or a checkout)."""
    if name not in TEMPLATES:
        raise SpecError("--template", name, "one of " + ", ".join(TEMPLATES))
    from importlib import resources

    try:
        root = resources.files("moldgen.templates")
    except ModuleNotFoundError:  # a source checkout on sys.path, not installed
        from pathlib import Path

        root = Path(__file__).resolve().parents[2] / "templates"
    path = root / f"{name}.toml"
    if not path.is_file():
        raise SpecError("--template", name, "one of " + ", ".join(TEMPLATES),
                        f"template file {path} is missing from the installation")
    return path


def load_template(name: str, /, **overrides: Any) -> DesignSpec:
    """One of the paper's designs (:data:`TEMPLATES`) as a DesignSpec, with field overrides
    (``name`` is positional-only: the spec's own ``name`` field is an override like any other;
    a server request with both a template and a name raised TypeError, issue 27)."""
    return spec_from_mapping({**load_toml(str(template_path(name))), **overrides})


def load_spec(path: str, **overrides: Any) -> DesignSpec:
    """A design TOML file ([design] table or top-level keys) as a DesignSpec."""
    return spec_from_mapping({**load_toml(str(path)), **overrides})
