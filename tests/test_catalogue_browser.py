"""The catalogue page in a real headless browser (Debian's ``chromium``, .ci/setup.d/chromium.sh).

The page's inline script counts, after the load event, the table rows, the thumbnails that loaded
with a non-zero size and the rendered summary plots, and writes them as attributes of <html>;
``--dump-dom`` shows them. A screenshot is taken too and checked to be a non-blank PNG.
"""

from __future__ import annotations

import re
import shutil
import struct
import subprocess
import zlib
from pathlib import Path

import pytest

from moldgen import catalogue as cat

HERE = Path(__file__).resolve().parent


def _chromium() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    reason = ("chromium is not installed (run .ci/setup.d/chromium.sh: "
              "apt-get install chromium); cannot render index.html")
    print("SKIP:", reason)
    pytest.skip(reason)


def _browser(exe: str, tmp: Path, *args: str) -> subprocess.CompletedProcess:
    cmd = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
           "--no-first-run", "--disable-background-networking", "--disable-component-update",
           "--disable-sync", "--disable-dev-shm-usage", "--hide-scrollbars",
           f"--user-data-dir={tmp / 'chromium-profile'}", "--virtual-time-budget=10000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def _png_stats(path: Path) -> tuple[int, int, int]:
    """(width, height, distinct byte values of the decoded scanlines): a blank page has ~1."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, w, h = 8, b"", 0, 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h = struct.unpack(">II", body[:8])
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    return w, h, len(set(raw[: 4 * 1024 * 1024]))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    root = tmp_path_factory.mktemp("browser") / "cat"
    grid = cat.parse_grid({"theta": "-1.5,1.5", "rin": "0,0.5", "R": "38"})
    designs = cat.expand(grid) + cat.expand(cat.parse_grid({"hc": "9", "hs": "9"}))
    import sys
    sys.path.insert(0, str(HERE))
    try:
        result = cat.run_catalogue(designs, root, grid=grid, jobs=1,
                                   builder="catalogue_standin:build_design")
    finally:
        sys.path.remove(str(HERE))
    assert result.built == 4 and result.failed == 1, [r["error"] for r in result.rows]
    return root


def test_rows_and_images_render_in_chromium(page, tmp_path):
    exe = _chromium()
    out = _browser(exe, tmp_path, "--dump-dom", (page / "index.html").as_uri())
    assert out.returncode == 0, out.stderr[-2000:]
    m = re.search(r"<html[^>]*>", out.stdout)
    assert m, out.stdout[:500]
    attrs = dict(re.findall(r'(data-[\w-]+)="([^"]*)"', m.group(0)))
    assert attrs.get("data-render-check") == "done", attrs
    assert attrs["data-rows"] == "5"                     # 4 built + 1 failed row
    assert attrs["data-images-total"] == "8"             # 2 thumbnails per built design
    assert attrs["data-images-loaded"] == "8"            # all loaded with a non-zero size
    assert attrs["data-plots-rendered"] == "2/2"
    assert out.stdout.count("<tr class=\"ok\"") == 4 and "class=\"failed\"" in out.stdout

    png = tmp_path / "index.png"
    shot = _browser(exe, tmp_path, "--window-size=1400,1000", f"--screenshot={png}",
                    (page / "index.html").as_uri())
    assert shot.returncode == 0 and png.is_file(), shot.stderr[-2000:]
    w, h, distinct = _png_stats(png)
    assert (w, h) == (1400, 1000)
    assert distinct > 50, "the screenshot is blank"


@pytest.mark.parametrize("order", ["", ":desc"])
def test_table_sorts_in_chromium(page, tmp_path, order):
    """``#sort=KEY`` clicks that column's header on load: the inline sort runs in the browser."""
    exe = _chromium()
    url = (page / "index.html").as_uri() + f"#sort=phi_composite_deg{order}"
    out = _browser(exe, tmp_path, "--dump-dom", url)
    assert out.returncode == 0, out.stderr[-2000:]
    body = out.stdout.split("<tbody>", 1)[1].split("</tbody>", 1)[0]
    phis = [float(v) for v in
            re.findall(r'<td data-col="phi_composite_deg" data-v="([^"]+)"', body)]
    assert len(phis) == 4  # the failed row has no value
    assert phis == sorted(phis, reverse=bool(order))
    assert phis != sorted(phis, reverse=not order)  # really reordered (values differ)
