"""Hostile input, faults and load, measured: the figures of docs/reliability.md (issue 27).

    python benchmarks/reliability.py [--write docs/reliability.md] [--skip-suites]
                                     [--skip-load] [--catalogue 100,300] [--predicts 500]

1. **Suites.** The hostile-input suites (tests/test_fuzz_*.py) in the default run (timed: what
   they add to ``pytest``), then under ``HYPOTHESIS_PROFILE=slow -m slow`` with the fault tests
   (tests/test_faults.py), every case tallied (``MOLDGEN_FUZZ_TALLY``, tests/fuzz_support.py):
   cases per family, how they ended, and the violations -- tracebacks, hangs, memory, file
   escapes, partial files, refusals longer than 3 lines.
2. **Faults.** From the same tally: each kill -9 (when, what the folder held, whether the next
   build was identical), the ENOSPC cases, the concurrent builds.
3. **Load.** ``moldgen catalogue --jobs 2`` of N designs (default 100 and 300; real builds of
   the top mould, STL, no verdict, no pictures): the parent's peak RSS (VmHWM, sampled from
   /proc) against N. ``moldgen serve`` on 127.0.0.1: 500 predict requests 16 at a time while
   simulate runs are started (two run, the rest must be 429); every answer is 200 or 429; then
   the server is back to idle: no worker process left, its temporary directory empty.

The script prints Markdown; ``--write`` also writes it (with the command line) to the file.
Figures are what this run measured on this machine; nothing is asserted on a time.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from _common import REPO, machine, table  # noqa: E402

FUZZ_TESTS = sorted(str(p.relative_to(REPO)) for p in (REPO / "tests").glob("test_fuzz_*.py"))
#: The pytest outputs and the tally of the last run (out/ is not committed).
LOG_DIR = REPO / "out"
VIOLATIONS = ("traceback", "hang", "memory", "escape", "partial", "lines", "long line")


#: What the suites found while they were written, and the input that showed it (static text:
#: the history of the fixes; the tables above are this run's).
FOUND = (
    "`build --name ../../escape`, `--name a/b`, a 300-character name: FileNotFoundError / "
    "OSError 36 -> the spec's one name rule (moldgen.spec.designspec.NAME_RE), for CLI, API and serve.",
    "a design TOML with a 5000-digit integer: ValueError (int digit limit) -> `--R = <integer "
    "of 5000 digits> is invalid: allowed [1, 1000] mm` (moldgen.spec.tomlfile).",
    "`profile = 5` in a design TOML: AttributeError -> text fields must be text.",
    "`--Ef 5e-324 --Es 5e-324`: ZeroDivisionError; `--hs 1e-300`: NaN -> layer floor 1e-4 mm, "
    "modulus floor 1e-3 kPa.",
    "`R = 10**400` through the Python API: OverflowError -> a range error.",
    "a 3MF that inflates to 2 GiB: MemoryError under a 1 GiB limit -> refused from the ZIP "
    "directory before inflating; DTDs (billion laughs, XXE) refused; a damaged deflate stream "
    "(zlib.error) or an encrypted entry (RuntimeError) -> one line.",
    "a coupon/actuator CSV with a 200,000-character field: csv.Error traceback -> one line; "
    "long or control-character headers (\\x1e) are shown abbreviated and escaped (coupon "
    "and --profile CSV).",
    "a material.toml constant of 400 digits: TypeError / OverflowError -> one line.",
    "`POST /api/predict` with a template and a name: 500 (load_template got two 'name's).",
    "405 responses without `Allow`; `Allow` missing DELETE on /api/simulate/{job}; "
    "`/api/parts?n_assistors=0.0` accepted -> fixed (schemathesis).",
    "a full disk while writing: OSError traceback -> one line naming the file, nothing left; "
    "kill -9 during the writes left staging files forever -> removed by the next build.",
    "a stopped `moldgen serve` that had run a simulation left its `pymp-*` folder in TMPDIR "
    "(uvicorn re-raises SIGTERM, so atexit never ran) -> removed at shutdown.",
    "`predict --model large --rin 5e-324`: a one-line error naming no option -> names "
    "`--model large`.",
)


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYPOTHESIS_PROFILE", "CI")}
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO), str(REPO / "tests"),
                                                    os.environ.get("PYTHONPATH", "")) if p)
    env.update(extra)
    return env


def _pytest(args: list[str], env: dict) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          "-W", "ignore::DeprecationWarning", *args], cwd=REPO, env=env,
                         capture_output=True, text=True)
    return res.returncode, res.stdout + res.stderr, time.perf_counter() - t0


def _summary(text: str) -> str:
    lines = [ln for ln in text.splitlines() if re.search(r"\d+ (passed|failed)", ln)]
    return lines[-1].strip("= ") if lines else "(no summary)"


# --- 1, 2: suites and faults ---------------------------------------------------------------------
def suites() -> tuple[list[str], dict]:
    out: list[str] = []
    rc, text, secs = _pytest(FUZZ_TESTS, _env())
    default = {"rc": rc, "summary": _summary(text), "seconds": secs}
    with tempfile.NamedTemporaryFile("w", suffix=".jsonl", delete=False) as fh:
        tally_path = fh.name
    rc2, text2, secs2 = _pytest(["-m", "slow", *FUZZ_TESTS, "tests/test_faults.py"],
                                _env(HYPOTHESIS_PROFILE="slow", MOLDGEN_FUZZ_TALLY=tally_path))
    records = [json.loads(ln) for ln in Path(tally_path).read_text().splitlines() if ln]
    os.unlink(tally_path)
    LOG_DIR.mkdir(parents=True, exist_ok=True)
    (LOG_DIR / "reliability-default.log").write_text(text)
    (LOG_DIR / "reliability-slow.log").write_text(text2)
    (LOG_DIR / "reliability-tally.jsonl").write_text("".join(json.dumps(r) + "\n"
                                                             for r in records))
    slow = {"rc": rc2, "summary": _summary(text2), "seconds": secs2}
    if rc2 != 0:
        fails = [ln for ln in text2.splitlines() if ln.startswith(("FAILED", "ERROR"))]
        slow["failures"] = fails[:20]
    return records, {"default": default, "slow": slow}


def family_table(records: list[dict]) -> str:
    fams: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    for r in records:
        c = fams[r["family"]]
        c["cases"] += 1
        c[r["outcome"]] += 1
        for v in r["violations"]:
            c[v if v in VIOLATIONS else "other"] += 1
        c["numeric warnings"] += 1 if r.get("numeric_warnings") else 0
        c["slowest"] = max(c["slowest"], r.get("elapsed_s") or 0.0)
    rows = []
    for fam in sorted(fams):
        c = fams[fam]
        rows.append([fam, c["cases"], c["ok"] + c["killed"], c["error"], c["traceback"],
                     c["hang"], c["memory"], c["escape"], c["partial"],
                     c["lines"] + c["long line"], c["other"], c["numeric warnings"],
                     f"{c['slowest']:.2f}" if c["slowest"] else "-"])
    total = [sum(r[i] for r in rows) for i in range(1, len(rows[0]) - 1)] if rows else []
    rows.append(["**all**", *total, "-"])
    return table(["family", "cases", "succeeded", "refused (exit != 0)", "tracebacks", "hangs",
                  "memory", "escapes", "partial files", "> 3 lines / long", "other", "numeric"
                  " warnings", "slowest case s"], rows)


def fault_tables(records: list[dict]) -> list[str]:
    out = []
    kills = [r for r in records if r["family"] == "kill -9 build"]
    if kills:
        rows = [[i + 1, f"{r['delay_s']:.3f}", "among the writes" if r.get("aimed") else "any",
                 r["state"], r["temp_files_left"], "yes" if r["next_identical"] else "NO",
                 len(r["temp_after_next"]), ", ".join(r["violations"]) or "none"]
                for i, r in enumerate(kills)]
        out += ["kill -9 during `moldgen build --template gripper --no-verify` (a rebuild, "
                "theta 1.0, over the previous build of the same name):", "",
                table(["run", "killed after s", "aimed", "visible files left", "staging temp "
                       "files left", "next build identical", "temp files after it",
                       "violations"], rows), ""]
    for fam, what in (("ENOSPC build", "a full disk at the write layer (budgets 0 B, 50 kB, "
                       "400 kB, all but the report; fresh folder and over a previous build)"),
                      ("concurrent builds", "two builds of one design into one folder at once")):
        rs = [r for r in records if r["family"] == fam]
        if rs:
            bad = collections.Counter(v for r in rs for v in r["violations"])
            ended = collections.Counter(r["outcome"] for r in rs)
            out.append(f"- {what}: {len(rs)} runs, ended {dict(ended)}, violations "
                       f"{dict(bad) or 'none'}.")
    return out


# --- 3: load --------------------------------------------------------------------------------------
def _vmhwm_kb(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"VmHWM:\s+(\d+) kB", text)
    return int(m.group(1)) if m else None


def catalogue_rss(n: int, root: Path) -> dict:
    """``moldgen catalogue --jobs 2`` of ``n`` designs; the parent's peak RSS (VmHWM)."""
    thetas = ",".join(f"{-3.0 + 6.0 * i / (n - 1):.6f}" for i in range(n))
    cmd = [sys.executable, "-m", "moldgen.cli", "catalogue", "--theta", thetas,
           "--parts", "top", "--formats", "stl", "--no-preview", "--no-verify",
           "--tolerance", "0.2", "--jobs", "2", "--out", str(root)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=REPO, env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    peak, samples = 0, []
    while proc.poll() is None:
        v = _vmhwm_kb(proc.pid)
        if v:
            peak = max(peak, v)
            samples.append(v)
        time.sleep(0.05)
    out, err = proc.communicate()
    built = len([p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")])
    return {"designs": n, "rc": proc.returncode, "built_dirs": built,
            "peak_rss_mb": peak / 1024.0, "wall_s": time.perf_counter() - t0,
            "tail": (out + err).strip().splitlines()[-1:] if proc.returncode else []}


def _children(pid: int) -> list[tuple[int, str]]:
    import psutil

    try:
        me = psutil.Process(pid)
        direct = {c.pid for c in me.children()}
        return [(c.pid, " ".join(c.cmdline())[:300], 1 if c.pid in direct else 2)
                for c in me.children(recursive=True)]
    except psutil.Error:
        return []


def serve_load(n_predict: int, concurrency: int, work: Path) -> dict:
    sys.path.insert(0, str(REPO / "tests"))
    os.environ["PYTHONPATH"] = _env()["PYTHONPATH"]
    from serve_server import running_server

    tmp = work / "server-tmp"
    statuses: collections.Counter = collections.Counter()
    sim_status: collections.Counter = collections.Counter()
    errors: list[str] = []
    lat: list[float] = []
    lock = threading.Lock()

    def call(base: str, method: str, path: str, body: dict | None = None) -> tuple[int, bytes]:
        data = json.dumps(body).encode() if body is not None else None
        req = urllib.request.Request(base + path, data=data, method=method,
                                     headers={"content-type": "application/json"})
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return r.status, r.read()
        except urllib.error.HTTPError as exc:
            return exc.code, exc.read()

    with running_server(tmp) as (base, proc):
        idle_before = _children(proc.pid)
        jobs = []
        for i in range(6):  # two run, the others are refused with 429 while they do
            st, body = call(base, "POST", "/api/simulate",
                            {"template": "swimmer", "theta": -1.5 + 0.25 * i, "kind": "as_built"})
            sim_status[st] += 1
            if st == 202:
                jobs.append(json.loads(body)["id"])
            elif st != 429:
                errors.append(f"simulate {st}: {body[:200]!r}")
        running_during = len(_children(proc.pid))

        def one(i: int) -> None:
            t0 = time.perf_counter()
            st, body = call(base, "POST", "/api/predict",
                            {"theta": round(-3 + 6 * i / max(n_predict - 1, 1), 6),
                             "rin": 0.2 * (i % 4), "R": 30.0 + 8.0 * (i % 2)})
            with lock:
                statuses[st] += 1
                lat.append(time.perf_counter() - t0)
                if st not in (200, 429):
                    errors.append(f"predict {st}: {body[:200]!r}")
            if i % 50 == 25:  # more simulate requests while the runs are under way
                st2, body2 = call(base, "POST", "/api/simulate",
                                  {"template": "gripper", "theta": i / 100.0})
                with lock:
                    sim_status[st2] += 1
                    if st2 == 202:
                        jobs.append(json.loads(body2)["id"])
                    elif st2 != 429:
                        errors.append(f"simulate {st2}: {body2[:200]!r}")
        t0 = time.perf_counter()
        with ThreadPoolExecutor(concurrency) as ex:
            list(ex.map(one, range(n_predict)))
        wall = time.perf_counter() - t0
        for job in jobs:  # cancel what still runs; then the server must be idle again
            call(base, "DELETE", f"/api/simulate/{job}")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            if not [c for c in _children(proc.pid) if not _helper(c)]:
                break
            time.sleep(0.2)
        idle_tmp = sorted(p.name for p in tmp.iterdir())
        after = _children(proc.pid)
    left_tmp = sorted(p.name for p in tmp.iterdir())  # after the server stopped
    lat.sort()
    return {"predicts": n_predict, "concurrency": concurrency, "statuses": dict(statuses),
            "simulate_statuses": dict(sim_status), "errors": errors[:10], "wall_s": wall,
            "p50_ms": 1000 * lat[len(lat) // 2], "p99_ms": 1000 * lat[int(len(lat) * 0.99) - 1],
            "children_before": len(idle_before), "children_during": running_during,
            "workers_left": [c for c in after if not _helper(c)],
            "helpers_after": [c[1] for c in after if _helper(c)], "tmp_idle": idle_tmp,
            "tmp_left": left_tmp}


def _helper(child: tuple[int, str, int]) -> bool:
    """multiprocessing's own long-lived helpers (started with the first run, kept for the
    server's life): the forkserver (a child of the server itself; the runs are the
    forkserver's forks, with its command line) and the resource tracker."""
    return ("multiprocessing.forkserver" in child[1] and child[2] == 1) or \
        "resource_tracker" in child[1]


# --- the document ---------------------------------------------------------------------------------
def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", type=Path, default=None)
    ap.add_argument("--skip-suites", action="store_true")
    ap.add_argument("--skip-load", action="store_true")
    ap.add_argument("--catalogue", default="100,300")
    ap.add_argument("--predicts", type=int, default=500)
    ap.add_argument("--concurrency", type=int, default=16)
    args = ap.parse_args()
    doc = ["# Reliability: hostile input, faults and load", "",
           "Generated by `python benchmarks/reliability.py "
           + " ".join(a for a in sys.argv[1:]) + "` (issue 27); do not edit by hand. "
           "Every figure below is what that run measured.", "", f"Machine: {machine()}", ""]
    if not args.skip_suites:
        records, runs = suites()
        d, s = runs["default"], runs["slow"]
        doc += ["## Hostile-input suites", "",
                f"- Default run (`python -m pytest {' '.join(FUZZ_TESTS)}`, the modest budget "
                f"that runs with every `pytest`): {d['summary']}, {d['seconds']:.1f} s wall "
                "for the process (collection and imports included).",
                f"- Slow profile (`HYPOTHESIS_PROFILE=slow python -m pytest -m slow` over the "
                f"same files and tests/test_faults.py): {s['summary']}, {s['seconds']:.0f} s.",
                *(["- Failures: " + "; ".join(s["failures"])] if s.get("failures") else []),
                "- The pytest outputs and every tallied case (its arguments, how it ended, its "
                "time) are left in out/reliability-*.log and out/reliability-tally.jsonl.",
                "", "Cases of the slow run per family, and how each ended (a case is one "
                "command line, API call, HTTP request or fault run; *refused* is a non-zero "
                "exit, a MoldgenError or a 4xx; the violation columns count cases that broke "
                "the oracle of tests/fuzz_support.py -- a traceback, over the time limit "
                "(hang), over the memory limit, a file written outside the output folder "
                "(escape), a partial file, a refusal of more than 3 lines or a line over "
                "1000 characters). *numeric warnings*: cases during which numpy warned "
                "(a printed warning for a user, not a failure).", "",
                family_table(records), "", "## Faults", "", *fault_tables(records), ""]
    if not args.skip_load:
        doc += ["## Load", ""]
        rows = []
        with tempfile.TemporaryDirectory(prefix="moldgen-reliability-") as tmp:
            for n in (int(v) for v in args.catalogue.split(",")):
                r = catalogue_rss(n, Path(tmp) / f"cat{n}")
                rows.append([r["designs"], r["rc"], r["built_dirs"], f"{r['peak_rss_mb']:.1f}",
                             f"{r['wall_s']:.1f}", "; ".join(r["tail"])])
            doc += ["`moldgen catalogue --theta <N values> --parts top --formats stl "
                    "--no-preview --no-verify --tolerance 0.2 --jobs 2` (one run each; the "
                    "parent's VmHWM sampled every 50 ms from /proc):", "",
                    table(["designs", "exit", "design folders", "parent peak RSS MB",
                           "wall s", "error"], rows), ""]
            if len(rows) >= 2:
                a, b = float(rows[0][3]), float(rows[-1][3])
                doc += [f"Parent peak RSS {rows[-1][0]} designs / {rows[0][0]} designs: "
                        f"{b / a:.3f}.", ""]
            s = serve_load(args.predicts, args.concurrency, Path(tmp))
        doc += [f"`moldgen serve` (uvicorn, 127.0.0.1): {s['predicts']} `POST /api/predict` "
                f"requests, {s['concurrency']} at a time, while `POST /api/simulate` runs were "
                "requested (6 before, one every 50 predicts):", "",
                f"- predict answers by status: {s['statuses']}; simulate answers: "
                f"{s['simulate_statuses']}; other failures: {s['errors'] or 'none'}.",
                f"- {s['wall_s']:.1f} s for all predicts; latency p50 {s['p50_ms']:.0f} ms, "
                f"p99 {s['p99_ms']:.0f} ms.",
                f"- server child processes: {s['children_before']} idle before, "
                f"{s['children_during']} with the runs under way; worker processes left after "
                f"the runs were cancelled: {len(s['workers_left'])}; multiprocessing's helpers "
                f"that stay for the server's life: {len(s['helpers_after'])}.",
                f"- the server's TMPDIR once idle: {s['tmp_idle'] or 'empty'} (`pymp-*` is the "
                f"forkserver's socket folder); after the server stopped: "
                f"{s['tmp_left'] or 'empty'}.", ""]
    doc += ["## Defects these suites found (fixed with issue 27)", "",
            *[f"- {d}" for d in FOUND], ""]
    text = "\n".join(doc).rstrip() + "\n"
    print(text)
    if args.write:
        args.write.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
