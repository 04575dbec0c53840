"""The design spec's fields as data: name, flag, type, unit, range, choices, default and help.

Generated from :class:`~moldgen.spec.designspec.DesignSpec` field metadata, the same source as every CLI
design option (``moldgen.cli.options``): a field added to the spec appears here, in the
command-line help and in ``moldgen serve``'s page (``GET /api/schema``) with nothing else to
edit. Imports nothing heavy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from moldgen.spec.designspec import DesignSpec, Range

__all__ = ["FieldSchema", "field_help", "spec_schema"]


@dataclass(frozen=True)
class FieldSchema:
    """One spec field as a form control needs it. ``type``: "float", "int", "str" or "bool";
    ``range``: numbers only; ``choices``: closed sets of words; ``group``: "model" (every design
    command) or "fabrication" (the commands that build); ``help``: the CLI option's help text."""

    name: str
    cli: str
    type: str
    group: str
    doc: str
    help: str
    default: Any
    default_doc: str | None
    unit: str = ""
    range: Range | None = None
    choices: tuple[str, ...] | None = None

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        if self.range is not None:
            r = self.range
            d["range"] = {"lo": r.lo, "hi": r.hi, "lo_open": r.lo_open, "hi_open": r.hi_open,
                          "text": str(r)}
        if self.choices is not None:
            d["choices"] = list(self.choices)
        return d


def field_help(f: dataclasses.Field) -> str:
    """``Doc, in RANGE [default].`` from a field's metadata (the CLI option's help)."""
    md = f.metadata
    doc = md["doc"][0].upper() + md["doc"][1:]
    if md.get("range") is not None:
        doc += f", in {md['range']}"
    if md.get("choices"):
        doc += ": " + "|".join(md["choices"])
    default = md.get("default_doc")
    if default is None:
        default = f"{f.default:g}" if isinstance(f.default, (int, float)) else str(f.default)
    return f"{doc} [{default}]."


def _type_name(f: dataclasses.Field) -> str:
    name = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return name.split("|")[0].strip()


def spec_schema() -> tuple[FieldSchema, ...]:
    """Every :class:`DesignSpec` field, in field order."""
    out = []
    for f in dataclasses.fields(DesignSpec):
        md = f.metadata
        rng = md.get("range")
        choices = md.get("choices")
        out.append(FieldSchema(
            name=f.name, cli=md.get("cli") or f"--{f.name}", type=_type_name(f),
            group=md.get("group") or "fabrication", doc=md.get("doc") or f.name,
            help=field_help(f) if md.get("doc") else f.name,
            default=f.default if f.default is not dataclasses.MISSING else None,
            default_doc=md.get("default_doc"), unit=rng.unit if rng is not None else "",
            range=rng, choices=tuple(choices) if choices else None))
    return tuple(out)
