"""schemathesis over ``moldgen serve``'s /openapi.json, in process against the ASGI app.

Every operation of the document (generated from the spec's field metadata) gets positive and
negative cases. The bar: no 500 (no server error at all), every response as documented, and
every 4xx a JSON object whose ``error`` is one line -- the CLI's message, never a traceback.
Small budget in the default run (the operations that build or run the FE get the fewest), the
full one under HYPOTHESIS_PROFILE=slow.
"""

from __future__ import annotations

import shutil
import tempfile
import warnings

import pytest

schemathesis = pytest.importorskip("schemathesis",
                                   reason="the test extra has it: pip install -e '.[test]'")
pytest.importorskip("starlette", reason="the test extra has it: pip install -e '.[test]'")

from hypothesis import HealthCheck, settings  # noqa: E402

import fuzz_support as F  # noqa: E402
from moldgen.serve import create_app  # noqa: E402
from moldgen.serve.jobs import Jobs  # noqa: E402

_TMP = tempfile.mkdtemp(prefix="moldgen-fuzz-serve-")
APP = create_app(allowed_hosts=("testserver", "localhost"), tmp_dir=_TMP,
                 jobs=Jobs(max_running=1))


def _schema(phases: list[str] | None = None):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        schema = schemathesis.openapi.from_asgi("/openapi.json", APP)
    schema.config.generation.update(modes=list(schemathesis.GenerationMode))
    if phases:
        schema.config.phases.update(phases=phases)
    return schema


SCHEMA = _schema()
#: The operations that build: in the default run only the random (fuzzing) phase, a few
#: cases; the coverage phase (every boundary of every field: hundreds of builds) runs in slow.
HEAVY_SCHEMA = _schema(None if F.SLOW else ["fuzzing"])
#: The schema states each field's own range, not what the spec checks across fields (h_c < h_s,
#: the design fits the printer, the channel makes a turn): a schema-valid body may get 422
#: with the one line naming the parameter, which positive_data_acceptance would call a failure.
EXCLUDED = [schemathesis.checks.positive_data_acceptance]
#: Operations that build meshes or start a section FE: seconds per valid case.
HEAVY = "^(build|mesh|picture|simulate_start)$"
#: predict runs the as-built section FE too (~1 s a valid case, up to serve's 10 s bound), and
#: headline its 4 mL leg (~0.2 s): in the default run the random phase only, a few cases; every
#: phase and 1000 in slow.
PREDICT = "^(predict|headline)$"
PREDICT_SCHEMA = _schema(None if F.SLOW else ["fuzzing"])


@schemathesis.check
def error_is_one_line(ctx, response, case):
    """A 4xx is ``{"error": "<one line>", ...}``: the CLI's message, abbreviated values."""
    if not 400 <= response.status_code < 500:
        return None
    body = response.json()
    msg = body.get("error") if isinstance(body, dict) else None
    if not isinstance(msg, str) or not msg.strip():
        raise AssertionError(f"{response.status_code} without an 'error' line: {body!r}")
    if "\n" in msg or len(msg) > F.MAX_LINE_CHARS or "Traceback" in msg:
        raise AssertionError(f"{response.status_code} error is not one short line: {msg!r}")
    return None


def _call(case, family: str) -> None:
    import time

    violations = []
    status = None
    t0 = time.perf_counter()
    try:
        response = case.call()
        status = response.status_code
        case.validate_response(response, additional_checks=[error_is_one_line],
                               excluded_checks=EXCLUDED)
    except Exception as exc:
        violations.append("server error" if status is not None and status >= 500
                          else "check")
        F.tally(family, "error", violations, status=status, failure=str(exc)[:2000],
                args=f"{case.method} {case.path}")
        raise
    F.tally(family, "ok" if status < 400 else "error", violations, status=status,
            elapsed_s=round(time.perf_counter() - t0, 4), args=f"{case.method} {case.path}")


@SCHEMA.exclude(operation_id_regex=HEAVY).exclude(operation_id_regex=PREDICT).parametrize()
@settings(max_examples=F.examples(15, 1000), deadline=None,
          suppress_health_check=list(HealthCheck))
def test_api_light(case):
    _call(case, "http api")


@PREDICT_SCHEMA.include(operation_id_regex=PREDICT).parametrize()
@settings(max_examples=F.examples(8, 1000), deadline=None,
          suppress_health_check=list(HealthCheck))
def test_api_predict(case):
    _call(case, "http api")


@HEAVY_SCHEMA.include(operation_id_regex=HEAVY).parametrize()
@settings(max_examples=F.examples(3, 30), deadline=None,
          suppress_health_check=list(HealthCheck))
def test_api_heavy(case):
    _call(case, "http api (build, FE)")


def test_openapi_is_the_spec_metadata():
    """/openapi.json's predict body has every spec field, with the spec's ranges and rule."""
    import dataclasses

    from moldgen.spec.designspec import NAME_RE, DesignSpec

    doc = SCHEMA.raw_schema
    props = doc["paths"]["/api/predict"]["post"]["requestBody"]["content"][
        "application/json"]["schema"]["properties"]
    for f in dataclasses.fields(DesignSpec):
        assert f.name in props
        rng = f.metadata.get("range")
        if rng is not None:
            assert (props[f.name]["minimum"], props[f.name]["maximum"]) == (rng.lo, rng.hi)
            assert props[f.name].get("exclusiveMinimum", False) == rng.lo_open
    assert NAME_RE.pattern in props["name"]["pattern"]


def teardown_module(module):
    APP.jobs.shutdown()
    shutil.rmtree(_TMP, ignore_errors=True)
