"""The ASGI app of ``moldgen serve``: one page and a JSON API over the library.

Routes (spec fields as a JSON object for POST, as query parameters for GET; ``template`` as the
base, as ``--template`` is for the CLI):

- ``GET /``: the page; ``GET /static/...``: its script, style and the vendored three.js.
- ``GET /openapi.json``: this API as OpenAPI 3.0, from the same field metadata
  (:mod:`moldgen.serve.openapi`).
- ``GET /api/schema``: every DesignSpec field (:func:`moldgen.spec.schema.spec_schema`), the
  templates' fields, the part and picture names.
- ``POST /api/predict``: ``moldgen predict --json``'s object (the as-built prediction).
- ``POST /api/build``: a zip of the files ``moldgen build`` writes (``<name>/...``).
- ``GET /api/parts``, ``GET /api/mesh/<part>``: the design's parts and one part's binary STL.
- ``GET /api/picture/<layout|profile>``: the build's ``--preview`` pictures (SVG).
- ``POST /api/simulate``; ``GET /api/simulate/<id>`` (poll), ``GET /api/simulate/<id>/events``
  (server-sent events), ``DELETE /api/simulate/<id>`` (cancel).

A :class:`~moldgen.errors.MoldgenError` is HTTP 422 with the CLI's one-line message (``error``)
and, for a SpecError, the parameter (``param``). Starlette is imported here only.

Every computation that runs the section FE -- predict, the pictures, a build -- runs in a
worker process with a time bound (:data:`moldgen.serve.jobs.FE_DEADLINE_S`, 10 s;
``BUILD_DEADLINE_S``, 60 s, for a build): past it the worker is killed and the request is
answered 422 with one line saying so and naming the CLI command that has no limit; with every
slot busy for that long, 429. Answers of predict and the pictures are cached per design.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import json
import re
import threading
from pathlib import Path
from typing import Any, Callable

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.exceptions import HTTPException
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response, StreamingResponse
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles

from moldgen.errors import MoldgenError
from moldgen.serve import inputs, openapi
from moldgen.serve.jobs import (BUILD_DEADLINE_S, FE_CONCURRENCY, FE_DEADLINE_S, KINDS, Bounded,
                                 Busy, Jobs)

STATIC = Path(__file__).resolve().parent / "static"
#: Largest request body: a spec is well under 2 KiB as JSON.
MAX_BODY_BYTES = 64 * 1024
#: Builds at once (the CAD kernel uses the cores itself) and designs whose meshes are kept.
BUILD_CONCURRENCY = 2
MESH_CACHE = 8
#: Designs whose ``/api/predict`` answer is kept (the page asks again as sliders move back).
PREDICT_CACHE = 64
#: Host headers answered by default (DNS rebinding: a page elsewhere cannot reach the server
#: through a name of its own that resolves to 127.0.0.1).
LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "[::1]", "::1")
CSP = ("default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
       "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; "
       "form-action 'none'")
_JOB_ID = re.compile(r"[0-9a-f]{32}")


class _Guard:
    """ASGI middleware: Host header check, Content-Length limit, security headers."""

    def __init__(self, app, allowed_hosts: tuple[str, ...] | None, max_body: int):
        self.app = app
        self.allowed = None if allowed_hosts is None else {h.lower() for h in allowed_hosts}
        self.max_body = max_body

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        headers = dict(scope["headers"])
        if self.allowed is not None:
            host = headers.get(b"host", b"").decode("latin-1").lower()
            name = host.rsplit(":", 1)[0] if not host.endswith("]") else host
            if name not in self.allowed and host not in self.allowed:
                return await _plain(send, 421, "host not served (moldgen serve answers "
                                    "127.0.0.1 / localhost only unless --host says otherwise)")
        length = headers.get(b"content-length")
        if length is not None and (not length.isdigit() or int(length) > self.max_body):
            return await _plain(send, 413, f"request body larger than {self.max_body} bytes")

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                extra = [(b"x-content-type-options", b"nosniff"),
                         (b"referrer-policy", b"no-referrer"),
                         (b"content-security-policy", CSP.encode())]
                if scope["path"].startswith("/api/"):
                    extra.append((b"cache-control", b"no-store"))
                message = {**message, "headers": list(message.get("headers", [])) + extra}
            await send(message)
        await self.app(scope, receive, send_with_headers)


async def _plain(send, status: int, text: str) -> None:
    body = json.dumps({"error": text}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})


async def _json_body(request: Request) -> Any:
    """The request's JSON object; 415 unless it says application/json, 413 past the limit
    (also for a body without Content-Length), 422 if it does not parse."""
    ctype = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if ctype != "application/json":
        raise HTTPException(415, "send the spec as application/json")
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > MAX_BODY_BYTES:
            raise HTTPException(413, f"request body larger than {MAX_BODY_BYTES} bytes")
        chunks.append(chunk)
    try:
        return json.loads(b"".join(chunks) or b"{}")
    except (ValueError, UnicodeDecodeError) as exc:
        raise MoldgenError(f"request body is not JSON: {exc}") from None


#: The prediction's keys the headline (POST /api/headline) answers with.
HEADLINE_KEYS = ("phi_deg", "dome_height_mm", "cavity_volume_ml", "condition", "fold")


class _LRU:
    """A small thread-safe cache: key -> value, the least recently used dropped."""

    def __init__(self, size: int):
        self.size = size
        self._d: collections.OrderedDict = collections.OrderedDict()
        self._lock = threading.Lock()

    def peek(self, key, default=None):
        """The value of ``key`` if it is held (not made, its place unchanged)."""
        with self._lock:
            return self._d.get(key, default)

    def get(self, key, make: Callable[[], Any]):
        with self._lock:
            if key in self._d:
                self._d.move_to_end(key)
                return self._d[key]
        value = make()
        with self._lock:
            self._d[key] = value
            while len(self._d) > self.size:
                self._d.popitem(last=False)
        return value


def create_app(*, allowed_hosts: tuple[str, ...] | None = LOOPBACK_HOSTS,
               tmp_dir: str | None = None, jobs: Jobs | None = None,
               fe_deadline_s: float = FE_DEADLINE_S,
               build_deadline_s: float = BUILD_DEADLINE_S) -> "_Guard":
    """The app. ``allowed_hosts``: Host header names answered (None: any, for --host on a
    network interface); ``tmp_dir``: where builds get their per-request directory (default
    the system's); ``fe_deadline_s``, ``build_deadline_s``: the time bounds of a request's
    section FE (predict, pictures) and of a build (default the constants of
    :mod:`moldgen.serve.jobs`). Returns the ASGI app (its ``jobs``: the background runs)."""
    import moldgen

    jobs = jobs or Jobs()
    builds = threading.BoundedSemaphore(BUILD_CONCURRENCY)
    meshes = _LRU(MESH_CACHE)
    pictures = _LRU(MESH_CACHE)
    predictions = _LRU(PREDICT_CACHE)
    headlines = _LRU(PREDICT_CACHE)
    bounded = Bounded(FE_CONCURRENCY)
    version = moldgen.__version__

    def query_spec(request: Request):
        return inputs.spec_from_request(inputs.query_to_mapping(dict(request.query_params)))[0]

    # --- schema, predict -------------------------------------------------------------------
    async def schema(request: Request) -> JSONResponse:
        return JSONResponse(await run_in_threadpool(_schema))

    async def predict(request: Request) -> JSONResponse:
        spec, _ = inputs.spec_from_request(await _json_body(request))
        return JSONResponse(await run_in_threadpool(predictions.get, spec.digest(version),
                                                    lambda: _predict(spec)))

    async def headline(request: Request) -> JSONResponse:
        """The as-built 4 mL point alone (moldgen.serve.jobs.headline_json), shown while the
        whole prediction runs; from the prediction itself once that is held."""
        spec, _ = inputs.spec_from_request(await _json_body(request))
        key = spec.digest(version)
        whole = predictions.peek(key)
        if whole is not None:
            return JSONResponse({**{k: whole[k] for k in HEADLINE_KEYS}, "pending": None})
        return JSONResponse(await run_in_threadpool(
            headlines.get, key,
            lambda: bounded.run("the as-built 4 mL point of this design",
                                "moldgen.serve.jobs:headline_json", (spec,), fe_deadline_s)))

    def _predict(spec) -> dict:
        """``moldgen predict --json``'s object, its as-built FE bounded (FE_DEADLINE_S)."""
        return bounded.run("the as-built FE of this design", "moldgen.serve.jobs:predict_json",
                           (spec,), fe_deadline_s)

    # --- build, meshes, pictures -----------------------------------------------------------
    async def build(request: Request) -> Response:
        req = inputs.build_request(await _json_body(request))
        data = await run_in_threadpool(
            bounded.run, "the build", "moldgen.serve.jobs:build_zip", (req, tmp_dir),
            build_deadline_s, builds, "moldgen build")
        return Response(data, media_type="application/zip", headers={
            "content-disposition": f'attachment; filename="{req.spec.name}.zip"'})

    def design_meshes(spec) -> dict[str, bytes]:
        """part short name -> binary STL of every part the design has (one build, cached)."""
        def make():
            from moldgen.build import build as run_build

            with builds:
                result = run_build(spec, formats="stl", verify=False)  # geometry only
            return {p.name: result.files[p.file] for p in result.parts}
        return meshes.get(spec.digest(version), make)

    async def parts(request: Request) -> JSONResponse:
        from moldgen.files.parts import PART_KEYS, default_parts

        spec = query_spec(request)
        return JSONResponse({"name": spec.name, "parts": [
            {"part": p, "key": PART_KEYS[p]} for p in default_parts(spec)]})

    async def mesh(request: Request) -> Response:
        part = inputs.mesh_part(request.path_params["part"])
        if part is None:
            raise HTTPException(404, "no such part")
        spec = query_spec(request)
        stls = await run_in_threadpool(design_meshes, spec)
        if part not in stls:
            raise HTTPException(404, f"this design has no {part} (it has "
                                f"{', '.join(stls)})")
        return Response(stls[part], media_type="model/stl")

    async def picture(request: Request) -> Response:
        name = request.path_params["name"]
        if name not in inputs.PICTURES:
            raise HTTPException(404, "no such picture")
        spec = query_spec(request)

        def make():
            return bounded.run("the as-built FE of this design's pictures",
                               "moldgen.serve.jobs:preview_svgs", (spec,), fe_deadline_s)
        svgs = await run_in_threadpool(pictures.get, spec.digest(version), make)
        return Response(svgs[inputs.PICTURES.index(name)], media_type="image/svg+xml")

    # --- simulate ---------------------------------------------------------------------------
    async def simulate_start(request: Request) -> JSONResponse:
        from moldgen.simulate.output import parse_loads

        spec, extra = inputs.spec_from_request(await _json_body(request),
                                               ("kind", "pressure", "volume", "mesh_size"))
        kind = extra.get("kind", "as_built")
        if kind not in KINDS:
            raise MoldgenError(f"kind = {kind!r} is invalid: allowed one of {', '.join(KINDS)}")
        loads = None
        if kind != "as_built":
            text = extra.get(kind)
            if text is None:
                raise MoldgenError(f"--{kind} is missing: a value, 'a,b,c' or 'start:stop:step'")
            loads = parse_loads(f"--{kind}", str(text))
        job = jobs.start(kind, spec, loads, extra.get("mesh_size"))
        return JSONResponse({**job.status(), "events": f"/api/simulate/{job.id}/events"},
                            status_code=202)

    def find_job(request: Request):
        job_id = request.path_params["job"]
        job = jobs.get(job_id) if _JOB_ID.fullmatch(job_id) else None
        if job is None:
            raise HTTPException(404, "no such run")
        return job

    async def simulate_status(request: Request) -> JSONResponse:
        return JSONResponse(find_job(request).status())

    async def simulate_cancel(request: Request) -> JSONResponse:
        job = find_job(request)
        await run_in_threadpool(jobs.cancel, job.id)
        return JSONResponse(job.status())

    async def simulate_job(request: Request) -> JSONResponse:
        """One route for both methods, so a 405 there lists both in ``Allow``."""
        if request.method == "DELETE":
            return await simulate_cancel(request)
        return await simulate_status(request)

    async def simulate_events(request: Request) -> StreamingResponse:
        job = find_job(request)

        async def stream():
            last = None
            while True:
                status = job.status()
                brief = (status["state"], round(status["progress"], 3))
                if brief != last:
                    last = brief
                    yield f"data: {json.dumps(status, allow_nan=False)}\n\n"
                if status["state"] != "running" or await request.is_disconnected():
                    return
                await asyncio.sleep(0.2)
        return StreamingResponse(stream(), media_type="text/event-stream")

    # --- the page -----------------------------------------------------------------------------
    async def index(request: Request) -> FileResponse:
        return FileResponse(STATIC / "index.html", media_type="text/html")

    async def moldgen_error(request: Request, exc: MoldgenError) -> JSONResponse:
        status = 429 if isinstance(exc, Busy) else 422
        return JSONResponse({"error": str(exc), "param": getattr(exc, "param", None)},
                            status_code=status)

    async def http_error(request: Request, exc: HTTPException) -> JSONResponse:
        return JSONResponse({"error": exc.detail}, status_code=exc.status_code,
                            headers=exc.headers)  # e.g. 405's Allow (RFC 9110)

    @contextlib.asynccontextmanager
    async def lifespan(app):
        yield
        await run_in_threadpool(jobs.shutdown)

    app = Starlette(routes=[
        Route("/", index),
        Route("/api/schema", schema),
        Route("/openapi.json", openapi.endpoint),
        Route("/api/predict", predict, methods=["POST"]),
        Route("/api/headline", headline, methods=["POST"]),
        Route("/api/build", build, methods=["POST"]),
        Route("/api/parts", parts),
        Route("/api/mesh/{part}", mesh),
        Route("/api/picture/{name}", picture),
        Route("/api/simulate", simulate_start, methods=["POST"]),
        Route("/api/simulate/{job}", simulate_job, methods=["GET", "DELETE"]),
        Route("/api/simulate/{job}/events", simulate_events),
        Mount("/static", StaticFiles(directory=STATIC)),
    ], exception_handlers={MoldgenError: moldgen_error, HTTPException: http_error},
        lifespan=lifespan)
    guard = _Guard(app, allowed_hosts, MAX_BODY_BYTES)
    guard.jobs = jobs
    return guard


def _schema() -> dict:
    from moldgen.files.parts import PART_KEYS
    from moldgen.spec.schema import spec_schema
    from moldgen.spec.designspec import TEMPLATES, load_toml, template_path

    fields = []
    for f in spec_schema():
        d = f.to_dict()
        if f.name == "profile":  # the served subset (no files)
            d["choices"] = list(inputs.SERVED_PROFILES)
        fields.append(d)
    return {"fields": fields,
            "templates": {t: load_toml(str(template_path(t))) for t in TEMPLATES},
            "parts": PART_KEYS, "pictures": list(inputs.PICTURES),
            "simulate": {"kinds": list(KINDS)}}
