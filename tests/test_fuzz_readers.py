"""Hostile files for the readers: ``check`` (STL, 3MF), ``calibrate coupon|actuator`` (CSV),
``--profile FILE.csv`` and ``--material FILE.toml``.

STL: mutated, truncated and lying binary STL (a header declaring 10^9 triangles, NaN and inf
vertices), ASCII STL holding garbage. 3MF: a broken ZIP, a missing or mutated model part, bad
XML, entity expansion (billion laughs, an external entity), declared sizes of gigabytes, and a
real ZIP bomb (an entry that inflates to 2 GiB), which must be refused without inflating it --
run in a child process under an address-space limit. The oracle is tests/fuzz_support.py's;
``check``'s own defect report (exit 1, ``FAIL: n defect(s)``) is the command doing its job.
"""

from __future__ import annotations

import io
import json
import os
import struct
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_support as F

FUZZ = dict(deadline=None, suppress_health_check=list(HealthCheck), print_blob=True)
ROOT = Path(__file__).resolve().parents[1]


def _cube():
    import trimesh

    m = trimesh.creation.box((20.0, 20.0, 10.0))
    return np.asarray(m.vertices, np.float32), np.asarray(m.faces, np.int64)


def _binary_stl() -> bytes:
    from moldgen.files import stl

    return stl.to_bytes(*_cube())


def _ascii_stl() -> bytes:
    v, f = _cube()
    out = ["solid cube"]
    for tri in f:
        out += ["  facet normal 0 0 0", "    outer loop"]
        out += [f"      vertex {v[i][0]:g} {v[i][1]:g} {v[i][2]:g}" for i in tri]
        out += ["    endloop", "  endfacet"]
    return ("\n".join(out + ["endsolid cube"]) + "\n").encode()


def _3mf(model: bytes | None = None, extra: dict | None = None) -> bytes:
    from moldgen.files import threemf

    good = threemf.to_bytes([("cube", *_cube(), (0.0, 0.0))])
    if model is None and extra is None:
        return good
    src = zipfile.ZipFile(io.BytesIO(good))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        for info in src.infolist():
            data = src.read(info)
            if info.filename.lower().endswith(".model"):
                if model == b"<missing>":
                    continue
                data = model if model is not None else data
            z.writestr(info.filename, data)
        for name, data in (extra or {}).items():
            z.writestr(name, data)
    return buf.getvalue()


BINARY_STL = _binary_stl()
ASCII_STL = _ascii_stl()
GOOD_3MF = _3mf()
GOOD_MODEL = next(zipfile.ZipFile(io.BytesIO(GOOD_3MF)).read(n)
                  for n in zipfile.ZipFile(io.BytesIO(GOOD_3MF)).namelist()
                  if n.endswith(".model"))
LAUGHS = (b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
          + b"".join(b'<!ENTITY lol%d "%s">' % (i, (b"&lol%d;" % (i - 1) if i > 1 else b"&lol;")
                                                  * 10) for i in range(1, 10))
          + b']>\n<model xmlns="http://schemas.microsoft.com/3dmanufacturing/core/2015/02">'
          b"<metadata name=\"Title\">&lol9;</metadata></model>")
XXE = (b'<?xml version="1.0"?>\n<!DOCTYPE m [<!ENTITY x SYSTEM "file:///etc/passwd">]>\n'
       + GOOD_MODEL.split(b"?>", 1)[1].replace(b"<resources>", b"<resources>&x;", 1))


def _mutate(draw, data: bytes, max_ops: int = 8) -> bytes:
    b = bytearray(data)
    for _ in range(draw(st.integers(1, max_ops))):
        if not b:
            break
        i = draw(st.integers(0, len(b) - 1))
        op = draw(st.sampled_from(["flip", "insert", "delete", "float"]))
        if op == "flip":
            b[i] = draw(st.integers(0, 255))
        elif op == "insert":
            b[i:i] = draw(st.binary(min_size=1, max_size=16))
        elif op == "delete":
            del b[i:i + draw(st.integers(1, 64))]
        else:
            b[i:i + 4] = struct.pack("<f", draw(st.sampled_from(
                [float("nan"), float("inf"), -float("inf"), 3e38, 1e-45])))
    return bytes(b)


@st.composite
def stl_bytes(draw) -> bytes:
    kind = draw(st.sampled_from(["mutated", "truncated", "count", "nan", "ascii-garbage",
                                 "ascii-mutated", "random"]))
    if kind == "mutated":
        return _mutate(draw, BINARY_STL)
    if kind == "truncated":
        return BINARY_STL[:draw(st.integers(0, len(BINARY_STL) - 1))]
    if kind == "count":  # a header that lies about the triangle count
        n = draw(st.sampled_from([10 ** 9, 2 ** 32 - 1, 0, 13, 11]))
        return BINARY_STL[:80] + struct.pack("<I", n) + BINARY_STL[84:]
    if kind == "nan":
        v, f = _cube()
        v = v.copy()
        idx = draw(st.lists(st.integers(0, v.size - 1), min_size=1, max_size=6))
        v.reshape(-1)[idx] = draw(st.sampled_from([np.nan, np.inf, -np.inf, 3e38]))
        from moldgen.files import stl

        with np.errstate(all="ignore"):  # the normals of NaN triangles
            return stl.to_bytes(v, f)
    if kind == "ascii-garbage":
        words = st.sampled_from(["solid", "facet", "normal", "outer", "loop", "vertex",
                                 "endloop", "endfacet", "endsolid", "nan", "inf", "1e999",
                                 "-0", "1", "2.5", "x", "\n", "  "])
        return ("solid g\n" + " ".join(draw(st.lists(words, max_size=200)))).encode()
    if kind == "ascii-mutated":
        return _mutate(draw, ASCII_STL)
    return draw(st.binary(max_size=400))


@st.composite
def threemf_bytes(draw) -> bytes:
    kind = draw(st.sampled_from(["mutated", "truncated", "no-model", "bad-xml", "laughs",
                                 "xxe", "model-mutated", "not-zip", "declared-huge"]))
    if kind == "mutated":
        return _mutate(draw, GOOD_3MF)
    if kind == "truncated":
        return GOOD_3MF[:draw(st.integers(0, len(GOOD_3MF) - 1))]
    if kind == "no-model":
        return _3mf(b"<missing>", {"3D/readme.txt": b"hello"})
    if kind == "bad-xml":
        return _3mf(draw(st.sampled_from([b"", b"<model>", b"<<<", b"\xff\xfe", b"<a></b>",
                                          b'<?xml version="1.0" encoding="U-F-8"?><model/>'])))
    if kind == "laughs":
        return _3mf(LAUGHS)
    if kind == "xxe":
        return _3mf(XXE)
    if kind == "model-mutated":
        return _3mf(_mutate(draw, GOOD_MODEL))
    if kind == "declared-huge":  # a central directory claiming gigabytes for the model
        data = bytearray(GOOD_3MF)
        cd = data.rfind(b"PK\x01\x02")
        while cd >= 0:
            data[cd + 24:cd + 28] = struct.pack("<I", draw(st.sampled_from(
                [2 ** 32 - 1, 3 * 2 ** 30, 2 ** 31])))
            cd = data.rfind(b"PK\x01\x02", 0, cd)
        return bytes(data)
    return b"PK\x03\x04" + draw(st.binary(max_size=300))


def _check_outcome(o: F.Outcome, data: bytes) -> None:
    """Clean, and a refusal is one ``Error:`` line or check's own defect report (exit 1,
    ``FAIL: n defect(s)``: the oracle lets it be longer than 3 lines)."""
    report = o.exit_code == 1 and "FAIL:" in o.output
    F.assert_clean(o, data[:200])
    if o.exit_code != 0 and not report:
        assert o.error_line.startswith("Error: check: "), o.output


@settings(max_examples=F.examples(40), **FUZZ)
@given(data=stl_bytes())
def test_check_reads_any_stl(data):
    _check_file("stl", data)


@settings(max_examples=F.examples(40), **FUZZ)
@given(data=threemf_bytes())
def test_check_reads_any_3mf(data):
    _check_file("3mf", data)


def _check_file(ext: str, data: bytes) -> None:
    """``moldgen check f.EXT`` on ``data`` through the oracle."""
    with tempfile.TemporaryDirectory(prefix="moldgen-fuzz-") as tmp:
        (Path(tmp) / "work").mkdir()
        (Path(tmp) / "work" / f"f.{ext}").write_bytes(data)
        o = F.run_cli(f"check {ext}", ["check", "--no-thickness", f"f.{ext}"], Path(tmp),
                      outs=(), report_marker="FAIL:")
    _check_outcome(o, data)


def test_check_refuses_entity_expansion_and_external_entities(tmp_path):
    for name, model in (("laughs", LAUGHS), ("xxe", XXE)):
        (tmp_path / "work").mkdir(exist_ok=True)
        (tmp_path / "work" / f"{name}.3mf").write_bytes(_3mf(model))
        o = F.run_cli("check 3mf", ["check", f"{name}.3mf"], tmp_path, outs=())
        F.assert_clean(o, name)
        assert o.exit_code != 0 and o.error_line.startswith("Error: check: "), o.output
        assert "root:" not in o.output  # /etc/passwd is never read into a message


def _zip_bomb(path: Path, gib: int = 2) -> int:
    """A valid 3MF (CRCs and sizes true) whose model part inflates to ``gib`` GiB: the model's
    own XML with gigabytes of spaces before ``</model>``. Written by hand: after a full flush a
    deflate block of 16 MiB of spaces does not depend on what came before, so one block is
    repeated (about 9 MB on disk, a second to make: the CRC). Returns the inflated size."""
    import zlib

    chunk = b" " * (1 << 24)
    n = gib * (1 << 30) // len(chunk)
    head, tail = GOOD_MODEL[:-len(b"</model>")], b"</model>"
    co = zlib.compressobj(1, zlib.DEFLATED, -15)
    first = co.compress(head) + co.flush(zlib.Z_FULL_FLUSH)
    block = co.compress(chunk) + co.flush(zlib.Z_FULL_FLUSH)
    last = co.compress(tail) + co.flush(zlib.Z_FINISH)
    crc = zlib.crc32(head)
    for _ in range(n):
        crc = zlib.crc32(chunk, crc)
    crc = zlib.crc32(tail, crc)
    size = len(head) + n * len(chunk) + len(tail)
    good = zipfile.ZipFile(io.BytesIO(GOOD_3MF))
    entries = []
    for name in ("[Content_Types].xml", "_rels/.rels"):
        raw = good.read(name)
        c = zlib.compressobj(6, zlib.DEFLATED, -15)
        entries.append((name, [c.compress(raw) + c.flush()], zlib.crc32(raw), len(raw)))
    entries.append(("3D/3dmodel.model", [first, *([block] * n), last], crc, size))
    central, offset = [], 0
    with open(path, "wb") as fh:
        for name, parts, crc_, usize in entries:
            csize = sum(len(p) for p in parts)
            fname = name.encode()
            local = struct.pack("<4sHHHHHIIIHH", b"PK\x03\x04", 20, 0, 8, 0, 0x21, crc_,
                                csize, usize, len(fname), 0) + fname
            fh.write(local)
            for p in parts:
                fh.write(p)
            central.append(struct.pack("<4sHHHHHHIIIHHHHHII", b"PK\x01\x02", 20, 20, 0, 8, 0,
                                       0x21, crc_, csize, usize, len(fname), 0, 0, 0, 0,
                                       0o644 << 16, offset) + fname)
            offset += len(local) + csize
        cd = b"".join(central)
        fh.write(cd)
        fh.write(struct.pack("<4sHHHHIIH", b"PK\x05\x06", 0, 0, len(central), len(central),
                             len(cd), offset, 0))
    return size


@pytest.fixture(scope="module")
def bomb(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("bomb") / "bomb.3mf"
    assert _zip_bomb(path) > 2 << 30
    return path


def test_the_zip_bomb_is_a_valid_zip(bomb):
    """The bomb is honest: the directory's sizes are true and the first megabytes inflate
    as the model's XML (the CRC of all 2 GiB is checked by zipfile only at the end; the
    builder computes it over the same bytes)."""
    with zipfile.ZipFile(bomb) as z:
        info = z.getinfo("3D/3dmodel.model")
        assert info.file_size > 2 << 30 and info.compress_size < 20 << 20
        with z.open(info) as fh:
            start = fh.read(64 << 20)
        assert start.startswith(GOOD_MODEL[:100]) and start.endswith(b" " * 1000)


def _limited_child(args: list[str], cwd: Path, mem_mb: int = 1024, timeout: float = 60.0):
    """``python -m moldgen.cli ARGS`` under an address-space limit and a timeout."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (mem_mb << 20, mem_mb << 20))

    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "moldgen.cli", *args], cwd=cwd, env=env,
                         capture_output=True, text=True, timeout=timeout, preexec_fn=limit)
    return res, time.perf_counter() - t0


def test_zip_bomb_is_refused_without_inflating_it(bomb):
    """2 GiB inflated, 1 GiB address space: a reader that inflated it would die of
    MemoryError; it must say why it refuses, in one line, within seconds."""
    assert bomb.stat().st_size < 50 << 20
    res, elapsed = _limited_child(["check", bomb.name], bomb.parent)
    text = res.stdout + res.stderr
    bad = F.violations_of(res.returncode, text, None, elapsed)
    F.tally("check 3mf", "error" if res.returncode else "ok", bad, case="zip bomb")
    assert not bad, text
    assert res.returncode != 0 and "Traceback" not in text
    assert len(F.lines_of(text)) == 1 and "Error: check: " in text, text
    assert elapsed < 15, elapsed


# --- CSV readers -----------------------------------------------------------------------------
cells = st.one_of(st.floats(), st.integers(-10 ** 6, 10 ** 6).map(str),
                  st.sampled_from(["", "nan", "inf", "-inf", "1e999", "abc", "1,5", '"',
                                   "9" * 400, "-0", "0x1p3", " 2 "]), st.text(max_size=8))


@st.composite
def csv_bytes(draw, columns: tuple[str, ...]) -> bytes:
    kind = draw(st.sampled_from(["table", "table", "bytes", "not-utf8", "long-line"]))
    if kind == "bytes":
        return draw(st.binary(max_size=300))
    header = draw(st.lists(st.one_of(st.sampled_from(columns), st.text(max_size=6)),
                           min_size=0, max_size=4))
    rows = draw(st.lists(st.lists(cells, min_size=0, max_size=5), max_size=12))
    text = "\n".join([",".join(header)] + [",".join(map(str, r)) for r in rows])
    data = text.encode("utf-8", "surrogatepass")
    if kind == "not-utf8":
        data = data[:len(data) // 2] + b"\xff\xfe" + data[len(data) // 2:]
    if kind == "long-line":
        data = (",".join(columns[:2]) + "\n" + "1," + "2" * 200_000 + "\n").encode()
    return data


def _csv_case(family: str, args_for, data: bytes, name: str = "d.csv") -> F.Outcome:
    with tempfile.TemporaryDirectory(prefix="moldgen-fuzz-") as tmp:
        work = Path(tmp) / "work"
        work.mkdir()
        (work / name).write_bytes(data)
        extra = args_for(work)
        o = F.run_cli(family, extra, Path(tmp), outs=("work/out",))
    F.assert_clean(o, data[:200])
    return o


@settings(max_examples=F.examples(40), **FUZZ)
@given(data=csv_bytes(("extension_mm", "force_n", "mass_g")),
       dims=st.lists(st.sampled_from([None, "0", "-1", "nan", "inf", "1e-300", "12"]),
                     min_size=3, max_size=3))
def test_calibrate_coupon_takes_any_csv(data, dims):
    def args(work):
        a = ["calibrate", "coupon", "d.csv", "--out", "out/m.toml"]
        (work / "out").mkdir()
        for flag, v in zip(("--gauge-mm", "--width-mm", "--thickness-mm"), dims):
            if v is not None:
                a += [flag, v]
        return a
    o = _csv_case("calibrate coupon", args, data)
    if o.exit_code != 0:
        assert o.error_line.startswith("Error: "), o.output


@pytest.fixture(scope="module")
def design_report(tmp_path_factory) -> Path:
    from moldgen.spec.designspec import load_template

    path = tmp_path_factory.mktemp("design") / "report.json"
    path.write_text(json.dumps({"spec": load_template("swimmer").to_dict()}))
    return path


actuator_cols = ("input_volume_ml", "pressure_kpa", "phi_deg", "dome_height_mm")


@settings(max_examples=F.examples(30), **FUZZ)
@given(data=csv_bytes(actuator_cols),
       design=st.sampled_from(["good", "missing", "garbage", "spec-bad"]))
def test_calibrate_actuator_takes_any_csv(data, design, design_report):
    from moldgen.calibrate import actuator_data as ca

    try:  # a CSV the reader accepts starts FE fits (minutes): only the refusals are fuzzed
        ca.read_csv(_tmp_write(data))
        valid = True
    except Exception:  # noqa: BLE001 -- judged below through the command
        valid = False
    if valid and design == "good":
        design = "spec-bad"

    def args(work):
        if design == "good":
            d = str(design_report)
        elif design == "missing":
            d = "nope.json"
        elif design == "garbage":
            (work / "r.json").write_bytes(b"\x00{not json")
            d = "r.json"
        else:
            (work / "r.json").write_text(json.dumps({"spec": {"R": "x" * 500}}))
            d = "r.json"
        return ["calibrate", "actuator", "d.csv", "--design", d, "--out", "out"]
    o = _csv_case("calibrate actuator", args, data)
    if o.exit_code != 0:
        assert o.error_line.startswith("Error: "), o.output


def _tmp_write(data: bytes) -> str:
    fd, path = tempfile.mkstemp(suffix=".csv", prefix="moldgen-fuzz-")
    with os.fdopen(fd, "wb") as fh:
        fh.write(data)
    import atexit

    atexit.register(lambda: os.path.exists(path) and os.unlink(path))
    return path


@settings(max_examples=F.examples(40), **FUZZ)
@given(data=csv_bytes(("r_over_R", "strain")))
def test_profile_csv_takes_any_table(data):
    o = _csv_case("profile csv", lambda work: ["predict", "--profile", "p.csv"], data, "p.csv")
    if o.exit_code != 0:
        assert "--profile" in o.error_line or "p.csv" in o.error_line, o.output


toml_scalars = st.one_of(st.integers(-10 ** 30, 10 ** 30), st.floats(), st.booleans(),
                         st.text(max_size=10),
                         st.sampled_from(["1" + "0" * 400, "1e999", "nan", "-inf", "[]",
                                          "{}", '"kPa"', '"MPa"', "1979-05-27"]).map(_Raw := type(
                                              "_Raw", (str,), {})))


def _tv(v) -> str:
    if isinstance(v, _Raw):
        return str(v)
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return {"nan": "nan", "inf": "inf", "-inf": "-inf"}.get(repr(v), repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    return str(v)


@st.composite
def material_toml(draw) -> bytes:
    from moldgen.simulate.hyperelastic import MODELS
    from moldgen.simulate.material_file import TOML_KEYS

    kind = draw(st.sampled_from(["table", "table", "table", "bytes", "no-table"]))
    if kind == "bytes":
        return draw(st.binary(max_size=200))
    keys = st.one_of(st.sampled_from(list(TOML_KEYS)), st.text("abcxyz_", min_size=1,
                                                               max_size=6))
    top = draw(st.dictionaries(keys.filter(lambda k: k != "constants"), toml_scalars,
                               max_size=4))
    if draw(st.booleans()):
        top["model"] = draw(st.sampled_from(list(MODELS)))
    consts = draw(st.dictionaries(st.sampled_from(["C10", "C20", "C30", "mu", "Jm", "mu1",
                                                   "alpha1", "mu2", "alpha2", "k"]),
                                  toml_scalars, max_size=4))
    lines = ["[material]" if kind == "table" else "[other]"]
    lines += [f"{k} = {_tv(v)}" for k, v in top.items()]
    lines += ["[material.constants]" if kind == "table" else "[x]"]
    lines += [f"{k} = {_tv(v)}" for k, v in consts.items()]
    return ("\n".join(lines) + "\n").encode("utf-8", "surrogatepass")


@settings(max_examples=F.examples(40), **FUZZ)
@given(data=material_toml())
def test_material_file_takes_any_toml(data):
    o = _csv_case("material toml", lambda work: ["predict", "--material", "m.toml"], data,
                  "m.toml")
    if o.exit_code != 0:
        assert "--material" in o.error_line, o.output
