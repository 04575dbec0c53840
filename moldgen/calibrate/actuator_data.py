"""The bench data of ``moldgen calibrate actuator``: the measured inflation curve read from its
CSV and checked (one line per problem), the honest limits of the data as warnings, and the
design read from a build's report.json.

Data (CSV, a header row): ``input_volume_ml`` and/or ``pressure_kpa``, optionally ``phi_deg``
and ``dome_height_mm``. With a volume column the FE is volume-controlled (the syringe) and
compared on every other column; with pressure only, it is pressure-controlled and compared on
``phi_deg`` / ``dome_height_mm`` (at least one is then needed).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from moldgen.errors import SpecError

COLUMNS = ("input_volume_ml", "pressure_kpa", "phi_deg", "dome_height_mm")
OBSERVABLES = ("pressure_kpa", "phi_deg", "dome_height_mm")
#: Fewest data rows: one constant (or two) and an error estimate need n - p >= 2.
MIN_POINTS = 3
#: Plausible ranges of the measured columns; outside, a units warning (an actuator of this
#: kind works at 0-60 kPa (Tang & Yin drive theirs at 30-40 kPa) with at most ~100 mL of air;
#: a rim angle past 180 deg is impossible, one below 1.6 (rad) everywhere may be radians).
PRESSURE_PLAUSIBLE_KPA = (0.0, 200.0)
VOLUME_PLAUSIBLE_ML = (0.0, 500.0)


@dataclass(frozen=True)
class ActuatorData:
    """Measured rows, sorted by the control column (columns absent are None)."""

    columns: tuple[str, ...]
    input_volume_ml: tuple[float, ...] | None
    pressure_kpa: tuple[float, ...] | None
    phi_deg: tuple[float, ...] | None
    dome_height_mm: tuple[float, ...] | None
    source: str = ""

    @property
    def control(self) -> str:
        return "volume" if self.input_volume_ml is not None else "pressure"

    @property
    def loads(self) -> tuple[float, ...]:
        return self.input_volume_ml if self.control == "volume" else self.pressure_kpa

    @property
    def observed(self) -> tuple[str, ...]:
        return tuple(c for c in OBSERVABLES if getattr(self, c) is not None
                     and not (self.control == "pressure" and c == "pressure_kpa"))

    def __len__(self) -> int:
        return len(self.loads)


def read_csv(path: str | Path) -> ActuatorData:
    """Read and check an actuator CSV (one line per problem: SpecError naming the file)."""
    label = f"actuator data {path}"
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:  # csv.Error: a field over 128 KiB
        raise SpecError(label, "", "a readable UTF-8 CSV file", str(exc)) from None
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows:
        raise SpecError(label, "empty", "a header row and data rows")
    header = [h.strip().lower() for h in rows[0]]
    unknown = [h for h in header if h not in COLUMNS]
    if unknown:
        raise SpecError(label, ",".join(unknown), "columns among " + ", ".join(COLUMNS))
    if "input_volume_ml" not in header and "pressure_kpa" not in header:
        raise SpecError(label, ",".join(header), "an input_volume_ml or pressure_kpa column")
    if "input_volume_ml" not in header and not ({"phi_deg", "dome_height_mm"} & set(header)):
        raise SpecError(label, ",".join(header), "phi_deg or dome_height_mm beside "
                        "pressure_kpa (pressure alone says nothing about the material)")
    if set(header) <= {"input_volume_ml"}:
        raise SpecError(label, ",".join(header), "a measured column beside input_volume_ml "
                        "(pressure_kpa, phi_deg or dome_height_mm)")
    data: dict[str, list[float]] = {h: [] for h in header}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise SpecError(f"{label} line {i}", ",".join(row), f"{len(header)} values")
        for h, cell in zip(header, row):
            try:
                v = float(cell)
            except ValueError:
                raise SpecError(f"{label} line {i} column {h}", cell.strip(),
                                "a number") from None
            if not math.isfinite(v):
                raise SpecError(f"{label} line {i} column {h}", cell.strip(),
                                "a finite number")
            if h in ("input_volume_ml", "pressure_kpa") and v < 0:
                raise SpecError(f"{label} line {i} column {h}", cell.strip(), ">= 0")
            data[h].append(v)
    n = len(rows) - 1
    if n < MIN_POINTS:
        raise SpecError(label, f"{n} rows", f"at least {MIN_POINTS} data rows (too few points "
                        "to fit a constant and estimate its interval)")
    control = "input_volume_ml" if "input_volume_ml" in data else "pressure_kpa"
    order = np.argsort(data[control], kind="stable")
    loads = [data[control][i] for i in order]
    if any(b <= a for a, b in zip(loads, loads[1:])):
        raise SpecError(f"{label} column {control}", "repeated values",
                        "distinct values (one row per load)")
    if loads[-1] <= 0:
        raise SpecError(f"{label} column {control}", "all zero", "some positive load")
    cols = {h: tuple(data[h][i] for i in order) for h in header}
    return ActuatorData(columns=tuple(header), input_volume_ml=cols.get("input_volume_ml"),
                        pressure_kpa=cols.get("pressure_kpa"), phi_deg=cols.get("phi_deg"),
                        dome_height_mm=cols.get("dome_height_mm"), source=str(path))


def data_warnings(data: ActuatorData) -> list[str]:
    """The honest limits of the data, one line each."""
    out = []
    if data.pressure_kpa is not None:
        p = max(data.pressure_kpa)
        lo, hi = PRESSURE_PLAUSIBLE_KPA
        if p > hi:
            out.append(f"pressure_kpa up to {p:g}: units look wrong (Pa or mbar given as kPa?)")
        elif 0 < p < 0.2 and data.control == "volume":
            out.append(f"pressure_kpa at most {p:g}: units look wrong (bar or MPa given as "
                       "kPa?)")
    if data.input_volume_ml is not None and max(data.input_volume_ml) > VOLUME_PLAUSIBLE_ML[1]:
        out.append(f"input_volume_ml up to {max(data.input_volume_ml):g}: units look wrong "
                   "(uL or mm^3 given as mL?)")
    if data.phi_deg is not None:
        a = max(abs(v) for v in data.phi_deg)
        if a > 180:
            out.append(f"|phi_deg| up to {a:g}: not an angle in degrees")
        elif 0 < a < 1.6 and len(data) >= MIN_POINTS:
            out.append(f"|phi_deg| at most {a:g}: radians given as degrees?")
    if data.control == "volume" and data.pressure_kpa is not None:
        p = np.asarray(data.pressure_kpa)
        dp = np.diff(p)
        k = int(np.argmax(p))
        if np.any(dp[:k] < 0) or np.any(dp[k:] > 0):
            out.append("pressure_kpa is not monotone in input_volume_ml (rises and falls "
                       "more than once): a leak or a reading error? the fit uses it as given")
    if data.control == "pressure":
        for c in ("phi_deg", "dome_height_mm"):
            v = getattr(data, c)
            if v is not None:
                d = np.sign(np.diff(v))
                d = d[d != 0]
                if d.size and np.any(d != d[0]):
                    out.append(f"{c} is not monotone in pressure_kpa")
    return out


def spec_from_report(path: str | Path):
    """The design of a build's report.json (its ``spec``)."""
    import json

    from moldgen.spec.designspec import FIELD_NAMES, spec_from_mapping

    try:
        rep = json.loads(Path(path).read_text())
        spec = rep["spec"]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise SpecError("--design", str(path), "a build's report.json (with its 'spec')",
                        str(exc)) from None
    return spec_from_mapping({k: v for k, v in spec.items() if k in FIELD_NAMES})
