"""Hostile design TOML files: mutated, truncated, wrong types, unknown and duplicate keys, huge
numbers, bytes that are not UTF-8 -- through ``predict --config`` and ``build --config``.

The oracle is tests/fuzz_support.py's: success, or exit != 0 with at most 3 lines, no
traceback, within the time and memory limits, nothing outside the output folder, nothing
partial in it; a refusal names ``--config`` or the parameter.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_support as F
from moldgen.spec.designspec import FIELD_NAMES, TEMPLATES, template_path

FUZZ = dict(deadline=None, suppress_health_check=list(HealthCheck), print_blob=True)
TEMPLATE_TEXT = {t: Path(str(template_path(t))).read_bytes() for t in TEMPLATES}


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=True)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + "}"
    return str(v)  # a raw token (a datetime, a huge number)


scalars = st.one_of(
    st.integers(), st.floats(), st.booleans(), st.text(max_size=30),
    st.sampled_from(["1979-05-27T07:32:00Z", "07:32:00", "1979-05-27", "9" * 5000,
                     "-" + "1" * 4400, "1" + "0" * 400 + ".0", "1e999", "0x7fffffffffffffffff",
                     "0b1", "0o7"]).map(lambda s: _Raw(s)))


class _Raw(str):
    """A TOML token written as is (a datetime, an over-long integer)."""


def _value(v) -> str:
    return str(v) if isinstance(v, _Raw) else toml_value(v)


values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.from_regex(r"[a-z]{1,5}", fullmatch=True),
                                                 inner, max_size=2)), max_leaves=5)
keys = st.one_of(st.sampled_from(FIELD_NAMES), st.sampled_from(FIELD_NAMES),
                 st.from_regex(r"[A-Za-z_][A-Za-z0-9_-]{0,10}", fullmatch=True))


@st.composite
def design_toml(draw) -> bytes:
    """One hostile design file."""
    kind = draw(st.sampled_from(["structured", "structured", "mutated", "truncated",
                                 "not-utf8", "duplicate"]))
    base = TEMPLATE_TEXT[draw(st.sampled_from(TEMPLATES))]
    if kind == "mutated":
        data = bytearray(base)
        for _ in range(draw(st.integers(1, 6))):
            i = draw(st.integers(0, len(data) - 1))
            op = draw(st.sampled_from(["flip", "insert", "delete"]))
            if op == "flip":
                data[i] = draw(st.integers(0, 255))
            elif op == "insert":
                data[i:i] = draw(st.binary(min_size=1, max_size=8))
            else:
                del data[i:i + draw(st.integers(1, 8))]
        return bytes(data)
    if kind == "truncated":
        return base[:draw(st.integers(0, len(base) - 1))]
    if kind == "not-utf8":
        i = draw(st.integers(0, len(base)))
        return base[:i] + draw(st.sampled_from([b"\xff", b"\xc3\x28", b"\xed\xa0\x80",
                                                b"\x80abc", b"\xfe\xff"])) + base[i:]
    if kind == "duplicate":
        key = draw(st.sampled_from(FIELD_NAMES))
        return base + f"\n{key} = 1\n{key} = 2\n".encode()
    entries = draw(st.dictionaries(keys, values, min_size=1, max_size=5))
    table = draw(st.sampled_from(["[design]\n", "", "[other]\n", "design = 3\n"]))
    body = "".join(f"{k} = {_value(v)}\n" for k, v in entries.items())
    return (table + body).encode("utf-8", "surrogatepass")


@settings(max_examples=F.examples(60), **FUZZ)
@given(text=design_toml())
def test_predict_config_takes_any_file(text):
    with tempfile.TemporaryDirectory(prefix="moldgen-fuzz-") as tmp:
        work = Path(tmp) / "work"
        work.mkdir()
        (work / "d.toml").write_bytes(text)
        o = F.run_cli("design toml", ["predict", "--config", "d.toml"], Path(tmp), outs=())
    F.assert_clean(o, text[:300])
    if o.exit_code != 0:
        assert F.names_a_parameter(o.error_line), o.output


@settings(max_examples=F.examples(5, 200), **FUZZ)
@given(text=design_toml())
def test_build_config_takes_any_file(text):
    with tempfile.TemporaryDirectory(prefix="moldgen-fuzz-") as tmp:
        work = Path(tmp) / "work"
        work.mkdir()
        (work / "d.toml").write_bytes(text)
        o = F.run_cli("design toml", ["build", "--config", "d.toml", "--parts", "top",
                                      "--no-verify", "--format", "stl"], Path(tmp),
                      outs=("work/out",), build_outs=("work/out",))
    F.assert_clean(o, text[:300])
    if o.exit_code != 0:
        assert F.names_a_parameter(o.error_line), o.output
