"""``GET /openapi.json``: moldgen serve's API as an OpenAPI 3.0 document.

Generated, like ``GET /api/schema``, from :func:`moldgen.spec.schema.spec_schema` -- the DesignSpec
field metadata every CLI option comes from: each field is a JSON body property and a query
parameter with its type, range (``minimum``/``maximum``, open ends ``exclusive*``), choices
(``enum``) and, for ``name``, the spec's one name rule (``pattern``, ``maxLength``). A field
added to the spec appears here with nothing else to edit. What the schema cannot say (``h_c <
h_s``, the printer's build volume) the server answers with 422 and the CLI's one line.

tests/test_fuzz_serve.py runs schemathesis over this document against the ASGI app.
"""

from __future__ import annotations

from typing import Any

from moldgen.serve import inputs

ERROR = {"$ref": "#/components/schemas/Error"}


def _field_schema(f) -> dict[str, Any]:
    if f.type in ("float", "int"):
        s: dict[str, Any] = {"type": "number" if f.type == "float" else "integer"}
        r = f.range
        if r is not None:
            s["minimum"], s["maximum"] = r.lo, r.hi
            if r.lo_open:
                s["exclusiveMinimum"] = True
            if r.hi_open:
                s["exclusiveMaximum"] = True
    elif f.type == "bool":
        s = {"type": "boolean"}
    else:
        s = {"type": "string"}
        if f.name == "profile":
            s["enum"] = list(inputs.SERVED_PROFILES)
        elif f.choices:
            s["enum"] = list(f.choices)
        pattern = _metadata(f.name).get("pattern")
        if pattern is not None:  # the field's rule (the name rule), or empty
            s["pattern"] = f"^(|{pattern.pattern})$"
            s["maxLength"] = _max_length(pattern.pattern)
    s["nullable"] = True  # null: the field's default (or the template's), as if absent
    s["description"] = f.help
    return s


def _metadata(name: str) -> dict:
    import dataclasses

    from moldgen.spec.designspec import DesignSpec

    return dict(next(f.metadata for f in dataclasses.fields(DesignSpec) if f.name == name))


def _max_length(pattern: str) -> int | None:
    """1 + n of a ``[first][rest]{0,n}`` pattern (the name rule's 64)."""
    import re

    m = re.search(r"\{0,(\d+)\}$", pattern)
    return 1 + int(m.group(1)) if m else None


def _fields() -> dict[str, dict]:
    from moldgen.spec.schema import spec_schema

    return {f.name: _field_schema(f) for f in spec_schema()}


def _body(extra: dict[str, dict]) -> dict:
    from moldgen.spec.designspec import TEMPLATES

    props = {**_fields(), inputs.TEMPLATE_KEY: {"type": "string", "enum": list(TEMPLATES)},
             **extra}
    return {"required": False, "content": {"application/json": {"schema": {
        "type": "object", "properties": props, "additionalProperties": False}}}}


def _query() -> list[dict]:
    from moldgen.spec.designspec import TEMPLATES

    params = [{"name": k, "in": "query", "required": False, "schema": s}
              for k, s in _fields().items()]
    params.append({"name": inputs.TEMPLATE_KEY, "in": "query", "required": False,
                   "schema": {"type": "string", "enum": list(TEMPLATES)}})
    return params


def _responses(ok: str, media: str, schema: dict | None = None) -> dict:
    return {ok: {"description": "success", "content": {media: {"schema": schema or {}}}},
            "4XX": {"description": "the request is refused (422 also when its computation "
                                   "passed the server's time bound): the CLI's one-line message",
                    "content": {"application/json": {"schema": ERROR}}}}


def document() -> dict[str, Any]:
    import moldgen
    from moldgen.files.parts import FORMATS, PARTS
    from moldgen.serve.jobs import KINDS, MESH_SIZE_RANGE_MM

    lo, hi = MESH_SIZE_RANGE_MM
    names = {"type": "array", "items": {"type": "string"}}
    build_extra = {
        "parts": {"oneOf": [{**names, "items": {"type": "string", "enum": list(PARTS)}},
                            {"type": "string"}]},
        "formats": {"oneOf": [{**names, "items": {"type": "string", "enum": list(FORMATS)}},
                              {"type": "string"}]},
        "plate": {"type": "boolean"}, "preview": {"type": "boolean"}}
    sim_extra = {"kind": {"type": "string", "enum": list(KINDS)},
                 "pressure": {"type": "string"}, "volume": {"type": "string"},
                 "mesh_size": {"type": "number", "minimum": lo, "maximum": hi}}
    job = {"name": "job", "in": "path", "required": True,
           "schema": {"type": "string", "pattern": "^[0-9a-f]{32}$"}}
    obj = {"type": "object"}
    return {
        "openapi": "3.0.3",
        "info": {"title": "moldgen serve", "version": moldgen.__version__,
                 "description": "The local design page's API (moldgen.serve.app)."},
        "paths": {
            "/": {"get": {"operationId": "page", "responses": _responses("200", "text/html")}},
            "/openapi.json": {"get": {"operationId": "openapi",
                                      "responses": _responses("200", "application/json", obj)}},
            "/api/schema": {"get": {"operationId": "schema",
                                    "responses": _responses("200", "application/json", obj)}},
            "/api/predict": {"post": {"operationId": "predict", "requestBody": _body({}),
                                      "responses": _responses("200", "application/json",
                                                              obj)}},
            "/api/headline": {"post": {"operationId": "headline", "requestBody": _body({}),
                                       "responses": _responses("200", "application/json",
                                                               obj)}},
            "/api/build": {"post": {"operationId": "build", "requestBody": _body(build_extra),
                                    "responses": _responses("200", "application/zip")}},
            "/api/parts": {"get": {"operationId": "parts", "parameters": _query(),
                                   "responses": _responses("200", "application/json", obj)}},
            "/api/mesh/{part}": {"get": {
                "operationId": "mesh", "parameters": [
                    {"name": "part", "in": "path", "required": True,
                     "schema": {"type": "string", "enum": sorted(inputs.MESH_PARTS)}},
                    *_query()],
                "responses": _responses("200", "model/stl")}},
            "/api/picture/{name}": {"get": {
                "operationId": "picture", "parameters": [
                    {"name": "name", "in": "path", "required": True,
                     "schema": {"type": "string", "enum": list(inputs.PICTURES)}}, *_query()],
                "responses": _responses("200", "image/svg+xml")}},
            "/api/simulate": {"post": {"operationId": "simulate_start",
                                       "requestBody": _body(sim_extra),
                                       "responses": _responses("202", "application/json",
                                                               obj)}},
            "/api/simulate/{job}": {
                "get": {"operationId": "simulate_status", "parameters": [job],
                        "responses": _responses("200", "application/json", obj)},
                "delete": {"operationId": "simulate_cancel", "parameters": [job],
                           "responses": _responses("200", "application/json", obj)}},
            "/api/simulate/{job}/events": {"get": {
                "operationId": "simulate_events", "parameters": [job],
                "responses": _responses("200", "text/event-stream")}},
        },
        "components": {"schemas": {"Error": {
            "type": "object", "required": ["error"],
            "properties": {"error": {"type": "string"},
                           "param": {"type": "string", "nullable": True}}}}},
    }


async def endpoint(request) -> Any:
    from starlette.concurrency import run_in_threadpool
    from starlette.responses import JSONResponse

    return JSONResponse(await run_in_threadpool(document))
