"""Hostile photos for ``moldgen measure`` (issue 27, the family issue 26 added): random bytes,
truncated and bit-flipped PNG/JPEG, images with no marker, tiny and blank images, and lying
headers -- through the one oracle of the hostile-input suites (tests/fuzz_support.py): success
or one line naming the problem, no traceback, nothing written outside the case's folder, no
partial ``--out`` file."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fuzz_support as F

cv2 = pytest.importorskip("cv2")

FUZZ = dict(deadline=None, suppress_health_check=list(HealthCheck), print_blob=True)


def _encoded(ext: str, h: int, w: int, seed: int) -> bytes:
    img = np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)
    ok, buf = cv2.imencode(ext, img)
    assert ok
    return buf.tobytes()


@st.composite
def photo_bytes(draw) -> bytes:
    kind = draw(st.sampled_from(["random", "png", "jpg", "truncated", "flipped", "header",
                                 "blank"]))
    if kind == "random":
        return draw(st.binary(max_size=4096))
    ext = draw(st.sampled_from([".png", ".jpg"]))
    h, w = draw(st.integers(1, 64)), draw(st.integers(1, 64))
    data = _encoded(ext, h, w, draw(st.integers(0, 2 ** 16)))
    if kind == "truncated":
        return data[:draw(st.integers(0, len(data)))]
    if kind == "flipped":
        b = bytearray(data)
        for _ in range(draw(st.integers(1, 16))):
            b[draw(st.integers(0, len(b) - 1))] ^= 1 << draw(st.integers(0, 7))
        return bytes(b)
    if kind == "header":   # a PNG whose IHDR claims 65535 x 65535 pixels
        if ext == ".png" and len(data) > 24:
            return data[:16] + (65535).to_bytes(4, "big") * 2 + data[24:]
        return data
    if kind == "blank":
        ok, buf = cv2.imencode(ext, np.full((h, w), draw(st.integers(0, 255)), np.uint8))
        return buf.tobytes()
    return data


@settings(max_examples=F.examples(30), **FUZZ)
@given(data=photo_bytes(), suffix=st.sampled_from([".jpg", ".png", ".txt", ""]),
       to_csv=st.booleans())
def test_measure_takes_any_photo(data, suffix, to_csv):
    with tempfile.TemporaryDirectory(prefix="moldgen-fuzz-") as tmp:
        work = Path(tmp) / "work"
        work.mkdir()
        (work / f"p{suffix}").write_bytes(data)
        args = ["measure", f"p{suffix}", "--marker-mm", "30", "--json"]
        if to_csv:
            (work / "c.csv").write_text(f"photo,pressure_kpa\np{suffix},5\n")
            args += ["--conditions", "c.csv", "--out", "out/m.csv"]
        o = F.run_cli("measure", args, Path(tmp), outs=("work/out",))
        if not o.ok:
            assert not (work / "out" / "m.csv").exists()   # nothing half-written
    F.assert_clean(o, (len(data), suffix))
    if not o.ok:
        assert o.error_line.strip(), o.output
