"""What a request may ask for: a spec (JSON object or query string), build options, names.

No web framework here: plain functions from request data to a validated
:class:`~moldgen.spec.designspec.DesignSpec` (or :class:`~moldgen.errors.SpecError`, whose message the
API returns with HTTP 422, exactly as the CLI prints it).

What the server refuses that the CLI accepts, because it would let a request reach the file
system or run for minutes: a ``profile`` that is a CSV path or ``simulated`` (the CLI reads the
file / runs the FE), and a ``name`` that is not a plain file stem (the build names its files
after it, and the zip its folder).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Mapping

from moldgen.spec import designspec as _spec
from moldgen.errors import SpecError
from moldgen.files.parts import PART_KEYS, PARTS
from moldgen.spec.schema import spec_schema
from moldgen.spec.designspec import (FIELD_NAMES, PROFILE_NAMES, TEMPLATES, DesignSpec, load_template,
                          spec_from_mapping)

#: Strain profiles the server evaluates (no file).
SERVED_PROFILES = PROFILE_NAMES   # every named profile (simulated: from the prediction's own FE)
#: A design name becomes file names and the zip's folder: the spec's one name rule (the
#: ``name`` field's metadata; DesignSpec checks it for the CLI, the API and the server alike).
NAME_RE, NAME_RULE = _spec.NAME_RE, _spec.NAME_RULE
#: Keys a request may add to the spec fields: the base template, and for /api/build the build
#: options that moldgen build takes as flags (--slice is not served: it needs CuraEngine).
TEMPLATE_KEY = "template"
BUILD_KEYS = ("parts", "formats", "plate", "preview")
#: Part names /api/mesh/<part> answers: the short names and the report keys, nothing else.
MESH_PARTS = {**{k: k for k in PARTS}, **{v: k for k, v in PART_KEYS.items()}}
PICTURES = ("layout", "profile")

_SCHEMA = {f.name: f for f in spec_schema()}
assert not set(_SCHEMA) & {TEMPLATE_KEY, *BUILD_KEYS}, "a spec field shadows a request key"


def _coerce(name: str, text: str) -> Any:
    """A query-string value as the field's type (JSON bodies arrive typed)."""
    f = _SCHEMA[name]
    if f.type == "int":  # as the CLI's integer options: '3', not '3.0' (issue 27)
        if not re.fullmatch(r"[+-]?\d{1,20}", text.strip()):
            raise SpecError(f.cli, text, f"a whole number in {f.range}")
        return int(text)
    if f.type == "float":
        try:
            return float(text)
        except ValueError:
            raise SpecError(f.cli, text, f"a number in {f.range}") from None
    if f.type == "bool":
        if text.lower() in ("1", "true", "yes", "on"):
            return True
        if text.lower() in ("0", "false", "no", "off"):
            return False
        raise SpecError(f.cli, text, "true or false")
    return text


def query_to_mapping(items: Mapping[str, str]) -> dict[str, Any]:
    """Query-string parameters (strings) -> typed spec fields (plus ``template``)."""
    out: dict[str, Any] = {}
    for key, value in items.items():
        out[key] = _coerce(key, value) if key in _SCHEMA else value
    return out


def spec_from_request(data: Any, extra_keys: tuple[str, ...] = ()) -> tuple[DesignSpec, dict]:
    """``(spec, the extra keys' values)`` from a request's JSON object or query mapping.

    ``template`` (optional) is the base, as ``--template`` is for the CLI; every other key must
    be a spec field or one of ``extra_keys``. Raises SpecError, naming the parameter.
    """
    if not isinstance(data, Mapping):
        raise SpecError("request body", _short(data), "a JSON object of spec fields")
    data = dict(data)
    extras = {k: data.pop(k) for k in extra_keys if k in data}
    template = data.pop(TEMPLATE_KEY, None)
    unknown = sorted(set(data) - set(FIELD_NAMES))
    if unknown:
        allowed = ", ".join((*FIELD_NAMES, TEMPLATE_KEY, *extra_keys))
        raise SpecError(unknown[0], _short(data[unknown[0]]), "one of " + allowed)
    for key, value in data.items():  # JSON 50 for a float field is the CLI's --theta 50 (50.0)
        if _SCHEMA[key].type == "float" and isinstance(value, int) and not isinstance(value, bool):
            data[key] = float(value)
    if "profile" in data and data["profile"] not in SERVED_PROFILES:
        raise SpecError("--profile", _short(data["profile"]), "one of " + ", ".join(SERVED_PROFILES)
                        + " (moldgen serve reads no files)")
    if template is not None:
        if template not in TEMPLATES:
            raise SpecError("--template", _short(template), "one of " + ", ".join(TEMPLATES))
        spec = load_template(template, **{k: v for k, v in data.items() if v is not None})
    else:
        spec = spec_from_mapping(data)
    if spec.profile not in SERVED_PROFILES:  # e.g. a template naming a file
        raise SpecError("--profile", spec.profile, "one of " + ", ".join(SERVED_PROFILES))
    return spec, extras


@dataclass(frozen=True)
class BuildRequest:
    """What ``POST /api/build`` builds: the spec and the ``moldgen build`` flags it may carry."""

    spec: DesignSpec
    parts: tuple[str, ...] | None = None
    formats: tuple[str, ...] = ("stl", "3mf")
    plate: bool = False
    preview: bool = False

    def options(self):
        from moldgen.result import BuildOptions

        return BuildOptions(parts=self.parts, formats=self.formats, plate=self.plate,
                            preview=self.preview).resolved(self.spec)


def build_request(data: Any) -> BuildRequest:
    spec, extras = spec_from_request(data, BUILD_KEYS)
    kw: dict[str, Any] = {}
    for key, flag in (("parts", "--parts"), ("formats", "--format")):
        value = extras.get(key)
        if value is None:
            continue
        if isinstance(value, str):
            value = value.split(",")
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise SpecError(flag, _short(value), "a list of names or 'a,b'")
        kw[key] = tuple(value)
    for key in ("plate", "preview"):
        if key in extras:
            if not isinstance(extras[key], bool):
                raise SpecError(f"--{key}", _short(extras[key]), "true or false")
            kw[key] = extras[key]
    req = BuildRequest(spec=spec, **kw)
    req.options()  # SpecError for an unknown part or format, before anything is built
    return req


def mesh_part(name: str) -> str | None:
    """The short part name for /api/mesh/<name>, or None (the route answers 404)."""
    return MESH_PARTS.get(name)


def _short(value: Any, limit: int = 80) -> Any:
    """The value as the error message shows it: long input is cut, not echoed whole."""
    if isinstance(value, (int, float, bool)) or value is None:
        return value
    text = value if isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[:limit] + "..."
