"""serve's as-built headline after a slider move (issue 23, item 6: within 1 s), in one run.

    python benchmarks/serve_headline.py [--moves N] [--cache]

A real ``moldgen serve`` (simulation cache off unless ``--cache``: every move runs its FE) and
the system's Chromium driven by Playwright, as tests/test_serve_browser.py does. The page opens
on the swimmer; the theta slider is moved N times to values not seen before, each move waiting
for the page to settle. Per move it times, from the slider's input event:

* ``headline``: ``#phi`` shows the as-built phi at 4 mL (``body[data-headline]`` changes: the
  4 mL point alone, ``POST /api/headline``; without that endpoint, the prediction's time);
* ``prediction``: the whole prediction is shown (``body[data-predicted]`` changes: the working
  point, the stability check, the plate block and the warnings, ``POST /api/predict``);

and checks that the headline's phi is the prediction's (the same number, shown twice). It
prints the medians, the ratio of each to the 1 s target and the ratio headline / prediction.
It never fails on a time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, os.path.dirname(__file__))
from _common import machine  # noqa: E402

TARGET_S = 1.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--moves", type=int, default=8)
    ap.add_argument("--cache", action="store_true", help="leave the simulation cache on")
    args = ap.parse_args()
    if not args.cache:
        os.environ["MOLDGEN_CACHE_DIR"] = "off"
    from playwright.sync_api import sync_playwright
    from serve_server import running_server
    from test_serve_browser import _chromium, _launch

    print(machine())
    thetas = [round(-1.45 + 0.35 * k, 2) for k in range(args.moves)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp, running_server(Path(tmp) / "srv") as (base, _), \
            sync_playwright() as pw:
        browser = _launch(pw, _chromium())
        page = browser.new_page()
        page.goto(base + "/?preset=swimmer")
        page.wait_for_selector("body[data-ready='1']", timeout=60_000)
        page.wait_for_selector("body[data-predicted]", state="attached", timeout=60_000)
        for th in thetas:
            page.wait_for_timeout(2500)           # the previous move's verdict and meshes settle
            t = page.evaluate("""(th) => new Promise((done) => {
                const s = document.getElementById('s-theta');
                const b = document.body.dataset;
                const before = {head: b.headline, full: b.predicted};
                const t0 = performance.now();
                let head = null;
                const poll = () => {
                    if (head === null && b.headline !== undefined && b.headline !== before.head)
                        head = {t: performance.now() - t0,
                                phi: document.getElementById('phi').textContent};
                    if (b.predicted !== before.full) {
                        const full = performance.now() - t0;
                        done({head: head === null ? full : head.t, full: full,
                              phi: document.getElementById('phi').textContent,
                              headPhi: head === null ? null : head.phi});
                    } else setTimeout(poll, 5);
                };
                s.value = String(th);
                s.dispatchEvent(new Event('input', {bubbles: true}));
                poll();
            })""", th)
            rows.append(t)
            print(f"theta {th:+.2f}: headline {t['head'] / 1000:.3f} s, prediction "
                  f"{t['full'] / 1000:.3f} s, phi {t['phi']} (headline {t['headPhi']})",
                  flush=True)
        browser.close()
    head = statistics.median(r["head"] for r in rows) / 1000
    full = statistics.median(r["full"] for r in rows) / 1000
    same = all(r["headPhi"] in (None, r["phi"]) for r in rows)
    print(f"median of {len(rows)} moves: headline {head:.3f} s ({head / TARGET_S:.2f}x the "
          f"{TARGET_S:g} s target: {'PASS' if head <= TARGET_S else 'MISS'}), whole prediction "
          f"{full:.3f} s ({full / TARGET_S:.2f}x); headline / prediction {head / full:.2f}; "
          f"the headline's phi is the prediction's: {same}")


if __name__ == "__main__":
    main()
