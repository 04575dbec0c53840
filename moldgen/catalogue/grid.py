"""Grid parsing and the catalogue TOML: which designs a catalogue holds.

A grid maps spec fields (or their CLI spellings) to values: a number, ``a,b,c``, an inclusive
range ``start:stop:step``, or a TOML list of such items. :func:`expand` takes the cartesian
product over a base design; each point is a :class:`Design` with its id (the resolved spec plus
the tool version) or the error that made it invalid.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, Sequence

import moldgen
from moldgen import constants as C
from moldgen.errors import MoldgenError, SpecError
from moldgen.spec.designspec import FIELD_NAMES, DesignSpec, spec_from_mapping

_FIELDS = {f.name: f for f in fields(DesignSpec)}
#: Grid keys accepted besides field names: the CLI spelling without dashes (``hs``, ``Ef``,
#: ``channel-width``, ``assistors``) and its underscore form.
_ALIASES: dict[str, str] = {}
for _f in fields(DesignSpec):
    _cli = _f.metadata.get("cli")
    if _cli:
        _ALIASES[_cli.lstrip("-")] = _f.name
        _ALIASES[_cli.lstrip("-").replace("-", "_")] = _f.name
del _f, _cli

#: Fields a grid may not vary: the name is derived per design (and is not part of the id).
_NOT_GRIDDABLE = ("name",)


def field_name(key: str) -> str:
    """The spec field a grid key names (field name or CLI spelling), else :class:`SpecError`."""
    k = key.strip().lstrip("-")
    name = k if k in _FIELDS else _ALIASES.get(k)
    if name is None or name in _NOT_GRIDDABLE:
        allowed = [f for f in FIELD_NAMES if f not in _NOT_GRIDDABLE]
        raise SpecError(f"grid key '{key}'", key, "one of " + ", ".join(allowed))
    return name


def _label(name: str) -> str:
    return _FIELDS[name].metadata.get("cli") or name


def _kind(name: str) -> type:
    t = _FIELDS[name].type
    return {"float": float, "int": int, "str": str}.get(t, t) if isinstance(t, str) else t


def _clean(x: float) -> float:
    """Round off float noise of range arithmetic (0.1*3) and fold -0.0 into 0.0 (the id hashes
    the JSON text, where ``-0.0`` and ``0.0`` differ)."""
    y = float(f"{x:.12g}")
    return 0.0 if y == 0.0 else y


def _number(name: str, text: Any, raw: Any) -> float | int:
    kind = _kind(name)
    if isinstance(text, bool):
        raise SpecError(_label(name), raw, "numbers, 'a,b,c' or 'start:stop:step'")
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise SpecError(_label(name), raw, "numbers, 'a,b,c' or 'start:stop:step'") from None
    if not math.isfinite(x):
        raise SpecError(_label(name), raw, "finite numbers")
    if kind is int:
        if x != int(x):
            raise SpecError(_label(name), raw, "whole numbers")
        return int(x)
    return _clean(x)


def _range(name: str, text: str, raw: Any) -> list[float | int]:
    parts = text.split(":")
    if len(parts) != 3:
        raise SpecError(_label(name), raw, "a range 'start:stop:step' (stop included)")
    start, stop, step = (float(_number(name, p, raw)) for p in parts)
    if step == 0:
        raise SpecError(_label(name), raw, "a range with a non-zero step")
    span = (stop - start) / step
    if span < -C.GRID_RANGE_REL_TOL:
        raise SpecError(_label(name), raw, "a range whose step points from start to stop")
    n = int(math.floor(span + C.GRID_RANGE_REL_TOL))
    if n + 1 > C.GRID_MAX_VALUES:
        raise SpecError(_label(name), raw, f"at most {C.GRID_MAX_VALUES} values per axis")
    values = [start + i * step for i in range(n + 1)]
    if abs(values[-1] - stop) <= C.GRID_RANGE_REL_TOL * abs(step):
        values[-1] = stop  # the end is included exactly, not as 2.9999999999
    return [_number(name, v, raw) for v in values]


def parse_values(key: str, value: Any) -> tuple[str, list[Any]]:
    """One grid axis: ``(field, values)`` from a CLI string or a TOML value.

    Accepted: a number; a string of comma-separated items, each a number or an inclusive range
    ``start:stop:step`` (``-1.5:3:0.75`` -> -1.5, -0.75, 0, 0.75, 1.5, 2.25, 3; the stop is
    included when within 1e-9 steps of a grid point); a TOML list of such items. String fields
    (``profile``, ``model``) take comma-separated words. Each value is checked against the
    field's range here, so a typo fails before anything is built; duplicates are dropped.
    """
    name = field_name(key)
    kind = _kind(name)
    items: list[Any]
    if isinstance(value, (list, tuple)):
        items = list(value)
    elif isinstance(value, str):
        items = [s.strip() for s in value.split(",")]
    else:
        items = [value]
    if not items or any(isinstance(i, str) and not i for i in items):
        raise SpecError(_label(name), value, "a non-empty list without empty items")
    out: list[Any] = []
    for item in items:
        if kind is str:
            out.append(str(item).strip())
        elif isinstance(item, str) and ":" in item:
            out.extend(_range(name, item.strip(), value))
        else:
            out.append(_number(name, item, value))
    rng = _FIELDS[name].metadata.get("range")
    if rng is not None:
        for v in out:
            if not rng.contains(float(v)):
                raise SpecError(_label(name), v, str(rng), f"in grid '{value}'")
    seen: list[Any] = []
    for v in out:
        if v not in seen:
            seen.append(v)
    return name, seen


def parse_grid(axes: Mapping[str, Any]) -> dict[str, list[Any]]:
    """All axes, keyed by spec field in the spec's field order (the product's stable order)."""
    grid: dict[str, list[Any]] = {}
    for key, value in axes.items():
        name, values = parse_values(key, value)
        if name in grid:
            raise SpecError(_label(name), value, "one axis per field", f"'{key}' repeats it")
        grid[name] = values
    return {n: grid[n] for n in FIELD_NAMES if n in grid}


@dataclass(frozen=True)
class Design:
    """One grid point: its resolved spec and id, or the error that made it invalid."""

    id: str
    point: dict[str, Any]
    spec: DesignSpec | None = None
    error: str | None = None


def design_id(spec: DesignSpec) -> str:
    return spec.digest(moldgen.__version__)


def expand(grid: Mapping[str, Sequence[Any]], base: Mapping[str, Any] | None = None
           ) -> list[Design]:
    """The grid's cartesian product over the base design, deduplicated by id.

    A point whose values are each valid but not together (``h_c >= h_s``) becomes a design with
    an error (``status failed`` in the index) rather than stopping the catalogue.
    """
    base = dict(base or {})
    base.pop("name", None)  # each design gets its derived name
    names = list(grid)
    designs: list[Design] = []
    seen: set[str] = set()
    for combo in itertools.product(*(grid[n] for n in names)):
        point = dict(zip(names, combo))
        try:
            spec = spec_from_mapping({**base, **point})
        except MoldgenError as exc:
            blob = json.dumps({"base": base, "point": point, "v": moldgen.__version__},
                              sort_keys=True, default=str)
            did = "invalid-" + hashlib.sha256(blob.encode()).hexdigest()[:12]
            if did not in seen:
                seen.add(did)
                designs.append(Design(did, point, None, str(exc)))
            continue
        did = design_id(spec)
        if did not in seen:
            seen.add(did)
            designs.append(Design(did, point, spec))
    return designs


@dataclass
class CatalogueConfig:
    """A catalogue TOML file: ``[design]`` base, ``[grid]`` axes, optional ``[catalogue]``."""

    base: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, Any] = field(default_factory=dict)
    parts: list[str] | None = None
    formats: list[str] | None = None
    out: str | None = None
    jobs: int | None = None
    scheduler: str | None = None


_CONFIG_KEYS = ("parts", "formats", "out", "jobs", "scheduler")


def load_config(path: str | os.PathLike) -> CatalogueConfig:
    """Read a catalogue TOML (see ``templates/catalogue-example.toml``).

    ``[design]`` is the base spec (as in a design file); ``[grid]`` maps fields to values
    (``theta = "-1.5:3:0.75"``, ``rin = [0, 0.25, 0.5]``); ``[catalogue]`` (or top-level keys)
    may set ``parts``, ``formats``, ``out``, ``jobs`` and ``scheduler``.
    """
    from moldgen.spec.tomlfile import read_toml

    data = read_toml(path, "--config")  # missing, unreadable, not UTF-8, not TOML: one line
    settings = dict(data.get("catalogue", {}))
    for k in _CONFIG_KEYS:
        if k in data and k not in settings:
            settings[k] = data[k]
    unknown = sorted(set(data) - {"design", "grid", "catalogue", *_CONFIG_KEYS})
    unknown += sorted(set(settings) - set(_CONFIG_KEYS))
    if unknown:
        raise SpecError("--config", f"{path}: '{unknown[0]}'",
                        "tables [design], [grid], [catalogue] with keys " + ", ".join(_CONFIG_KEYS))
    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise SpecError("--config", f"{path}: grid", "a [grid] table")
    cfg = CatalogueConfig(base=dict(data.get("design", {})), grid=dict(grid))
    for k in _CONFIG_KEYS:
        if k in settings:
            v = settings[k]
            if k in ("parts", "formats") and isinstance(v, str):
                v = [s.strip() for s in v.split(",") if s.strip()]
            setattr(cfg, k, v)
    return cfg
