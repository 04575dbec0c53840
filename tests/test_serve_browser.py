"""``moldgen serve``'s page in a real headless Chromium (Playwright for Python driving the
system's /usr/bin/chromium; .ci/setup.d/chromium.sh installs it), against the CLI.

The page is loaded from a real server on 127.0.0.1 with every request leaving 127.0.0.1
aborted and recorded (the test fails if there was one: the page works offline). It sets
R_in/R = 0.5 and moves the θ slider to −1.5; the element ``#phi`` must then show what
``moldgen predict --json`` prints for that design, formatted by the page's rule (two
decimals: ``f"{phi_deg:.2f}"``). The zip the button downloads must hold the files
``moldgen build`` writes for the design, with the same sha256.

``MOLDGEN_SERVE_SCREENSHOT=docs/serve.png`` also waits for the as-built verdict and writes the
README's screenshot there.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from urllib.parse import urlparse

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run",
                 "--disable-dev-shm-usage"]


def _skip(reason: str):
    print("SKIP:", reason)
    pytest.skip(reason)


def _chromium() -> str:
    for path in ("/usr/bin/chromium", shutil.which("chromium"), shutil.which("chromium-browser")):
        if path and Path(path).exists():
            return path
    _skip("chromium is not installed (run .ci/setup.d/chromium.sh: apt-get install chromium)")


def _playwright():
    try:
        from playwright.sync_api import expect, sync_playwright
    except ImportError:
        _skip("playwright is not installed (pip install -e '.[test]')")
    for mod in ("starlette", "uvicorn"):
        try:
            __import__(mod)
        except ImportError:
            _skip(f"{mod} is not installed (pip install -e '.[test]')")
    return sync_playwright, expect


def _launch(pw, exe: str):
    try:
        return pw.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
    except Exception as exc:  # a chromium Playwright cannot drive
        _skip(f"playwright cannot launch {exe}: {exc}")


def _cli(*args) -> subprocess.CompletedProcess:
    res = subprocess.run([sys.executable, "-m", "moldgen.cli", *args], capture_output=True,
                         text=True, timeout=300, cwd=ROOT)
    assert res.returncode == 0, res.stderr
    return res


def _cli_phi(*args) -> str:
    """The page's display rule applied to the CLI's value: two decimals. ``moldgen predict
    --json`` in-process (click's runner; its real-process run is test_cli_predict's and
    test_serve_api's; the build below stays a real process)."""
    from click.testing import CliRunner

    from moldgen.cli import main

    res = CliRunner().invoke(main, ["predict", "--json", *args], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    return f"{json.loads(res.stdout)['phi_deg']:.2f}"


def test_page_moves_theta_shows_cli_phi_and_downloads_the_cli_build(tmp_path):
    exe = _chromium()
    sync_playwright, expect = _playwright()
    from serve_server import running_server

    phi_rin = _cli_phi("--rin", "0.5")
    phi_both = _cli_phi("--rin", "0.5", "--theta", "-1.5")
    assert phi_rin != phi_both  # the slider's effect is visible at the displayed precision
    cli_out = tmp_path / "cli"
    _cli("build", "--rin", "0.5", "--theta", "-1.5", "--out", str(cli_out))  # as serve: verified
    screenshot = os.environ.get("MOLDGEN_SERVE_SCREENSHOT")

    outside: list[str] = []
    with running_server(tmp_path / "server-tmp") as (base, _), sync_playwright() as pw:
        browser = _launch(pw, exe)
        try:
            context = browser.new_context(accept_downloads=True,
                                          viewport={"width": 1400, "height": 1000})

            def guard(route):
                if urlparse(route.request.url).hostname == "127.0.0.1":
                    route.continue_()
                else:
                    outside.append(route.request.url)
                    route.abort()
            context.route("**/*", guard)
            page = context.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.goto(base + "/")
            expect(page.locator("body")).to_have_attribute("data-ready", "1", timeout=30_000)

            page.locator("#f-rin").fill("0.5")
            expect(page.locator("#phi")).to_have_text(phi_rin, timeout=30_000)
            page.locator("#s-theta").fill("-1.5")  # the slider (an <input type=range>)
            expect(page.locator("#phi")).to_have_text(phi_both, timeout=30_000)
            # the whole prediction for this design is shown (the 4 mL headline, POST
            # /api/headline, may have come first: the same number), and #phi is the CLI's
            expect(page.locator("body")).to_have_attribute(
                "data-predicted", re.compile(r"(^|&)theta=-1\.5(&|$)"), timeout=30_000)
            expect(page.locator("#phi")).to_have_text(phi_both)
            assert page.locator("#f-theta").input_value() == "-1.5"

            query = dict(p.split("=") for p in urlparse(page.url).query.split("&"))
            assert query == {"rin": "0.5", "theta": "-1.5"}  # the state is in the URL
            shared = context.new_page()  # ... and the URL is the design
            shared.goto(page.url)
            expect(shared.locator("#phi")).to_have_text(phi_both, timeout=30_000)
            assert shared.locator("#s-theta").input_value() == "-1.5"
            shared.close()

            # the as-built verdict's run starts once the design stops changing
            expect(page.locator("#verdict")).to_have_attribute(
                "data-state", re.compile("running|done"), timeout=30_000)
            with page.expect_download(timeout=120_000) as dl:
                page.locator("#download").click()
            zpath = tmp_path / "download.zip"
            dl.value.save_as(zpath)

            if screenshot:
                expect(page.locator("#verdict")).to_have_attribute("data-state", "done",
                                                                   timeout=300_000)
                expect(page.locator("#view3d-note")).to_contain_text("top_mould",
                                                                     timeout=60_000)
                page.wait_for_timeout(500)
                page.screenshot(path=str(ROOT / screenshot), full_page=True)
            assert errors == []
        finally:
            browser.close()
    assert outside == [], f"requests beyond 127.0.0.1: {outside}"

    with zipfile.ZipFile(zpath) as zf:
        got = {n.split("/", 1)[1]: zf.read(n) for n in zf.namelist()}
    cli_files = {p.name: p.read_bytes() for p in cli_out.iterdir()}
    assert set(got) == set(cli_files)
    manifest = json.loads(cli_files["report.json"])["files"]
    assert set(manifest) == set(cli_files) - {"report.json"}
    for name in manifest:
        assert hashlib.sha256(got[name]).hexdigest() == manifest[name], name
        assert got[name] == cli_files[name]


def test_the_4ml_headline_shows_while_the_prediction_runs(tmp_path):
    """The slider's design gets its as-built 4 mL phi from POST /api/headline while its whole
    prediction is held back (Playwright holds the request: the order is forced, not raced);
    released, the prediction shows the same #phi and the working point."""
    exe = _chromium()
    sync_playwright, expect = _playwright()
    from serve_server import running_server

    phi = _cli_phi("--theta", "-0.7")
    held = []

    def hold(route):
        if '"theta":-0.7' in (route.request.post_data or ""):
            held.append(route)
        else:
            route.continue_()
    with running_server(tmp_path / "server-tmp") as (base, _), sync_playwright() as pw:
        browser = _launch(pw, exe)
        try:
            page = browser.new_page()
            errors: list[str] = []
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.route("**/api/predict", hold)
            page.goto(base + "/")
            expect(page.locator("body")).to_have_attribute("data-predicted", re.compile("."),
                                                           timeout=30_000)
            page.locator("#s-theta").fill("-0.7")
            this = re.compile(r"(^|&)theta=-0\.7(&|$)")
            expect(page.locator("body")).to_have_attribute("data-headline", this, timeout=30_000)
            expect(page.locator("#phi")).to_have_text(phi)
            expect(page.locator("#model-note")).to_contain_text("at 4 mL")
            expect(page.locator("#model-note")).to_contain_text("computing")
            assert not this.search(page.locator("body").get_attribute("data-predicted"))
            assert len(held) == 1
            held.pop().continue_()
            expect(page.locator("body")).to_have_attribute("data-predicted", this,
                                                           timeout=30_000)
            expect(page.locator("#phi")).to_have_text(phi)
            expect(page.locator("#model-note")).to_contain_text("working")
            expect(page.locator("#model-note")).not_to_contain_text("computing")
            assert errors == []
        finally:
            browser.close()
