"""The design commands' options, generated from :class:`~moldgen.spec.designspec.DesignSpec` field metadata
(flag, type, default, range, help: spec.py is their one source), and their merge into a spec.

Precedence: built-in defaults < ``--template`` < ``--config FILE.toml`` < explicit options.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import click

from moldgen.spec.designspec import TEMPLATES, DesignSpec, load_toml, spec_from_mapping, template_path

__all__ = ["DESIGN_OPTIONS", "FAB_OPTIONS", "TEMPLATES", "template_path", "design_options",
           "fabrication_options", "spec_from_options", "option_help", "material_option"]

_TYPES = {"float": float, "int": int, "str": str}


def option_help(f: dataclasses.Field) -> str:
    """``Doc, in RANGE [default].`` from a field's metadata (moldgen.spec.schema.field_help: the CLI
    and the web schema say the same)."""
    from moldgen.spec.schema import field_help

    return field_help(f)


def _table(group: str) -> list[tuple[str, str, Any, str]]:
    """``(flag, field, click type, help)`` of every spec field of the group, in field order."""
    rows = []
    for f in dataclasses.fields(DesignSpec):
        md = f.metadata
        if md.get("group") != group:
            continue
        # choices are checked by the spec (one line naming the option, as everywhere)
        typ = _TYPES[str(f.type)]
        rows.append((md["cli"], f.name, typ, option_help(f)))
    return rows


#: The model parameters every design command takes, and the fabrication (mould) options of the
#: commands that build.
DESIGN_OPTIONS = _table("model")
FAB_OPTIONS = _table("fabrication")
_ALL = {opt: fld for opt, fld, _, _ in DESIGN_OPTIONS + FAB_OPTIONS}


def _decorator(table: list[tuple[str, str, Any, str]]) -> Callable:
    def wrap(fn: Callable) -> Callable:
        for opt, fld, typ, help_ in reversed(table):
            fn = click.option(opt, fld, type=typ, default=None, help=help_)(fn)
        return fn
    return wrap


def design_options(fn: Callable) -> Callable:
    """--template, --config and the model parameters."""
    fn = _decorator(DESIGN_OPTIONS)(fn)
    fn = click.option("--config", "config", type=click.Path(dir_okay=False), default=None,
                      help="Design TOML file ([design] table).")(fn)
    fn = click.option("--template", "template", type=click.Choice(TEMPLATES), default=None,
                      help="Start from one of the paper's designs.")(fn)
    return fn


def fabrication_options(fn: Callable) -> Callable:
    return _decorator(FAB_OPTIONS)(fn)


def spec_from_options(kwargs: dict[str, Any]) -> DesignSpec:
    """Pop the design/fabrication options from click's kwargs and build the spec."""
    data: dict[str, Any] = {}
    template = kwargs.pop("template", None)
    config = kwargs.pop("config", None)
    if template:
        data.update(load_toml(str(template_path(template))))
    if config:
        data.update(load_toml(config))
    for fld in _ALL.values():
        if fld in kwargs:
            value = kwargs.pop(fld)
            if value is not None:
                data[fld] = value
    return spec_from_mapping(data)


def material_option(fn: Callable) -> Callable:
    """``--material NAME|FILE.toml``: a named material or a material file (``moldgen calibrate
    coupon --out``); the value stays a string, checked by
    :func:`moldgen.simulate.material.load_material` where it is used (one line naming
    --material). The default is the best stable fit (docs/material.md)."""
    from moldgen import constants as C

    return click.option(
        "--material", "material", type=str, default=C.ECOFLEX_0050_DEFAULT_FIT,
        metavar="NAME|FILE",
        help="Silicone constants: a name (moldgen.simulate.material.MATERIALS: the fits over "
             "the whole Marechal curve, the 0.1.x marechal-yeoh / marechal-neohookean, "
             "sorotoki-yeoh, smooth-on-tds) or a material.toml from `moldgen calibrate` "
             f"[{C.ECOFLEX_0050_DEFAULT_FIT}].")(fn)
