"""``material.toml``, the material file of ``--material FILE``: writing a :class:`Material`
(:func:`to_toml`) and reading one back (:func:`read_material_file`; a named material or a file:
:func:`moldgen.simulate.material.load_material`). Bad input: SpecError naming --material.
"""

from __future__ import annotations

import os

import numpy as np

from moldgen import constants as C
from moldgen.errors import SpecError
from moldgen.simulate.hyperelastic import MODELS, SIM_BULK_RATIO, Material

#: The keys of a material file's [material] table.
TOML_KEYS = ("name", "model", "constants", "units", "max_stretch", "source", "bulk_ratio")


def to_toml(mat: Material, extra: dict | None = None) -> str:
    """A ``material.toml`` that :func:`read_material_file` reads back to ``mat`` (floats
    written with repr, so exactly). ``extra`` adds a [fit] table of scalars/strings (not read
    back)."""
    def q(v: str) -> str:
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'

    lines = ["# moldgen material file: --material FILE (simulate, predict, design, build)",
             "[material]", f"name = {q(mat.name)}", f"model = {q(mat.model)}",
             'units = "kPa"', f"max_stretch = {mat.max_stretch!r}",
             f"bulk_ratio = {mat.bulk_ratio!r}", f"source = {q(mat.source)}",
             "", "[material.constants]"]
    lines += [f"{k} = {v!r}" for k, v in mat.constants().items()]
    if extra:
        lines += ["", "[fit]"]
        for k, v in extra.items():
            val = q(v) if isinstance(v, str) else v if isinstance(v, int) else repr(float(v))
            lines.append(f"{k} = {val}")
    return "\n".join(lines) + "\n"


def _finite(v: int | float) -> bool:
    """A finite float, or an int a float can hold (TOML integers have any number of digits)."""
    try:
        return bool(np.isfinite(float(v)))
    except OverflowError:
        return False


def _from_table(t: dict, where: str) -> Material:
    def bad(what, value, allowed):
        return SpecError(f"--material {where}: {what}", value, allowed)

    unknown = sorted(set(t) - set(TOML_KEYS))
    if unknown:
        raise bad("key", unknown[0], "one of " + ", ".join(TOML_KEYS))
    model = t.get("model")
    if model not in MODELS:
        raise bad("model", model, "one of " + ", ".join(MODELS))
    if t.get("units", "kPa") != "kPa":
        raise bad("units", t.get("units"), '"kPa"')
    consts = t.get("constants")
    if not isinstance(consts, dict) or not consts:
        raise bad("constants", consts, "a [material.constants] table")
    for k, v in consts.items():
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not _finite(v):
            raise bad(f"constants.{k}", v, "a finite number")
    names = {"yeoh": [f"C{i}0" for i in (1, 2, 3)], "gent": ["mu", "Jm"],
             "ogden": [f"{p}{i}" for i in (1, 2, 3) for p in ("mu", "alpha")]}[model]
    extra = sorted(set(consts) - set(names))
    if extra:
        raise bad("constant", extra[0], f"{model} constants " + ", ".join(names))
    if model == "yeoh":
        n = max(i for i in (1, 2, 3) if f"C{i}0" in consts) if "C10" in consts else 0
        if n == 0:
            raise bad("constants", sorted(consts), "C10 (and optionally C20, C30)")
        c, shape = tuple(float(consts.get(f"C{i}0", 0.0)) for i in range(1, n + 1)), ()
        if c[0] <= 0:
            raise bad("constants.C10", c[0], "> 0")
    elif model == "gent":
        if set(consts) != {"mu", "Jm"}:
            raise bad("constants", sorted(consts), "mu and Jm")
        c, shape = (float(consts["mu"]),), (float(consts["Jm"]),)
        if c[0] <= 0 or shape[0] <= 0:
            raise bad("constants", consts, "mu > 0 and Jm > 0")
    else:
        n = len(consts) // 2
        want = [f"{p}{i}" for i in range(1, n + 1) for p in ("mu", "alpha")]
        if sorted(consts) != sorted(want):
            raise bad("constants", sorted(consts), "mu1, alpha1[, mu2, alpha2[, mu3, alpha3]]")
        c = tuple(float(consts[f"mu{i}"]) for i in range(1, n + 1))
        shape = tuple(float(consts[f"alpha{i}"]) for i in range(1, n + 1))
    try:
        max_stretch = float(t.get("max_stretch", C.SIM_MAX_SURFACE_STRETCH))
        bulk_ratio = float(t.get("bulk_ratio", SIM_BULK_RATIO))
    except (TypeError, ValueError, OverflowError):  # OverflowError: a 400-digit integer
        raise bad("max_stretch/bulk_ratio", (t.get("max_stretch"), t.get("bulk_ratio")),
                  "numbers") from None
    if not (max_stretch > 1.0 and np.isfinite(max_stretch)):
        raise bad("max_stretch", max_stretch, "a stretch > 1 (the end of the fitted range)")
    if not bulk_ratio > 1.0:
        raise bad("bulk_ratio", bulk_ratio, "> 1")
    mat = Material(str(t.get("name", "material-file")), c, str(t.get("source", where)),
                   bulk_ratio, model, shape, max_stretch)
    if not mat.mu0 > 0:
        raise bad("constants", consts, "an initial shear modulus mu0 > 0")
    return mat


def read_material_file(key: str) -> Material:
    """The material of the ``material.toml`` file at ``key`` ([material] table: model,
    units = "kPa", max_stretch, source, [material.constants])."""
    from moldgen.spec.tomlfile import read_toml

    if not os.path.exists(key):
        raise SpecError("--material", key, "a named material or an existing TOML file")
    data = read_toml(key, "--material")  # unreadable, not UTF-8, not TOML: one line
    table = data.get("material")
    if not isinstance(table, dict):
        raise SpecError("--material", key, "a TOML file with a [material] table")
    return _from_table(table, key)
